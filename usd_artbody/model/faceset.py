"""The FaceSet: one polygon mesh read from a source file, in world space.

A :class:`FaceSet` is what every geometry reader hands to the binding code: points, polygon
topology in USD's ``faceVertexCounts`` / ``faceVertexIndices`` form, an optional colour and
normals, and where the mesh came from. Arrays are numpy; points are float64 and already carry
every transform above the shape in its source file (world space).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

_INTERPOLATIONS = ("constant", "uniform", "vertex", "faceVarying")
_ORIENTATIONS = ("rightHanded", "leftHanded")


_SMALL = 256
"""Arrays up to this size are checked with Python's ``min``/``max`` on ``tolist()``: a numpy
reduction's call overhead (1.5-2 us) is more than the work (a reader makes many small
shapes)."""


def index_outside(index: np.ndarray, n: int) -> bool:
    """True when some entry of a non-empty integer array is negative or >= *n*."""
    if index.size <= _SMALL:
        values = index.ravel().tolist()
        return min(values) < 0 or max(values) >= n
    if index.dtype.kind == "i" and index.dtype.itemsize in (4, 8):
        # one reduction: an unsigned view turns negative entries into huge ones
        unsigned = np.ascontiguousarray(index).view(f"u{index.dtype.itemsize}")
        return bool(np.maximum.reduce(unsigned, axis=None) >= n)
    return bool(index.min() < 0 or index.max() >= n)


@dataclass(eq=False, repr=False)
class FaceSet:
    """A polygon mesh in world space, with its colour and provenance.

    Parameters
    ----------
    name
        A name unique among the facesets of one file (readers make it so).
    points
        (N, 3) float64 world-space positions.
    face_vertex_counts
        (F,) int32 number of vertices of each face.
    face_vertex_indices
        (sum of counts,) int32 indices into ``points``, face after face.
    color
        Diffuse colour (r, g, b) in 0..1 for the whole mesh, or None when the source has none.
    normals
        Normals, shaped (K, 3), or None; K depends on ``normals_interpolation``.
    normals_interpolation
        ``"vertex"`` (one per point), ``"faceVarying"`` (one per face vertex) or ``"uniform"``
        (one per face), as in USD; None exactly when ``normals`` is None.
    orientation
        ``"rightHanded"`` when faces wind counter-clockwise seen from their front, else
        ``"leftHanded"`` (USD's ``orientation`` attribute).
    source_file
        The file the mesh was read from.
    node_path
        Where in that file, e.g. ``"Separator[3]/IndexedFaceSet[0]"``.
    group_path
        Names of the enclosing named groups from the root to the mesh.
    primitive
        For meshes tessellated from an implicit shape, what the shape was, e.g.
        ``{"type": "Sphere", "radius": 1.0, "matrix": M}`` with ``M`` the 4x4 world matrix in
        the package's column-vector convention (``p_world = M @ [p, 1]``; USD's transpose,
        converted by :mod:`usd_artbody.stage.matrices` where it is written), so a caller may
        keep it as an implicit USD prim; None for ordinary meshes.
    colors
        Per-face or per-vertex colours, shaped (K, 3), or None when one ``color`` covers the
        mesh.
    colors_interpolation
        Interpolation of ``colors``, in the same vocabulary as ``normals_interpolation``.
    source_faces
        (F,) int32: for a mesh read back from a stage that recorded it (``artbody import``),
        the index of each face in the faceset of ``source_file`` it came from; None when face
        ``i`` is source face ``i``.
    """

    name: str
    points: np.ndarray
    face_vertex_counts: np.ndarray
    face_vertex_indices: np.ndarray
    color: tuple[float, float, float] | None = None
    normals: np.ndarray | None = None
    normals_interpolation: str | None = None
    orientation: str = "rightHanded"
    source_file: str = ""
    node_path: str = ""
    group_path: tuple[str, ...] = ()
    primitive: dict[str, Any] | None = None
    colors: np.ndarray | None = field(default=None)
    colors_interpolation: str | None = None
    source_faces: np.ndarray | None = field(default=None)

    def __post_init__(self) -> None:
        self.points = np.asarray(self.points, dtype=np.float64).reshape(-1, 3)
        self.face_vertex_counts = np.asarray(self.face_vertex_counts, dtype=np.int32).ravel()
        self.face_vertex_indices = np.asarray(self.face_vertex_indices, dtype=np.int32).ravel()
        self.group_path = tuple(self.group_path)
        if self.color is not None:
            r, g, b = (float(c) for c in self.color)
            self.color = (r, g, b)
        counts = self.face_vertex_counts
        if counts.size <= _SMALL:  # Python's sum/min beat numpy's call overhead here
            listed = counts.tolist()
            total, smallest = sum(listed), min(listed, default=3)
        else:
            total, smallest = int(counts.sum(dtype=np.int64)), int(counts.min(initial=3))
        if total != len(self.face_vertex_indices):
            raise ValueError(
                f"FaceSet {self.name!r}: face vertex counts add up to "
                f"{int(self.face_vertex_counts.sum(dtype=np.int64))}, "
                f"but there are {len(self.face_vertex_indices)} indices"
            )
        if smallest < 3:
            raise ValueError(f"FaceSet {self.name!r}: a face has fewer than 3 vertices")
        if len(self.face_vertex_indices) and index_outside(
            self.face_vertex_indices, len(self.points)
        ):
            raise ValueError(f"FaceSet {self.name!r}: a face vertex index is out of range")
        if self.orientation not in _ORIENTATIONS:
            raise ValueError(f"FaceSet {self.name!r}: orientation {self.orientation!r}")
        self.normals, self.normals_interpolation = self._check_primvar(
            "normals", self.normals, self.normals_interpolation
        )
        self.colors, self.colors_interpolation = self._check_primvar(
            "colors", self.colors, self.colors_interpolation
        )
        if self.source_faces is not None:
            self.source_faces = np.asarray(self.source_faces, dtype=np.int32).ravel()
            if len(self.source_faces) != len(self.face_vertex_counts):
                raise ValueError(
                    f"FaceSet {self.name!r}: {len(self.source_faces)} source face indices for "
                    f"{len(self.face_vertex_counts)} faces"
                )

    def _check_primvar(
        self, what: str, values: np.ndarray | None, interpolation: str | None
    ) -> tuple[np.ndarray | None, str | None]:
        if values is None:
            if interpolation is not None:
                raise ValueError(f"FaceSet {self.name!r}: {what}_interpolation without {what}")
            return None, None
        values = np.asarray(values, dtype=np.float64).reshape(-1, 3)
        expected = {
            "constant": 1,
            "uniform": len(self.face_vertex_counts),
            "vertex": len(self.points),
            "faceVarying": len(self.face_vertex_indices),
        }
        if interpolation not in _INTERPOLATIONS:
            raise ValueError(f"FaceSet {self.name!r}: {what} interpolation {interpolation!r}")
        if len(values) != expected[interpolation]:
            raise ValueError(
                f"FaceSet {self.name!r}: {len(values)} {what} for {interpolation!r} "
                f"interpolation, expected {expected[interpolation]}"
            )
        return values, interpolation

    def __repr__(self) -> str:
        return (
            f"FaceSet(name={self.name!r}, points={len(self.points)}, "
            f"faces={len(self.face_vertex_counts)}, triangles={self.triangle_count()}, "
            f"node_path={self.node_path!r})"
        )

    @property
    def face_count(self) -> int:
        """Number of faces."""
        return len(self.face_vertex_counts)

    def triangle_count(self) -> int:
        """Number of triangles a fan triangulation makes: the sum of (count - 2).

        Returns
        -------
        int
        """
        return int(self.face_vertex_counts.sum(dtype=np.int64)) - 2 * len(self.face_vertex_counts)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounding box of the points actually used by faces.

        Returns
        -------
        (numpy.ndarray, numpy.ndarray)
            The (3,) minimum and maximum corners.

        Raises
        ------
        ValueError
            If the faceset has no faces.
        """
        if len(self.face_vertex_indices) == 0:
            raise ValueError(f"FaceSet {self.name!r} has no faces")
        mask = np.zeros(len(self.points), dtype=bool)
        mask[self.face_vertex_indices] = True
        used = self.points if mask.all() else self.points[mask]
        return used.min(axis=0), used.max(axis=0)

    def transformed(self, linear: np.ndarray) -> FaceSet:
        """A copy with every point taken through the 3x3 matrix *linear* (column vectors:
        ``p' = linear @ p``), e.g. a unit scale or a turn between up axes. Normals turn with
        the inverse transpose (and are renormalised); a kept primitive's world matrix gets the
        same transform; a mirroring matrix flips ``orientation``."""
        m = np.asarray(linear, dtype=np.float64).reshape(3, 3)
        normals = self.normals
        if normals is not None:
            n = normals @ np.linalg.inv(m)  # inverse transpose on (N, 3): (M^-T n^T)^T = n M^-1
            length = np.linalg.norm(n, axis=1, keepdims=True)
            normals = np.divide(n, length, out=np.zeros_like(n), where=length > 0)
        primitive = self.primitive
        if primitive is not None and primitive.get("matrix") is not None:
            world = np.eye(4)
            world[:3, :3] = m
            primitive = {**primitive, "matrix": world @ np.asarray(primitive["matrix"])}
        orientation = self.orientation
        if np.linalg.det(m) < 0:
            orientation = "leftHanded" if orientation == "rightHanded" else "rightHanded"
        return replace(
            self,
            points=self.points @ m.T,
            normals=normals,
            primitive=primitive,
            orientation=orientation,
        )

    def triangulated(self) -> np.ndarray:
        """Fan-triangulate every face.

        Face ``(v0, v1, ..., vn)`` becomes ``(v0, v1, v2), (v0, v2, v3), ...``, keeping the
        face's winding (see ``orientation``).

        Returns
        -------
        numpy.ndarray
            (M, 3) int32 indices into ``points``, M = :meth:`triangle_count`.
        """
        return fan_triangles(self.face_vertex_counts, self.face_vertex_indices)


