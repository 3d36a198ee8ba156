"""The one tessellator of implicit shapes (box, sphere, cylinder, cone), in object space.

Used for Inventor's Cube/Sphere/Cylinder/Cone, USD's implicit prims and the renderer. Each
shape is centred on the origin with its axis on *axis* (``"Y"`` by default), faces counter-
clockwise seen from outside, no degenerate faces; a :class:`Resolution` fixes the number of
sides. The two resolutions in use:

- :data:`INVENTOR` matches SGI's ``ivfix`` at default complexity: sphere 20 slices x 6 bands
  (200 triangles, 102 points), cylinder 16 sides (64 triangles), cone 24 sides (48 triangles).
- :data:`USD`: sphere 24 x 12 (288 faces, 266 points), cylinder 24 sides (72 faces, 50
  points), cone 24 sides (48 faces, 26 points).

- **Box** (width, height, depth): 8 corners (corner *k* has x from bit 0, y bit 1, z bit 2),
  6 quads.
- **Sphere**: poles on the axis; triangle fans at the poles, quads between.
- **Cylinder**: side quads, ``TOP`` and ``BOTTOM`` caps as fans round a centre point.
- **Cone**: apex at +height/2 on the axis; side triangles meet at the apex, ``BOTTOM`` a fan.

``parts`` keeps only the listed parts (points no kept face uses are dropped). The X and Z axes
are the Y-axis shape under the cyclic permutations (x, y, z) -> (y, z, x) / (z, x, y), which are
rotations, so winding is kept. Results are cached; the arrays are read-only (copy to change).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

Mesh = tuple[np.ndarray, np.ndarray, np.ndarray]
"""(points (n, 3) float64, face vertex counts int32, face vertex indices int32)."""

CYLINDER_PARTS = ("SIDES", "TOP", "BOTTOM")
CONE_PARTS = ("SIDES", "BOTTOM")


@dataclass(frozen=True)
class Resolution:
    """Sides of the tessellated round shapes."""

    sphere_slices: int
    sphere_bands: int
    cylinder_sides: int
    cone_sides: int


INVENTOR = Resolution(sphere_slices=20, sphere_bands=6, cylinder_sides=16, cone_sides=24)
USD = Resolution(sphere_slices=24, sphere_bands=12, cylinder_sides=24, cone_sides=24)

_AXES = {"Y": None, "X": [1, 2, 0], "Z": [2, 0, 1]}


def _frozen(points: np.ndarray, counts: np.ndarray, indices: np.ndarray, axis: str) -> Mesh:
    order = _AXES.get(axis, ())
    if order == ():
        raise ValueError(f"axis must be X, Y or Z, not {axis!r}")
    points = np.ascontiguousarray(points if order is None else points[:, order], dtype=np.float64)
    arrays = (points, counts.astype(np.int32), indices.astype(np.int32))
    for a in arrays:
        a.setflags(write=False)
    return arrays


def _ring(radius: float, y: float, sides: int) -> np.ndarray:
    angle = np.arange(sides) * (2.0 * np.pi / sides)
    return np.stack([radius * np.sin(angle), np.full(sides, y), radius * np.cos(angle)], axis=1)


def _assemble(points: np.ndarray, faces: list[np.ndarray], axis: str) -> Mesh:
    """Concatenate face blocks (each (k, n) indices) and drop points no face uses."""
    faces = [f for f in faces if len(f)]
    if not faces:
        empty = np.zeros(0, dtype=np.int32)
        return _frozen(np.zeros((0, 3)), empty, empty, axis)
    counts = np.concatenate([np.full(len(f), f.shape[1], dtype=np.int32) for f in faces])
    indices = np.concatenate([f.ravel() for f in faces]).astype(np.int64)
    used = np.zeros(len(points), dtype=bool)
    used[indices] = True
    remap = np.cumsum(used) - 1
    return _frozen(points[used], counts, remap[indices], axis)


@lru_cache(maxsize=256)
def box(width: float, height: float, depth: float) -> Mesh:
    """A box centred on the origin: 8 points, 6 quads."""
    x, y, z = width / 2.0, height / 2.0, depth / 2.0
    points = np.array([[a, b, c] for c in (-z, z) for b in (-y, y) for a in (-x, x)])
    quads = np.array(
        [
            [0, 2, 3, 1],  # -z
            [4, 5, 7, 6],  # +z
            [0, 4, 6, 2],  # -x
            [1, 3, 7, 5],  # +x
            [0, 1, 5, 4],  # -y
            [2, 6, 7, 3],  # +y
        ]
    )
    return _frozen(points, np.full(6, 4), quads.ravel(), "Y")


@lru_cache(maxsize=256)
def sphere(radius: float, resolution: Resolution = INVENTOR, axis: str = "Y") -> Mesh:
    """A sphere centred on the origin, poles on *axis*."""
    s, bands = resolution.sphere_slices, resolution.sphere_bands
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
    return _assemble(points, [top, *quads, bottom], axis)


@lru_cache(maxsize=256)
def cylinder(
    radius: float,
    height: float,
    resolution: Resolution = INVENTOR,
    parts: tuple[str, ...] = CYLINDER_PARTS,
    axis: str = "Y",
) -> Mesh:
    """A cylinder centred on the origin along *axis*, keeping *parts*."""
    n = resolution.cylinder_sides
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
    return _assemble(points, faces, axis)


@lru_cache(maxsize=256)
def cone(
    bottom_radius: float,
    height: float,
    resolution: Resolution = INVENTOR,
    parts: tuple[str, ...] = CONE_PARTS,
    axis: str = "Y",
) -> Mesh:
    """A cone centred on the origin along *axis*, apex at +height/2, keeping *parts*."""
    n = resolution.cone_sides
    half = height / 2.0
    points = np.concatenate([_ring(bottom_radius, -half, n), [[0.0, half, 0.0], [0.0, -half, 0.0]]])
    j = np.arange(n)
    nxt = (j + 1) % n
    faces = []
    if "SIDES" in parts:
        faces.append(np.stack([j, nxt, np.full(n, n)], axis=1))
    if "BOTTOM" in parts:
        faces.append(np.stack([np.full(n, n + 1), nxt, j], axis=1))
    return _assemble(points, faces, axis)
