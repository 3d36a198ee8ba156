"""Mass properties of rigid bodies from their bound meshes: volume integrals over closed
triangle meshes (divergence theorem, one signed tetrahedron per triangle), a convex-hull
fallback for pieces that are not closed, and the combination of several pieces into one body.

All quantities are in the mesh's own units: lengths in stage units, densities in mass units
per cubic stage unit (the caller converts kg/m³ with the stage's metersPerUnit and
kilogramsPerUnit). Inertia tensors are about the centre of mass, in the mesh's frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from usd_artbody.kinematics.rotations import matrix_to_quat


@dataclass(frozen=True)
class MassProperties:
    """Mass, volume, centre of mass (3,) and inertia tensor (3, 3) about the centre of mass."""

    mass: float
    volume: float
    center: np.ndarray
    inertia: np.ndarray

    def principal(self) -> tuple[np.ndarray, np.ndarray]:
        """``(diagonal inertia (3,), principal axes quaternion (w, x, y, z))``: the rotation
        taking the principal frame to the mesh's frame (``I = R diag R^T``), right-handed."""
        return principal_axes(self.inertia)


def weld_vertices(points: np.ndarray, triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Merge coincident vertices (to 1e-9 of the piece's size) so seams split for normals or
    UVs do not open a closed surface; drops triangles that collapse."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    triangles = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    if len(points) == 0:
        return points, triangles
    size = float(np.ptp(points, axis=0).max()) or 1.0
    keys = np.round((points - points.min(axis=0)) / (size * 1e-9)).astype(np.int64)
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    tri = inverse.reshape(-1)[triangles]
    keep = (tri[:, 0] != tri[:, 1]) & (tri[:, 1] != tri[:, 2]) & (tri[:, 0] != tri[:, 2])
    return points[first], tri[keep]


def is_closed(triangles: np.ndarray) -> bool:
    """True when every edge is shared by exactly two triangles that traverse it in opposite
    directions (a closed, consistently oriented, edge-manifold surface)."""
    tri = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    if len(tri) < 4:
        return False
    directed = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
    n = int(tri.max()) + 1
    code = directed[:, 0] * n + directed[:, 1]
    if np.unique(code).size != code.size:
        return False  # an edge traversed twice the same way: non-manifold or mis-oriented
    reverse = directed[:, 1] * n + directed[:, 0]
    return bool(np.isin(reverse, code).all())


def closed_mesh_properties(
    points: np.ndarray, triangles: np.ndarray, density: float = 1.0
) -> MassProperties:
    """Mass properties of the solid bounded by a closed triangle mesh.

    Each triangle ``(a, b, c)`` and the origin span a tetrahedron of signed volume
    ``det[a b c] / 6``; its first moment is ``v (a + b + c) / 4`` and its second moment
    ``∫ x xᵀ dV = v / 20 (a aᵀ + b bᵀ + c cᵀ + s sᵀ)``, ``s = a + b + c``. An inside-out
    surface (negative total volume) is read as the same solid.
    """
    p = np.asarray(points, dtype=np.float64)[np.asarray(triangles, dtype=np.int64)]
    a, b, c = p[:, 0], p[:, 1], p[:, 2]
    v = np.einsum("ij,ij->i", a, np.cross(b, c)) / 6.0
    volume = float(v.sum())
    if volume < 0:
        v, volume = -v, -volume
    if volume <= 0:
        return MassProperties(0.0, 0.0, np.zeros(3), np.zeros((3, 3)))
    s = a + b + c
    center = (v[:, None] * s).sum(axis=0) / (4.0 * volume)
    second = (
        np.einsum("i,ij,ik->jk", v, a, a)
        + np.einsum("i,ij,ik->jk", v, b, b)
        + np.einsum("i,ij,ik->jk", v, c, c)
        + np.einsum("i,ij,ik->jk", v, s, s)
    ) / 20.0
    second_c = second - volume * np.outer(center, center)  # about the centre (parallel axes)
    inertia = density * (np.trace(second_c) * np.eye(3) - second_c)
    return MassProperties(density * volume, volume, center, inertia)


def convex_hull(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and outward triangles of the convex hull of *points*; empty when the points
    span no volume (fewer than 4, or all on one plane)."""
    from scipy.spatial import ConvexHull, QhullError

    pts = np.unique(np.asarray(points, dtype=np.float64).reshape(-1, 3), axis=0)
    empty = (np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64))
    if len(pts) < 4:
        return empty
    try:
        hull = ConvexHull(pts)
    except QhullError:
        return empty
    tri = hull.simplices.astype(np.int64)
    # Qhull's simplices are not consistently wound: orient each away from the interior.
    inside = pts[hull.vertices].mean(axis=0)
    p = pts[tri]
    normal = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    flip = np.einsum("ij,ij->i", normal, p[:, 0] - inside) < 0
    tri[flip] = tri[flip][:, [0, 2, 1]]
    return pts, tri


@dataclass(frozen=True)
class PieceResult:
    """The mass properties of one piece and how they were obtained."""

    properties: MassProperties
    method: str  # "closed", "convexHull" (fallback) or "zeroVolume"


def piece_properties(
    points: np.ndarray, triangles: np.ndarray, density: float, min_volume: float = 0.0
) -> PieceResult:
    """Mass properties of one bound piece: exact for a closed mesh, else of its convex hull;
    ``zeroVolume`` when neither encloses more than *min_volume*."""
    pts, tri = weld_vertices(points, triangles)
    if is_closed(tri):
        props = closed_mesh_properties(pts, tri, density)
        if props.volume > min_volume:
            return PieceResult(props, "closed")
    hull_pts, hull_tri = convex_hull(pts)
    if len(hull_tri):
        props = closed_mesh_properties(hull_pts, hull_tri, density)
        if props.volume > min_volume:
            return PieceResult(props, "convexHull")
    return PieceResult(MassProperties(0.0, 0.0, np.zeros(3), np.zeros((3, 3))), "zeroVolume")


def combine(parts: list[MassProperties]) -> MassProperties:
    """One body of several pieces: masses add, the centre is mass-weighted, and each piece's
    inertia moves to the common centre by the parallel-axis theorem."""
    parts = [p for p in parts if p.mass > 0]
    if not parts:
        return MassProperties(0.0, 0.0, np.zeros(3), np.zeros((3, 3)))
    mass = sum(p.mass for p in parts)
    center = np.sum([p.mass * p.center for p in parts], axis=0) / mass
    inertia = np.zeros((3, 3))
    for p in parts:
        d = p.center - center
        inertia += p.inertia + p.mass * (float(d @ d) * np.eye(3) - np.outer(d, d))
    return MassProperties(mass, sum(p.volume for p in parts), center, inertia)


def sphere_properties(radius: float, density: float, center: np.ndarray) -> MassProperties:
    """A solid sphere: ``m = 4/3 π r³ ρ``, ``I = 2/5 m r²`` (the default body of a joint with
    no bound geometry)."""
    volume = 4.0 / 3.0 * np.pi * radius**3
    mass = density * volume
    return MassProperties(
        mass, volume, np.asarray(center, dtype=np.float64), 0.4 * mass * radius**2 * np.eye(3)
    )


def principal_axes(inertia: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigen-decomposition of a symmetric inertia tensor: ``(diagonal (3,), quaternion)`` with
    the quaternion's rotation R (right-handed) such that ``inertia = R diag(d) Rᵀ``."""
    sym = 0.5 * (np.asarray(inertia, dtype=np.float64) + np.asarray(inertia).T)
    d, r = np.linalg.eigh(sym)
    if np.linalg.det(r) < 0:
        r[:, 2] = -r[:, 2]
    return d, matrix_to_quat(r)


__all__ = [
    "MassProperties",
    "PieceResult",
    "closed_mesh_properties",
    "combine",
    "convex_hull",
    "is_closed",
    "piece_properties",
    "principal_axes",
    "sphere_properties",
    "weld_vertices",
]
