"""Nearest skeleton element of many points, with joint boundaries respected, accelerated by
a uniform grid so the cost grows linearly with the number of points.

The score of point p against element j (segment o_j -> e_j, parameter t along it) is

    score = |p - clamp(t)| + overshoot,

where *overshoot* is how far p lies beyond a joint plane that j shares with a competing element:
behind o_j (t < 0) when j's parent competes, past e_j (t > 1) when one of j's children does.
So a point just past the elbow goes to the forearm, not to the upper arm it is nearly as close
to. For every grid cell, an element can only win if its lower bound (distance from the cell's
box) is below the best upper bound (twice the distance from the cell centre plus half the cell
diagonal, since ``score <= 2 * distance``); exact scores are computed only for those.
"""

from __future__ import annotations

import numpy as np


def _segment_terms(p: np.ndarray, o: np.ndarray, d: np.ndarray, len2: np.ndarray):
    """Parameter t and clamped distance of points p (..., 3) to segments (o, d=e-o)."""
    rel = p - o
    t = np.einsum("...k,...k->...", rel, d) / np.where(len2 > 0, len2, 1.0)
    t = np.where(len2 > 0, t, 0.0)
    tc = np.clip(t, 0.0, 1.0)
    closest = o + tc[..., None] * d
    dist = np.linalg.norm(p - closest, axis=-1)
    return t, dist


def element_scores(
    points: np.ndarray,
    origins: np.ndarray,
    ends: np.ndarray,
    guard_start: np.ndarray,
    guard_end: np.ndarray,
) -> np.ndarray:
    """Scores ``(m, k)`` of *m* points against *k* elements (see the module docstring).

    ``guard_start[j]`` / ``guard_end[j]``: whether the plane at j's origin / end is a joint
    boundary with a competing element. Dot products go through two ``(m, 3) @ (3, k)``
    matrix products (coordinates centred first, for precision), so the cost per pair is a
    handful of flops.
    """
    centre = points.mean(axis=0) if len(points) else np.zeros(3)
    p = points - centre
    o = origins - centre
    d = ends - origins
    len2 = np.einsum("kj,kj->k", d, d)
    safe = np.where(len2 > 0, len2, 1.0)
    pd = p @ d.T - np.einsum("kj,kj->k", o, d)  # (p - o) . d
    t = np.where(len2 > 0, pd / safe, 0.0)
    tc = np.clip(t, 0.0, 1.0)
    rel2 = np.einsum("mj,mj->m", p, p)[:, None] - 2.0 * (p @ o.T) + np.einsum("kj,kj->k", o, o)
    dist2 = rel2 - 2.0 * tc * pd + tc * tc * len2
    score = np.sqrt(np.maximum(dist2, 0.0))
    over = np.where(guard_start, np.maximum(-t, 0.0), 0.0) + np.where(
        guard_end, np.maximum(t - 1.0, 0.0), 0.0
    )
    score += over * np.sqrt(len2)
    return score


PAIRS_PER_BLOCK = 1_048_576
"""Point x candidate pairs scored at once by :func:`nearest_element` (~25 MiB per array)."""


def guards(parents_all: np.ndarray, elements: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Joint-boundary guards for a set of competing elements (indices into the skeleton)."""
    chosen = set(int(e) for e in elements)
    start = np.array([int(parents_all[e]) in chosen for e in elements])
    end = np.array(
        [any(int(c) in chosen for c in np.nonzero(parents_all == e)[0]) for e in elements]
    )
    return start, end


def nearest_element(
    points: np.ndarray,
    origins: np.ndarray,
    ends: np.ndarray,
    guard_start: np.ndarray | None = None,
    guard_end: np.ndarray | None = None,
    cells: int = 24,
    chunk: int = 262_144,
) -> np.ndarray:
    """Index (into the given elements) of the best element for every point, ``(m,)`` int."""
    points = np.asarray(points, dtype=np.float64)
    k = len(origins)
    m = len(points)
    gs = np.zeros(k, bool) if guard_start is None else np.asarray(guard_start, bool)
    ge = np.zeros(k, bool) if guard_end is None else np.asarray(guard_end, bool)
    if k == 1 or m == 0:
        return np.zeros(m, dtype=np.int64)
    if m * k <= 4_000_000:
        return np.argmin(element_scores(points, origins, ends, gs, ge), axis=1)
    # Grid over the points' box.
    lo = points.min(axis=0)
    hi = points.max(axis=0)
    ext = np.maximum(hi - lo, 1e-12)
    res = np.maximum(1, np.round(cells * ext / ext.max()).astype(np.int64))
    cell_size = ext / res
    ijk = np.minimum(((points - lo) / cell_size).astype(np.int64), res - 1)
    cell_id = (ijk[:, 0] * res[1] + ijk[:, 1]) * res[2] + ijk[:, 2]
    used, inverse = np.unique(cell_id, return_inverse=True)
    cijk = np.stack([used // (res[1] * res[2]), (used // res[2]) % res[1], used % res[2]], 1)
    centres = lo + (cijk + 0.5) * cell_size
    half_diag = 0.5 * float(np.linalg.norm(cell_size))
    d = ends - origins
    len2 = np.einsum("kj,kj->k", d, d)
    _, dc = _segment_terms(centres[:, None, :], origins[None], d[None], len2[None])
    lower = dc - half_diag
    upper = 2.0 * (dc + half_diag)
    keep = lower <= upper.min(axis=1, keepdims=True)  # (cells, k)
    kmax = int(keep.sum(axis=1).max())
    # Candidate lists per cell, padded with the cell's best candidate.
    order = np.argsort(~keep, axis=1, kind="stable")[:, :kmax]
    valid = np.take_along_axis(keep, order, axis=1)
    cand = np.where(valid, order, order[:, :1])
    out = np.empty(m, dtype=np.int64)
    # Points per block so that (points x candidates) stays bounded: memory does not grow with
    # faces x joints.
    chunk = max(256, min(chunk, PAIRS_PER_BLOCK // max(kmax, 1)))
    for s in range(0, m, chunk):
        e = min(m, s + chunk)
        c = cand[inverse[s:e]]  # (n, kmax)
        p = points[s:e]
        t, dist = _segment_terms(p[:, None, :], origins[c], d[c], len2[c])
        over = np.where(gs[c], np.maximum(-t, 0.0), 0.0) + np.where(
            ge[c], np.maximum(t - 1.0, 0.0), 0.0
        )
        score = dist + over * np.sqrt(len2[c])
        out[s:e] = c[np.arange(e - s), np.argmin(score, axis=1)]
    return out
