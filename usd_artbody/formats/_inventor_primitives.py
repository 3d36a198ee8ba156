"""Tessellation of Inventor's implicit shapes (Cube, Sphere, Cylinder, Cone), in object space.

Inventor's own tessellation depends on the library and on Complexity; this module makes one
fixed, documented choice, with the same triangle counts as SGI's ``ivfix`` at default
complexity for Sphere, Cylinder and Cone (200, 64, 48) and without degenerate faces:

- **Cube** (width, height, depth; default 2 each), centred on the origin: 8 corners,
  6 sides of 2 triangles each, 12 triangles.
- **Sphere** (radius; default 1), poles on the Y axis: 20 slices around Y and 6 bands from pole
  to pole; the two polar bands are triangle fans (20 triangles each), the four middle bands are
  quads (80 quads): 200 triangles, 102 points.
- **Cylinder** (radius 1, height 2 by default), axis Y, centred: 16 sides. SIDES are 16 quads
  (32 triangles); TOP and BOTTOM caps are fans of 16 triangles round a centre point: 64 in all.
- **Cone** (bottomRadius 1, height 2 by default), axis Y, apex at +height/2: 24 sides.
  SIDES are 24 triangles meeting at the apex, BOTTOM a fan of 24 triangles round a centre
  point: 48 in all.

Faces wind counter-clockwise seen from outside (right-handed), whatever ShapeHints says, as in
Inventor. ``parts`` of Cylinder/Cone keep only the listed parts (``ALL`` by default).

Results are cached by size; the arrays returned are read-only (copy before changing them).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

SPHERE_SLICES = 20
SPHERE_BANDS = 6
CYLINDER_SIDES = 16
CONE_SIDES = 24

CYLINDER_PARTS = ("SIDES", "TOP", "BOTTOM")
CONE_PARTS = ("SIDES", "BOTTOM")


@lru_cache(maxsize=256)
def cube(width: float, height: float, depth: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tessellate a box centred on the origin.

    Returns
    -------
    (points, counts, indices)
        (8, 3) points, (12,) face vertex counts and (36,) indices.
    """
    x, y, z = width / 2.0, height / 2.0, depth / 2.0
    points = np.array(
        [
            [-x, -y, -z],
            [x, -y, -z],
            [x, y, -z],
            [-x, y, -z],
            [-x, -y, z],
            [x, -y, z],
            [x, y, z],
            [-x, y, z],
        ],
        dtype=np.float64,
    )
    quads = np.array(
        [[0, 3, 2, 1], [4, 5, 6, 7], [0, 4, 7, 3], [1, 2, 6, 5], [0, 1, 5, 4], [3, 7, 6, 2]]
    )
    triangles = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]], axis=1).reshape(-1, 3)
    return _frozen(points, np.full(12, 3, dtype=np.int32), triangles.ravel().astype(np.int32))


def _ring(radius: float, y: float, sides: int) -> np.ndarray:
    angle = np.arange(sides) * (2.0 * np.pi / sides)
    return np.stack([radius * np.sin(angle), np.full(sides, y), radius * np.cos(angle)], axis=1)


def _assemble(
    points: np.ndarray, faces: list[np.ndarray]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Concatenate face blocks (each (k, n) indices) and drop points no face uses."""
    faces = [f for f in faces if len(f)]
    counts = np.concatenate([np.full(len(f), f.shape[1], dtype=np.int32) for f in faces])
    indices = np.concatenate([f.ravel() for f in faces]).astype(np.int64)
    used = np.zeros(len(points), dtype=bool)
    used[indices] = True
    remap = np.cumsum(used) - 1
    return _frozen(points[used], counts, remap[indices].astype(np.int32))


def _frozen(*arrays: np.ndarray) -> tuple[np.ndarray, ...]:
    for a in arrays:
        a.setflags(write=False)
    return arrays


@lru_cache(maxsize=256)
def sphere(radius: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tessellate a sphere centred on the origin (see the module docstring)."""
    s, bands = SPHERE_SLICES, SPHERE_BANDS
    polar = np.arange(1, bands) * (np.pi / bands)
    rings = [_ring(radius * np.sin(t), radius * np.cos(t), s) for t in polar]
    points = np.concatenate([[[0.0, radius, 0.0]], *rings, [[0.0, -radius, 0.0]]])
    j = np.arange(s)
    nxt = (j + 1) % s
    south = len(points) - 1

    def ring(k: int, col: np.ndarray) -> np.ndarray:
        return 1 + k * s + col

    top = np.stack([np.zeros(s, dtype=np.int64), ring(0, j), ring(0, nxt)], axis=1)
    quads = [
        np.stack([ring(k, j), ring(k + 1, j), ring(k + 1, nxt), ring(k, nxt)], axis=1)
        for k in range(bands - 2)
    ]
    bottom = np.stack([np.full(s, south), ring(bands - 2, nxt), ring(bands - 2, j)], axis=1)
    return _assemble(points, [top, *quads, bottom])


@lru_cache(maxsize=256)
def cylinder(
    radius: float, height: float, parts: tuple[str, ...]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tessellate a Y-axis cylinder centred on the origin, keeping ``parts``."""
    n = CYLINDER_SIDES
    half = height / 2.0
    points = np.concatenate(
        [_ring(radius, -half, n), _ring(radius, half, n), [[0.0, half, 0.0], [0.0, -half, 0.0]]]
    )
    j = np.arange(n)
    nxt = (j + 1) % n
    faces = []
    if "SIDES" in parts:
        faces.append(np.stack([j, nxt, n + nxt, n + j], axis=1))
    if "TOP" in parts:
        faces.append(np.stack([np.full(n, 2 * n), n + j, n + nxt], axis=1))
    if "BOTTOM" in parts:
        faces.append(np.stack([np.full(n, 2 * n + 1), nxt, j], axis=1))
    if not faces:
        return _frozen(np.zeros((0, 3)), np.zeros(0, dtype=np.int32), np.zeros(0, dtype=np.int32))
    return _assemble(points, faces)


@lru_cache(maxsize=256)
def cone(
    bottom_radius: float, height: float, parts: tuple[str, ...]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tessellate a Y-axis cone centred on the origin (apex up), keeping ``parts``."""
    n = CONE_SIDES
    half = height / 2.0
    points = np.concatenate([_ring(bottom_radius, -half, n), [[0.0, half, 0.0], [0.0, -half, 0.0]]])
    j = np.arange(n)
    nxt = (j + 1) % n
    faces = []
    if "SIDES" in parts:
        faces.append(np.stack([np.full(n, n), j, nxt], axis=1))
    if "BOTTOM" in parts:
        faces.append(np.stack([np.full(n, n + 1), nxt, j], axis=1))
    if not faces:
        return _frozen(np.zeros((0, 3)), np.zeros(0, dtype=np.int32), np.zeros(0, dtype=np.int32))
    return _assemble(points, faces)
