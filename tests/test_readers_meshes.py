"""Mesh file readers (OBJ, STL, PLY, OFF): file order kept, against hand parsing and trimesh."""

from __future__ import annotations

import shutil
import struct
import warnings
from pathlib import Path

import numpy as np
import pytest
import trimesh

from usd_artbody.errors import InputError
from usd_artbody.formats.mesh_file import MeshFileError, MeshWarning
from usd_artbody.formats.names import unique_names
from usd_artbody.formats.obj import load_obj
from usd_artbody.formats.table import FormatError, load_geometry
from usd_artbody.model.faceset import face_corners

DATA = Path(__file__).resolve().parent / "data" / "meshes"


def _faces(fs) -> list[list[int]]:
    """The faces of a FaceSet as lists of point indices."""
    out, pos = [], 0
    for count in fs.face_vertex_counts:
        out.append(fs.face_vertex_indices[pos : pos + count].tolist())
        pos += count
    return out


def _trimesh(path: Path) -> list[trimesh.Trimesh]:
    scene = trimesh.load(path, process=False, maintain_order=True, force="scene")
    return list(scene.geometry.values())


# -- an independent OBJ reading of the fixtures ---------------------------------------------------


def _reference_obj(path: Path) -> tuple[np.ndarray, dict[tuple, list[list[int]]]]:
    """Plain-Python OBJ reading: vertices and, per (o, g) key, faces as 0-based file indices."""
    text = path.read_text().replace("\\\n", " ")
    vertices: list[list[float]] = []
    groups: dict[tuple, list[list[int]]] = {}
    o = g = None
    for line in text.splitlines():
        t = line.split("#")[0].split()
        if not t:
            continue
        if t[0] == "v":
            vertices.append([float(x) for x in t[1:4]])
        elif t[0] == "o":
            o, g = t[1], None
        elif t[0] == "g":
            g = t[1]
        elif t[0] == "f":
            face = []
            for c in t[1:]:
                i = int(c.split("/")[0])
                face.append(i - 1 if i > 0 else len(vertices) + i)
            groups.setdefault((o, g), []).append(face)
    return np.array(vertices), groups


def test_obj_groups_keep_file_face_order_and_polygons():
    path = DATA / "groups.obj"
    with pytest.warns(MeshWarning, match="'l'"):
        facesets = load_geometry(path)
    vertices, reference = _reference_obj(path)
    assert [fs.name for fs in facesets] == ["torso", "arm", "head", "torso_1"]
    assert [fs.node_path for fs in facesets] == [
        "o body/g torso",
        "o body/g arm",
        "o head",
        "o head/g torso",
    ]
    assert [fs.group_path for fs in facesets] == [("body",), ("body",), (), ("head",)]
    assert list(reference) == [
        ("body", "torso"),
        ("body", "arm"),
        ("head", None),
        ("head", "torso"),
    ]
    for fs, ref_faces in zip(facesets, reference.values(), strict=True):
        assert fs.source_file == str(path)
        ours = _faces(fs)
        assert len(ours) == len(ref_faces)
        for face, ref in zip(ours, ref_faces, strict=True):
            # face i of the FaceSet is face i of the group in the file, corner for corner
            np.testing.assert_array_equal(fs.points[face], vertices[ref])
        # points: the file's vertices used by the group, in file order
        used = sorted({i for ref in ref_faces for i in ref})
        np.testing.assert_array_equal(fs.points, vertices[used])
    # hand-read values: torso is 2 quads, a quad, then the pentagon of the reopened group
    torso = facesets[0]
    np.testing.assert_array_equal(torso.face_vertex_counts, [4, 4, 4, 5])
    assert _faces(torso)[0] == [0, 3, 2, 1]
    # the arm's quad came through a line continuation; its triangle "f -6 -5 -1", read
    # after 9 vertices, is vertices 4, 5 and 9 of the file
    np.testing.assert_array_equal(facesets[1].face_vertex_counts, [4, 3])
    np.testing.assert_array_equal(
        facesets[1].points[_faces(facesets[1])[1]], [[0, 1, 0], [0, 0, 1], [0.5, 1.5, 0.5]]
    )


