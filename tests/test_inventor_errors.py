"""Bad Inventor input: each one-error fixture gives one specific message with its location."""

from __future__ import annotations

import io
import struct
from pathlib import Path

import pytest

from usd_artbody.errors import ArtBodyError, InputError
from usd_artbody.formats.inventor.reader import MAX_DEPTH, InventorError, load_inventor

ERRORS = Path(__file__).resolve().parent / "data" / "inventor" / "errors"

# fixture -> (location, node path, message start)
EXPECTED = {
    "unsupported_version.iv": ("line 1:1", None, "Inventor V9.9 ascii files are not supported"),
    "not_inventor.iv": ("line 1:1", None, "not an Open Inventor file (header 'solid cube')"),
    "vrml2.wrl": ("line 1:1", None, "VRML V2.0 utf8 files are not supported"),
    "v1_binary.iv": ("line 1:1", None, "Inventor V1.0 binary files are not supported"),
    "unclosed_brace.iv": ("line 2:11", "Separator[0]", "'{' of Separator is never closed"),
    "extra_brace.iv": ("line 3:1", "(top level)", "expected a node, found '}'"),
    "bad_number.iv": ("line 3:33", "Separator[0]/Translation[0]", "expected a number, found 'x'"),
    "bad_number_in_list.iv": (
        "line 4:11",
        "Separator[0]/Coordinate3[0]",
        "expected a number, found 'oops'",
    ),
    "unclosed_bracket.iv": (
        "line 3:33",
        "Separator[0]/IndexedFaceSet[0]",
        "'[' of coordIndex is never closed",
    ),
    "unclosed_string.iv": ("line 3:19", "Separator[0]/Info[0]", "unterminated string"),
    "unknown_field.iv": ("line 3:12", "Separator[0]/Cube[0]", "Cube has no field 'radius'"),
    "unknown_node.iv": (
        "line 3:5",
        "Separator[0]/Frobnicate[0]",
        "unknown node type 'Frobnicate' (no 'fields [...]' declaration)",
    ),
    "undefined_use.iv": ("line 3:9", "Separator[0]", "USE of undefined name 'nothing'"),
    "index_out_of_range.iv": (
        "line 4:5",
        "Separator[0]/IndexedFaceSet[0]",
        "coordIndex 7 is out of range (there are 3 coordinates)",
    ),
    "index_out_of_range.bin.iv": (
        "byte 132",
        "Separator[0]/IndexedFaceSet[0]",
        "coordIndex 7 is out of range (there are 3 coordinates)",
    ),
    "negative_index.iv": (
        "line 4:5",
        "Separator[0]/IndexedFaceSet[0]",
        "coordIndex -2 is out of range",
    ),
    "normal_index_out_of_range.iv": (
        "line 5:5",
        "Separator[0]/IndexedFaceSet[0]",
        "normalIndex 3 is out of range (there are 1)",
    ),
    "material_index_out_of_range.iv": (
        "line 6:5",
        "Separator[0]/IndexedFaceSet[0]",
        "materialIndex 9 is out of range (there are 2)",
    ),
    "incomplete_vector.iv": (
        "line 3:25",
        "Separator[0]/Coordinate3[0]",
        "point holds 8 numbers, not a multiple of 3",
    ),
    "integer_too_large.iv": (
        "line 3:27",
        "Separator[0]/FaceSet[0]",
        "numVertices: integer 99999999999 is out of range",
    ),
    "too_few_coordinates.iv": (
        "line 4:5",
        "Separator[0]/FaceSet[0]",
        "numVertices and startIndex need 6 coordinates, there are 3",
    ),
    "quad_mesh_too_big.iv": (
        "line 4:5",
        "Separator[0]/QuadMesh[0]",
        "a 3 x 2 QuadMesh from 0 needs 6 coordinates, there are 4",
    ),
    "bad_field_type.iv": (
        "line 3:23",
        "Separator[0]/Gadget[0]",
        "expected a field type in the fields declaration of Gadget, found 'SFBogus'",
    ),
    "bad_integer.iv": ("line 3:25", "Separator[0]/Switch[0]", "expected an integer, found 'TRUE'"),
    "stray_bracket.iv": ("line 3:37", "Separator[0]/Cube[1]", "unexpected ']' in Cube"),
    "file_missing.iv": (
        "line 3:5",
        "Separator[0]/File[0]",
        "File names 'missing.iv': no such file",
    ),
    "file_self.iv": ("line 3:5", "Separator[0]/File[0]", "File 'file_self.iv' includes itself"),
    "file_absolute.iv": (
        "line 3:5",
        "Separator[0]/File[0]",
        "File names '/etc/hostname' leads outside",
    ),
    "array_too_large.iv": (
        "line 2:1",
        "Separator[0]",
        "scene expands to 900000002 node visits and 900000000 shape instances",
    ),
    "use_explosion.iv": (
        "line 19:1",
        "Group[16]",
        "scene expands to 393196 node visits and 131071 shape instances",
    ),
    "image_too_large.iv": (
        "line 3:38",
        "Separator[0]/Texture2[0]",
        "image of 10000000000 pixels is larger than the rest of the file",
    ),
    "truncated.bin.iv": (
        "byte 180",
        "Separator[0]/IndexedFaceSet[0]",
        "4 values of coordIndex needs 16 bytes but only 10 are left",
    ),
    "huge_count.bin.iv": (
        "byte 92",
        "Separator[0]/Coordinate3[0]",
        "268435456 values of point needs 3221225472 bytes but only 16 are left",
    ),
    "huge_children.bin.iv": (
        "byte 48",
        "Separator[0]",
        "Separator claims 2147483647 children, more than the bytes left hold",
    ),
    "huge_string.bin.iv": (
        "byte 24",
        "(top level)",
        "a node type of length 2147483392 runs past the end of the file (40 bytes)",
    ),
    "unknown_type.bin.iv": (
        "byte 52",
        "Separator[0]/Frobnicate[0]",
        "unknown node type 'Frobnicate' (not built in, and no field descriptions)",
    ),
    "unknown_field.bin.iv": ("byte 68", "Separator[0]/Cube[0]", "Cube has no field 'radius'"),
    "bad_node_flags.bin.iv": ("byte 52", "Separator[0]/Cube[0]", "bad node flags 0x10 for Cube"),
    "engine.bin.iv": (
        "byte 52",
        "Separator[0]/Calculator[0]",
        "engine 'Calculator': engines are not supported",
    ),
    "stray_bytes.bin.iv": ("byte 200", "(top level)", "3 stray bytes after the last node"),
    "bad_fields_word.bin.iv": (
        "byte 44",
        "Separator[0]",
        "bad fields word 0x00123400 for Separator",
    ),
}


