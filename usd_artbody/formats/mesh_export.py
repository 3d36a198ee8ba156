"""The posed skin as plain mesh files (glTF/GLB, OBJ, PLY, STL, OFF), for tools that do not read
USD: every visible Mesh and implicit prim of the stage at one time code, in world space, one
named mesh per prim (glTF nodes, OBJ objects; PLY, STL and OFF hold one mesh, so the pieces are
concatenated), with its display colour. Written by trimesh's exporters, atomically.

The geometry is what :func:`usd_artbody.stage.render.gather` draws, so a file matches the pictures;
polygons are fan-triangulated (glTF and STL hold triangles only). No skeleton or animation goes
into these formats: for a rig that moves in a DCC use ``artbody export-skel`` (UsdSkel).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pxr import Usd

from usd_artbody.errors import ArtBodyError
from usd_artbody.formats import table
from usd_artbody.formats.names import prim_names
from usd_artbody.model.faceset import fan_triangles
from usd_artbody.stage.authoring import atomic_output

MESH_FORMATS = table.extensions(writes="mesh")
"""What export-mesh writes: the table's formats that write ``mesh``."""


def export_meshes(stage: Usd.Stage, out: str | Path, time: float | None = None) -> dict:
    """Write the stage's visible geometry at *time* (default: the default time) to *out*, whose
    extension picks the format (:data:`MESH_FORMATS`). Returns ``{"meshes", "triangles"}``."""
    import trimesh

    from usd_artbody.stage.render import gather

    out = Path(out)
    ext = out.suffix.lower()
    if ext not in MESH_FORMATS:
        raise ArtBodyError(f"{out}: export-mesh writes {', '.join(MESH_FORMATS)}")
    geoms = gather(stage, time, "display")
    if not geoms:
        raise ArtBodyError(f"{stage.GetRootLayer().identifier}: no geometry to export")
    scene = trimesh.Scene()
    meshes = []
    names = prim_names([g.path.rsplit("/", 1)[-1] for g in geoms])  # the pieces' prim names
    for g, name in zip(geoms, names, strict=True):
        faces = fan_triangles(g.counts, g.indices)
        rgba = np.array([*(round(255 * c) for c in g.color), 255], dtype=np.uint8)
        mesh = trimesh.Trimesh(
            vertices=np.asarray(g.points, dtype=np.float64),
            faces=faces,
            face_colors=np.tile(rgba, (len(faces), 1)),
            process=False,
        )
        scene.add_geometry(mesh, node_name=name, geom_name=name)
        meshes.append(mesh)
    triangles = int(sum(len(m.faces) for m in meshes))
    with atomic_output(out) as tmp:
        if ext in (".glb", ".gltf", ".obj"):
            if ext == ".gltf":
                # A .gltf with its buffers embedded, one file (no .bin beside it).
                data = trimesh.exchange.gltf.export_gltf(scene, embed_buffers=True)
                Path(tmp).write_bytes(data["model.gltf"])
            else:
                scene.export(str(tmp), file_type=ext[1:])
        else:
            trimesh.util.concatenate(meshes).export(str(tmp), file_type=ext[1:])
    return {"meshes": len(meshes), "triangles": triangles}
