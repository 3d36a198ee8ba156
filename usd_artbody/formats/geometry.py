"""One entry point for geometry: ``load_geometry(path)`` picks the reader by extension.

=================================  ====================================================
extension                          reader
=================================  ====================================================
``.iv`` (ASCII or binary), ``.wrl``  :func:`usd_artbody.formats.inventor.load_inventor`
``.obj .stl .ply .off .gltf .glb``  :func:`usd_artbody.formats.meshes.load_mesh_file`
``.usd .usda .usdc .usdz``          :func:`usd_artbody.formats.usd_meshes.load_usd_meshes`
=================================  ====================================================
"""

from __future__ import annotations

import os
from pathlib import Path

from usd_artbody.errors import InputError
from usd_artbody.model.faceset import FaceSet
from usd_artbody.progress import report

INVENTOR = (".iv", ".wrl", ".vrml")
MESHES = (".obj", ".stl", ".ply", ".off", ".gltf", ".glb")
USD = (".usd", ".usda", ".usdc", ".usdz")


def load_geometry(path: str | os.PathLike[str], allow_outside: bool = False) -> list[FaceSet]:
    """Read the facesets of any supported geometry file (see the module docstring).

    *allow_outside* lets an Inventor file's ``File`` nodes, and a USD file's sublayers,
    references, payloads and clips, reach outside the file's folder (refused by default).
    """
    p = Path(path)
    if not p.is_file():
        raise InputError("no such file", str(p))
    ext = p.suffix.lower()
    if ext in INVENTOR:
        from usd_artbody.formats.inventor import load_inventor

        return _read(p, load_inventor(p, allow_outside=allow_outside))
    if ext in MESHES:
        from usd_artbody.formats.meshes import load_mesh_file

        return _read(p, load_mesh_file(p))
    if ext in USD:
        from usd_artbody.formats.usd_meshes import load_usd_meshes

        return _read(p, load_usd_meshes(p, allow_outside=allow_outside))
    known = " ".join(INVENTOR + MESHES + USD)
    raise InputError(f"unknown geometry format {ext or '(none)'!r} (known: {known})", str(p))


def _read(path: Path, facesets: list[FaceSet]) -> list[FaceSet]:
    tris = sum(fs.triangle_count() for fs in facesets)
    report(f"read {len(facesets)} facesets ({tris:,} triangles) from {path.name}")
    return facesets
