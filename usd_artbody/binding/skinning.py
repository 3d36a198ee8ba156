"""Skin deformation (the paper's future work): smooth weights from the bound skeleton and
linear blend skinning, vectorised over points and frames.

- :func:`smooth_weights` — up to four influences per point, normalised. Given the skin's
  triangles, by **bone heat** (:mod:`usd_artbody.binding.bone_heat`, Baran & Popović 2007:
  heat diffused over the surface from each vertex's nearest visible bone); without them (a
  point cloud), by ``method="distance"``: each point's nearest links weighted by an
  inverse-distance falloff.
- :func:`lbs` — ``p' = sum_k w_k (M_{j_k} p)`` with ``M_j = W_j(t) B_j^-1`` (world joint
  matrix at t times the inverse bind matrix), for one frame or many; it calls Pixar's
  ``UsdSkel.SkinPointsLBS`` (faster here than numpy can be); :func:`lbs_numpy` is the numpy
  reference.
"""

from __future__ import annotations

import numpy as np

from usd_artbody.binding.nearest_bone import element_scores
from usd_artbody.errors import ModelError


def skinning_matrices(world: np.ndarray, bind: np.ndarray) -> np.ndarray:
    """``W_j(t) @ inv(B_j)``: (..., n, 4, 4) from world (..., n, 4, 4) and bind (n, 4, 4)."""
    return world @ np.linalg.inv(bind)


def lbs_numpy(
    points: np.ndarray, joint_indices: np.ndarray, weights: np.ndarray, skin: np.ndarray
) -> np.ndarray:
    """Linear blend skinning in numpy (the reference for :func:`lbs`).

    Parameters
    ----------
    points
        (N, 3) rest points in skeleton space (bind pose).
    joint_indices, weights
        (N, k) influences per point (weights normalised; unused slots weight 0).
    skin
        (n, 4, 4) or (F, n, 4, 4) skinning matrices (:func:`skinning_matrices`).

    Returns
    -------
    (N, 3) or (F, N, 3) deformed points. The matrices are blended per point, then applied
    once: for a few frames frame by frame (one gather of the flattened 3x4 rows and a weighted
    sum), for more all frames at once (one weight-matrix product, :data:`_FRAMES_AT_ONCE`).
    """
    single = skin.ndim == 3
    s = skin[None] if single else skin
    p = np.asarray(points, dtype=np.float64)
    w = np.asarray(weights, dtype=np.float64)
    j = np.asarray(joint_indices)
    if len(s) >= _FRAMES_AT_ONCE:
        return _lbs_frames_at_once(p, j, w, s)
    x, y, z = p.T
    out = np.empty((len(s), len(p), 3))
    for f in range(len(s)):
        rows = s[f, :, :3, :].reshape(len(s[f]), 12)
        b = np.einsum("nk,nkc->nc", w, rows[j])
        out[f, :, 0] = b[:, 0] * x + b[:, 1] * y + b[:, 2] * z + b[:, 3]
        out[f, :, 1] = b[:, 4] * x + b[:, 5] * y + b[:, 6] * z + b[:, 7]
        out[f, :, 2] = b[:, 8] * x + b[:, 9] * y + b[:, 10] * z + b[:, 11]
    return out[0] if single else out


_FRAMES_AT_ONCE = 4
"""From this many frames on, :func:`lbs_numpy` blends all frames in one matrix product (measured
on 100k points, 100 joints: 1 frame 23 vs 44 ms, 4 frames 100 vs 90 ms, 30 frames 722 vs 359
ms, per-frame loop vs all at once)."""