def test_obj_materials_and_normals():
    with pytest.warns(MeshWarning):
        torso, arm, head, head_torso = load_geometry(DATA / "groups.obj")
    # torso faces: red, red, blue, red (usemtl carries over into the reopened group)
    assert torso.color == (1.0, 0.0, 0.0)
    assert torso.colors_interpolation == "uniform"
    np.testing.assert_array_equal(torso.colors, [[1, 0, 0], [1, 0, 0], [0, 0, 1], [1, 0, 0]])
    assert arm.color == (1.0, 0.0, 0.0) and arm.colors is None
    assert head.color == (0.0, 0.0, 1.0) and head.colors is None
    assert head.normals_interpolation == "faceVarying"
    np.testing.assert_array_equal(head.normals, [[0, 0, -1]] * 3 + [[0, 0, 1]] * 3)
    assert torso.normals is None
    assert head_torso.color == (0.0, 0.0, 1.0)


def test_obj_without_groups_and_against_trimesh():
    path = DATA / "plain.obj"
    (fs,) = load_geometry(path)
    assert fs.name == "plain" and fs.node_path == "g default" and fs.color is None
    assert _faces(fs) == [[0, 1, 2, 3], [0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]]
    (ref,) = _trimesh(path)
    np.testing.assert_array_equal(fs.points, ref.vertices)
    assert fs.triangle_count() == len(ref.faces) == 6  # trimesh triangulates the quad


def test_obj_total_triangles_match_trimesh():
    path = DATA / "groups.obj"
    with pytest.warns(MeshWarning):
        facesets = load_geometry(path)
    assert sum(fs.triangle_count() for fs in facesets) == sum(len(m.faces) for m in _trimesh(path))


def test_obj_vertex_colors():
    (fs,) = load_geometry(DATA / "vcolor.obj")
    # the unused 4th vertex is left out; the used ones stay in file order
    np.testing.assert_array_equal(fs.points, [[0, 0, 0], [1, 0, 0], [0, 1, 0]])
    assert _faces(fs) == [[2, 0, 1]]
    assert fs.colors_interpolation == "vertex"
    np.testing.assert_array_equal(fs.colors, np.eye(3))


