"""Rig: a numpy snapshot of a body, compiled from the stage (like UsdSkel's topology).

Joints are in depth-first order (parents before children), indexed 0..n-1; ``parents[i]`` is
the index of joint i's parent or -1 for a joint directly under the body prim. Spaces, as in
UsdSkel: *local* (a joint in its parent's frame), *body* (below the body prim's own xformOps)
and *world* (the stage's world space, through the body prim's local-to-world matrix).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from pxr import Usd

from usd_artbody.kinematics import fk
from usd_artbody.kinematics.dof_map import DofMap, jump_pointers, propagate_jumping
from usd_artbody.kinematics.rotations import quat_normalize, rigid_matrix
from usd_artbody.model import joint_types as jt

if TYPE_CHECKING:  # for annotations only: the rig reads a Body it is handed
    from usd_artbody.model.body import Body


@dataclass
class Rig:
    """Arrays describing a body's joint tree; see the module docstring for the spaces."""

    body_path: str
    ids: np.ndarray
    names: list[str]
    paths: list[str]
    parents: np.ndarray
    types: list[str]
    axes: list[str]
    rotation_orders: list[str]
    limits_min: list[np.ndarray]
    limits_max: list[np.ndarray]
    link_lengths: np.ndarray
    rest_translate: np.ndarray
    rest_orient: np.ndarray
    root_matrix: np.ndarray = field(default_factory=lambda: np.eye(4))
    _dof_map: tuple | None = field(default=None, init=False, repr=False, compare=False)

    # -- compiling -----------------------------------------------------------------------------
    @classmethod
    def from_body(cls, body: Body, time: float | None = None) -> Rig:
        """Compile the snapshot of *body*; *time* picks the root transform's sample."""
        joints = body.joints()
        index = {j.path: i for i, j in enumerate(joints)}
        parents = np.array(
            [index.get(j.prim.GetParent().GetPath(), -1) for j in joints], dtype=np.int64
        )
        lims = [j.limits for j in joints]
        return cls(
            body_path=str(body.path),
            ids=np.array([j.id for j in joints], dtype=np.int64),
            names=[j.name for j in joints],
            paths=[str(j.path) for j in joints],
            parents=parents,
            types=[j.joint_type for j in joints],
            axes=[j.axis for j in joints],
            rotation_orders=[j.rotation_order for j in joints],
            limits_min=[lo for lo, _ in lims],
            limits_max=[hi for _, hi in lims],
            link_lengths=np.array([j.link_length for j in joints], dtype=np.float64),
            rest_translate=np.array([j.rest_translate for j in joints]).reshape(-1, 3),
            rest_orient=quat_normalize(np.array([j.rest_orient for j in joints]).reshape(-1, 4)),
            root_matrix=body.root_transform(time),
        )

    # -- basic facts ---------------------------------------------------------------------------
    @property
    def count(self) -> int:
        return len(self.names)

    @property
    def dof_counts(self) -> np.ndarray:
        return np.array([jt.dof_count(t) for t in self.types], dtype=np.int64)

    @property
    def dof_offsets(self) -> np.ndarray:
        """Start of each joint's values in a flat DOF vector (length n + 1)."""
        return np.concatenate([[0], np.cumsum(self.dof_counts)])

    @property
    def dof_names(self) -> list[str]:
        """``joint.dof`` names of the flat DOF vector."""
        return [
            f"{n}.{d.name}"
            for n, t, a in zip(self.names, self.types, self.axes, strict=True)
            for d in jt.dofs_of(t, a)
        ]

    def index(self, name_or_id: str | int) -> int:
        """Index of a joint by name or id."""
        if isinstance(name_or_id, (int, np.integer)):
            hits = np.nonzero(self.ids == name_or_id)[0]
            if hits.size:
                return int(hits[0])
        elif name_or_id in self.names:
            return self.names.index(name_or_id)
        raise KeyError(name_or_id)

    def levels(self) -> list[np.ndarray]:
        return fk.levels(self.parents)

    # -- poses ---------------------------------------------------------------------------------
    def rest_dofs(self) -> np.ndarray:
        """The flat DOF vector of the rest pose (all zeros)."""
        return np.zeros(int(self.dof_offsets[-1]))

    def local_from_dofs(self, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Local (orient (..., n, 4), translate (..., n, 3)) from flat DOF values (..., ndof)."""
        values = np.asarray(values, dtype=np.float64)
        lead = values.shape[:-1]
        q = np.empty((*lead, self.count, 4))
        t = np.empty((*lead, self.count, 3))
        off = self.dof_offsets
        for i in range(self.count):
            q[..., i, :], t[..., i, :] = jt.local_from_dofs(
                self.types[i],
                self.axes[i],
                self.rotation_orders[i],
                self.rest_translate[i],
                self.rest_orient[i],
                values[..., off[i] : off[i + 1]],
            )
        return q, t

    def dofs_from_local(self, q: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Flat DOF values (..., ndof) from local transforms (..., n, 4) and (..., n, 3)."""
        parts = [
            jt.dofs_from_local(
                self.types[i],
                self.axes[i],
                self.rotation_orders[i],
                self.rest_translate[i],
                self.rest_orient[i],
                q[..., i, :],
                t[..., i, :],
                (self.limits_min[i], self.limits_max[i]),
            )
            for i in range(self.count)
        ]
        return np.concatenate(parts, axis=-1) if parts else np.zeros((*q.shape[:-2], 0))

    def clamp(self, values: np.ndarray) -> np.ndarray:
        """Flat DOF values clamped into every joint's limits."""
        out = np.array(values, dtype=np.float64, copy=True)
        off = self.dof_offsets
        for i in range(self.count):
            lo, hi = self.limits_min[i], self.limits_max[i]
            if lo.size:
                out[..., off[i] : off[i + 1]] = np.clip(out[..., off[i] : off[i + 1]], lo, hi)
        return out

    # -- forward kinematics --------------------------------------------------------------------
    def world_matrices(self, q: np.ndarray, t: np.ndarray, space: str = "world") -> np.ndarray:
        """World (or ``space="body"``) matrices ``(..., n, 4, 4)`` from local transforms."""
        local = rigid_matrix(q, t)
        root = self.root_matrix if space == "world" else np.eye(4)
        return fk.propagate_matrices(self.parents, local, root)

    def fk(self, values: np.ndarray | None = None, space: str = "world") -> np.ndarray:
        """World (or body-space) matrices ``(..., n, 4, 4)`` of poses given as flat DOF values
        ``(..., ndof)`` (None: the rest pose).

        Uses the compiled :class:`~usd_artbody.kinematics.dof_map.DofMap` and pointer-jumping
        propagation: a handful of numpy calls whatever the number of joints or frames.
        """
        values = self.rest_dofs() if values is None else np.asarray(values, dtype=np.float64)
        dm, rounds = self._compiled()
        root = self.root_matrix if space == "world" else None
        if values.ndim == 1:
            return dm.world_matrices_one(rounds, values, root).copy()
        return propagate_jumping(
            rounds, dm.local_matrices(values), np.eye(4) if root is None else root
        )

    def _compiled(self) -> tuple[DofMap, list[np.ndarray]]:
        if self._dof_map is None:
            self._dof_map = (
                DofMap(
                    self.types,
                    self.axes,
                    self.rotation_orders,
                    self.rest_translate,
                    self.rest_orient,
                ),
                jump_pointers(self.parents),
            )
        return self._dof_map

    def link_points(self, world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Origins and link end points ``(..., n, 3)`` of world matrices ``(..., n, 4, 4)``."""
        return fk.link_points(world, self.link_lengths)

    def rest_body_space(self) -> tuple[np.ndarray, np.ndarray]:
        """Body-space rest (orientation (n, 4), position (n, 3)) of every joint."""
        q = self.rest_orient.T[:, :, None]
        t = self.rest_translate.T[:, :, None]
        wq, wt = fk.propagate_rigid(self.parents, q, t)
        return wq[:, :, 0].T.copy(), wt[:, :, 0].T.copy()


def read_local(body: Body, rig: Rig, time: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The authored local transforms ``(n, 4)``, ``(n, 3)`` of *rig*'s joints at *time*."""
    stage = body.stage
    q = np.empty((rig.count, 4))
    t = np.empty((rig.count, 3))
    tc = Usd.TimeCode.Default() if time is None else Usd.TimeCode(time)
    from usd_artbody.model.body import Joint

    for i, p in enumerate(rig.paths):
        q[i], t[i] = Joint(stage.GetPrimAtPath(p)).local_transform(tc)
    return q, t
