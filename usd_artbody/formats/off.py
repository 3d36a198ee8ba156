"""OFF files (Geomview's object file format) to FaceSets, in the file's own order.

**OFF** (:func:`load_off`): ``OFF``, ``COFF``, ``NOFF``, ``CNOFF``, ``STOFF`` and friends
(ASCII); vertex colours, vertex normals and per-face RGB colours (0..1 or 0..255).
"""

from __future__ import annotations

import math
import os
import re

import numpy as np

from usd_artbody.formats.mesh_file import (
    MeshFileError,
    byte_colors,
    decode_text,
    read_mesh_file,
    stem_name,
    uniform_or_constant,
)
from usd_artbody.formats.numbers import plain_float, plain_int
from usd_artbody.model.faceset import FaceSet

_OFF_KEYWORD = re.compile(r"^(ST)?(C)?(N)?(4)?(n)?OFF$")


def load_off(path: str | os.PathLike[str]) -> list[FaceSet]:
    """Read an ASCII OFF file (``OFF``, ``COFF``, ``NOFF``, ``CNOFF``, ``STOFF``...).

    Parameters
    ----------
    path
        The ``.off`` file.

    Returns
    -------
    list of FaceSet
        One FaceSet.

    Raises
    ------
    MeshFileError
        Naming the file and ``line N``.
    """
    data, source = read_mesh_file(path)
    text = decode_text(data, source, "OFF")
    lines = []
    for number, raw in enumerate(text.splitlines(), start=1):
        tokens = raw.split("#", 1)[0].split()
        if tokens:
            lines.append((number, tokens))

    def fail(message: str, number: int) -> MeshFileError:
        return MeshFileError(message, source, f"line {number}")

    if not lines:
        raise MeshFileError("not an OFF file (only comments)", source)
    number, tokens = lines[0]
    m = _OFF_KEYWORD.match(tokens[0])
    if m is None:
        raise fail(f"not an OFF file (header {tokens[0]!r})", number)
    _, has_color, has_normal, four, n_dim = m.groups()
    if four or n_dim or "BINARY" in tokens[1:2]:
        raise fail(f"{' '.join(tokens[:2])} files are not supported", number)
    rest = tokens[1:]
    cursor = 1
    if not rest:
        if len(lines) < 2:
            raise fail("no counts line", number)
        number, rest = lines[1]
        cursor = 2
    try:
        n_vertices, n_faces = plain_int(rest[0]), plain_int(rest[1])
    except (IndexError, ValueError):
        raise fail("the counts line needs vertex, face and edge counts", number) from None
    if n_vertices < 0 or n_faces <= 0:
        raise fail("no faces" if n_faces == 0 else "negative count", number)
    if len(lines) < cursor + n_vertices + n_faces:
        raise MeshFileError(
            f"expected {n_vertices} vertex and {n_faces} face lines, the file ends first "
            "(truncated?)",
            source,
            f"line {lines[-1][0]}",
        )
    need = 3 + (3 if has_normal else 0)
    vertex_rows = []
    for number, tokens in lines[cursor : cursor + n_vertices]:
        try:
            row = [plain_float(t) for t in tokens]
        except ValueError:
            raise fail(f"bad number in vertex line {' '.join(tokens)!r}", number) from None
        if len(row) < need + (3 if has_color else 0) or not all(map(math.isfinite, row[:3])):
            raise fail(f"a vertex line needs {need + (3 if has_color else 0)} numbers", number)
        vertex_rows.append(row[: need + (3 if has_color else 0)])
    table = np.array(vertex_rows, dtype=np.float64).reshape(n_vertices, -1)
    counts, indices, face_colors = [], [], []
    for number, tokens in lines[cursor + n_vertices : cursor + n_vertices + n_faces]:
        try:
            k = plain_int(tokens[0])
            face = [plain_int(t) for t in tokens[1 : 1 + k]]
            extra = [plain_float(t) for t in tokens[1 + k :]]
        except ValueError:
            raise fail(f"bad face line {' '.join(tokens)!r}", number) from None
        if k < 3 or len(face) != k:
            raise fail(f"a face needs at least 3 vertex indices, got {len(face)}", number)
        if min(face) < 0 or max(face) >= n_vertices:
            raise fail(f"vertex index out of range ({n_vertices} vertices)", number)
        counts.append(k)
        indices.extend(face)
        face_colors.append(extra[:3] if len(extra) in (3, 4) else None)
    color, colors, interpolation = None, None, None
    if has_color:
        rgb = table[:, need : need + 3]
        color, colors = uniform_or_constant(byte_colors(rgb, bool(np.max(rgb) > 1.0)))
        interpolation = "vertex" if colors is not None else None
    elif all(c is not None for c in face_colors):
        rgb = np.array(face_colors, dtype=np.float64)
        color, colors = uniform_or_constant(byte_colors(rgb, bool(np.max(rgb) > 1.0)))
        interpolation = "uniform" if colors is not None else None
    return [
        FaceSet(
            name=stem_name(source),
            points=table[:, :3],
            face_vertex_counts=counts,
            face_vertex_indices=indices,
            color=color,
            normals=table[:, 3:6] if has_normal else None,
            normals_interpolation="vertex" if has_normal else None,
            source_file=source,
            colors=colors,
            colors_interpolation=interpolation,
        )
    ]


def read_geometry(path: str | os.PathLike[str], *, allow_outside: bool = False) -> list[FaceSet]:
    """The table's geometry reader: :func:`load_off` (the file names no other file)."""
    return load_off(path)
