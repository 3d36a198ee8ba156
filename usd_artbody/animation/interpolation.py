"""Evaluating keyframe curves: per span linear (slerp of rotations, lerp of translations, as
USD interpolates time samples), held, or cubic (Catmull-Rom on the DOF values).

A linear span USD cannot draw from its two keys (a rotation of 180 degrees or more, or a
universal joint turning about both axes) is linear in the DOF values instead, and baked.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from usd_artbody.errors import ModelError
from usd_artbody.kinematics.rotations import quat_conj, quat_mul, quat_normalize
from usd_artbody.model import joint_types as jt

INTERPOLATIONS = ("linear", "held", "cubic")


@dataclass
class JointKeys:
    """The keys of one joint: times (K,), DOF values (K, ndof), interpolation per span."""

    times: np.ndarray = field(default_factory=lambda: np.zeros(0))
    values: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    interpolation: list[str] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.times)

    def with_key(
        self, time: float, values: npt.ArrayLike, interpolation: str = "linear"
    ) -> JointKeys:
        """A copy with a key at *time* (replacing one there)."""
        if interpolation not in INTERPOLATIONS:
            raise ModelError(f"unknown interpolation {interpolation!r} (linear, held or cubic)")
        values = np.asarray(values, dtype=np.float64).reshape(1, -1)
        keep = np.abs(self.times - time) > 1e-9
        times = np.concatenate([self.times[keep], [float(time)]])
        old = self.values[keep].reshape(int(keep.sum()), values.shape[1])
        vals = np.concatenate([old, values])
        interp = [i for i, k in zip(self.interpolation, keep, strict=True) if k] + [interpolation]
        order = np.argsort(times, kind="stable")
        return JointKeys(times[order], vals[order], [interp[i] for i in order])

    def without_key(self, time: float) -> JointKeys:
        keep = np.abs(self.times - time) > 1e-9
        if keep.all():
            raise ModelError(f"no key at time {time:g}")
        return JointKeys(
            self.times[keep],
            self.values[keep],
            [i for i, k in zip(self.interpolation, keep, strict=True) if k],
        )


def _slerp(q0: np.ndarray, q1: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Shortest-path slerp between unit quaternions, broadcast over u (...,)."""
    q0 = quat_normalize(q0)
    q1 = quat_normalize(q1)
    if float(np.dot(q0, q1)) < 0:
        q1 = -q1
    dot = float(np.clip(np.dot(q0, q1), -1.0, 1.0))
    if dot > 0.9995:
        out = q0 + (q1 - q0) * u[..., None]
        return out / np.linalg.norm(out, axis=-1, keepdims=True)
    theta = np.arccos(dot)
    s = np.sin(theta)
    return (np.sin((1 - u) * theta) / s)[..., None] * q0 + (np.sin(u * theta) / s)[..., None] * q1


def _catmull_rom(times: np.ndarray, values: np.ndarray, i: int, t: np.ndarray) -> np.ndarray:
    """Cubic Hermite on span i with Catmull-Rom tangents (one-sided at the ends)."""
    k = len(times)
    t0, t1 = times[i], times[i + 1]
    h = t1 - t0
    u = (t - t0) / h

    def tangent(j: int) -> np.ndarray:
        a, b = max(j - 1, 0), min(j + 1, k - 1)
        return (values[b] - values[a]) / (times[b] - times[a])

    m0, m1 = tangent(i) * h, tangent(i + 1) * h
    u2, u3 = u * u, u * u * u
    h00, h10 = 2 * u3 - 3 * u2 + 1, u3 - 2 * u2 + u
    h01, h11 = -2 * u3 + 3 * u2, u3 - u2
    return (
        h00[:, None] * values[i]
        + h10[:, None] * m0
        + h01[:, None] * values[i + 1]
        + h11[:, None] * m1
    )


