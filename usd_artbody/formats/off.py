"""OFF files (Geomview's object file format) to FaceSets, in the file's own order.

**OFF** (:func:`load_off`): ``OFF``, ``COFF``, ``NOFF``, ``CNOFF``, ``STOFF`` and friends
(ASCII); vertex colours, vertex normals and per-face RGB colours (0..1 or 0..255).
"""

from __future__ import annotations

import math
import os
import re
from array import array
from collections.abc import Iterator

import numpy as np

from usd_artbody.formats.mesh_file import (
    MeshFileError,
    byte_colors,
    decode_text,
    read_mesh_file,
    stem_name,
    text_lines,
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
    del data
    # one line at a time, into flat typed arrays: a list of every line's tokens and a list of
    # floats per vertex took ~25 bytes of memory per byte of file
    lines = _statements(text)
    last = 0

    def fail(message: str, number: int) -> MeshFileError:
        return MeshFileError(message, source, f"line {number}")

    def following(what: str) -> tuple[int, list[str]]:
        nonlocal last
        item = next(lines, None)
        if item is None:
            raise MeshFileError(
                f"expected {n_vertices} vertex and {n_faces} face lines, the file ends first "
                f"(truncated?) in the {what} lines",
                source,
                f"line {last}",
            )
        last = item[0]
        return item

    first = next(lines, None)
    if first is None:
        raise MeshFileError("not an OFF file (only comments)", source)
    number, tokens = first
    m = _OFF_KEYWORD.match(tokens[0])
    if m is None:
        raise fail(f"not an OFF file (header {tokens[0]!r})", number)
    _, has_color, has_normal, four, n_dim = m.groups()
    if four or n_dim or "BINARY" in tokens[1:2]:
        raise fail(f"{' '.join(tokens[:2])} files are not supported", number)
    rest = tokens[1:]
    if not rest:
        second = next(lines, None)
        if second is None:
            raise fail("no counts line", number)
        number, rest = second
    last = number
    try:
        n_vertices, n_faces = plain_int(rest[0]), plain_int(rest[1])
    except (IndexError, ValueError):
        raise fail("the counts line needs vertex, face and edge counts", number) from None
    if n_vertices < 0 or n_faces <= 0:
        raise fail("no faces" if n_faces == 0 else "negative count", number)
    need = 3 + (3 if has_normal else 0)
    width = need + (3 if has_color else 0)
    flat = array("d")
    for _ in range(n_vertices):
        number, tokens = following("vertex")
        try:
            row = [plain_float(t) for t in tokens]
        except ValueError:
            raise fail(f"bad number in vertex line {' '.join(tokens)!r}", number) from None
        if len(row) < width or not all(map(math.isfinite, row[:3])):
            raise fail(f"a vertex line needs {width} numbers", number)
        flat.extend(row[:width])
    table = np.frombuffer(flat, dtype=np.float64).reshape(n_vertices, width)
    counts, indices, rgb_flat = array("q"), array("q"), array("d")
    all_colored = True
    for _ in range(n_faces):
        number, tokens = following("face")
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
        if all_colored and len(extra) in (3, 4):
            rgb_flat.extend(extra[:3])
        else:
            all_colored = False
    del text
    color, colors, interpolation = None, None, None
    if has_color:
        rgb = table[:, need : need + 3]
        color, colors = uniform_or_constant(byte_colors(rgb, bool(np.max(rgb) > 1.0)))
        interpolation = "vertex" if colors is not None else None
    elif all_colored:
        rgb = np.frombuffer(rgb_flat, dtype=np.float64).reshape(-1, 3)
        color, colors = uniform_or_constant(byte_colors(rgb, bool(np.max(rgb) > 1.0)))
        interpolation = "uniform" if colors is not None else None
    return [
        FaceSet(
            name=stem_name(source),
            points=table[:, :3],
            face_vertex_counts=np.frombuffer(counts, dtype=np.int64),
            face_vertex_indices=np.frombuffer(indices, dtype=np.int64),
            color=color,
            normals=table[:, 3:6] if has_normal else None,
            normals_interpolation="vertex" if has_normal else None,
            source_file=source,
            colors=colors,
            colors_interpolation=interpolation,
        )
    ]


def _statements(text: str) -> Iterator[tuple[int, list[str]]]:
    """(line number, tokens) of each line with tokens, comments dropped."""
    for number, raw in enumerate(text_lines(text), start=1):
        tokens = raw.split("#", 1)[0].split()
        if tokens:
            yield number, tokens


def read_geometry(path: str | os.PathLike[str], *, allow_outside: bool = False) -> list[FaceSet]:
    """The table's geometry reader: :func:`load_off` (the file names no other file)."""
    return load_off(path)
