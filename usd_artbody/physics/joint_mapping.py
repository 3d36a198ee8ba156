"""How each artbody joint type becomes UsdPhysics joints.

UsdPhysics names joint axes only ``X``, ``Y`` or ``Z`` and reads a generic joint's DOFs as
``transX..rotZ`` of the joint frame, rotations composed intrinsically in X, Y, Z order. Our
joints turn about any of their frame's axes, universal joints about ``A`` then the next axis,
ball joints in any rotation order. So both joint frames are turned by ``qAlign``, a proper
rotation taking the *aligned* axes X', Y', Z' onto the joint frame's axes, chosen so that our
DOFs become the aligned frame's DOFs in the order UsdPhysics composes them:

==========================  ========================  =================================
ours                        aligned X', Y', Z'        physics DOFs
==========================  ========================  =================================
revolute / prismatic  A     A, next(A), next²(A)      rotX' / transX'
cylindrical A               A, next(A), next²(A)      rotX', transX'
universal A (q_A · q_B)     A, B = next(A), next²(A)  rotX', rotY'
ball, order "abc"           c, b, ±a                  rotX', rotY', rotZ' (= ±angle a)
(``R = R_c R_b R_a``)
free (not a root)           as ball                   transX'..Z', rotX'..Z'
==========================  ========================  =================================

The sign of Z' keeps qAlign a proper rotation (odd permutations of the axes); a DOF read
along a negated axis has its value and limits negated (``[lo, hi] -> [-hi, -lo]``). The joint
frames are then ``localRot0 = restOrient · qAlign`` (in the parent) and ``localRot1 = qAlign``
(in the child), ``localPos0 = restTranslate``, ``localPos1 = 0``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from usd_artbody.kinematics.rotations import AXIS_INDEX, matrix_to_quat
from usd_artbody.model import joint_types as jt

XYZ = "XYZ"


@dataclass(frozen=True)
class AlignedDof:
    """One of our DOFs as a DOF of the aligned joint frame."""

    source: str  # our DOF name, e.g. "rotY"
    token: str  # the aligned DOF, a UsdPhysics limit/drive instance name: "rotX", "transX"...
    axis: str  # the aligned axis token X/Y/Z
    rotational: bool
    sign: float  # aligned value = sign * our value

    def limits(self, lo: float, hi: float) -> tuple[float, float]:
        """Our ``[lo, hi]`` as limits of the aligned DOF."""
        return (lo, hi) if self.sign > 0 else (-hi, -lo)


def aligned_axes(joint_type: str, axis: str, order: str) -> tuple[tuple[int, int, int], tuple]:
    """``(perm, signs)``: aligned axis k is ``signs[k] * e[perm[k]]`` of the joint frame."""
    if joint_type in ("ball", "free"):
        a, b, c = (AXIS_INDEX[ch] for ch in order)
        perm = (c, b, a)
        m = np.eye(3)[:, list(perm)]
        return perm, (1.0, 1.0, float(np.sign(np.linalg.det(m))))
    i = AXIS_INDEX[axis] if joint_type != "fixed" else 0
    return (i, (i + 1) % 3, (i + 2) % 3), (1.0, 1.0, 1.0)


def q_align(joint_type: str, axis: str, order: str) -> np.ndarray:
    """The quaternion (w, x, y, z) of the rotation taking X', Y', Z' to the aligned axes."""
    perm, signs = aligned_axes(joint_type, axis, order)
    m = np.zeros((3, 3))
    for k in range(3):
        m[perm[k], k] = signs[k]
    return matrix_to_quat(m)


def aligned_dofs(joint_type: str, axis: str, order: str) -> tuple[AlignedDof, ...]:
    """Our DOFs of a joint, in value order, as DOFs of its aligned frame."""
    perm, signs = aligned_axes(joint_type, axis, order)
    out = []
    for d in jt.dofs_of(joint_type, axis):
        k = perm.index(AXIS_INDEX[d.axis])
        kind = "rot" if d.rotational else "trans"
        out.append(AlignedDof(d.name, f"{kind}{XYZ[k]}", XYZ[k], d.rotational, signs[k]))
    return tuple(out)


def stacked_order(dofs: tuple[AlignedDof, ...]) -> list[AlignedDof]:
    """The order in which stacked 1-DOF joints reproduce the motion when composed one after
    the other in the child's frame (MuJoCo's rule): translations first, then rotations about
    X', Y', Z' (intrinsic, the UsdPhysics D6 order)."""
    return sorted(dofs, key=lambda d: (d.rotational, d.axis))


__all__ = ["AlignedDof", "aligned_axes", "aligned_dofs", "q_align", "stacked_order"]
