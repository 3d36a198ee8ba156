"""Topology of Inventor's vertex-based shapes, and how normals and materials bind to it.

Every shape becomes a :class:`Topology`: polygon faces over coordinate indices, plus for each
face its *part* and *face* number and for each face vertex its *vertex* number and position in
the shape's index stream, which is what Inventor's bindings (PER_PART, PER_FACE, PER_VERTEX and
their _INDEXED forms) count. All of it is vectorised: no Python loop over faces.

- IndexedFaceSet: ``coordIndex`` faces ended by -1 (the last -1 may be left out).
- IndexedTriangleStripSet: ``coordIndex`` strips ended by -1; strip vertex k >= 2 makes
  triangle (k-2, k-1, k), its first two swapped for odd k so that all keep the strip's winding.
  A part is a strip, a face is a triangle.
- FaceSet / TriangleStripSet: ``numVertices`` consecutive coordinates from ``startIndex``
  (-1 as the last count takes the rest).
- QuadMesh: ``verticesPerColumn`` rows of ``verticesPerRow`` coordinates from ``startIndex``;
  quad (r, c) is (r, c), (r+1, c), (r+1, c+1), (r, c+1), the order Inventor draws it in; a part
  is a row of quads.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from usd_artbody.model.faceset import index_outside


class ShapeError(ValueError):
    """A shape's fields are inconsistent; the reader turns it into an InventorError."""


class Topology:
    """Faces of one shape with the counters Inventor's bindings use.

    Parameters
    ----------
    counts
        (F,) vertices per face.
    corner_coord
        (C,) coordinate index of each face vertex.
    corner_pos
        (C,) position of each face vertex in the shape's index stream (``coordIndex``, so that
        ``normalIndex``/``materialIndex`` can be looked up at the same place), or a function
        computing it when first needed.
    corner_seq
        (C,) vertex number used by PER_VERTEX bindings, or a function computing it.
    face_part
        (F,) part number used by PER_PART bindings.
    face_index
        (F,) face number used by PER_FACE bindings.
    indexed
        True for indexed shapes, whose _INDEXED bindings read an index field.
    """

    def __init__(
        self,
        counts: np.ndarray,
        corner_coord: np.ndarray,
        corner_pos: np.ndarray | Callable[[], np.ndarray],
        corner_seq: np.ndarray | Callable[[], np.ndarray],
        face_part: np.ndarray,
        face_index: np.ndarray,
        indexed: bool,
    ) -> None:
        self.counts = counts
        self.corner_coord = corner_coord
        self._corner_pos = corner_pos
        self._corner_seq = corner_seq
        self.face_part = face_part
        self.face_index = face_index
        self.indexed = indexed

    @property
    def corner_pos(self) -> np.ndarray:
        if callable(self._corner_pos):
            self._corner_pos = self._corner_pos()
        return self._corner_pos

    @property
    def corner_seq(self) -> np.ndarray:
        if callable(self._corner_seq):
            self._corner_seq = self._corner_seq()
        return self._corner_seq

    def keep_faces(self, keep: np.ndarray) -> Topology:
        """The topology with only the faces where ``keep`` is True."""
        corner_keep = np.repeat(keep, self.counts)
        return Topology(
            self.counts[keep],
            self.corner_coord[corner_keep],
            self.corner_pos[corner_keep],
            self.corner_seq[corner_keep],
            self.face_part[keep],
            self.face_index[keep],
            self.indexed,
        )


def _outside(index: np.ndarray, n: int) -> bool:
    """True when some entry of an integer array is negative or >= n."""
    return bool(len(index)) and index_outside(index, n)


def _check_coords(coords: np.ndarray, ncoords: int, what: str) -> None:
    if _outside(coords, ncoords):
        bad = coords[(coords < 0) | (coords >= ncoords)][0]
        raise ShapeError(f"{what} {int(bad)} is out of range (there are {ncoords} coordinates)")


