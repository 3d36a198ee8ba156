"""Link segments for skeletons that give joints but no bone tails (glTF skins, BVH, UsdSkel).

The paper's link lies along the joint's +X with a length; a glTF or BVH skeleton only places
joints. Where each link ends decides which skin a bone claims, so the rule is deliberate:

1. **a joint with one child**: the link ends at the child;
2. **a joint with several children**: at the child that continues the chain — the child most
   in line with the incoming direction (parent -> joint); for a root, which has no incoming
   direction, the child with the most joints below it (the spine, not a leg);
3. **a leaf** (head, hand, toe): it reaches into the geometry beyond the joint, as far as the
   surface does. Two directions are tried: the incoming direction, and the direction from the
   joint to the mean of the surface points just ahead of it (ahead along the incoming
   direction, within the parent's link length — at least 5 % of the skeleton size — of that
   line and twice that length of the joint). For each, the *reach* is the 98th percentile of
   how far the surface points go along it, among the points ahead within the parent's link
   length (at least 10 % of the skeleton size) of the line; the direction reaching farther
   wins and its reach is the link length. So a head continues up its neck, while a toe joint
   whose ankle sits above it points forward along the foot, not down into the floor. Without
   geometry: the incoming direction, half the parent's link length.
"""

from __future__ import annotations

import numpy as np


def _descendant_counts(parents: np.ndarray) -> np.ndarray:
    n = len(parents)
    counts = np.zeros(n, dtype=np.int64)
    for i in range(n - 1, -1, -1):
        p = parents[i]
        if p >= 0:
            counts[p] += counts[i] + 1
    return counts


def _reach(rel: np.ndarray, direction: np.ndarray, radius: float) -> float:
    """98th percentile of how far points (relative to a joint) go along *direction*, among
    those ahead of the joint within *radius* of the line."""
    along = rel @ direction
    radial = np.linalg.norm(rel - along[:, None] * direction, axis=1)
    near = (along > 0) & (radial <= radius)
    return float(np.percentile(along[near], 98)) if np.any(near) else 0.0


def estimate_tails(
    positions: np.ndarray, parents: np.ndarray, points: np.ndarray | None = None
) -> np.ndarray:
    """Tail point of every joint's link (rules in the module docstring), ``(n, 3)``."""
    pos = np.asarray(positions, dtype=np.float64)
    parents = np.asarray(parents)
    n = len(pos)
    below = _descendant_counts(parents)
    size = float(np.linalg.norm(pos.max(axis=0) - pos.min(axis=0))) if n > 1 else 1.0
    tails = pos.copy()
    children = [np.nonzero(parents == i)[0] for i in range(n)]
    for i in range(n):
        kids = [k for k in children[i] if np.linalg.norm(pos[k] - pos[i]) > 1e-9 * size]
        p = parents[i]
        incoming = pos[i] - pos[p] if p >= 0 else None
        if incoming is not None and np.linalg.norm(incoming) < 1e-12:
            incoming = None
        if len(kids) == 1:
            tails[i] = pos[kids[0]]
        elif len(kids) > 1:
            if incoming is not None:
                d = incoming / np.linalg.norm(incoming)
                v = pos[kids] - pos[i]
                cos = (v @ d) / np.linalg.norm(v, axis=1)
                tails[i] = pos[kids[int(np.argmax(cos))]]
            else:
                tails[i] = pos[kids[int(np.argmax(below[kids]))]]
        elif incoming is not None:
            d = incoming / np.linalg.norm(incoming)
            parent_len = float(np.linalg.norm(incoming))
            length = 0.5 * parent_len
            if points is not None and len(points):
                rel = np.asarray(points, dtype=np.float64) - pos[i]
                radius = max(parent_len, 0.1 * size)

                options = [d]
                along0 = rel @ d
                radial0 = np.linalg.norm(rel - along0[:, None] * d, axis=1)
                ahead = (
                    (along0 > 0)
                    & (radial0 <= max(parent_len, 0.05 * size))
                    & (np.linalg.norm(rel, axis=1) <= max(2 * parent_len, 0.15 * size))
                )
                if np.any(ahead):
                    m = rel[ahead].mean(axis=0)
                    if np.linalg.norm(m) > 1e-12:
                        options.append(m / np.linalg.norm(m))
                reaches = [_reach(rel, o, radius) for o in options]
                best = int(np.argmax(reaches))
                if reaches[best] > 0:
                    d, length = options[best], reaches[best]
            tails[i] = pos[i] + d * length
    return tails
