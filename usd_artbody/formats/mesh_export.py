"""The posed skin as plain mesh files (glTF/GLB, OBJ, PLY, STL, OFF), for tools that do not read
USD: every visible Mesh and implicit prim of the stage at one time code, in world space, one
named mesh per prim (glTF nodes, OBJ objects; PLY, STL and OFF hold one mesh, so the pieces are
concatenated), with its display colour. Written by trimesh's exporters, atomically.

The geometry is what :func:`usd_artbody.stage.render.gather` draws, so a file matches the pictures;
polygons are fan-triangulated (glTF and STL hold triangles only). No skeleton or animation goes
into these formats: for a rig that moves in a DCC use ``artbody export-skel`` (UsdSkel) or
``artbody export-gltf``.

Conventions: glTF states its own (Y up, metres), so a glTF/GLB file is converted to them from the
stage's ``upAxis`` and ``metersPerUnit`` (a Z-up millimetre stage comes out 1/1000 the size and
turned upright). OBJ, PLY, STL and OFF state no up axis nor unit: their points keep the stage's,
and :func:`export_meshes` says which they are.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pxr import Usd, UsdGeom

from usd_artbody.errors import ArtBodyError
from usd_artbody.formats import table
from usd_artbody.formats.names import prim_names
from usd_artbody.kinematics.rotations import up_axis_turn
from usd_artbody.model.faceset import fan_triangles
from usd_artbody.stage.authoring import atomic_output

MESH_FORMATS = table.extensions(writes="mesh")
"""What export-mesh writes: the table's formats that write ``mesh``."""

GLTF_EXTENSIONS = table.named("gltf").extensions


def stage_units(stage: Usd.Stage) -> tuple[str, float]:
    """The stage's up axis (``"Y"`` or ``"Z"``) and metersPerUnit."""
    up = "Z" if UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z else "Y"
    return up, float(UsdGeom.GetStageMetersPerUnit(stage))


def to_target(stage: Usd.Stage, ext: str) -> tuple[np.ndarray, str]:
    """The 3x3 linear map from the stage's space to the conventions of the format *ext*, and a
    phrase saying what was done: glTF's Y up and metres for ``.glb``/``.gltf``; the identity
    for the formats that state no units (their points keep the stage's)."""
    up, mpu = stage_units(stage)
    if ext in GLTF_EXTENSIONS:
        return up_axis_turn(
            up, "Y"
        ) * mpu, f"from the stage's {up} up, {mpu:g} m/unit to glTF's Y up, metres"
    return np.eye(3), f"in the stage's {up} up, {mpu:g} m/unit ({ext} states no units)"


def export_meshes(stage: Usd.Stage, out: str | Path, time: float | None = None) -> dict:
    """Write the stage's visible geometry at *time* (default: the default time) to *out*, whose
        extension picks the format (:data:`MESH_FORMATS`), converted to its conventions
    (:func:`to_target`). Returns ``{"meshes", "triangles", "units"}`` (``units``: what was done
    about up axis and unit, for the command's message)."""
    import trimesh

    from usd_artbody.stage.render import gather

    out = Path(out)
    ext = out.suffix.lower()
    if ext not in MESH_FORMATS:
        raise ArtBodyError(f"{out}: export-mesh writes {', '.join(MESH_FORMATS)}")
    geoms = gather(stage, time, "display")
    if not geoms:
        raise ArtBodyError(f"{stage.GetRootLayer().identifier}: no geometry to export")
    linear, units = to_target(stage, ext)
    scene = trimesh.Scene()
    meshes = []
    names = prim_names([g.path.rsplit("/", 1)[-1] for g in geoms])  # the pieces' prim names
    for g, name in zip(geoms, names, strict=True):
        faces = fan_triangles(g.counts, g.indices)
        rgba = np.array([*(round(255 * c) for c in g.color), 255], dtype=np.uint8)
        mesh = trimesh.Trimesh(
            vertices=np.asarray(g.points, dtype=np.float64) @ linear.T,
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
    return {"meshes": len(meshes), "triangles": triangles, "units": units}
