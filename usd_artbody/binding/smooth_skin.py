"""Smooth skins on a stage, deformed by their weights: the meshes under ``/<Body>/SmoothSkin``
(points at bind in body space, ``artbody:skin:*`` influences, the bind matrices on the scope)
posed at a time by linear blend skinning — ``p' = R · Σ_k w_k W_jk(t) B_jk⁻¹ p`` with ``W``
the joints' body-space matrices at t, ``B`` the bind matrices and ``R`` the body's own
transform — for drawing, and one joint's weights per face for a heat map."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pxr import Usd, UsdGeom

from usd_artbody.binding.skinning import lbs, skinning_matrices
from usd_artbody.errors import ModelError
from usd_artbody.model import schema as S


@dataclass
class PosedSkin:
    """One smooth skin mesh posed at a time, in world space."""

    path: str
    points: np.ndarray  # (N, 3) world
    counts: np.ndarray
    indices: np.ndarray
    joint_indices: np.ndarray  # (N, k), Rig order
    weights: np.ndarray  # (N, k)
    joint_names: list[str]
    joint_ids: np.ndarray  # (J,) artbody joint ids, Rig order

    def dominant_joints(self) -> np.ndarray:
        """(F,) per face the joint (Rig index) with the largest summed corner weight."""
        from usd_artbody.binding.bone_heat import face_joints

        return face_joints(self.counts, self.indices, self.joint_indices, self.weights)

    def joint_weight(self, joint: str) -> np.ndarray:
        """(N,) the weight of *joint* at each point (0 where it has no influence)."""
        if joint not in self.joint_names:
            raise ModelError(
                f"no joint {joint!r} in the skeleton of {self.path} (joints: "
                f"{', '.join(self.joint_names[:8])}{', ...' if len(self.joint_names) > 8 else ''})"
            )
        j = self.joint_names.index(joint)
        return np.where(self.joint_indices == j, self.weights, 0.0).sum(axis=1)

    def face_values(self, values: np.ndarray) -> np.ndarray:
        """Per-point *values* averaged over each face's corners, (F,)."""
        starts = np.concatenate(([0], np.cumsum(self.counts)[:-1]))
        return np.add.reduceat(values[self.indices], starts) / self.counts


def posed_smooth_skins(stage: Usd.Stage, time: float | None = None) -> list[PosedSkin]:
    """Every body's smooth skins on *stage*, posed at *time* (default: the authored defaults)."""
    from usd_artbody.kinematics.rig import Rig, read_local
    from usd_artbody.model.body import Body

    out: list[PosedSkin] = []
    for prim in stage.Traverse():
        if prim.GetName() != S.SMOOTH_SKIN or not prim.GetAttribute(S.SKIN_BIND_TRANSFORMS):
            continue
        body = Body(prim.GetParent())
        rig = Rig.from_body(body, time)
        stored = prim.GetAttribute(S.SKIN_BIND_TRANSFORMS).Get()
        if rig.count == 0 or stored is None or len(stored) != rig.count:
            continue
        bind = np.array([np.array(m).T for m in stored])
        q, t = read_local(body, rig, time)
        skin = skinning_matrices(rig.world_matrices(q, t, space="body"), bind)
        root = rig.root_matrix
        tc = Usd.TimeCode.Default() if time is None else Usd.TimeCode(time)
        for child in prim.GetChildren():
            if not child.IsA(UsdGeom.Mesh):
                continue
            mesh = UsdGeom.Mesh(child)
            k = int(child.GetAttribute(S.SKIN_INFLUENCES).Get() or 0)
            pts = mesh.GetPointsAttr().Get(tc)
            if k <= 0 or pts is None:
                continue
            pts = np.asarray(pts, dtype=np.float64)
            ji = np.asarray(child.GetAttribute(S.SKIN_JOINT_INDICES).Get()).reshape(-1, k)
            jw = np.asarray(child.GetAttribute(S.SKIN_JOINT_WEIGHTS).Get()).reshape(-1, k)
            posed = lbs(pts, ji, jw, skin)
            world = posed @ root[:3, :3].T + root[:3, 3]
            out.append(
                PosedSkin(
                    str(child.GetPath()),
                    world,
                    np.asarray(mesh.GetFaceVertexCountsAttr().Get(tc)),
                    np.asarray(mesh.GetFaceVertexIndicesAttr().Get(tc)),
                    ji,
                    jw.astype(np.float64),
                    list(rig.names),
                    np.asarray(rig.ids),
                )
            )
    return out


def heat_colors(values: np.ndarray) -> np.ndarray:
    """A blue (0) -> green -> yellow -> red (1) ramp for values in 0..1, (F, 3)."""
    v = np.clip(np.asarray(values, dtype=np.float64), 0.0, 1.0)
    stops = np.array([[0.15, 0.2, 0.75], [0.1, 0.7, 0.35], [0.95, 0.85, 0.1], [0.85, 0.1, 0.1]])
    x = v * (len(stops) - 1)
    i = np.minimum(x.astype(int), len(stops) - 2)
    f = (x - i)[:, None]
    return stops[i] * (1 - f) + stops[i + 1] * f
