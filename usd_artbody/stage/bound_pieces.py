"""The bound skin of a body as the stage holds it: every Mesh or kept implicit prim under a
joint (the rigid binding's pieces), with the joint it hangs under and its points in that
joint's frame. Read by the UsdSkel export and the physics export alike."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from pxr import Usd, UsdGeom

from usd_artbody.formats.usd.meshes import implicit_shape
from usd_artbody.kinematics.rig import Rig
from usd_artbody.model import schema as S
from usd_artbody.model.body import Body
from usd_artbody.stage.matrices import from_gf

IMPLICIT = ("Cube", "Sphere", "Cylinder", "Cone")


@dataclass
class BoundPiece:
    """One bound Gprim: its path and name, the rig index of its joint, its points in that
    joint's frame (any transform between joint and prim applied), topology and colour."""

    path: str
    name: str
    joint: int
    points: np.ndarray
    counts: np.ndarray
    indices: np.ndarray
    color: Any


def bound_pieces(body: Body, rig: Rig) -> list[BoundPiece]:
    """Every Mesh and implicit Cube/Sphere/Cylinder/Cone under one of *rig*'s joints (smooth
    skins under ``SmoothSkin`` left out), in stage order; implicit prims tessellated in their
    own space as the readers do."""
    index = {p: i for i, p in enumerate(rig.paths)}
    smooth = body.path.AppendChild(S.SMOOTH_SKIN)
    cache = UsdGeom.XformCache()
    out = []
    for prim in Usd.PrimRange(body.prim):
        if not prim.IsA(UsdGeom.Gprim) or prim.GetPath().HasPrefix(smooth):
            continue
        parent = prim.GetParent()
        while parent and str(parent.GetPath()) not in index and parent != body.prim:
            parent = parent.GetParent()
        if not parent or parent == body.prim:
            continue
        if prim.IsA(UsdGeom.Mesh):
            mesh = UsdGeom.Mesh(prim)
            pts = np.asarray(mesh.GetPointsAttr().Get() or [], dtype=np.float64).reshape(-1, 3)
            counts = np.asarray(mesh.GetFaceVertexCountsAttr().Get() or [], dtype=np.int64)
            idx = np.asarray(mesh.GetFaceVertexIndicesAttr().Get() or [], dtype=np.int64)
        elif prim.GetTypeName() in IMPLICIT:
            pts, counts, idx, _ = implicit_shape(prim)
        else:
            continue
        rel = from_gf(cache.ComputeRelativeTransform(prim, parent)[0])
        out.append(
            BoundPiece(
                str(prim.GetPath()),
                prim.GetName(),
                index[str(parent.GetPath())],
                pts @ rel[:3, :3].T + rel[:3, 3],
                counts,
                idx,
                UsdGeom.Gprim(prim).GetDisplayColorAttr().Get(),
            )
        )
    return out
