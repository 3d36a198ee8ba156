"""STL files (binary and ASCII) to FaceSets, in the file's own order.

**STL** (:func:`load_stl`): binary (size must be 84 + 50 n) or ASCII; one FaceSet per ASCII
``solid`` (``node_path`` ``solid[k]``, named by the solid), one for a binary file (named by
the file's stem); the points of each facet as stored (three; an ASCII loop of more
vertices is kept as a polygon). Facet normals and colour attributes are not read.
"""

from __future__ import annotations

import math
import os

import numpy as np

from usd_artbody.formats.mesh_file import (
    MeshFileError,
    decode_text,
    read_mesh_file,
    stem_name,
)
from usd_artbody.formats.names import unique_names
from usd_artbody.formats.numbers import plain_float
from usd_artbody.model.faceset import FaceSet

_STL_RECORD = np.dtype([("normal", "<f4", (3,)), ("vertices", "<f4", (3, 3)), ("attr", "<u2")])


def load_stl(path: str | os.PathLike[str]) -> list[FaceSet]:
    """Read a binary or ASCII STL file: three points per facet, in file order.

    Parameters
    ----------
    path
        The ``.stl`` file.

    Returns
    -------
    list of FaceSet
        One per ASCII ``solid`` (one for a binary file).

    Raises
    ------
    MeshFileError
        For a truncated binary file (``byte N``) or a malformed ASCII one (``line N``).
    """
    data, source = read_mesh_file(path)
    count = -1
    if len(data) >= 84:
        count = int(np.frombuffer(data, dtype="<u4", count=1, offset=80)[0])
        if 84 + 50 * count == len(data):
            return [_binary_stl(data, count, source)]
    if data.lstrip()[:5].lower() == b"solid" and b"\x00" not in data:
        return _ascii_stl(decode_text(data, source, "STL"), source)
    if count < 0:
        raise MeshFileError("not an STL file (too short for a binary header)", source)
    raise MeshFileError(
        f"binary STL header says {count} triangles ({84 + 50 * count} bytes), "
        f"the file has {len(data)} bytes (truncated or not STL)",
        source,
        "byte 80",
    )


def _binary_stl(data: bytes, count: int, source: str) -> FaceSet:
    if count == 0:
        raise MeshFileError("no faces", source, "byte 80")
    records = np.frombuffer(data, dtype=_STL_RECORD, count=count, offset=84)
    points = records["vertices"].reshape(-1, 3).astype(np.float64)
    finite = np.isfinite(points).all(axis=1)
    if not finite.all():
        facet = int(np.argmin(finite)) // 3
        raise MeshFileError("vertex is not finite", source, f"byte {84 + 50 * facet}")
    return FaceSet(
        name=stem_name(source),
        points=points,
        face_vertex_counts=np.full(count, 3),
        face_vertex_indices=np.arange(3 * count),
        source_file=source,
    )


def _ascii_stl(text: str, source: str) -> list[FaceSet]:
    solids: list[tuple[str, list[list[float]], list[int]]] = []
    points: list[list[float]] = []
    counts: list[int] = []
    loop: int | None = None  # vertices in the open loop
    name: str | None = None
    state = "outside"  # outside, solid, facet, loop, endloop
    line = 0

    def fail(message: str) -> MeshFileError:
        node = f"solid[{len(solids)}]" if name is not None else None
        return MeshFileError(message, source, f"line {line}", node)

    for number, raw in enumerate(text.splitlines(), start=1):
        line = number
        tokens = raw.split()
        if not tokens:
            continue
        key = tokens[0].lower()
        if key == "solid" and state == "outside":
            name, points, counts, state = " ".join(tokens[1:]), [], [], "solid"
        elif key == "facet" and state == "solid":
            state = "facet"
        elif key == "outer" and state == "facet":
            state, loop = "loop", 0
        elif key == "vertex" and state == "loop":
            try:
                xyz = [plain_float(t) for t in tokens[1:]]
            except ValueError:
                raise fail(f"bad number in {raw.strip()!r}") from None
            if len(xyz) != 3 or not all(math.isfinite(v) for v in xyz):
                raise fail("'vertex' needs 3 finite numbers")
            points.append(xyz)
            loop = (loop or 0) + 1
        elif key == "endloop" and state == "loop":
            if (loop or 0) < 3:
                raise fail(f"a facet needs at least 3 vertices, got {loop}")
            counts.append(loop or 0)
            state = "endloop"
        elif key == "endfacet" and state == "endloop":
            state = "solid"
        elif key == "endsolid" and state == "solid":
            solids.append((name or "", points, counts))
            name, state = None, "outside"
        else:
            raise fail(f"unexpected {tokens[0]!r} (truncated or not STL?)")
    if state != "outside":
        raise MeshFileError("file ends inside a solid (truncated?)", source, f"line {line}")
    facesets = []
    for k, (solid_name, solid_points, solid_counts) in enumerate(solids):
        if not solid_counts:
            raise MeshFileError("solid has no facets", source, None, f"solid[{k}]")
        facesets.append(
            FaceSet(
                name=solid_name or stem_name(source),
                points=np.array(solid_points, dtype=np.float64),
                face_vertex_counts=np.asarray(solid_counts, dtype=np.int32),
                face_vertex_indices=np.arange(len(solid_points)),
                source_file=source,
                node_path=f"solid[{k}]",
            )
        )
    if not facesets:
        raise MeshFileError("no solids", source)
    for fs, unique in zip(facesets, unique_names([fs.name for fs in facesets]), strict=True):
        fs.name = unique
    return facesets


def read_geometry(path: str | os.PathLike[str], *, allow_outside: bool = False) -> list[FaceSet]:
    """The table's geometry reader: :func:`load_stl` (the file names no other file)."""
    return load_stl(path)
