"""Faceset split (paper 3.3.4): cut a case-3 faceset into one piece per skeleton element.

Two modes, both assigning every polygon (by its centre) to exactly one element, so no face is
lost or duplicated:

**paper** — the paper's ``bind_flag``, chosen from the shapes of the elements: if their links
run mostly along X the centres are tested along X (flag 10), along Y otherwise (20); each
element covers the interval of its link on the test axis, and a centre goes to the element
whose interval contains it (the nearest interval when none does). When the elements' intervals
overlap on the test axis (e.g. two arms side by side along Y), the flag is 11 (or 21): the
elements matched along the test axis are tested again in the opposite direction (Y for 11, X
for 21), picking the nearest interval there. Z is never tested, as in the paper.

**general** — any bone orientation: every centre goes to the element with the smallest
distance to its link segment, joint boundaries respected
(:mod:`~usd_artbody.binding.nearest_bone`).
"""

from __future__ import annotations

import numpy as np

from usd_artbody.binding.nearest_bone import guards, nearest_element
from usd_artbody.binding.preprocessing import SkeletonArray

SPLIT_MODES = ("general", "paper")


def choose_bind_flag(skel: SkeletonArray, elements: np.ndarray) -> int:
    """10/11 (test X) or 20/21 (test Y), from the directions and overlap of the links."""
    d = np.abs(skel.ends[elements] - skel.origins[elements])
    axis = 0 if d[:, 0].sum() >= d[:, 1].sum() else 1
    lo = np.minimum(skel.origins[elements, axis], skel.ends[elements, axis])
    hi = np.maximum(skel.origins[elements, axis], skel.ends[elements, axis])
    overlap = False
    for a in range(len(elements)):
        for b in range(a + 1, len(elements)):
            inter = min(hi[a], hi[b]) - max(lo[a], lo[b])
            shorter = max(min(hi[a] - lo[a], hi[b] - lo[b]), 1e-12)
            if inter > 0.1 * shorter:
                overlap = True
    return (10 if axis == 0 else 20) + (1 if overlap else 0)


def _interval_distance(x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    return np.maximum(lo[None] - x[:, None], 0.0) + np.maximum(x[:, None] - hi[None], 0.0)


def split_paper(
    centres: np.ndarray, skel: SkeletonArray, elements: np.ndarray, flag: int
) -> np.ndarray:
    """Paper mode: index into *elements* for every polygon centre."""
    axis = 0 if flag in (10, 11) else 1
    other = 1 - axis
    o, e = skel.origins[elements], skel.ends[elements]
    lo, hi = np.minimum(o, e), np.maximum(o, e)
    dist = _interval_distance(centres[:, axis], lo[:, axis], hi[:, axis])
    if flag in (10, 20):
        # Ties (a centre exactly on a shared joint): the element whose interval centre is
        # nearest.
        mid = 0.5 * (lo[:, axis] + hi[:, axis])
        tie = np.abs(centres[:, axis, None] - mid[None])
        return np.argmin(dist + 1e-9 * tie, axis=1)
    best = dist.min(axis=1, keepdims=True)
    matched = dist <= best + 1e-12
    dist2 = _interval_distance(centres[:, other], lo[:, other], hi[:, other])
    mid2 = 0.5 * (lo[:, other] + hi[:, other])
    tie2 = np.abs(centres[:, other, None] - mid2[None])
    score = np.where(matched, dist2 + 1e-9 * tie2, np.inf)
    return np.argmin(score, axis=1)


def split_general(centres: np.ndarray, skel: SkeletonArray, elements: np.ndarray) -> np.ndarray:
    """General mode: index into *elements* of the nearest link for every polygon centre."""
    gs, ge = guards(skel.parents, elements)
    return nearest_element(centres, skel.origins[elements], skel.ends[elements], gs, ge)
