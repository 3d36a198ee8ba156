"""Joint types: their degrees of freedom, limits, and DOF values <-> local transforms.

The paper (section 2.1) names revolute, prismatic (translational), cylindrical, universal and
free (ball) joints; we add ``free`` with translations for a body's root and ``fixed`` for
rigid attachments. DOFs act in the joint frame (the frame given by the joint's rest translate
and rest orient in its parent's frame):

============  =========================  ===================================================
type          DOFs (in order)            motion in the joint frame
============  =========================  ===================================================
revolute      rot<A>                     rotation about axis A
prismatic     trans<A>                   translation along axis A
cylindrical   rot<A>, trans<A>           rotation about and translation along axis A
universal     rot<A>, rot<B>             rotation about A, then about the rotated next axis B
                                         (X->Y, Y->Z, Z->X): ``q = q_A * q_B``
ball          rotX, rotY, rotZ           Euler angles applied in the joint's rotation order
free          transX..Z, rotX..Z         translation, then rotation as ball
fixed         (none)                     none
============  =========================  ===================================================

Rotations are degrees, translations stage units. The local transform of a joint is then
``translate = restTranslate + restOrient * t_dof`` and ``orient = restOrient * q_dof``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from usd_artbody.errors import LimitError, ModelError
from usd_artbody.kinematics.rotations import (
    AXIS_INDEX,
    angle_about,
    euler_to_quat,
    quat_about,
    quat_conj,
    quat_identity,
    quat_mul,
    quat_rotate,
    quat_to_euler,
    quat_to_matrix,
    wrap_degrees,
)

JOINT_TYPES = ("revolute", "prismatic", "cylindrical", "universal", "ball", "free", "fixed")
NEXT_AXIS = {"X": "Y", "Y": "Z", "Z": "X"}


@dataclass(frozen=True)
class Dof:
    """One degree of freedom: its name and whether it rotates (degrees) or slides (units)."""

    name: str
    rotational: bool
    axis: str


def dofs_of(joint_type: str, axis: str = "X") -> tuple[Dof, ...]:
    """The degrees of freedom of a joint type, in value order."""
    if joint_type not in JOINT_TYPES:
        raise ModelError(
            f"unknown joint type {joint_type!r} (expected one of {', '.join(JOINT_TYPES)})"
        )
    if axis not in AXIS_INDEX:
        raise ModelError(f"unknown axis {axis!r} (expected X, Y or Z)")
    rot3 = tuple(Dof(f"rot{a}", True, a) for a in "XYZ")
    trans3 = tuple(Dof(f"trans{a}", False, a) for a in "XYZ")
    table = {
        "revolute": (Dof(f"rot{axis}", True, axis),),
        "prismatic": (Dof(f"trans{axis}", False, axis),),
        "cylindrical": (Dof(f"rot{axis}", True, axis), Dof(f"trans{axis}", False, axis)),
        "universal": (
            Dof(f"rot{axis}", True, axis),
            Dof(f"rot{NEXT_AXIS[axis]}", True, NEXT_AXIS[axis]),
        ),
        "ball": rot3,
        "free": trans3 + rot3,
        "fixed": (),
    }
    return table[joint_type]


def dof_count(joint_type: str) -> int:
    """Number of DOFs of a joint type."""
    return len(dofs_of(joint_type))


def dof_motion(
    joint_type: str, axis: str, order: str, values: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The joint-frame motion of DOF values ``(..., ndof)``: quaternions and translations.

    Returns ``(q_dof (..., 4), t_dof (..., 3))``.
    """
    values = np.asarray(values, dtype=np.float64)
    n = dof_count(joint_type)
    if values.shape[-1:] != (n,):
        raise ModelError(f"a {joint_type} joint takes {n} value(s), got {values.shape[-1]}")
    lead = values.shape[:-1]
    q = quat_identity(lead)
    t = np.zeros((*lead, 3))
    a = AXIS_INDEX[axis]
    if joint_type == "revolute":
        q = quat_about(a, values[..., 0])
    elif joint_type == "prismatic":
        t[..., a] = values[..., 0]
    elif joint_type == "cylindrical":
        q = quat_about(a, values[..., 0])
        t[..., a] = values[..., 1]
    elif joint_type == "universal":
        q = quat_mul(quat_about(a, values[..., 0]), quat_about((a + 1) % 3, values[..., 1]))
    elif joint_type == "ball":
        q = euler_to_quat(values, order)
    elif joint_type == "free":
        t = values[..., :3].copy()
        q = euler_to_quat(values[..., 3:], order)
    return q, t