def _lbs_frames_at_once(p: np.ndarray, j: np.ndarray, w: np.ndarray, s: np.ndarray) -> np.ndarray:
    """LBS vectorised over points and frames: per block of points, the (points x joints)
    weight matrix times every joint's 3x4 rows of every frame (one BLAS product), then the
    blended matrices applied to the points."""
    frames, n = s.shape[0], s.shape[1]
    count = len(j)
    rows = np.ascontiguousarray(s[:, :, :3, :].transpose(1, 0, 2, 3).reshape(n, frames * 12))
    out = np.empty((frames, count, 3))
    block = max(1024, min(32768, 2**22 // max(n, 12 * frames)))  # ~32 MiB of scratch
    for a in range(0, count, block):
        b = min(a + block, count)
        c = b - a
        flat = (np.arange(c)[:, None] * n + j[a:b]).reshape(-1)
        weight = np.bincount(flat, weights=w[a:b].reshape(-1), minlength=c * n).reshape(c, n)
        blend = (weight @ rows).reshape(c, frames, 3, 4)
        out[:, a:b] = np.einsum("cfij,cj->fci", blend[..., :3], p[a:b]) + blend[..., 3].transpose(
            1, 0, 2
        )
    return out


def lbs(
    points: np.ndarray, joint_indices: np.ndarray, weights: np.ndarray, skin: np.ndarray
) -> np.ndarray:
    """Linear blend skinning through Pixar's C++ ``UsdSkel.SkinPointsLBS``, frame by frame.

    Same arguments and result as :func:`lbs_numpy`. This is the right tool here: on this
    machine it is 3-4x faster than the numpy version (benchmarks/bench_skinning.py), and it
    is exactly what UsdSkel clients compute.
    """
    from pxr import Gf, UsdSkel, Vt

    single = skin.ndim == 3
    s = skin[None] if single else skin
    k = np.asarray(joint_indices).shape[1]
    ji = Vt.IntArray.FromNumpy(
        np.ascontiguousarray(np.asarray(joint_indices).reshape(-1), dtype=np.int32)
    )
    jw = Vt.FloatArray.FromNumpy(
        np.ascontiguousarray(np.asarray(weights).reshape(-1), dtype=np.float32)
    )
    rest = np.ascontiguousarray(points, dtype=np.float32)
    out = np.empty((len(s), len(rest), 3))
    ident = Gf.Matrix4d(1)
    for f in range(len(s)):
        xf = Vt.Matrix4dArray.FromNumpy(np.ascontiguousarray(np.transpose(s[f], (0, 2, 1))))
        pts = Vt.Vec3fArray.FromNumpy(rest)
        if not UsdSkel.SkinPointsLBS(ident, xf, ji, jw, k, pts):
            raise ValueError("UsdSkel.SkinPointsLBS refused the influences")
        out[f] = np.asarray(pts)
    return out[0] if single else out


SMOOTH_METHODS = ("heat", "distance")


def smooth_weights(
    points: np.ndarray,
    origins: np.ndarray,
    ends: np.ndarray,
    influences: int = 4,
    falloff: float = 4.0,
    chunk: int = 65_536,
    triangles: np.ndarray | None = None,
    parents: np.ndarray | None = None,
    method: str | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Up to *influences* (joint index, weight) per point.

    ``method="heat"`` (the default when *triangles* are given): bone heat over the triangle
    mesh (every bone given deforms; pick the deforming ones with
    :func:`usd_artbody.binding.smooth.smooth_bind`); *parents* bound each bone's heat source at
    its joint planes. ``method="distance"`` (the default without triangles): ``d^-falloff``
    over each point's nearest links, normalised; links more than twice as far as the nearest
    one are dropped, so flesh in the middle of a bone stays rigid.
    Returns ``(indices (N, k) int32, weights (N, k) float32)``.
    """
    method = method or ("heat" if triangles is not None else "distance")
    if method not in SMOOTH_METHODS:
        raise ModelError(f"unknown smooth-weights method {method!r} (heat or distance)")
    if method == "heat":
        if triangles is None:
            raise ModelError("smooth weights by bone heat need the skin's triangles")
        from usd_artbody.binding.bone_heat import bone_heat

        hw = bone_heat(points, triangles, origins, ends, influences=influences, parents=parents)
        return hw.indices, hw.weights
    n = len(origins)
    k = min(influences, n)
    guard = np.zeros(n, dtype=bool)
    idx_out = np.zeros((len(points), k), dtype=np.int32)
    w_out = np.zeros((len(points), k), dtype=np.float32)
    for s in range(0, len(points), chunk):
        p = points[s : s + chunk]
        d = element_scores(p, origins, ends, guard, guard)
        order = np.argsort(d, axis=1)[:, :k]
        dk = np.take_along_axis(d, order, axis=1)
        near = np.maximum(dk[:, :1], 1e-9 * (1 + dk.max()))
        w = (np.maximum(dk, near) / near) ** -falloff
        w[dk > 2.0 * near] = 0.0
        w /= w.sum(axis=1, keepdims=True)
        idx_out[s : s + chunk] = order
        w_out[s : s + chunk] = w
    return idx_out, w_out