def evaluate(
    keys: JointKeys,
    times: np.ndarray,
    joint_type: str,
    axis: str,
    order: str,
    limits: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """DOF values ``(T, ndof)`` of the curve at *times* (held outside the keyed range).

    With *limits*, the curve never leaves them: cubic overshoot is clamped, and a linear span
    whose slerp would swing outside the limits is linear in the DOF values instead.
    """
    times = np.atleast_1d(np.asarray(times, dtype=np.float64))
    n = jt.dof_count(joint_type)
    if len(keys) == 0:
        return np.zeros((len(times), n))
    out = np.empty((len(times), n))
    kt, kv = keys.times, keys.values
    span = np.clip(np.searchsorted(kt, times, side="right") - 1, 0, max(len(kt) - 2, 0))
    before, after = times <= kt[0], times >= kt[-1]
    out[before] = kv[0]
    out[after] = kv[-1]
    # Times on a key take the key's value directly (dense keys need no span evaluation).
    at = np.clip(np.searchsorted(kt, times), 0, len(kt) - 1)
    on_key = np.abs(kt[at] - times) <= 1e-9
    out[on_key] = kv[at[on_key]]
    inside = ~(before | after | on_key)
    for i in np.unique(span[inside]):
        sel = inside & (span == i)
        t = times[sel]
        mode = keys.interpolation[i]
        if mode == "held":
            out[sel] = kv[i]
        elif mode == "cubic":
            out[sel] = _catmull_rom(kt, kv, int(i), t)
            if limits is not None and limits[0].size:
                out[sel] = np.clip(out[sel], limits[0], limits[1])
        else:
            u = (t - kt[i]) / (kt[i + 1] - kt[i])
            if usd_reproduces(kv[i], kv[i + 1], joint_type, axis, order, limits):
                out[sel] = linear_span(kv[i], kv[i + 1], u, joint_type, axis, order)
            else:  # baked frame by frame: linear in the DOF values (the long way round)
                out[sel] = kv[i] + (kv[i + 1] - kv[i]) * u[:, None]
    return out


def linear_span(
    v0: npt.ArrayLike, v1: npt.ArrayLike, u: npt.ArrayLike, joint_type: str, axis: str, order: str
) -> np.ndarray:
    """The linear span as USD interpolates samples: lerp of translations, slerp of the joint
    rotation (which is not linear in Euler angles)."""
    q0, t0 = jt.dof_motion(joint_type, axis, order, np.asarray(v0)[None])
    q1, t1 = jt.dof_motion(joint_type, axis, order, np.asarray(v1)[None])
    q = _slerp(q0[0], q1[0], np.asarray(u))
    t = t0[0] + (t1[0] - t0[0]) * np.asarray(u)[:, None]
    vals = jt.motion_to_dofs(joint_type, axis, order, q, t)
    # Unwrap rotational DOFs toward the straight line so angles stay continuous.
    lin = np.asarray(v0) + (np.asarray(v1) - np.asarray(v0)) * np.asarray(u)[:, None]
    for k, d in enumerate(jt.dofs_of(joint_type, axis)):
        if d.rotational:
            vals[:, k] += 360.0 * np.round((lin[:, k] - vals[:, k]) / 360.0)
    return vals


def usd_reproduces(
    v0: np.ndarray,
    v1: np.ndarray,
    joint_type: str,
    axis: str,
    order: str,
    limits: tuple[np.ndarray, np.ndarray] | None = None,
) -> bool:
    """Whether samples at the two keys alone make USD draw the linear span: the rotation
    between them must be under 180 degrees (slerp takes the short way), and (with *limits*)
    the slerp path must stay within the limits."""
    q0, _ = jt.dof_motion(joint_type, axis, order, np.asarray(v0)[None])
    q1, _ = jt.dof_motion(joint_type, axis, order, np.asarray(v1)[None])
    rel = quat_mul(quat_conj(q0[0]), q1[0])
    angle = 2 * np.degrees(np.arccos(np.clip(abs(rel[0]), 0, 1)))
    rot = [k for k, d in enumerate(jt.dofs_of(joint_type, axis)) if d.rotational]
    big_step = any(abs(float(v1[k]) - float(v0[k])) >= 180.0 for k in rot)
    # A universal joint's slerp leaves its two-axis set unless one of its angles is constant.
    off_manifold = joint_type == "universal" and all(
        abs(float(v1[k]) - float(v0[k])) > 1e-9 for k in rot
    )
    if angle >= 179.0 or big_step or off_manifold:
        return False
    if (
        limits is not None
        and limits[0].size
        and any(d.rotational for d in jt.dofs_of(joint_type, axis))
    ):
        mid = linear_span(v0, v1, np.array([0.25, 0.5, 0.75]), joint_type, axis, order)
        if np.any(mid < limits[0] - 1e-6) or np.any(mid > limits[1] + 1e-6):
            return False
    return True