def _euler_within(
    e: np.ndarray, order: str, lo: np.ndarray | None, hi: np.ndarray | None
) -> np.ndarray:
    """Of the two Euler triples of a rotation, the one inside the limits (or nearer them).

    ``(a, b, c)`` and ``(a + 180, 180 - b, c + 180)`` (axes in the order of application) are
    the same rotation; the canonical one has the middle angle within +-90 degrees, but limits
    may allow more (a hip flexing 120 degrees)."""
    if lo is None or lo.size != 3:
        return e
    a, b, c = (AXIS_INDEX[ch] for ch in order)
    alt = e.copy()
    alt[..., a] += 180.0
    alt[..., b] = 180.0 - alt[..., b]
    alt[..., c] += 180.0
    alt = wrap_degrees(alt)

    def excess(v: np.ndarray) -> np.ndarray:
        return (np.maximum(lo - v, 0) + np.maximum(v - hi, 0)).sum(axis=-1)

    return np.where((excess(alt) < excess(e) - 1e-9)[..., None], alt, e)


def motion_to_dofs(
    joint_type: str,
    axis: str,
    order: str,
    q_dof: np.ndarray,
    t_dof: np.ndarray,
    limits: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """DOF values ``(..., ndof)`` of a joint-frame motion (the inverse of :func:`dof_motion`).

    Motion the type cannot express (e.g. a swing on a revolute joint) is dropped. With
    *limits*, ball and free joints read back the Euler triple that lies within them.
    """
    q_dof = np.asarray(q_dof, dtype=np.float64)
    t_dof = np.asarray(t_dof, dtype=np.float64)
    a = AXIS_INDEX[axis]
    if joint_type == "revolute":
        return angle_about(q_dof, a)[..., None]
    if joint_type == "prismatic":
        return t_dof[..., a : a + 1].copy()
    if joint_type == "cylindrical":
        return np.stack([angle_about(q_dof, a), t_dof[..., a]], axis=-1)
    if joint_type == "universal":
        b, c = (a + 1) % 3, (a + 2) % 3
        m = quat_to_matrix(q_dof)
        first = np.degrees(np.arctan2(m[..., c, b], m[..., b, b]))
        second = np.degrees(np.arctan2(m[..., a, c], m[..., a, a]))
        return np.stack([first, second], axis=-1)
    lo = hi = None
    if limits is not None and np.asarray(limits[0]).size:
        lo, hi = np.asarray(limits[0], dtype=np.float64), np.asarray(limits[1], dtype=np.float64)
    if joint_type == "ball":
        return _euler_within(quat_to_euler(q_dof, order), order, lo, hi)
    if joint_type == "free":
        rot = quat_to_euler(q_dof, order)
        if lo is not None and hi is not None:
            rot = _euler_within(rot, order, lo[3:], hi[3:])
        return np.concatenate([t_dof, rot], axis=-1)
    return np.zeros((*q_dof.shape[:-1], 0))


def local_from_dofs(
    joint_type: str,
    axis: str,
    order: str,
    rest_translate: np.ndarray,
    rest_orient: np.ndarray,
    values: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Local ``(orient, translate)`` of a joint posed by DOF *values* ``(..., ndof)``."""
    q_dof, t_dof = dof_motion(joint_type, axis, order, values)
    rest_orient = np.asarray(rest_orient, dtype=np.float64)
    orient = quat_mul(rest_orient, q_dof)
    translate = np.asarray(rest_translate, dtype=np.float64) + quat_rotate(
        np.broadcast_to(rest_orient, (*t_dof.shape[:-1], 4)), t_dof
    )
    return orient, translate


def dofs_from_local(
    joint_type: str,
    axis: str,
    order: str,
    rest_translate: np.ndarray,
    rest_orient: np.ndarray,
    orient: np.ndarray,
    translate: np.ndarray,
    limits: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """DOF values of a joint whose local transform is ``(orient, translate)`` (within
    *limits* where the rotation allows two readings)."""
    rest_inv = quat_conj(np.asarray(rest_orient, dtype=np.float64))
    q_dof = quat_mul(rest_inv, np.asarray(orient, dtype=np.float64))
    t_dof = quat_rotate(
        np.broadcast_to(rest_inv, (*np.shape(translate)[:-1], 4)),
        np.asarray(translate, dtype=np.float64) - np.asarray(rest_translate, dtype=np.float64),
    )
    values = motion_to_dofs(joint_type, axis, order, q_dof, t_dof, limits)
    # Rotational values read back from float quaternions: snap -0.0 and tiny noise.
    values[np.abs(values) < 1e-9] = 0.0
    return values


def check_limits(
    joint_type: str, lo: npt.ArrayLike, hi: npt.ArrayLike, what: str = "joint", axis: str = "X"
) -> tuple[np.ndarray, np.ndarray]:
    """Validate per-DOF limits (empty = unlimited); returns them as float arrays. *axis*
    names the DOFs in messages (an elbow about Y has rotY, not rotX)."""
    lo = np.asarray(lo, dtype=np.float64).reshape(-1)
    hi = np.asarray(hi, dtype=np.float64).reshape(-1)
    n = dof_count(joint_type)
    if lo.size == 0 and hi.size == 0:
        return lo, hi
    if lo.size != n or hi.size != n:
        raise ModelError(
            f"{what}: a {joint_type} joint needs {n} limit pair(s), got {lo.size} min / "
            f"{hi.size} max"
        )
    if np.any(~np.isfinite(lo) & ~np.isinf(lo)) or np.any(np.isnan(hi)):
        raise ModelError(f"{what}: limits must be numbers")
    bad = np.nonzero(lo > hi)[0]
    if bad.size:
        d = dofs_of(joint_type, axis)[bad[0]].name
        raise ModelError(f"{what}: limit min {lo[bad[0]]:g} > max {hi[bad[0]]:g} for {d}")
    return lo, hi


def apply_limits(
    values: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    mode: str = "clamp",
    what: str = "joint",
    names: tuple[str, ...] = (),
) -> np.ndarray:
    """Clamp DOF values into ``[lo, hi]`` (mode ``"clamp"``) or raise :class:`LimitError`
    when any lies outside (mode ``"raise"``). Empty limits leave values as they are."""
    values = np.asarray(values, dtype=np.float64)
    if np.any(~np.isfinite(values)):
        raise ModelError(f"{what}: pose values must be finite numbers")
    if lo.size == 0:
        return values
    if mode == "raise":
        out = (values < lo - 1e-9) | (values > hi + 1e-9)
        if np.any(out):
            i = int(np.nonzero(out.reshape(-1, lo.size).any(axis=0))[0][0])
            name = names[i] if i < len(names) else f"DOF {i}"
            v = values.reshape(-1, lo.size)[:, i]
            bad = v[(v < lo[i] - 1e-9) | (v > hi[i] + 1e-9)][0]
            raise LimitError(
                f"{what}: {name} = {bad:g} is outside its limits [{lo[i]:g}, {hi[i]:g}]"
            )
        return values
    if mode != "clamp":
        raise ModelError(f"unknown limit mode {mode!r} (clamp or raise)")
    return np.clip(values, lo, hi)


__all__ = [
    "JOINT_TYPES",
    "Dof",
    "apply_limits",
    "check_limits",
    "dof_count",
    "dof_motion",
    "dofs_from_local",
    "dofs_of",
    "local_from_dofs",
    "motion_to_dofs",
    "wrap_degrees",
]
