"""What the plain mesh readers (OBJ, STL, PLY, OFF) share: their error and warning types,
reading and decoding a file, and colour helpers.

Every reader keeps the file's own vertex and face order: nothing is merged, triangulated,
reordered or dropped, so face ``i`` of a FaceSet is face ``i`` of its source group, solid or
primitive and provenance indices point back into the file.

Why not trimesh's loaders
-------------------------
trimesh (5.2, ``process=False, maintain_order=True``) was checked against that rule and fails
it: its OBJ loader triangulates quads (and splits ``g`` groups only with ``split_groups``,
which still merges an object's ungrouped faces into its last group); its PLY and OFF loaders
triangulate polygons and put the triangles of a mixed file *before* the quads; its binary PLY
loader cannot read faces of differing sizes; its ASCII STL loader merges the vertices of a
multi-solid file; garbage or truncated STL loads as an empty scene without an error. So
OBJ, STL, PLY and OFF are parsed here with numpy, and glTF/GLB by
:mod:`usd_artbody.formats.gltf`; the tests use trimesh as the independent reference (same
vertex positions, same triangle counts, same triangles where a file has only triangles).

Every format is right-handed (counter-clockwise front faces). Bad input (an empty, truncated or
garbage file, an index out of range, a face of fewer than 3 vertices, an unknown extension)
raises :class:`MeshFileError` naming the file and, where it can, the line (OBJ, STL, OFF), the
byte (binary STL/PLY) or the element row (PLY).
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from usd_artbody.errors import InputError
from usd_artbody.formats.opener import read_input


class MeshFileError(InputError):
    """A mesh file could not be read; names the file, the place in it and the group."""


class MeshWarning(UserWarning):
    """Something in a mesh file was skipped while reading it."""


def read_mesh_file(path: str | os.PathLike[str]) -> tuple[bytes, str]:
    """The non-empty bytes of a mesh file and its name as given."""
    source = os.fspath(path)
    data = read_input(source, MeshFileError)
    if not data.strip():
        raise MeshFileError("empty file", source)
    return data, source


def decode_text(data: bytes, source: str, what: str) -> str:
    """A text format's bytes as text (UTF-8, else Latin-1); NUL bytes are refused."""
    if b"\x00" in data:
        raise MeshFileError(f"not a text {what} file (it has NUL bytes)", source)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        return data.decode("latin-1")


_CHUNK = 1 << 20
"""Characters of text split into lines at a time (a list of every line of a large file would
take several times the file's size)."""


def text_lines(text: str) -> Iterator[str]:
    """``text.splitlines()``, a chunk at a time: each chunk ends just after a ``\\n``, so the
    lines are the same as splitting the whole text."""
    start = 0
    while start < len(text):
        end = text.find("\n", start + _CHUNK) if len(text) - start > _CHUNK else -1
        end = len(text) if end < 0 else end + 1
        yield from text[start:end].splitlines()
        start = end


def stem_name(source: str) -> str:
    """The name a one-mesh file gives its FaceSet: the file's stem."""
    return Path(source).stem or "mesh"


def uniform_or_constant(
    colors: np.ndarray,
) -> tuple[tuple[float, float, float] | None, np.ndarray | None]:
    """(color, colors): one colour when all rows are equal, else the rows and the first."""
    if len(colors) == 0:
        return None, None
    first = (float(colors[0, 0]), float(colors[0, 1]), float(colors[0, 2]))
    if np.all(colors == colors[0]):
        return first, None
    return first, colors


def byte_colors(values: np.ndarray, integer: bool) -> np.ndarray:
    """Colours as 0..1 floats: integer channels are divided by 255."""
    values = np.asarray(values, dtype=np.float64)
    return values / 255.0 if integer else values
