"""Vectorised rotation maths: quaternions (w, x, y, z), axis angles, Euler angles, matrices.

Conventions, used throughout the package:

- quaternions are arrays ``(..., 4)`` ordered ``(w, x, y, z)`` (Gf.Quatf(real, i, j, k));
- matrices act on column vectors (``p' = R @ p``); USD's Gf matrices act on row vectors, so a
  Gf matrix is the transpose of ours;
- Euler angles are degrees ``(..., 3)`` given as (x, y, z) whatever the order, and the order
  names the sequence in which they apply, as UsdGeom's ``xformOp:rotateXYZ``: ``"XYZ"`` rotates
  about X first, then Y, then Z (``R = Rz @ Ry @ Rx``).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

AXIS_INDEX = {"X": 0, "Y": 1, "Z": 2}


def quat_identity(shape: tuple[int, ...] = (), dtype: type = np.float64) -> np.ndarray:
    """Identity quaternions of the given leading shape."""
    q: np.ndarray = np.zeros((*shape, 4), dtype=dtype)
    q[..., 0] = 1.0
    return q


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` (apply b, then a), broadcasting over leading axes."""
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def quat_conj(q: np.ndarray) -> np.ndarray:
    """Conjugate (the inverse of a unit quaternion)."""
    out = np.array(q, copy=True)
    out[..., 1:] *= -1.0
    return out


def quat_normalize(q: np.ndarray) -> np.ndarray:
    """Unit quaternions with non-negative w (a canonical sign)."""
    q = np.asarray(q, dtype=np.float64)
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    q = q / np.where(n == 0.0, 1.0, n)
    return np.where(q[..., :1] < 0.0, -q, q)


def quat_rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors ``v (..., 3)`` by unit quaternions ``q (..., 4)``."""
    w = q[..., :1]
    u = q[..., 1:]
    uv = np.cross(u, v)
    return v + 2.0 * (w * uv + np.cross(u, uv))


def quat_from_axis_angle(axis: np.ndarray, degrees: np.ndarray) -> np.ndarray:
    """Quaternions rotating by *degrees* about unit *axis* (broadcasting)."""
    half = np.radians(np.asarray(degrees, dtype=np.float64)) * 0.5
    axis = np.asarray(axis, dtype=np.float64)
    s = np.sin(half)[..., None]
    return np.concatenate([np.cos(half)[..., None], axis * s], axis=-1)


def quat_about(axis_index: int, degrees: npt.ArrayLike) -> np.ndarray:
    """Quaternions rotating by *degrees* about coordinate axis 0 (X), 1 (Y) or 2 (Z)."""
    half = np.radians(np.asarray(degrees, dtype=np.float64)) * 0.5
    q = np.zeros((*half.shape, 4))
    q[..., 0] = np.cos(half)
    q[..., 1 + axis_index] = np.sin(half)
    return q


def angle_about(q: np.ndarray, axis_index: int) -> np.ndarray:
    """Signed angle in degrees (-180, 180] of the twist of *q* about a coordinate axis.

    Exact when *q* is a pure rotation about that axis; otherwise its swing is dropped.
    """
    a = 2.0 * np.degrees(np.arctan2(q[..., 1 + axis_index], q[..., 0]))
    return wrap_degrees(a)


def wrap_degrees(a: np.ndarray) -> np.ndarray:
    """Wrap angles in degrees into (-180, 180]."""
    return 180.0 - np.mod(180.0 - np.asarray(a, dtype=np.float64), 360.0)


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` (column-vector convention) of unit quaternions."""
    w, x, y, z = np.moveaxis(np.asarray(q, dtype=np.float64), -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=-2,
    )


def matrix_to_quat(m: np.ndarray) -> np.ndarray:
    """Unit quaternions (w >= 0) of rotation matrices ``(..., 3, 3)`` (column convention)."""
    m = np.asarray(m, dtype=np.float64)
    m00, m11, m22 = m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]
    # Shepherd's method: pick the largest of w, x, y, z for stability.
    cand = np.stack(
        [1 + m00 + m11 + m22, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22],
        axis=-1,
    )
    k = np.argmax(cand, axis=-1)
    r = np.sqrt(np.maximum(np.take_along_axis(cand, k[..., None], -1)[..., 0], 1e-300))
    s = 0.5 / r
    q = np.empty((*m.shape[:-2], 4))
    d21, d02, d10 = (
        m[..., 2, 1] - m[..., 1, 2],
        m[..., 0, 2] - m[..., 2, 0],
        m[..., 1, 0] - m[..., 0, 1],
    )
    s01, s02, s12 = (
        m[..., 0, 1] + m[..., 1, 0],
        m[..., 0, 2] + m[..., 2, 0],
        m[..., 1, 2] + m[..., 2, 1],
    )
    options = [
        np.stack([0.5 * r, d21 * s, d02 * s, d10 * s], -1),
        np.stack([d21 * s, 0.5 * r, s01 * s, s02 * s], -1),
        np.stack([d02 * s, s01 * s, 0.5 * r, s12 * s], -1),
        np.stack([d10 * s, s02 * s, s12 * s, 0.5 * r], -1),
    ]
    for i, opt in enumerate(options):
        q = np.where((k == i)[..., None], opt, q)
    return quat_normalize(q)


def euler_to_quat(degrees: np.ndarray, order: str = "XYZ") -> np.ndarray:
    """Quaternions of Euler angles ``(..., 3)`` given as (x, y, z), applied in *order*."""
    degrees = np.asarray(degrees, dtype=np.float64)
    q = None
    for ch in order:
        i = AXIS_INDEX[ch]
        qi = quat_about(i, degrees[..., i])
        q = qi if q is None else quat_mul(qi, q)
    assert q is not None
    return q


def quat_to_euler(q: np.ndarray, order: str = "XYZ") -> np.ndarray:
    """Euler angles (x, y, z) in degrees of unit quaternions, for rotations applied in *order*.

    The inverse of :func:`euler_to_quat` for middle angles within (-90, 90) degrees.
    """
    m = quat_to_matrix(q)
    a, b, c = (AXIS_INDEX[ch] for ch in order)
    # R = Rc(g) Rb(be) Ra(al); s = +1 for cyclic orders (XYZ, YZX, ZXY), -1 otherwise.
    s = 1.0 if (b - a) % 3 == 1 else -1.0
    beta = np.arcsin(np.clip(-s * m[..., c, a], -1.0, 1.0))
    alpha = np.arctan2(s * m[..., c, b], m[..., c, c])
    gamma = np.arctan2(s * m[..., b, a], m[..., a, a])
    out = np.empty((*m.shape[:-2], 3))
    out[..., a] = alpha
    out[..., b] = beta
    out[..., c] = gamma
    return np.degrees(out)


def rigid_matrix(q: np.ndarray, t: np.ndarray) -> np.ndarray:
    """4x4 matrices (column convention) of rotations *q* followed by translations *t*."""
    q = np.asarray(q, dtype=np.float64)
    m = np.zeros((*q.shape[:-1], 4, 4))
    m[..., :3, :3] = quat_to_matrix(q)
    m[..., :3, 3] = t
    m[..., 3, 3] = 1.0
    return m


def up_axis_turn(from_up: str, to_up: str) -> np.ndarray:
    """The 3x3 turn that takes a ``from_up`` (Y or Z) asset into a ``to_up`` scene: identity
    when they agree; Y up to Z up is 90 degrees about X (+Y goes to +Z, the front +Z to -Y),
    and Z up to Y up its inverse."""
    if from_up == to_up:
        return np.eye(3)
    turn = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])  # Y up -> Z up
    return turn if to_up == "Z" else turn.T
