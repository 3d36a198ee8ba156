"""Parser for ASCII Open Inventor (V1.0, V2.0, V2.1) and VRML 1.0 files.

The grammar is small: nodes ``[DEF name] Type { fields... children... }``, ``USE name``, field
values whose syntax follows the field's type, ``#`` comments. Structure is tokenised with one
regular expression; the bulk of a big file is the bracketed value lists of MF fields
(``point [...]``, ``coordIndex [...]``), which are cut out whole and converted by numpy in one
call each, falling back to token-by-token parsing only to report where a bad value is.
"""

from __future__ import annotations

import re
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

# whitespace and comments, then one token: a quoted string, punctuation, or a word
_TOKEN = re.compile(
    r'(?:\s+|#[^\n]*)*(?:("(?:[^"\\]|\\.)*")|([{}\[\],~()|=])|([^\s{}\[\],~()|="#]+))?', re.S
)
_STRING, _PUNCT, _WORD = 1, 2, 3
_SPECIAL_IN_LIST = ("#", '"', "{", "}", "[", "~", "=")
_NONBLANK = re.compile(r"[^\s,]")
_LIST_WORD = re.compile(r"[^\s,]+")
_INT_TOKEN = re.compile(r"[+-]?(?:0[xX][0-9a-fA-F]+|\d+)\Z")
_UNESCAPE = re.compile(r"\\(.)", re.S)

# (numpy dtype, components per value) of the numeric field types
_FLOAT_WIDTH = {
    "Float": 1,
    "Time": 1,
    "Vec2f": 2,
    "Vec3f": 3,
    "Color": 3,
    "Vec4f": 4,
    "Rotation": 4,
    "Plane": 4,
    "Matrix": 16,
}
_INT_RANGE = {
    "Int32": (-(2**31), 2**31 - 1),
    "Long": (-(2**31), 2**31 - 1),
    "Short": (-(2**15), 2**15 - 1),
    "UInt32": (0, 2**32 - 1),
    "ULong": (0, 2**32 - 1),
    "UShort": (0, 2**16 - 1),
}


class _Ignored:
    """Marker for a field written as ``~`` alone."""


_IGNORED_ONLY = _Ignored()