def test_obj_missing_mtllib_warns(tmp_path: Path):
    path = tmp_path / "m.obj"
    path.write_text("mtllib nowhere.mtl\nusemtl x\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    with pytest.warns(MeshWarning) as record:
        (fs,) = load_geometry(path)
    messages = [str(w.message) for w in record]
    assert any("nowhere.mtl" in m for m in messages)
    assert any("'x' not defined" in m for m in messages)
    assert fs.color is None


def test_extension_is_case_insensitive(tmp_path: Path):
    path = tmp_path / "PLAIN.OBJ"
    shutil.copy(DATA / "plain.obj", path)
    (fs,) = load_geometry(path)
    assert fs.name == "PLAIN" and fs.face_count == 5


def test_unknown_extension_names_the_file_and_the_accepted_formats():
    path = DATA / "errors" / "unknown.xyz"
    with pytest.raises(FormatError) as info:
        load_geometry(path)
    assert info.value.path == str(path)
    assert "unknown geometry format .xyz" in info.value.message
    assert "Wavefront OBJ (.obj)" in info.value.message


# -- STL ----------------------------------------------------------------------------------------

THREE_STL = [
    [[0, 0, 0], [1, 0, 0], [0, 1, 0]],
    [[1, 0, 0], [1, 1, 0], [0, 1, 0]],
    [[0, 0, 0], [0, 1, 0], [0, 0, 2.5]],
]


@pytest.mark.parametrize("name", ["three.stl", "solid_header.stl"])
def test_binary_stl(name: str):
    path = DATA / name
    (fs,) = load_geometry(path)
    np.testing.assert_array_equal(fs.points, np.reshape(THREE_STL, (-1, 3)))
    np.testing.assert_array_equal(fs.face_vertex_indices, np.arange(9))
    assert fs.name == Path(name).stem
    if name == "three.stl":
        (ref,) = _trimesh(path)
        np.testing.assert_array_equal(fs.points, ref.vertices)
        np.testing.assert_array_equal(fs.triangulated(), ref.faces)


def test_ascii_stl_solids():
    base, roof = load_geometry(DATA / "two_solids.stl")
    assert (base.name, base.node_path, roof.name, roof.node_path) == (
        "base",
        "solid[0]",
        "roof",
        "solid[1]",
    )
    # three points per facet as stored (trimesh merges the shared ones)
    np.testing.assert_array_equal(
        base.points, [[0, 0, 0], [0, 1, 0], [1, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]
    )
    np.testing.assert_array_equal(roof.points, [[0, 0, 1], [1, 0, 1], [0.5, 0.5, 2]])
    refs = _trimesh(DATA / "two_solids.stl")
    for fs, ref in zip((base, roof), refs, strict=True):
        np.testing.assert_array_equal(fs.points[fs.triangulated()], ref.vertices[ref.faces])


# -- PLY ----------------------------------------------------------------------------------------


def test_ascii_ply_mixed_polygons_keep_order():
    path = DATA / "mixed.ply"
    (fs,) = load_geometry(path)
    assert _faces(fs) == [[0, 1, 2, 3], [0, 1, 4], [0, 5, 1, 2, 3], [3, 2, 4]]
    assert fs.node_path == "element face"
    assert fs.colors_interpolation == "vertex"
    expected = np.array([[255, 0, 0], [0, 255, 0], [0, 0, 255], [255, 255, 0], [0, 255, 255]])
    np.testing.assert_allclose(fs.colors[:5], expected / 255.0)
    (ref,) = _trimesh(path)
    np.testing.assert_array_equal(fs.points, ref.vertices)
    assert fs.triangle_count() == len(ref.faces) == 7


def test_binary_big_endian_ply_with_face_colors():
    (fs,) = load_geometry(DATA / "pyramid_be.ply")
    np.testing.assert_array_equal(
        fs.points, [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.5, 0.5, 1]]
    )
    assert _faces(fs) == [[0, 1, 2, 3], [0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]]
    assert fs.colors_interpolation == "uniform"
    np.testing.assert_allclose(fs.colors, [[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0], [0, 1, 1]])


def test_binary_little_endian_ply_against_trimesh():
    path = DATA / "tetra_le.ply"
    (fs,) = load_geometry(path)
    assert _faces(fs) == [[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]]
    assert fs.normals_interpolation == "vertex"
    np.testing.assert_array_equal(fs.normals, [[0, 0, -1], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    (ref,) = _trimesh(path)
    np.testing.assert_array_equal(fs.points, ref.vertices)
    np.testing.assert_array_equal(fs.triangulated(), ref.faces)


# -- OFF ----------------------------------------------------------------------------------------


def test_off_quads_with_face_colors():
    path = DATA / "cube.off"
    (fs,) = load_geometry(path)
    np.testing.assert_array_equal(fs.face_vertex_counts, [4] * 6)
    assert _faces(fs)[0] == [0, 3, 2, 1] and _faces(fs)[5] == [1, 2, 6, 5]
    np.testing.assert_allclose(fs.colors[:2], [[1, 0, 0], [0, 1, 0]])
    (ref,) = _trimesh(path)
    np.testing.assert_array_equal(fs.points, ref.vertices)
    assert fs.triangle_count() == len(ref.faces) == 12
    # every quad faces outward (counter-clockwise seen from outside): right-handed
    for face in _faces(fs):
        p = fs.points[face]
        normal = np.cross(p[1] - p[0], p[2] - p[0])
        assert normal @ (p.mean(axis=0) - 0.5) > 0


def test_coff_vertex_colors():
    (fs,) = load_geometry(DATA / "tetra.off")
    np.testing.assert_array_equal(fs.colors, [[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]])
    assert fs.colors_interpolation == "vertex" and fs.color == (1.0, 0.0, 0.0)


# -- bad input ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "location", "fragment"),
    [
        ("empty.obj", None, "empty file"),
        ("no_faces.obj", None, "no faces"),
        ("index_out_of_range.obj", "line 4", "vertex index 4 is out of range"),
        ("bad_number.obj", "line 2", "bad number"),
        ("two_vertex_face.obj", "line 3", "at least 3 vertices"),
        ("zero_index.obj", "line 4", "index 0"),
        ("truncated.stl", "byte 80", "truncated"),
        ("garbage.stl", "byte 80", "not STL"),
        ("truncated_ascii.stl", "line 5", "truncated"),
        ("index_out_of_range.ply", None, "vertex index 7 is out of range"),
        ("truncated_ascii.ply", None, "data ends"),
        ("truncated_binary.ply", "byte 378", "truncated"),
        ("bad_format.ply", "line 2", "unknown PLY format"),
        ("garbage.off", "line 1", "not an OFF file"),
        ("truncated.off", "line 5", "truncated"),
        ("index_out_of_range.off", "line 6", "out of range"),
    ],
)
def test_bad_input_raises_input_error(name: str, location: str | None, fragment: str):
    path = DATA / "errors" / name
    with pytest.raises(MeshFileError) as info:
        load_geometry(path)
    err = info.value
    assert isinstance(err, InputError)
    assert err.path == str(path)
    assert err.location == location
    assert fragment in err.message
    assert str(err).startswith(str(path))


def test_ply_errors_name_the_element():
    with pytest.raises(MeshFileError) as info:
        load_geometry(DATA / "errors" / "index_out_of_range.ply")
    assert info.value.node == "element face" and "row 0" in info.value.message


def test_missing_file():
    with pytest.raises(MeshFileError, match="cannot open: No such file"):
        load_obj(DATA / "nowhere.obj")
    with pytest.raises(InputError, match=r"nowhere\.obj: no such file"):
        load_geometry(DATA / "nowhere.obj")


def test_random_bytes_never_escape_as_raw_errors(tmp_path: Path):
    rng = np.random.default_rng(7)
    for ext in ("obj", "stl", "ply", "off"):
        for k in range(5):
            path = tmp_path / f"junk{k}.{ext}"
            header = {"ply": b"ply\nformat ascii 1.0\n", "off": b"OFF\n"}.get(ext, b"")
            path.write_bytes(header + rng.integers(0, 256, 200 + 37 * k, dtype=np.uint8).tobytes())
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", MeshWarning)
                with pytest.raises(InputError):
                    load_geometry(path)


def test_binary_stl_with_nan_is_refused(tmp_path: Path):
    path = tmp_path / "nan.stl"
    coords = [0.0] * 3 + [0, 0, 0, 1, 0, 0, float("nan"), 1, 0]
    path.write_bytes(b" " * 80 + struct.pack("<I", 1) + struct.pack("<12f", *coords) + b"\0\0")
    with pytest.raises(MeshFileError, match="not finite"):
        load_geometry(path)


# -- helpers ------------------------------------------------------------------------------------


def test_unique_names():
    assert unique_names(["a", "b", "a", "a_1", "a"]) == ["a", "b", "a_2", "a_1", "a_3"]


def test_face_corners():
    # faces of counts 4, 3, 5 start at 0, 4, 7: pick the third and the first
    np.testing.assert_array_equal(
        face_corners(np.array([7, 0]), np.array([5, 4])), [7, 8, 9, 10, 11, 0, 1, 2, 3]
    )