def test_every_error_fixture_is_listed():
    assert sorted(p.name for p in ERRORS.iterdir()) == sorted(EXPECTED)


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_error_fixture(name):
    location, node, message = EXPECTED[name]
    path = ERRORS / name
    with pytest.raises(InventorError) as info:
        load_inventor(path)
    error = info.value
    assert isinstance(error, InputError) and isinstance(error, ArtBodyError)
    assert error.path == str(path)
    assert error.location == location
    assert error.node == node
    assert error.message.startswith(message), error.message
    prefix = f"{path}:{location}: " + (f"{node}: " if node else "")
    assert str(error).startswith(prefix + message)


def test_missing_file():
    with pytest.raises(InventorError, match="cannot open"):
        load_inventor(ERRORS / "no_such_file.iv")


def test_empty_input():
    with pytest.raises(InventorError, match="not an Open Inventor file"):
        load_inventor(io.BytesIO(b""))


def test_header_only_is_an_empty_scene():
    assert load_inventor(io.BytesIO(b"#Inventor V2.1 ascii\n")) == []
    assert load_inventor(io.BytesIO(b"#Inventor V2.1 binary  \n")) == []


def test_nesting_is_capped_in_ascii():
    depth = MAX_DEPTH + 1
    text = "#Inventor V2.1 ascii\n" + "Group {\n" * depth + "}\n" * depth
    with pytest.raises(InventorError, match=f"nested deeper than {MAX_DEPTH} levels") as info:
        load_inventor(io.BytesIO(text.encode()))
    assert info.value.location == f"line {MAX_DEPTH + 2}:1"


def test_nesting_at_the_cap_is_read():
    depth = MAX_DEPTH - 1
    text = "#Inventor V2.1 ascii\n" + "Group {\n" * depth + "Cube { }\n" + "}\n" * depth
    (cube,) = load_inventor(io.BytesIO(text.encode()))
    assert cube.node_path.count("/") == depth


def test_nesting_is_capped_in_binary():
    group = struct.pack(">I", 5) + b"Group\0\0\0" + struct.pack(">III", 2, 0, 1)
    data = b"#Inventor V2.1 binary  \n" + group * (MAX_DEPTH + 1) + group[:-4] + b"\0" * 4
    with pytest.raises(InventorError, match=f"nested deeper than {MAX_DEPTH} levels") as info:
        load_inventor(io.BytesIO(data))
    assert info.value.location == f"byte {24 + len(group) * MAX_DEPTH}"


def test_max_points():
    text = b"#Inventor V2.1 ascii\nSeparator { Sphere { } Sphere { } }\n"
    assert len(load_inventor(io.BytesIO(text), max_points=204)) == 2
    with pytest.raises(InventorError, match="more than 203 points") as info:
        load_inventor(io.BytesIO(text), max_points=203)
    assert info.value.node == "Separator[0]/Sphere[1]"
