"""Where a click on the mesh puts a new joint: the depth centre of the mesh under the cursor.

The paper defines joints *over the geometry*: a joint sits inside the limb, not on its skin.
The click's ray is cast through the clicked piece; the first surface it enters and the next
one it leaves bound the limb along the ray, and the joint goes half-way between them.
"""

from __future__ import annotations

import numpy as np


def ray_hits(
    vertices: np.ndarray, faces: np.ndarray, origin: np.ndarray, direction: np.ndarray
) -> np.ndarray:
    """Distances along the ray (unit *direction*) to every triangle it crosses, sorted
    (Moller-Trumbore, vectorised over the triangles; no spatial index needed per click)."""
    tri = np.asarray(vertices, dtype=np.float64)[np.asarray(faces)]
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    p = np.cross(direction, e2)
    det = np.einsum("ij,ij->i", e1, p)
    ok = np.abs(det) > 1e-15
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = origin - tri[:, 0]
    u = np.einsum("ij,ij->i", s, p) * inv
    q = np.cross(s, e1)
    v = (q @ direction) * inv
    t = np.einsum("ij,ij->i", e2, q) * inv
    eps = 1e-12
    hit = ok & (u >= -eps) & (v >= -eps) & (u + v <= 1 + eps)
    return np.sort(t[hit])


def depth_centre(
    vertices: np.ndarray, faces: np.ndarray, origin: np.ndarray, direction: np.ndarray
) -> np.ndarray | None:
    """The mid-point between the ray's first entry into the mesh and its next exit.

    *vertices* (N, 3) and the ray are in the same frame. None when the ray misses; a ray that
    hits the surface once (an open mesh) gives that hit.
    """
    direction = np.asarray(direction, dtype=np.float64)
    direction = direction / np.linalg.norm(direction)
    origin = np.asarray(origin, dtype=np.float64)
    depth = ray_hits(vertices, faces, origin, direction)
    if len(depth) == 0:
        return None
    depth = depth[depth > 0] if np.any(depth > 0) else depth
    # Hits closer than a hair are one crossing counted twice (an edge or a shared vertex).
    scale = float(np.ptp(vertices, axis=0).max()) or 1.0
    distinct = [depth[0]]
    for d in depth[1:]:
        if d - distinct[-1] > 1e-6 * scale:
            distinct.append(d)
    mid = distinct[0] if len(distinct) == 1 else 0.5 * (distinct[0] + distinct[1])
    return origin + mid * direction


def to_frame(matrix: np.ndarray, point: np.ndarray, vector: bool = False) -> np.ndarray:
    """*point* (or a direction, when *vector*) through the inverse of a column-vector 4x4."""
    inv = np.linalg.inv(matrix)
    p = np.asarray(point, dtype=np.float64)
    return inv[:3, :3] @ p if vector else inv[:3, :3] @ p + inv[:3, 3]