def _split(index: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Split an index stream at -1: run starts, run lengths (in stream positions), and the
    stream positions that are not separators."""
    sep = index == -1
    ends = np.flatnonzero(sep)
    if len(index) and not sep[-1]:
        ends = np.append(ends, len(index))
    starts = np.concatenate(([0], ends[:-1] + 1)) if len(ends) else np.zeros(0, dtype=np.int64)
    return starts, ends - starts, np.flatnonzero(~sep)


def _uniform_faces(index: np.ndarray) -> int:
    """k when ``index`` is k-vertex faces each ended by -1 (the common case), else 0."""
    first = np.flatnonzero(index[:64] == -1)
    if not len(first):
        return 0
    k = int(first[0])
    if k < 3 or len(index) % (k + 1):
        return 0
    grid = index.reshape(-1, k + 1)
    if not (grid[:, k] == -1).all() or grid[:, :k].min() < 0:
        return 0
    return k


def uniform_corners(
    index: np.ndarray | None, ncoords: int, k: int = 0
) -> tuple[int, np.ndarray] | None:
    """``(k, corners (F * k,))`` of an index stream of k-vertex faces (k >= 3) each ended by
    -1, every index in ``[0, ncoords)``; None when the stream is anything else (then the
    general code reads it, and reports what is wrong). ``k``: the face size to expect (0: the
    stream's first face's).

    A fast path for the common well-formed shape: a few numpy calls, where the general code
    (:func:`indexed_face_set`, :func:`bind`) makes some twenty for the same answer.
    """
    if index is None or index.dtype != np.int32 or len(index) < 4:
        return None
    if not k:
        head = index[:64].tolist()
        if -1 not in head:
            return None
        k = head.index(-1)
    if k < 3 or len(index) % (k + 1):
        return None
    grid = index.reshape(-1, k + 1)
    separators = grid[:, k]
    if len(separators) <= 64:
        if separators.tolist().count(-1) != len(separators):
            return None
    elif np.minimum.reduce(separators.view(np.uint32)) != 0xFFFFFFFF:  # all -1
        return None
    corners = grid[:, :k].ravel()
    if index_outside(corners, ncoords):
        return None
    return k, corners


def indexed_face_set(coord_index: np.ndarray, ncoords: int) -> Topology:
    """Faces of an IndexedFaceSet."""
    index = np.asarray(coord_index)
    if len(index) and index.min() < -1:
        raise ShapeError(f"coordIndex {int(index.min())} is out of range")
    k = _uniform_faces(index)
    if k:
        nfaces = len(index) // (k + 1)
        corner_coord = index.reshape(-1, k + 1)[:, :k].ravel()
        _check_coords(corner_coord, ncoords, "coordIndex")
        face_number = np.arange(nfaces)
        return Topology(
            np.full(nfaces, k, dtype=np.int64),
            corner_coord,
            lambda: np.arange(len(index)).reshape(-1, k + 1)[:, :k].ravel(),
            lambda: np.arange(nfaces * k),
            face_number,
            face_number,
            indexed=True,
        )
    index = index.astype(np.int64, copy=False)
    _, lengths, positions = _split(index)
    corner_coord = index[positions]
    _check_coords(corner_coord, ncoords, "coordIndex")
    counts = lengths[lengths > 0]
    face_number = np.arange(len(counts))
    return Topology(
        counts,
        corner_coord,
        positions,
        lambda: np.arange(len(positions)),
        face_number,
        face_number,
        indexed=True,
    )


def _strip_triangles(
    starts: np.ndarray, lengths: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Triangle corner stream positions (T, 3), strip number and triangle number of each."""
    per_strip = np.maximum(lengths - 2, 0)
    total = int(per_strip.sum())
    strip = np.repeat(np.arange(len(lengths)), per_strip)
    k = np.arange(total) - np.repeat(np.cumsum(per_strip) - per_strip, per_strip)
    first = starts[strip] + k
    odd = (k & 1).astype(bool)
    a = np.where(odd, first + 1, first)
    b = np.where(odd, first, first + 1)
    return np.stack([a, b, first + 2], axis=1), strip, np.arange(total)


def indexed_triangle_strip_set(coord_index: np.ndarray, ncoords: int) -> Topology:
    """Triangles of an IndexedTriangleStripSet."""
    index = coord_index.astype(np.int64, copy=False)
    if len(index) and index.min() < -1:
        raise ShapeError(f"coordIndex {int(index.min())} is out of range")
    starts, lengths, positions = _split(index)
    _check_coords(index[positions], ncoords, "coordIndex")
    corners, strip, tri = _strip_triangles(starts, lengths)
    corner_pos = corners.ravel()
    # vertex number of a stream position: positions before it that are not separators
    seq_of_pos = np.cumsum(index != -1) - 1
    return Topology(
        np.full(len(tri), 3, dtype=np.int64),
        index[corner_pos],
        corner_pos,
        seq_of_pos[corner_pos],
        strip,
        tri,
        indexed=True,
    )


def _sequential_counts(num_vertices: np.ndarray, start: int, ncoords: int) -> np.ndarray:
    counts = num_vertices.astype(np.int64, copy=True)
    if start < 0:
        raise ShapeError(f"startIndex {start} is negative")
    if len(counts) and counts[-1] == -1:
        counts[-1] = max(ncoords - start - int(counts[:-1].sum()), 0)
    if len(counts) and counts.min() < 0:
        raise ShapeError(f"numVertices {int(counts.min())} is negative")
    needed = start + int(counts.sum())
    if needed > ncoords:
        raise ShapeError(
            f"numVertices and startIndex need {needed} coordinates, there are {ncoords}"
        )
    return counts


def face_set(num_vertices: np.ndarray, start: int, ncoords: int) -> Topology:
    """Faces of a (non-indexed) FaceSet."""
    counts = _sequential_counts(num_vertices, start, ncoords)
    coords = start + np.arange(int(counts.sum()))
    counts_nz = counts[counts > 0]
    face_number = np.arange(len(counts_nz))
    return Topology(
        counts_nz, coords, coords - start, coords, face_number, face_number, indexed=False
    )


def triangle_strip_set(num_vertices: np.ndarray, start: int, ncoords: int) -> Topology:
    """Triangles of a (non-indexed) TriangleStripSet."""
    counts = _sequential_counts(num_vertices, start, ncoords)
    starts = np.concatenate(([0], np.cumsum(counts)[:-1])) if len(counts) else counts
    corners, strip, tri = _strip_triangles(starts, counts)
    coords = start + corners.ravel()
    return Topology(
        np.full(len(tri), 3, dtype=np.int64),
        coords,
        corners.ravel(),
        coords,
        strip,
        tri,
        indexed=False,
    )


def quad_mesh(rows: int, columns: int, start: int, ncoords: int) -> Topology:
    """Quads of a QuadMesh with ``rows`` (verticesPerColumn) x ``columns`` (verticesPerRow)."""
    if rows < 0 or columns < 0 or start < 0:
        raise ShapeError(f"bad QuadMesh size {rows} x {columns} from {start}")
    if start + rows * columns > ncoords:
        raise ShapeError(
            f"a {rows} x {columns} QuadMesh from {start} needs {start + rows * columns} "
            f"coordinates, there are {ncoords}"
        )
    r, c = np.mgrid[0 : max(rows - 1, 0), 0 : max(columns - 1, 0)]
    r, c = r.ravel(), c.ravel()
    quads = np.stack(
        [r * columns + c, (r + 1) * columns + c, (r + 1) * columns + c + 1, r * columns + c + 1],
        axis=1,
    ).ravel()
    coords = start + quads
    return Topology(
        np.full(len(r), 4, dtype=np.int64),
        coords,
        quads,
        coords,
        r,
        np.arange(len(r)),
        indexed=False,
    )


_BINDINGS = {
    "OVERALL": "OVERALL",
    "NONE": "OVERALL",
    "PER_PART": "PER_PART",
    "PER_PART_INDEXED": "PER_PART_INDEXED",
    "PER_FACE": "PER_FACE",
    "PER_FACE_INDEXED": "PER_FACE_INDEXED",
    "PER_VERTEX": "PER_VERTEX",
    "PER_VERTEX_INDEXED": "PER_VERTEX_INDEXED",
}


def canonical_binding(value: str, default: str) -> str:
    """An Inventor binding name with DEFAULT (and unknown names) replaced by ``default``."""
    return _BINDINGS.get(value, default)


def _take(values: np.ndarray, index: np.ndarray, what: str) -> np.ndarray:
    if _outside(index, len(values)):
        bad = index[(index < 0) | (index >= len(values))][0]
        raise ShapeError(f"{what} {int(bad)} is out of range (there are {len(values)})")
    return values[index]


@dataclass
class Bound:
    """Values spread over a shape by :func:`bind`.

    Parameters
    ----------
    values
        One value per face (``"uniform"``) or per face vertex (``"faceVarying"``, or
        ``"vertex"`` when they follow the coordinate index, so that the caller can store one
        per point).
    interpolation
        ``"uniform"``, ``"faceVarying"`` or ``"vertex"``.
    short
        True when the binding counted past the last value and the last was repeated, as
        Inventor's sample files expect (one colour with a PER_VERTEX binding).
    """

    values: np.ndarray
    interpolation: str
    short: bool = False


def _take_counted(values: np.ndarray, counter: np.ndarray) -> tuple[np.ndarray, bool]:
    if len(counter) and counter.max() >= len(values):
        return values[np.minimum(counter, len(values) - 1)], True
    return values[counter], False


def bind(
    values: np.ndarray,
    binding: str,
    index_field: np.ndarray | None,
    topology: Topology,
    what: str,
) -> Bound:
    """Spread ``values`` (normals or colours) over the faces as Inventor's ``binding`` says.

    Counted bindings (PER_PART, PER_FACE, PER_VERTEX) that run past the last value repeat it;
    explicit indices out of range are an error.

    Parameters
    ----------
    values
        (K, 3) values in the state, K >= 1.
    binding
        Canonical binding name (see :func:`canonical_binding`).
    index_field
        ``normalIndex`` or ``materialIndex`` of an indexed shape, or None when it is empty
        (Inventor then uses ``coordIndex`` for PER_VERTEX_INDEXED).
    topology
        The shape's faces.
    what
        Field name for error messages.

    Returns
    -------
    Bound
    """
    if not topology.indexed and binding.endswith("_INDEXED"):
        binding = binding[: -len("_INDEXED")]
    if binding == "OVERALL":
        return Bound(np.repeat(values[:1], len(topology.counts), axis=0), "uniform")
    if binding in ("PER_PART", "PER_FACE", "PER_PART_INDEXED", "PER_FACE_INDEXED"):
        per_part = binding.startswith("PER_PART")
        counter = topology.face_part if per_part else topology.face_index
        if binding.endswith("_INDEXED") and index_field is not None:
            index = _take(index_field.astype(np.int64), counter, f"{what}Index position")
            return Bound(_take(values, index, f"{what}Index"), "uniform")
        spread, short = _take_counted(values, counter)
        return Bound(spread, "uniform", short)
    if binding == "PER_VERTEX":
        spread, short = _take_counted(values, topology.corner_seq)
        return Bound(spread, "faceVarying", short)
    # PER_VERTEX_INDEXED
    if index_field is None:
        return Bound(_take(values, topology.corner_coord, f"{what} for coordIndex"), "vertex")
    index = _take(index_field.astype(np.int64), topology.corner_pos, f"{what}Index position")
    return Bound(_take(values, index, f"{what}Index"), "faceVarying")
