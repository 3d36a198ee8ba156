"""PLY files (ASCII and binary) to FaceSets, in the file's own order.

**PLY** (:func:`load_ply`): ASCII and binary, either byte order; ``vertex`` (x, y, z,
optional nx ny nz and red green blue) and ``face`` (``vertex_indices`` or ``vertex_index``,
optional red green blue) elements; other elements are ignored. One FaceSet, ``node_path``
``element face``.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from usd_artbody.formats.mesh_file import (
    MeshFileError,
    byte_colors,
    read_mesh_file,
    stem_name,
    uniform_or_constant,
)
from usd_artbody.formats.numbers import INDEX_LIMIT
from usd_artbody.model.faceset import FaceSet

_PLY_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}  # fmt: skip
_PLY_FORMATS = {"ascii": None, "binary_little_endian": "<", "binary_big_endian": ">"}
_PLY_END = re.compile(rb"end_header[ \t]*\r?\n")


@dataclass
class _PlyProperty:
    name: str
    dtype: np.dtype
    count_dtype: np.dtype | None = None  # set for list properties


@dataclass
class _PlyElement:
    name: str
    count: int
    properties: list[_PlyProperty] = field(default_factory=list)


def load_ply(path: str | os.PathLike[str]) -> list[FaceSet]:
    """Read an ASCII or binary PLY file: vertices and polygon faces in file order.

    Parameters
    ----------
    path
        The ``.ply`` file.

    Returns
    -------
    list of FaceSet
        One FaceSet.

    Raises
    ------
    MeshFileError
        For a bad header (``line N``), truncated data (``byte N`` or the element row) or bad
        indices.
    """
    data, source = read_mesh_file(path)
    fmt, elements, body = _ply_header(data, source)
    if fmt is None:
        values = _ply_ascii(data[body:], elements, source)
    else:
        values = _ply_binary(data, body, fmt, elements, source)
    return [_ply_faceset(values, elements, source)]


def _ply_header(data: bytes, source: str) -> tuple[str | None, list[_PlyElement], int]:
    if not data.startswith(b"ply"):
        raise MeshFileError("not a PLY file (no 'ply' magic)", source, "line 1")
    end = _PLY_END.search(data, 0, 1 << 20)
    if end is None:
        raise MeshFileError("no end_header (truncated or not PLY)", source)
    lines = data[: end.start()].decode("latin-1").splitlines()
    fmt: str | bool | None = False
    elements: list[_PlyElement] = []
    for number, raw in enumerate(lines[1:], start=2):
        tokens = raw.split()

        def fail(message: str, number: int = number) -> MeshFileError:
            return MeshFileError(message, source, f"line {number}")

        if not tokens or tokens[0] in ("comment", "obj_info"):
            continue
        if tokens[0] == "format":
            if len(tokens) != 3 or tokens[1] not in _PLY_FORMATS:
                raise fail(f"unknown PLY format {' '.join(tokens[1:])!r}")
            fmt = _PLY_FORMATS[tokens[1]]
        elif tokens[0] == "element":
            if len(tokens) != 3 or not (tokens[2].isascii() and tokens[2].isdigit()):
                raise fail(f"bad element line {raw!r}")
            if len(tokens[2]) > 10 or int(tokens[2]) > INDEX_LIMIT:
                raise fail(
                    f"element count {tokens[2][:20]} is out of range (at most {INDEX_LIMIT})"
                )
            elements.append(_PlyElement(tokens[1], int(tokens[2])))
        elif tokens[0] == "property":
            if not elements:
                raise fail("property before any element")
            if len(tokens) == 5 and tokens[1] == "list":
                if tokens[2] not in _PLY_TYPES or tokens[3] not in _PLY_TYPES:
                    raise fail(f"unknown property type in {raw!r}")
                prop = _PlyProperty(
                    tokens[4], np.dtype(_PLY_TYPES[tokens[3]]), np.dtype(_PLY_TYPES[tokens[2]])
                )
            elif len(tokens) == 3 and tokens[1] in _PLY_TYPES:
                prop = _PlyProperty(tokens[2], np.dtype(_PLY_TYPES[tokens[1]]))
            else:
                raise fail(f"bad property line {raw!r}")
            elements[-1].properties.append(prop)
        else:
            raise fail(f"unknown header keyword {tokens[0]!r}")
    if fmt is False:
        raise MeshFileError("no format line", source, "line 2")
    return fmt, elements, end.end()  # type: ignore[return-value]


_NOT_PLAIN = re.compile(rb"[_\x80-\xff]")
"""Bytes no ASCII PLY number has, though numpy's parser takes them (``1_0`` as 10, non-ASCII
digits)."""


def _ply_ascii(
    body: bytes, elements: list[_PlyElement], source: str
) -> dict[str, dict[str, np.ndarray | list[np.ndarray]]]:
    odd = _NOT_PLAIN.search(body)
    if odd is not None:
        raise MeshFileError(
            f"not a plain ASCII number (byte {odd.group()!r})", source, f"byte {odd.start()}"
        )
    tokens = body.decode("latin-1").split()
    pos = 0
    out: dict[str, dict[str, np.ndarray | list[np.ndarray]]] = {}
    for element in elements:
        where = f"element {element.name}"
        lists = [p for p in element.properties if p.count_dtype is not None]
        width = len(element.properties)
        table: np.ndarray | None = None
        if element.count and lists and len(lists) == 1 and element.properties[-1] is lists[0]:
            # fast path: every row has the same list length as the first
            try:
                k = int(tokens[pos + width - 1])
            except (IndexError, ValueError):
                k = -1
            if k >= 0:
                table = _ascii_table(tokens, pos, element.count, width + k)
                if table is not None and not np.all(table[:, width - 1] == k):
                    table = None
        if table is not None:
            columns: dict[str, np.ndarray | list[np.ndarray]] = {
                p.name: table[:, i] for i, p in enumerate(element.properties[:-1])
            }
            columns[lists[0].name] = table[:, width:].astype(np.int64)
            out[element.name] = columns
            pos += table.size
            continue
        if not lists:
            table = _ascii_table(tokens, pos, element.count, width)
            if table is None:
                raise MeshFileError(
                    f"data ends or is not numeric in the {element.count} rows", source, None, where
                )
            out[element.name] = {p.name: table[:, i] for i, p in enumerate(element.properties)}
            pos += table.size
            continue
        rows: dict[str, list] = {p.name: [] for p in element.properties}
        for row in range(element.count):
            for p in element.properties:
                try:
                    if p.count_dtype is None:
                        rows[p.name].append(float(tokens[pos]))
                        pos += 1
                    else:
                        k = int(tokens[pos])
                        if k < 0:
                            raise ValueError
                        rows[p.name].append(
                            np.array(tokens[pos + 1 : pos + 1 + k], dtype=np.float64)
                        )
                        if len(rows[p.name][-1]) != k:
                            raise IndexError
                        pos += 1 + k
                except (IndexError, ValueError):
                    raise MeshFileError(
                        f"row {row}: data ends or is not numeric", source, None, where
                    ) from None
        out[element.name] = {
            p.name: rows[p.name] if p.count_dtype is not None else np.array(rows[p.name])
            for p in element.properties
        }
    return out


def _ascii_table(tokens: list[str], pos: int, rows: int, width: int) -> np.ndarray | None:
    chunk = tokens[pos : pos + rows * width]
    if len(chunk) != rows * width:
        return None
    try:
        return np.array(chunk, dtype=np.float64).reshape(rows, width)
    except ValueError:
        return None


def _ply_binary(
    data: bytes, offset: int, order: str, elements: list[_PlyElement], source: str
) -> dict[str, dict[str, np.ndarray | list[np.ndarray]]]:
    out: dict[str, dict[str, np.ndarray | list[np.ndarray]]] = {}
    for element in elements:
        where = f"element {element.name}"
        props = element.properties
        lists = [p for p in props if p.count_dtype is not None]
        if element.count == 0:
            out[element.name] = {p.name: np.zeros(0) for p in props}
            continue
        # fixed layout: list lengths taken from the first row, verified for all rows
        fields: list[tuple[str, Any] | tuple[str, Any, tuple[int]]] = []
        sizes, pos, ok = {}, offset, True
        for p in props:
            if p.count_dtype is None:
                fields.append((p.name, order + p.dtype.str[1:]))
                pos += p.dtype.itemsize
                continue
            cdt = np.dtype(order + p.count_dtype.str[1:])
            if pos + cdt.itemsize > len(data):
                ok = False
                break
            k = int(np.frombuffer(data, dtype=cdt, count=1, offset=pos)[0])
            if not 0 <= k <= (len(data) - pos) // p.dtype.itemsize:
                ok = False  # a list longer than the file: the row reader says where
                break
            sizes[p.name] = k
            fields.append((f"{p.name}__count", cdt))
            fields.append((p.name, order + p.dtype.str[1:], (k,)))
            pos += cdt.itemsize + k * p.dtype.itemsize
        record = np.dtype(fields) if ok else None
        if record is not None and offset + element.count * record.itemsize <= len(data):
            table = np.frombuffer(data, dtype=record, count=element.count, offset=offset)
            if all(np.all(table[f"{p.name}__count"] == sizes[p.name]) for p in lists):
                out[element.name] = {
                    p.name: table[p.name].astype(np.int64) if p.count_dtype else table[p.name]
                    for p in props
                }
                offset += element.count * record.itemsize
                continue
        if not lists:
            raise MeshFileError(
                f"data for {element.count} rows runs past the end of the file (truncated?)",
                source,
                f"byte {offset}",
                where,
            )
        columns, offset = _ply_binary_rows(data, offset, order, element, source)
        out[element.name] = columns
    return out


def _ply_binary_rows(
    data: bytes, offset: int, order: str, element: _PlyElement, source: str
) -> tuple[dict[str, np.ndarray | list[np.ndarray]], int]:
    """Row by row, for lists of differing lengths."""
    rows: dict[str, list] = {p.name: [] for p in element.properties}
    for row in range(element.count):
        for p in element.properties:
            dt = np.dtype(order + p.dtype.str[1:])
            k = 1
            if p.count_dtype is not None:
                cdt = np.dtype(order + p.count_dtype.str[1:])
                if offset + cdt.itemsize > len(data):
                    k = -1
                else:
                    k = int(np.frombuffer(data, dtype=cdt, count=1, offset=offset)[0])
                    offset += cdt.itemsize
            if k < 0 or offset + k * dt.itemsize > len(data):
                raise MeshFileError(
                    f"row {row}: data runs past the end of the file (truncated?)",
                    source,
                    f"byte {offset}",
                    f"element {element.name}",
                )
            values = np.frombuffer(data, dtype=dt, count=k, offset=offset)
            offset += k * dt.itemsize
            rows[p.name].append(values.astype(np.int64) if p.count_dtype is not None else values[0])
    columns = {
        p.name: rows[p.name] if p.count_dtype is not None else np.array(rows[p.name])
        for p in element.properties
    }
    return columns, offset


def _ply_faceset(
    values: dict[str, dict[str, np.ndarray | list[np.ndarray]]],
    elements: list[_PlyElement],
    source: str,
) -> FaceSet:
    declared = {(e.name, p.name): p.dtype for e in elements for p in e.properties}
    vertex = values.get("vertex")
    if vertex is None or not all(k in vertex for k in "xyz"):
        raise MeshFileError("no vertex element with x, y, z", source, None, "element vertex")
    points = np.stack([np.asarray(vertex[k], dtype=np.float64) for k in "xyz"], axis=1)
    if not np.isfinite(points).all():
        row = int(np.argmin(np.isfinite(points).all(axis=1)))
        raise MeshFileError(f"row {row}: vertex is not finite", source, None, "element vertex")
    face = values.get("face")
    key = next((k for k in ("vertex_indices", "vertex_index") if face and k in face), None)
    if face is None or key is None:
        raise MeshFileError("no face element with vertex_indices", source, None, "element face")
    lists = face[key]
    if isinstance(lists, np.ndarray) and lists.ndim == 2:
        counts = np.full(len(lists), lists.shape[1], dtype=np.int64)
        indices = lists.ravel()
    else:
        counts = np.array([len(f) for f in lists], dtype=np.int64)
        indices = np.concatenate(lists).astype(np.int64) if len(lists) else np.zeros(0, int)
    if len(counts) == 0:
        raise MeshFileError("no faces", source, None, "element face")
    face_of = np.repeat(np.arange(len(counts)), counts)
    if counts.min() < 3:
        row = int(np.argmax(counts < 3))
        raise MeshFileError(
            f"row {row}: a face needs at least 3 vertices, got {counts[row]}",
            source,
            None,
            "element face",
        )
    bad = (indices < 0) | (indices >= len(points))
    if bad.any():
        corner = int(np.argmax(bad))
        raise MeshFileError(
            f"row {face_of[corner]}: vertex index {indices[corner]} is out of range "
            f"({len(points)} vertices)",
            source,
            None,
            "element face",
        )
    normals = None
    if all(k in vertex for k in ("nx", "ny", "nz")):
        normals = np.stack([np.asarray(vertex[k], dtype=np.float64) for k in ("nx", "ny", "nz")], 1)
    color, colors, interpolation = None, None, None
    for name, element, what in (("face", face, "uniform"), ("vertex", vertex, "vertex")):
        if all(k in element for k in ("red", "green", "blue")):
            raw = [np.asarray(element[k]) for k in ("red", "green", "blue")]
            integer = declared[(name, "red")].kind in "iu"
            colors = byte_colors(np.stack(raw, axis=1), integer)
            color, colors = uniform_or_constant(colors)
            interpolation = what if colors is not None else None
    return FaceSet(
        name=stem_name(source),
        points=points,
        face_vertex_counts=counts,
        face_vertex_indices=indices,
        color=color,
        normals=normals,
        normals_interpolation="vertex" if normals is not None else None,
        source_file=source,
        node_path="element face",
        colors=colors,
        colors_interpolation=interpolation,
    )


def read_geometry(path: str | os.PathLike[str], *, allow_outside: bool = False) -> list[FaceSet]:
    """The table's geometry reader: :func:`load_ply` (the file names no other file)."""
    return load_ply(path)