def fan_triangles(counts: np.ndarray, indices: np.ndarray) -> np.ndarray:
    """Fan-triangulate polygons given as USD face vertex counts and indices: face ``(v0, v1,
    ..., vn)`` becomes ``(v0, v1, v2), (v0, v2, v3), ...``, winding kept. Returns (M, 3)
    indices of *indices*' dtype."""
    counts = np.asarray(counts).astype(np.int64)
    indices = np.asarray(indices)
    if len(counts) == 0:
        return np.zeros((0, 3), dtype=indices.dtype if indices.size else np.int32)
    if np.all(counts == 3):
        return indices.reshape(-1, 3).copy()
    starts = np.concatenate(([0], np.cumsum(counts)[:-1]))
    per_face = np.maximum(counts - 2, 0)  # a face of fewer than 3 vertices gives none
    first = np.repeat(starts, per_face)
    # k = 0 .. count-3 within each face
    k = np.arange(int(per_face.sum())) - np.repeat(np.cumsum(per_face) - per_face, per_face)
    corners = np.stack([first, first + k + 1, first + k + 2], axis=1)
    return indices[corners]


def face_corners(starts: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """Positions of the corners of some faces in a flat face-vertex array.

    Parameters
    ----------
    starts
        (k,) position of each chosen face's first corner (the cumulative sum of the counts
        before it).
    counts
        (k,) vertex count of each chosen face.

    Returns
    -------
    numpy.ndarray
        (sum of counts,) int64 positions, face after face, e.g. to gather
        ``face_vertex_indices`` or face-varying primvars of a subset of faces.
    """
    counts = counts.astype(np.int64)
    total = int(counts.sum())
    return np.repeat(starts.astype(np.int64) - (np.cumsum(counts) - counts), counts) + np.arange(
        total
    )
