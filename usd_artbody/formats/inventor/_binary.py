"""Parser for binary Open Inventor files (V2.0 and V2.1).

After the header line everything is big-endian 32-bit words, 4-byte aligned; strings are a
length word and zero-padded bytes. A node is ``[DEF name] type [flags] fields-word fields
[child-count children]``; values carry no type tags, so the field table of
:mod:`._inventor_nodes` says how to read each one. MF values are read with one
``numpy.frombuffer`` each, after checking that the count fits in the bytes left.
"""

from __future__ import annotations

import struct
import warnings
from typing import Any

import numpy as np

from usd_artbody.formats.inventor._nodes import BUILTIN, FIELD_TYPES, NodeType, declared_type
from usd_artbody.formats.inventor._tree import (
    MAX_DEPTH,
    InventorError,
    InventorNode,
    InventorWarning,
    child_segment,
    field_segment,
)

_U32 = struct.Struct(">I")
_FLOAT_WIDTH = {
    "Float": 1,
    "Vec2f": 2,
    "Vec3f": 3,
    "Color": 3,
    "Vec4f": 4,
    "Rotation": 4,
    "Plane": 4,
    "Matrix": 16,
}
_INT_DTYPE = {
    "Int32": ">i4",
    "Long": ">i4",
    "Short": ">i4",
    "Bool": ">i4",
    "UInt32": ">u4",
    "ULong": ">u4",
    "UShort": ">u4",
}
# Fixed-size SF values read with one struct call (the same values as the general path below:
# a big-endian float32 widened to a Python float, a word to an int); Matrix, Time and the
# variable-size types take the general path.
_SF_STRUCT = {
    "Float": struct.Struct(">f"),
    "Vec2f": struct.Struct(">2f"),
    "Vec3f": struct.Struct(">3f"),
    "Color": struct.Struct(">3f"),
    "Vec4f": struct.Struct(">4f"),
    "Rotation": struct.Struct(">4f"),
    "Plane": struct.Struct(">4f"),
    "Int32": struct.Struct(">i"),
    "Long": struct.Struct(">i"),
    "Bool": struct.Struct(">i"),
    "UInt32": struct.Struct(">I"),
    "ULong": struct.Struct(">I"),
}
_SF_CONVERT: dict[str, Any] = {
    "Float": float,
    "Int32": int,
    "Long": int,
    "Bool": bool,
    "UInt32": int,
    "ULong": int,
}
_ITEMSIZE = {">f4": 4, ">f8": 8, ">i4": 4, ">u4": 4, ">u1": 1}
_FLAG_GROUP = 2
_FLAG_ENGINE = 1
_NOT_BUILTIN = 0x40
_FIELD_IGNORED, _FIELD_CONNECTED, _FIELD_DEFAULT = 1, 2, 4


def _text(raw: bytes) -> str:
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        return raw.decode("latin-1")


