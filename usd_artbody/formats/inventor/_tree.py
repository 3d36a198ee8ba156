"""The scene tree both Inventor parsers (ASCII and binary) produce, and the reader's error type.

A parsed file is a list of root :class:`InventorNode` objects. A node shared with ``DEF``/``USE``
is the same Python object wherever it is used, so the tree is a directed acyclic graph.

Field values are stored as:

- SFFloat, SFTime: ``float``; SFInt32, SFShort and the other integer types: ``int``;
  SFBool: ``bool``;
- SFVec2f/3f/4f, SFColor, SFRotation (axis x y z, angle), SFPlane: tuples of floats;
  SFMatrix: a (4, 4) float64 array in Inventor's (row-vector) layout;
- SFEnum, SFName, SFString: ``str``; SFBitMask: a tuple of flag names;
- SFNode: an :class:`InventorNode` or None; SFImage: ``(width, height, components, pixels)``;
- MF numeric fields: numpy arrays, float32 for float types (shaped (N, k) for vectors), int32
  for MFInt32 and the other signed types, uint32 for MFUInt32, (N, 4, 4) for MFMatrix;
- MFString, MFName, MFEnum, MFBitMask: lists; MFNode: a list of nodes.
"""

from __future__ import annotations

import sys
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

from usd_artbody.errors import InputError

MAX_DEPTH = 1000
"""Deepest node nesting the readers accept (groups, node-valued fields and File includes)."""


class InventorError(InputError):
    """An Open Inventor file could not be read.

    The message names the file, the place in it (``line L:C`` for ASCII, ``byte N`` for binary)
    and the path of the node being read, e.g.
    ``robot.iv:line 12:5: Separator[0]/IndexedFaceSet[1]: coordIndex 57 is out of range``.
    """


class InventorWarning(UserWarning):
    """Something in an Inventor file was skipped or changed while reading it."""


@dataclass(eq=False)
class InventorNode:
    """One node of a parsed Inventor file.

    Parameters
    ----------
    type
        The node type name, e.g. ``"Separator"``.
    fields
        Field values written in the file (fields left at their defaults are absent).
    children
        Child nodes, for groups.
    name
        The ``DEF`` name as written (SGI tools may append ``+N``), or None.
    ignored
        Names of fields flagged ignored (``~`` in ASCII).
    location
        Where the node starts, ``"line L:C"`` or ``"byte N"``.
    builtin
        False for a type the file described with a ``fields [...]`` declaration.
    source
        The file the node was read from.
    """

    type: str
    fields: dict[str, Any] = field(default_factory=dict)
    children: list[InventorNode] = field(default_factory=list)
    name: str | None = None
    ignored: frozenset[str] = frozenset()
    location: str = ""
    builtin: bool = True
    source: str = ""

    @property
    def display_name(self) -> str | None:
        """The DEF name without SGI's ``+N`` write counter, or None when that leaves nothing."""
        if self.name is None:
            return None
        stripped = self.name.split("+", 1)[0]
        return stripped or None

    def __repr__(self) -> str:
        named = f" {self.name!r}" if self.name else ""
        return (
            f"InventorNode({self.type}{named}, {len(self.fields)} fields, "
            f"{len(self.children)} children)"
        )


@dataclass
class InventorScene:
    """A parsed Inventor file.

    Parameters
    ----------
    roots
        The top-level nodes, in file order.
    header
        The header line, e.g. ``"#Inventor V2.1 binary"``.
    version
        ``"1.0"``, ``"2.0"`` or ``"2.1"``.
    binary
        True for binary files.
    vrml
        True for ``#VRML V1.0 ascii`` files.
    source
        The file read.
    skipped
        Node types the parser skipped (described only by a ``fields`` declaration), with the
        location of their first occurrence.
    """

    roots: list[InventorNode]
    header: str
    version: str
    binary: bool
    vrml: bool = False
    source: str = ""
    skipped: dict[str, str] = field(default_factory=dict)


def child_segment(node_type: str, index: int) -> str:
    """Node path segment of a group's child: its type and index among same-type siblings."""
    return f"{node_type}[{index}]"


def field_segment(field_name: str, node_type: str) -> str:
    """Node path segment of a node held in a node-valued field (node kit parts)."""
    return f"{field_name}:{node_type}"


@contextmanager
def deep_recursion(depth: int = MAX_DEPTH) -> Iterator[None]:
    """Let recursive descent reach ``depth`` nodes: a few Python frames per level.

    Pure-Python calls do not grow the C stack on CPython 3.11+, so a higher limit is safe.
    """
    wanted = depth * 8 + 2000
    old = sys.getrecursionlimit()
    if old < wanted:
        sys.setrecursionlimit(wanted)
    try:
        yield
    finally:
        if old < wanted:
            sys.setrecursionlimit(old)
