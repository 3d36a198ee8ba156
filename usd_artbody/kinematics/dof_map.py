"""Compiled DOF layout of a rig: DOF values -> local matrices for every joint in a few numpy
calls, vectorised over joints and frames (no per-joint Python loop).

Every joint type's rotation is a product of at most three rotations about coordinate axes of
the joint frame (revolute: 1, universal: 2, ball/free: 3, in matrix-product order), and its
translation puts at most three DOF values on coordinate axes. The map stores, per joint, the
axis and DOF index of each of the three rotation slots (index -1: identity) and of each
translation axis, so that::

    R_local = R_rest @ Rot(slot0) @ Rot(slot1) @ Rot(slot2)
    t_local = t_rest + R_rest @ t_dof
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from usd_artbody.kinematics.rotations import AXIS_INDEX, quat_to_matrix

_EYE = np.eye(4)

# Rotation about axis a by angle g: R = B + cos(g) C + sin(g) S.
_B = np.zeros((3, 3, 3))
_C = np.zeros((3, 3, 3))
_S = np.zeros((3, 3, 3))
for _a in range(3):
    _b, _c = (_a + 1) % 3, (_a + 2) % 3
    _B[_a, _a, _a] = 1.0
    _C[_a, _b, _b] = _C[_a, _c, _c] = 1.0
    _S[_a, _c, _b] = 1.0
    _S[_a, _b, _c] = -1.0


class DofMap:
    """Per-joint slots mapping a flat DOF vector to local matrices; see the module docstring."""

    def __init__(
        self,
        types: Sequence[str],
        axes: Sequence[str],
        orders: Sequence[str],
        rest_translate: np.ndarray,
        rest_orient: np.ndarray,
    ) -> None:
        n = len(types)
        self.count = n
        rot_axis = np.zeros((n, 3), dtype=np.int64)
        rot_dof = np.full((n, 3), -1, dtype=np.int64)
        trans_dof = np.full((n, 3), -1, dtype=np.int64)
        k = 0
        for i, (jtype, axis, order) in enumerate(zip(types, axes, orders, strict=True)):
            a = AXIS_INDEX[axis]
            if jtype == "revolute":
                rot_axis[i, 0], rot_dof[i, 0] = a, k
                k += 1
            elif jtype == "prismatic":
                trans_dof[i, a] = k
                k += 1
            elif jtype == "cylindrical":
                rot_axis[i, 0], rot_dof[i, 0] = a, k
                trans_dof[i, a] = k + 1
                k += 2
            elif jtype == "universal":
                rot_axis[i, :2] = a, (a + 1) % 3
                rot_dof[i, :2] = k, k + 1
                k += 2
            elif jtype in ("ball", "free"):
                if jtype == "free":
                    trans_dof[i] = k, k + 1, k + 2
                    k += 3
                # Extrinsic order: the first axis of the order is applied first, i.e. it is
                # the last factor of the matrix product.
                for slot, ch in enumerate(reversed(order)):
                    rot_axis[i, slot] = AXIS_INDEX[ch]
                    rot_dof[i, slot] = k + AXIS_INDEX[ch]
                k += 3
        self.dof_count = k
        self._rot_axis = rot_axis
        self._rot_dof = np.where(rot_dof < 0, k, rot_dof)  # index k reads an appended zero
        self._trans_dof = np.where(trans_dof < 0, k, trans_dof)
        self._B = _B[rot_axis]  # (n, 3, 3, 3)
        self._C = _C[rot_axis]
        self._S = _S[rot_axis]
        self.rest_rotation = quat_to_matrix(np.asarray(rest_orient, dtype=np.float64))
        self.rest_translate = np.asarray(rest_translate, dtype=np.float64)

    def _local_into(self, values: np.ndarray, out: np.ndarray) -> None:
        """Write local matrices of one flat DOF vector into ``out[:n]`` (a (n+1, 4, 4) buffer)."""
        padded = self._pad
        padded[:-1] = values
        ang = np.radians(padded[self._rot_dof])
        m = self._m
        np.multiply(np.cos(ang)[..., None, None], self._C, out=m)
        m += self._B
        m += np.sin(ang)[..., None, None] * self._S
        rot = out[:-1, :3, :3]
        np.matmul(self.rest_rotation, m[:, 0], out=self._r1)
        np.matmul(self._r1, m[:, 1], out=self._r2)
        np.matmul(self._r2, m[:, 2], out=rot)
        tdof = padded[self._trans_dof]
        out[:-1, :3, 3] = self.rest_translate
        out[:-1, :3, 3] += (self.rest_rotation @ tdof[..., None])[..., 0]

    def world_matrices_one(
        self, rounds: list[np.ndarray], values: np.ndarray, root: np.ndarray | None
    ) -> np.ndarray:
        """World matrices ``(n, 4, 4)`` of one pose: the fast path for a single frame."""
        if not hasattr(self, "_buf"):
            n = self.count
            self._pad = np.zeros(self.dof_count + 1)
            self._m = np.empty((n, 3, 3, 3))
            self._r1 = np.empty((n, 3, 3))
            self._r2 = np.empty((n, 3, 3))
            self._buf = np.zeros((n + 1, 4, 4))
            self._buf[:, 3, 3] = 1.0
            self._buf[n] = np.eye(4)
        a = self._buf
        self._local_into(np.asarray(values, dtype=np.float64), a)
        for anc in rounds:
            a = a[anc] @ a
        w = a[:-1]
        if root is not None and not np.array_equal(root, _EYE):
            w = root @ w
        return w

    def local_matrices(self, values: np.ndarray) -> np.ndarray:
        """Local 4x4 matrices ``(..., n, 4, 4)`` of flat DOF values ``(..., dof_count)``."""
        values = np.asarray(values, dtype=np.float64)
        padded = np.concatenate([values, np.zeros((*values.shape[:-1], 1))], axis=-1)
        ang = np.radians(padded[..., self._rot_dof])  # (..., n, 3)
        m = (
            self._B
            + np.cos(ang)[..., None, None] * self._C
            + np.sin(ang)[..., None, None] * self._S
        )
        rot = self.rest_rotation @ m[..., 0, :, :] @ m[..., 1, :, :] @ m[..., 2, :, :]
        tdof = padded[..., self._trans_dof]  # (..., n, 3)
        trans = self.rest_translate + (self.rest_rotation @ tdof[..., None])[..., 0]
        out = np.zeros((*values.shape[:-1], self.count, 4, 4))
        out[..., :3, :3] = rot
        out[..., :3, 3] = trans
        out[..., 3, 3] = 1.0
        return out


def jump_pointers(parents: np.ndarray) -> list[np.ndarray]:
    """Ancestor tables for pointer-jumping propagation: rounds of ``A = A[anc] @ A``.

    Index n is an identity sentinel. After ``len(result)`` rounds every joint's matrix is the
    product of its whole chain.
    """
    n = len(parents)
    anc = np.where(np.asarray(parents) < 0, n, parents)
    anc = np.concatenate([anc, [n]])
    rounds = []
    while np.any(anc[:n] != n):
        rounds.append(anc.copy())
        anc = anc[anc]
    return rounds


def propagate_jumping(rounds: list[np.ndarray], local: np.ndarray, root: np.ndarray) -> np.ndarray:
    """World matrices by pointer jumping: ``log2(depth)`` batched matmuls instead of one per
    tree level (fast for one or a few poses)."""
    lead = local.shape[:-3]
    a = np.concatenate([local, np.broadcast_to(np.eye(4), (*lead, 1, 4, 4))], axis=-3)
    for anc in rounds:
        a = a[..., anc, :, :] @ a
    return root @ a[..., :-1, :, :]