class BinaryParser:
    """Parse the bytes of one binary Inventor file into root nodes.

    Parameters
    ----------
    data
        The whole file.
    source
        File name used in error messages.
    body_start
        Offset of the first word after the header.
    version
        ``"2.0"`` or ``"2.1"``.
    """

    def __init__(self, data: bytes, source: str, body_start: int, version: str) -> None:
        self.data = data
        self.source = source
        self.pos = body_start
        self.v21 = version == "2.1"
        self.defs: dict[str, InventorNode] = {}
        # the node path being read, for messages: (type, sibling index, field or None) per
        # level, formatted only when a message needs it
        self.path: list[tuple[str, int, str | None]] = []
        self.skipped: dict[str, str] = {}
        self._strings: dict[bytes, str] = {}

    # -- primitives ----------------------------------------------------------------------------

    def error(self, message: str, pos: int | None = None) -> InventorError:
        """An InventorError at byte ``pos`` naming the node being read."""
        at = self.pos if pos is None else pos
        return InventorError(message, self.source, f"byte {at}", self._path_text() or "(top level)")

    def _path_text(self) -> str:
        return "/".join(
            child_segment(t, i) if f is None else field_segment(f, t) for t, i, f in self.path
        )

    def _need(self, nbytes: int, what: str) -> None:
        if nbytes > len(self.data) - self.pos:
            raise self.error(
                f"{what} needs {nbytes} bytes but only {len(self.data) - self.pos} are left"
            )

    def u32(self, what: str = "a word") -> int:
        """Read one unsigned 32-bit word."""
        try:
            (value,) = _U32.unpack_from(self.data, self.pos)
        except struct.error:
            self._need(4, what)  # raises the error that names what was being read
            raise
        self.pos += 4
        return value

    def string(self, what: str = "a string") -> str:
        """Read a length-prefixed, zero-padded string (decoded strings are interned: a file
        repeats the same field and type names thousands of times)."""
        data, at = self.data, self.pos
        try:
            (length,) = _U32.unpack_from(data, at)
        except struct.error:
            self._need(4, what)
            raise
        end = at + 4 + length
        if end > len(data):
            raise self.error(
                f"{what} of length {length} runs past the end of the file ({len(data)} bytes)",
                at,
            )
        raw = data[at + 4 : end]
        self.pos = at + 4 + ((length + 3) & ~3)
        text = self._strings.get(raw)
        if text is None:
            text = self._strings[raw] = _text(raw)
        return text

    def _array(self, dtype: str, count: int, what: str, count_of: int | None = None) -> np.ndarray:
        """``count`` values at the current position; ``what`` names them in the error (prefixed
        by ``"{count_of} values of "`` when given: the message is built only on failure)."""
        itemsize = _ITEMSIZE[dtype]
        nbytes = count * itemsize
        if nbytes > len(self.data) - self.pos:
            self._need(nbytes, what if count_of is None else f"{count_of} values of {what}")
        values = np.frombuffer(self.data, dtype=dtype, count=count, offset=self.pos)
        self.pos += nbytes
        return values

    # -- file ----------------------------------------------------------------------------------

    def parse_file(self) -> list[InventorNode]:
        """Parse every top-level node up to the end of the file."""
        roots: list[InventorNode] = []
        counts: dict[str, int] = {}
        while self.pos < len(self.data):
            if len(self.data) - self.pos < 4:
                raise self.error(f"{len(self.data) - self.pos} stray bytes after the last node")
            if self.data[self.pos : self.pos + 4] == b"\0\0\0\0":
                # zero padding after the last node is tolerated; anything else is not
                if any(self.data[self.pos :]):
                    raise self.error("expected a node, found an empty type name")
                break
            node = self.parse_node(counts, allow_null=False)
            if node is not None:
                roots.append(node)
        return roots

    # -- nodes ---------------------------------------------------------------------------------

    def parse_node(
        self, sibling_counts: dict[str, int], *, allow_null: bool, field: str | None = None
    ) -> InventorNode | None:
        """Parse one node, ``USE name`` or (if allowed) ``NULL``."""
        start = self.pos
        text = self.string("a node type")
        if text == "NULL" and allow_null:
            return None
        if text == "USE":
            at = self.pos
            name = self.string("a name after USE")
            node = self.defs.get(name)
            if node is None:
                raise self.error(f"USE of undefined name {name!r}", at)
            sibling_counts[node.type] = sibling_counts.get(node.type, 0) + 1
            return node
        def_name = None
        if text == "DEF":
            def_name = self.string("a name after DEF")
            text = self.string("a node type after DEF")
        node_type = text
        if not node_type or not node_type.isprintable():
            raise self.error(f"bad node type name {node_type!r}", start)
        index = sibling_counts.get(node_type, 0)
        sibling_counts[node_type] = index + 1
        if len(self.path) >= MAX_DEPTH:
            raise self.error(f"nodes nested deeper than {MAX_DEPTH} levels", start)
        self.path.append((node_type, index, field))
        try:
            node = self._parse_body(node_type, start)
        finally:
            self.path.pop()
        node.name = def_name
        if def_name is not None:
            self.defs[def_name] = node
        return node

    def _parse_body(self, node_type: str, start: int) -> InventorNode:
        spec = BUILTIN.get(node_type)
        node = InventorNode(node_type, location=f"byte {start}", source=self.source)
        if self.v21:
            try:
                (flags,) = _U32.unpack_from(self.data, self.pos)
                self.pos += 4
            except struct.error:
                flags = self.u32("the node flags")
            if flags & _FLAG_ENGINE:
                raise self.error(f"engine {node_type!r}: engines are not supported", start)
            if flags & ~(_FLAG_ENGINE | _FLAG_GROUP):
                raise self.error(f"bad node flags 0x{flags:x} for {node_type}", start)
            is_group = bool(flags & _FLAG_GROUP)
        else:
            is_group = spec is not None and spec.is_group
        if not self.v21 and spec is not None and not spec.fields:
            count, fieldflags = 0, 0  # V2.0 writes no fields word for field-less types
        else:
            word_at = self.pos
            try:
                (word,) = _U32.unpack_from(self.data, word_at)
                self.pos = word_at + 4
            except struct.error:
                word = self.u32("the fields word")
            count, fieldflags = word & 0xFF, (word >> 8) & 0xFF
            if word >> 16 or fieldflags & ~_NOT_BUILTIN:
                raise self.error(f"bad fields word 0x{word:08x} for {node_type}", word_at)
        if fieldflags & _NOT_BUILTIN:
            spec = self._parse_declarations(node_type, count, is_group)
            node.builtin = spec.builtin
            if not spec.builtin:
                self.skipped.setdefault(node_type, f"byte {start}")
        if spec is None:
            raise self.error(
                f"unknown node type {node_type!r} (not built in, and no field descriptions)",
                start,
            )
        ignored: set[str] = set()
        spec_fields, values, data, strings = spec.fields, node.fields, self.data, self._strings
        for _ in range(count):
            at = self.pos
            # the field name, inline (this loop runs for every field of every node): a
            # length word and padded bytes; anything unusual goes through string()
            try:
                (length,) = _U32.unpack_from(data, at)
            except struct.error:
                length = -1
            name_or_none = strings.get(data[at + 4 : at + 4 + length]) if length > 0 else None
            if name_or_none is not None and at + 4 + length <= len(data):
                name = name_or_none
                self.pos = at + 4 + ((length + 3) & ~3)
            else:
                name = self.string("a field name")
            ftype = spec_fields.get(name)
            if ftype is None:
                raise self.error(f"{node_type} has no field {name!r}", at)
            values[name] = self.parse_value(ftype, name)
            flags_at = self.pos
            try:
                (flags,) = _U32.unpack_from(data, flags_at)
                self.pos = flags_at + 4
            except struct.error:
                flags = self.u32("the field flags")
            if flags:
                if flags & ~(_FIELD_IGNORED | _FIELD_CONNECTED | _FIELD_DEFAULT):
                    raise self.error(f"bad flags 0x{flags:x} on field {name}", flags_at)
                if flags & _FIELD_IGNORED:
                    ignored.add(name)
                if flags & _FIELD_CONNECTED:
                    self._skip_connection(name, at)
        if ignored:
            node.ignored = frozenset(ignored)
        if is_group:
            at = self.pos
            nchildren = self.u32("the child count")
            if nchildren * 8 > len(self.data) - self.pos:  # a child takes at least 8 bytes
                raise self.error(
                    f"{node_type} claims {nchildren} children, more than the bytes left hold", at
                )
            counts: dict[str, int] = {}
            for _ in range(nchildren):
                child = self.parse_node(counts, allow_null=False)
                if child is not None:
                    node.children.append(child)
        return node

    def _skip_connection(self, field_name: str, at: int) -> None:
        """Skip the source node and output name of a connected field; the value is kept."""
        self.parse_node({}, allow_null=False, field=f"{field_name}=")
        self.string("the name of the connected output")
        warnings.warn(
            f"{self.source}:byte {at}: {self._path_text()}: connection of field "
            f"{field_name!r} ignored; its written value is used",
            InventorWarning,
            stacklevel=2,
        )

    def _parse_declarations(self, node_type: str, count: int, is_group: bool) -> NodeType:
        fields: dict[str, str] = {}
        for _ in range(count):
            at = self.pos
            ftype = self.string("a field type")
            if ftype not in FIELD_TYPES:
                raise self.error(f"unknown field type {ftype!r} declared by {node_type}", at)
            fields[self.string("a field name")] = ftype
        return declared_type(node_type, fields, is_group)

    # -- values --------------------------------------------------------------------------------

    def parse_value(self, ftype: str, field_name: str) -> Any:
        """Read one field value of Inventor type ``ftype``."""
        base = ftype[2:]
        if ftype[:2] == "SF":
            fixed = _SF_STRUCT.get(base)
            if fixed is not None:  # fixed-size SF value: one struct call
                try:
                    values = fixed.unpack_from(self.data, self.pos)
                except struct.error:
                    return self._single(base, field_name)  # raises the precise error
                self.pos += fixed.size
                return values if len(values) > 1 else _SF_CONVERT[base](values[0])
            return self._single(base, field_name)
        at = self.pos
        try:
            (count,) = _U32.unpack_from(self.data, at)
            self.pos = at + 4
        except struct.error:
            count = self.u32(f"the value count of {field_name}")
        width = _FLOAT_WIDTH.get(base)
        if width is not None:
            array = self._array(">f4", count * width, field_name, count)
            if base == "Matrix":
                return array.astype(np.float64).reshape(-1, 4, 4)
            array = array.astype(np.float32)
            return array if width == 1 else array.reshape(-1, width)
        if base == "Time":
            return self._array(">f8", count, field_name, count).astype(np.float64)
        dtype = _INT_DTYPE.get(base)
        if dtype is not None:
            array = self._array(dtype, count, field_name, count)
            if base == "Bool":
                return array != 0
            return array.astype(np.uint32 if dtype == ">u4" else np.int32)
        if count * 4 > len(self.data) - self.pos:
            raise self.error(f"{field_name} claims {count} values, more than the bytes left", at)
        if base == "Node":
            nodes = []
            for i in range(count):
                node = self.parse_node({}, allow_null=True, field=f"{field_name}[{i}]")
                if node is not None:
                    nodes.append(node)
            return nodes
        return [self._single(base, field_name) for _ in range(count)]

    def _single(self, base: str, field_name: str) -> Any:
        width = _FLOAT_WIDTH.get(base)
        if width is not None:
            values = self._array(">f4", width, field_name)
            if base == "Matrix":
                return values.astype(np.float64).reshape(4, 4)
            return float(values[0]) if width == 1 else tuple(float(v) for v in values)
        dtype = _INT_DTYPE.get(base)
        if dtype is not None:
            value = int(self._array(dtype, 1, field_name)[0])
            if base == "Short":
                value = (value + 2**15) % 2**16 - 2**15
            elif base == "UShort":
                value &= 0xFFFF
            return bool(value) if base == "Bool" else value
        if base in ("String", "Name", "Enum"):
            return self.string(f"the value of {field_name}")
        if base == "BitMask":
            flags: list[str] = []
            while True:
                flag = self.string(f"a flag of {field_name}")
                if not flag:
                    return tuple(flags)
                flags.append(flag)
        if base == "Node":
            return self.parse_node({}, allow_null=True, field=field_name)
        if base == "Image":
            return self._image(field_name)
        if base == "Time":
            return float(self._array(">f8", 1, field_name)[0])
        if base == "Trigger":
            return None
        raise self.error(f"fields of type SF{base} are not supported ({field_name})")

    def _image(self, field_name: str) -> tuple[int, int, int, np.ndarray]:
        at = self.pos
        width = self.u32("the image width")
        height = self.u32("the image height")
        components = self.u32("the image components")
        if components > 4:
            raise self.error(f"bad image size {width} x {height} x {components}", at)
        count = width * height
        if self.v21:
            nbytes = count * components
            pixels = self._array(">u1", nbytes, f"the pixels of {field_name}").copy()
            self._need(-nbytes % 4, "the image padding")
            self.pos += -nbytes % 4
        else:
            pixels = self._array(">u4", count, f"the pixels of {field_name}").astype(np.uint32)
        return width, height, components, pixels