class AsciiParser:
    """Parse the text of one ASCII Inventor / VRML 1.0 file into root nodes.

    Parameters
    ----------
    text
        The whole file, header included.
    source
        File name used in error messages.
    body_start
        Offset of the first character after the header line.
    """

    def __init__(self, text: str, source: str, body_start: int) -> None:
        self.text = text
        self.source = source
        self.pos = body_start
        self.defs: dict[str, InventorNode] = {}
        self.path: list[str] = []
        self.skipped: dict[str, str] = {}
        self._peeked: tuple[int, str, int, int] | None = None
        self._line, self._line_pos, self._line_start = 1, 0, 0

    # -- errors --------------------------------------------------------------------------------

    def location(self, pos: int) -> str:
        """``"line L:C"`` (1-based) of a character offset.

        Nodes are located in file order, so lines are counted on from the last call.
        """
        text = self.text
        if pos >= self._line_pos:
            last_newline = text.rfind("\n", self._line_pos, pos)
            if last_newline >= 0:
                self._line += text.count("\n", self._line_pos, pos)
                self._line_start = last_newline + 1
            self._line_pos = pos
            line, line_start = self._line, self._line_start
        else:
            line = 1 + text.count("\n", 0, pos)
            line_start = text.rfind("\n", 0, pos) + 1
        return f"line {line}:{pos - line_start + 1}"

    def error(self, message: str, pos: int) -> InventorError:
        """An InventorError at ``pos`` naming the node being read."""
        return InventorError(
            message, self.source, self.location(pos), "/".join(self.path) or "(top level)"
        )

    # -- tokens --------------------------------------------------------------------------------

    def _scan(self) -> tuple[int, str, int, int]:
        """Read the next token: (kind, text, start, end); kind 0 at end of file."""
        m = _TOKEN.match(self.text, self.pos)
        assert m is not None  # every part of _TOKEN is optional: it matches, maybe empty
        kind = m.lastindex
        if kind is None:
            end = m.end()
            if end < len(self.text):  # only an unterminated string stops the scanner
                raise self.error("unterminated string", end)
            return 0, "", end, end
        return kind, m.group(kind), m.start(kind), m.end()

    def next(self) -> tuple[int, str, int]:
        """Consume and return the next token as (kind, text, start)."""
        if self._peeked is not None:
            tok, self._peeked = self._peeked, None
        else:
            tok = self._scan()
        self.pos = tok[3]
        return tok[0], tok[1], tok[2]

    def peek(self) -> tuple[int, str, int]:
        """Return the next token without consuming it."""
        if self._peeked is None:
            self._peeked = self._scan()
        return self._peeked[0], self._peeked[1], self._peeked[2]

    def _describe(self, kind: int, text: str) -> str:
        return "end of file" if kind == 0 else repr(text)

    def expect(self, punct: str) -> int:
        """Consume the punctuation token ``punct``; return its offset."""
        kind, text, start = self.next()
        if kind != _PUNCT or text != punct:
            raise self.error(f"expected {punct!r}, found {self._describe(kind, text)}", start)
        return start

    def word(self, what: str) -> tuple[str, int]:
        """Consume a word token (a name or number)."""
        kind, text, start = self.next()
        if kind != _WORD:
            raise self.error(f"expected {what}, found {self._describe(kind, text)}", start)
        return text, start

    # -- file ----------------------------------------------------------------------------------

    def parse_file(self) -> list[InventorNode]:
        """Parse every top-level node up to the end of the file."""
        roots: list[InventorNode] = []
        counts: dict[str, int] = {}
        while True:
            kind, _, _ = self.peek()
            if kind == 0:
                return roots
            node = self.parse_node(counts, allow_null=False)
            if node is not None:
                roots.append(node)

    # -- nodes ---------------------------------------------------------------------------------

    def parse_node(
        self, sibling_counts: dict[str, int], *, allow_null: bool, field: str | None = None
    ) -> InventorNode | None:
        """Parse ``[DEF name] Type {...}``, ``USE name`` or (if allowed) ``NULL``.

        ``sibling_counts`` numbers a group's children by type for node paths; ``field`` names
        the node-valued field holding the node instead.
        """
        kind, text, start = self.next()
        if kind != _WORD:
            raise self.error(f"expected a node, found {self._describe(kind, text)}", start)
        if text == "NULL" and allow_null:
            return None
        if text == "USE":
            name, at = self.word("a name after USE")
            node = self.defs.get(name)
            if node is None:
                raise self.error(f"USE of undefined name {name!r}", at)
            self._count(sibling_counts, node.type)
            return node
        def_name = None
        if text == "DEF":
            def_name, _ = self.word("a name after DEF")
            text, _ = self.word("a node type after DEF")
        node_type = text
        index = self._count(sibling_counts, node_type)
        if len(self.path) >= MAX_DEPTH:
            raise self.error(f"nodes nested deeper than {MAX_DEPTH} levels", start)
        if field is None:
            self.path.append(child_segment(node_type, index))
        else:
            self.path.append(field_segment(field, node_type))
        try:
            node = self._parse_body(node_type, start)
        finally:
            self.path.pop()
        node.name = def_name
        if def_name is not None:
            self.defs[def_name] = node
        return node

    @staticmethod
    def _count(sibling_counts: dict[str, int], node_type: str) -> int:
        index = sibling_counts.get(node_type, 0)
        sibling_counts[node_type] = index + 1
        return index

    def _parse_body(self, node_type: str, start: int) -> InventorNode:
        brace = self.expect("{")
        spec = BUILTIN.get(node_type)
        node = InventorNode(node_type, location=self.location(start), source=self.source)
        kind, text, _ = self.peek()
        if kind == _WORD and text == "fields" and (spec is None or "fields" not in spec.fields):
            self.next()
            spec = self._parse_declarations(node_type)
        if spec is None:
            raise self.error(
                f"unknown node type {node_type!r} (no 'fields [...]' declaration)", start
            )
        node.builtin = spec.builtin
        if not node.builtin:
            self.skipped.setdefault(node_type, self.location(start))
        ignored: set[str] = set()
        counts: dict[str, int] = {}
        while True:
            kind, text, at = self.peek()
            if kind == _PUNCT and text == "}":
                self.next()
                break
            if kind == 0:
                raise self.error(f"'{{' of {node_type} is never closed", brace)
            if kind != _WORD:
                self.next()
                raise self.error(f"unexpected {text!r} in {node_type}", at)
            ftype = spec.fields.get(text)
            if ftype is not None:
                self.next()
                value = self.parse_value(ftype, text)
                if value is _IGNORED_ONLY:
                    ignored.add(text)
                    continue
                node.fields[text] = value
                if self._take_punct("~"):
                    ignored.add(text)
                if self._take_punct("="):
                    self._skip_connection(text, at)
                if text == "isA" and not node.builtin:
                    spec = self._with_base_fields(spec, value)
                continue
            if spec.is_group or not node.builtin:
                child = self.parse_node(counts, allow_null=False)
                if child is not None:
                    node.children.append(child)
                continue
            self.next()
            raise self.error(f"{node_type} has no field {text!r}", at)
        node.ignored = frozenset(ignored)
        return node

    def _take_punct(self, punct: str) -> bool:
        kind, text, _ = self.peek()
        if kind == _PUNCT and text == punct:
            self.next()
            return True
        return False

    def _parse_declarations(self, node_type: str) -> NodeType:
        """Read ``[ SFFloat a, MFVec3f b ]`` after ``fields``."""
        self.expect("[")
        fields: dict[str, str] = {}
        while True:
            kind, text, at = self.next()
            if kind == _PUNCT and text == "]":
                break
            if kind == _PUNCT and text == ",":
                continue
            if kind != _WORD or text not in FIELD_TYPES:
                raise self.error(
                    f"expected a field type in the fields declaration of {node_type}, "
                    f"found {self._describe(kind, text)}",
                    at,
                )
            name, _ = self.word("a field name")
            fields[name] = text
        return declared_type(node_type, fields, is_group=True)

    @staticmethod
    def _with_base_fields(spec: NodeType, is_a: Any) -> NodeType:
        """VRML 1.0 extensions name known types in ``isA``; accept those types' fields."""
        fields = dict(spec.fields)
        names = is_a if isinstance(is_a, list) else [is_a]
        for base in names:
            base_spec = BUILTIN.get(str(base))
            if base_spec is not None:
                for name, ftype in base_spec.fields.items():
                    fields.setdefault(name, ftype)
        return NodeType(spec.name, fields, is_group=True, builtin=False)

    def _skip_connection(self, field_name: str, at: int) -> None:
        """Skip ``= source . field`` after a value; the written value is kept."""
        kind, text, start = self.peek()
        if kind == _WORD and text == "USE":
            self.next()
            name, name_at = self.word("a name after USE")
            if name not in self.defs:
                raise self.error(f"USE of undefined name {name!r}", name_at)
        elif kind == _WORD:
            self.next()
            if text == "DEF":
                self.word("a name after DEF")
                self.word("a type after DEF")
            self._skip_braces()
        else:
            raise self.error(f"expected the source of the connection of {field_name}", start)
        kind, text, start = self.next()
        if kind != _WORD or not text.startswith("."):
            raise self.error(
                f"expected '.output' after the connection source of {field_name}", start
            )
        if text == ".":
            self.word("an output name")
        warnings.warn(
            f"{self.source}:{self.location(at)}: {'/'.join(self.path)}: connection of field "
            f"{field_name!r} ignored; its written value is used",
            InventorWarning,
            stacklevel=2,
        )

    def _skip_braces(self) -> None:
        open_at = self.expect("{")
        depth = 1
        while depth:
            kind, text, _ = self.next()
            if kind == 0:
                raise self.error("'{' is never closed", open_at)
            if kind == _PUNCT and text == "{":
                depth += 1
            elif kind == _PUNCT and text == "}":
                depth -= 1

    # -- values --------------------------------------------------------------------------------

    def parse_value(self, ftype: str, field_name: str) -> Any:
        """Parse one field value of Inventor type ``ftype``."""
        if self._take_punct("~"):
            return _IGNORED_ONLY
        base = ftype[2:]
        if ftype.startswith("MF"):
            kind, text, at = self.peek()
            if kind == _PUNCT and text == "[":
                self.next()
                return self._parse_list(base, field_name, at)
            if base in _FLOAT_WIDTH or base in _INT_RANGE or base == "Bool":
                return self._as_array(base, [self._parse_single(base, field_name)])
            if base == "Node":
                node = self.parse_node({}, allow_null=True, field=field_name)
                return [] if node is None else [node]
            return [self._parse_single(base, field_name)]
        return self._parse_single(base, field_name)

    def _parse_single(self, base: str, field_name: str) -> Any:
        width = _FLOAT_WIDTH.get(base)
        if width is not None:
            values = [self._float() for _ in range(width)]
            if base == "Matrix":
                return np.array(values, dtype=np.float64).reshape(4, 4)
            return values[0] if width == 1 else tuple(values)
        if base in _INT_RANGE:
            return self._int(base)
        if base == "Bool":
            text, at = self.word("TRUE or FALSE")
            if text in ("TRUE", "1"):
                return True
            if text in ("FALSE", "0"):
                return False
            raise self.error(f"expected TRUE or FALSE, found {text!r}", at)
        if base in ("String", "Name"):
            kind, text, at = self.next()
            if kind == _STRING:
                return _UNESCAPE.sub(r"\1", text[1:-1])
            if kind == _WORD:
                return text
            raise self.error(f"expected a string, found {self._describe(kind, text)}", at)
        if base == "Enum":
            return self.word("an enum value")[0]
        if base == "BitMask":
            if not self._take_punct("("):
                return (self.word("a flag name")[0],)
            flags = [self.word("a flag name")[0]]
            while self._take_punct("|"):
                flags.append(self.word("a flag name")[0])
            self.expect(")")
            return tuple(flags)
        if base == "Node":
            return self.parse_node({}, allow_null=True, field=field_name)
        if base == "Image":
            return self._image()
        if base == "Trigger":
            return None
        _, _, at = self.peek()
        raise self.error(f"fields of type {'SF' + base} are not supported", at)

    def _float(self) -> float:
        text, at = self.word("a number")
        try:
            return float(text)
        except ValueError:
            raise self.error(f"expected a number, found {text!r}", at) from None

    def _int(self, base: str) -> int:
        text, at = self.word("an integer")
        return self._int_value(text, at, base)

    def _int_value(self, text: str, at: int, base: str) -> int:
        if not _INT_TOKEN.match(text):
            raise self.error(f"expected an integer, found {text!r}", at)
        body = text.lstrip("+-")
        sign = -1 if text.startswith("-") else 1
        if body[:2] in ("0x", "0X"):
            value = int(body[2:], 16)
        elif len(body) > 1 and body.startswith("0"):
            try:
                value = int(body, 8)
            except ValueError:
                raise self.error(f"bad octal integer {text!r}", at) from None
        else:
            value = int(body)
        value *= sign
        low, high = _INT_RANGE[base]
        if base in ("UInt32", "ULong") and value < 0:
            value &= 0xFFFFFFFF  # Inventor reads -1 as 0xffffffff
        if not low <= value <= high:
            raise self.error(f"integer {text} is out of range for {base}", at)
        return value

    def _image(self) -> tuple[int, int, int, np.ndarray]:
        width = self._int("Int32")
        height = self._int("Int32")
        components = self._int("Int32")
        _, _, at = self.peek()
        if width < 0 or height < 0 or not 0 <= components <= 4:
            raise self.error(f"bad image size {width} x {height} x {components}", at)
        count = width * height
        if count > len(self.text) - self.pos:  # each pixel takes at least one character
            raise self.error(f"image of {count} pixels is larger than the rest of the file", at)
        pixels = np.array([self._int("UInt32") for _ in range(count)], dtype=np.uint32)
        return width, height, components, pixels

    def _parse_list(self, base: str, field_name: str, open_at: int) -> Any:
        """Parse the values of an MF field after its ``[``."""
        numeric = base in _FLOAT_WIDTH or base in _INT_RANGE
        if numeric:
            end = self.text.find("]", self.pos)
            if end < 0:
                raise self.error(f"'[' of {field_name} is never closed", open_at)
            span = self.text[self.pos : end]
            if not any(c in span for c in _SPECIAL_IN_LIST):
                values = self._fast_numbers(base, span)
                if values is not None:
                    values = self._shape_numbers(base, values, field_name, open_at)
                    self.pos = end + 1
                    self._peeked = None
                    return values
            return self._slow_numbers(base, field_name, open_at)
        items: list[Any] = []
        while True:
            kind, text, _ = self.peek()
            if kind == _PUNCT and text == "]":
                self.next()
                break
            if kind == _PUNCT and text == ",":
                self.next()
                continue
            if kind == 0:
                raise self.error(f"'[' of {field_name} is never closed", open_at)
            if base == "Node":
                node = self.parse_node({}, allow_null=True, field=f"{field_name}[{len(items)}]")
                if node is not None:
                    items.append(node)
            else:
                items.append(self._parse_single(base, field_name))
        if base == "Bool":
            return np.array(items, dtype=bool)
        return items

    @staticmethod
    def _fast_numbers(base: str, span: str) -> np.ndarray | None:
        """Convert a whole bracketed list with numpy; None when it needs a closer look."""
        is_float = base in _FLOAT_WIDTH
        if not _NONBLANK.search(span):
            return np.zeros(0, dtype=np.float64 if is_float else np.int64)
        if not is_float and "+" in span:
            return None
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            try:
                values = np.fromstring(
                    span.replace(",", " "), dtype=np.float64 if is_float else np.int64, sep=" "
                )
            except (ValueError, DeprecationWarning):
                return None
        # numpy reads a lone '-' as 0 in integer lists: every '-' must have made a negative
        if not is_float and span.count("-") != np.count_nonzero(values < 0):
            return None
        return values

    def _slow_numbers(self, base: str, field_name: str, open_at: int) -> np.ndarray:
        """Token-by-token conversion of a bracketed list, reporting the first bad value."""
        values: list[float | int] = []
        is_float = base in _FLOAT_WIDTH
        while True:
            kind, text, at = self.next()
            if kind == _PUNCT and text == "]":
                break
            if kind == _PUNCT and text == ",":
                continue
            if kind == 0:
                raise self.error(f"'[' of {field_name} is never closed", open_at)
            if kind != _WORD:
                raise self.error(f"expected a number in {field_name}, found {text!r}", at)
            if is_float:
                try:
                    values.append(float(text))
                except ValueError:
                    raise self.error(f"expected a number, found {text!r}", at) from None
            else:
                values.append(self._int_value(text, at, base))
        array = np.array(values, dtype=np.float64 if is_float else np.int64)
        return self._shape_numbers(base, array, field_name, open_at)

    def _shape_numbers(
        self, base: str, values: np.ndarray, field_name: str, open_at: int
    ) -> np.ndarray:
        width = _FLOAT_WIDTH.get(base)
        if width is not None:
            if len(values) % width:
                raise self.error(
                    f"{field_name} holds {len(values)} numbers, not a multiple of {width}",
                    open_at,
                )
            if base == "Matrix":
                return values.reshape(-1, 4, 4)
            out = values.astype(np.float32)
            return out if width == 1 else out.reshape(-1, width)
        low, high = _INT_RANGE[base]
        if len(values):
            if base in ("UInt32", "ULong"):
                values = np.where(values < 0, values & 0xFFFFFFFF, values)
            if values.min() < low or values.max() > high:
                bad = values[(values < low) | (values > high)][0]
                raise self.error(f"{field_name}: integer {bad} is out of range", open_at)
        return values.astype(np.uint32 if low == 0 and high > 2**16 else np.int32)

    def _as_array(self, base: str, values: list[Any]) -> np.ndarray:
        if base == "Bool":
            return np.array(values, dtype=bool)
        width = _FLOAT_WIDTH.get(base)
        if width is not None:
            if base == "Matrix":
                return np.array(values, dtype=np.float64).reshape(-1, 4, 4)
            return np.array(values, dtype=np.float32).reshape((-1, width) if width > 1 else -1)
        low, high = _INT_RANGE[base]
        return np.array(values, dtype=np.uint32 if low == 0 and high > 2**16 else np.int32)
