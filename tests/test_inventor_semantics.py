"""Inventor traversal semantics on small hand-written fixtures (tests/data/inventor/)."""

from __future__ import annotations

import io
import warnings
from pathlib import Path

import numpy as np
import pytest

from usd_artbody.formats.inventor.reader import (
    InventorError,
    InventorWarning,
    load_inventor,
    read_inventor_scene,
)
from usd_artbody.model.faceset import FaceSet

DATA = Path(__file__).resolve().parent / "data" / "inventor"
TRIANGLE = np.array([[1.0, 0, 0], [0, 1, 0], [0, 0, 1]])


def load(name: str, **kwargs) -> list[FaceSet]:
    with warnings.catch_warnings():
        warnings.simplefilter("error", InventorWarning)
        return load_inventor(DATA / name, **kwargs)


def by_name(facesets: list[FaceSet]) -> dict[str, FaceSet]:
    return {fs.name: fs for fs in facesets}


def faces(fs: FaceSet) -> list[np.ndarray]:
    """Each face as its (k, 3) world points, in winding order."""
    out, start = [], 0
    for count in fs.face_vertex_counts:
        out.append(fs.points[fs.face_vertex_indices[start : start + count]])
        start += count
    return out


def rotation(axis, angle) -> np.ndarray:
    """Column-vector 3x3 rotation (Rodrigues), independent of the reader's code."""
    a = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def homogeneous(linear=None, translation=(0, 0, 0)) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = np.eye(3) if linear is None else linear
    m[:3, 3] = translation
    return m


def apply(m: np.ndarray, points: np.ndarray) -> np.ndarray:
    return (m[:3, :3] @ points.T).T + m[:3, 3]


class TestTransforms:
    @pytest.fixture(scope="class")
    @classmethod
    def shapes(cls) -> dict[str, FaceSet]:
        return by_name(load("transforms.iv"))

    def world(self, shapes, name) -> np.ndarray:
        return faces(shapes[name])[0]

    def test_translation(self, shapes):
        np.testing.assert_allclose(
            self.world(shapes, "translation"), TRIANGLE + np.array([1, 2, 3])
        )

    def test_rotation_about_z(self, shapes):
        expected = [[0, 1, 0], [-1, 0, 0], [0, 0, 1]]
        np.testing.assert_allclose(self.world(shapes, "rotation"), expected, atol=1e-12)

    def test_rotation_xyz(self, shapes):
        expected = apply(homogeneous(rotation((0, 1, 0), np.pi / 2)), TRIANGLE)
        np.testing.assert_allclose(self.world(shapes, "rotationXYZ"), expected, atol=1e-12)

    def test_scale(self, shapes):
        np.testing.assert_allclose(self.world(shapes, "scale"), TRIANGLE * [2, 3, 4])

    def test_matrix_transform_is_row_vector(self, shapes):
        np.testing.assert_allclose(self.world(shapes, "matrix"), TRIANGLE * 2 + [5, 6, 7])

    def test_nearest_node_acts_first(self, shapes):
        np.testing.assert_allclose(self.world(shapes, "order"), TRIANGLE * 2 + [1, 0, 0])

    def test_reset_transform(self, shapes):
        np.testing.assert_allclose(self.world(shapes, "reset"), TRIANGLE)

    def test_units_scale_to_metres(self, shapes):
        np.testing.assert_allclose(self.world(shapes, "units"), TRIANGLE * 0.01)

    def test_transform_field_order(self, shapes):
        # T C R SR S SR^-1 C^-1 applied to column vectors, built independently here
        t = homogeneous(translation=(10, 20, 30))
        c = homogeneous(translation=(1, 2, 3))
        c_inv = homogeneous(translation=(-1, -2, -3))
        r = homogeneous(rotation((1, 1, 0), 0.7))
        sr = homogeneous(rotation((0, 1, 1), 0.5))
        s = homogeneous(np.diag([2.0, 3.0, 4.0]))
        m = t @ c @ r @ sr @ s @ np.linalg.inv(sr) @ c_inv
        np.testing.assert_allclose(self.world(shapes, "transform"), apply(m, TRIANGLE), atol=1e-5)


def test_state_scoping():
    shapes = by_name(load("scoping.iv"))
    base = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    # Group does not separate: its translation and material reach later siblings
    after_group = shapes["after group"]
    np.testing.assert_allclose(faces(after_group)[0], base + np.array([10, 0, 0]))
    assert after_group.color == (1.0, 0.0, 0.0)
    # Separator restores translation, material and coordinates
    after_sep = shapes["after separator"]
    np.testing.assert_allclose(faces(after_sep)[0], base + np.array([10, 0, 0]))
    assert after_sep.color == (1.0, 0.0, 0.0)
    # TransformSeparator restores the transform only
    after_tsep = shapes["after transform separator"]
    np.testing.assert_allclose(faces(after_tsep)[0], base + np.array([10, 0, 0]))
    assert after_tsep.color == (0.0, 0.0, 1.0)


def test_switch():
    facesets = load("switch.iv")
    assert [fs.name for fs in facesets] == ["all a", "all b", "one b", "inherit a", "after switch"]
    shapes = by_name(facesets)
    assert shapes["one b"].node_path == "Separator[0]/Switch[3]/Separator[1]/IndexedFaceSet[0]"
    # a Switch does not separate: the translation chosen inside it flows on
    assert faces(shapes["after switch"])[0][:, 0].min() == pytest.approx(5.0)


def test_array_and_multiple_copy():
    facesets = load("array.iv")
    centres = [tuple(np.round((fs.bounds()[0] + fs.bounds()[1]) / 2, 6)) for fs in facesets]
    first = [(0, 0, 0), (2, 0, 0), (4, 0, 0), (0, 5, 0), (2, 5, 0), (4, 5, 0)]
    centre = [(-2, 0, 0), (0, 0, 0), (2, 0, 0)]
    last = [(-4, 0, 0), (-2, 0, 0), (0, 0, 0)]
    copies = [(0, 0, -10), (0, 0, -20)]
    assert centres == [tuple(map(float, c)) for c in first + centre + last + copies]
    assert facesets[3].node_path == "Separator[0]/Array[0]/element[3]/Cube[0]"
    assert facesets[-1].node_path == "Separator[0]/MultipleCopy[0]/element[1]/Cube[0]"
    assert len({fs.name for fs in facesets}) == len(facesets)


def test_use_of_a_defined_group():
    facesets = load("use_def.iv")
    names = [fs.name for fs in facesets]
    # "+N" suffixes are SGI write counters; "+0" alone leaves no name
    assert names == ["leg", "leg_1", "leg_2", "arm", "arm_1", "Cube_0"]
    offsets = [fs.bounds()[0][0] for fs in facesets[:3]]
    np.testing.assert_allclose(offsets, [0, 5, 10])
    paths = [fs.node_path for fs in facesets[:3]]
    assert paths == [f"Separator[0]/Separator[{i}]/IndexedFaceSet[0]" for i in range(3)]
    # a USE'd shape picks up the state where it is used
    assert facesets[-1].color == (1.0, 0.0, 0.0)
    assert facesets[3].color == (0.8, 0.8, 0.8)


def test_shape_hints_winding():
    shapes = by_name(load("shape_hints.iv"))
    expected = {
        "default": "rightHanded",
        "ccw": "rightHanded",
        "cw": "leftHanded",
        "unknown": "rightHanded",
        "cw mirrored": "rightHanded",
        "cube": "rightHanded",
        "cube mirrored": "leftHanded",
    }
    assert {name: fs.orientation for name, fs in shapes.items()} == expected


class TestMaterialBinding:
    @pytest.fixture(scope="class")
    @classmethod
    def shapes(cls) -> dict[str, FaceSet]:
        return by_name(load("material_binding.iv"))

    palette = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0], [0, 1, 1], [1, 0, 1]], float)

    def test_overall_and_default(self, shapes):
        for name in ("overall", "default"):
            assert shapes[name].color == (1.0, 0.0, 0.0)
            assert shapes[name].colors is None

    def test_per_face(self, shapes):
        fs = shapes["per face"]
        assert fs.colors_interpolation == "uniform"
        np.testing.assert_allclose(fs.colors, self.palette[[0, 1]])
        assert fs.color == (1.0, 0.0, 0.0)

    def test_per_face_indexed(self, shapes):
        np.testing.assert_allclose(shapes["per face indexed"].colors, self.palette[[3, 2]])

    def test_per_vertex(self, shapes):
        fs = shapes["per vertex"]
        assert fs.colors_interpolation == "faceVarying"
        np.testing.assert_allclose(fs.colors, self.palette)

    def test_per_vertex_indexed_follows_coord_index(self, shapes):
        fs = shapes["per vertex indexed"]
        assert fs.colors_interpolation == "vertex"
        # point k has colour k (the points are not reordered here)
        np.testing.assert_allclose(fs.colors, self.palette[:4])

    def test_per_vertex_indexed_explicit(self, shapes):
        fs = shapes["per vertex indexed explicit"]
        assert fs.colors_interpolation == "faceVarying"
        np.testing.assert_allclose(fs.colors, self.palette[[5, 4, 3, 2, 1, 0]])

    def test_equal_colours_collapse(self, shapes):
        fs = shapes["one colour per face"]
        assert fs.colors is None
        assert fs.color == (0.5, 0.5, 0.5)

    def test_base_color_and_packed_color(self, shapes):
        assert shapes["base colour"].color == (0.0, 0.0, 1.0)
        np.testing.assert_allclose(shapes["packed"].colors, [[1, 0, 0], [0, 1, 0]])

    def test_primitive_colour(self, shapes):
        assert shapes["cube"].color == (0.2, 0.4, 0.6)


class TestNormalBinding:
    @pytest.fixture(scope="class")
    @classmethod
    def shapes(cls) -> dict[str, FaceSet]:
        return by_name(load("normal_binding.iv"))

    vectors = np.array([[0, 0, 1], [0, 1, 0], [1, 0, 0], [0, 0, -1], [0, -1, 0], [-1, 0, 0]], float)

    def test_no_normals_given(self, shapes):
        assert shapes["none given"].normals is None
        assert shapes["none given"].normals_interpolation is None

    def test_overall(self, shapes):
        fs = shapes["overall"]
        assert fs.normals_interpolation == "uniform"
        np.testing.assert_allclose(fs.normals, self.vectors[[0, 0]])

    def test_per_face(self, shapes):
        np.testing.assert_allclose(shapes["per face"].normals, self.vectors[[0, 1]])

    def test_per_vertex(self, shapes):
        fs = shapes["per vertex"]
        assert fs.normals_interpolation == "faceVarying"
        np.testing.assert_allclose(fs.normals, self.vectors)

    def test_default_is_per_vertex_indexed(self, shapes):
        fs = shapes["default"]
        assert fs.normals_interpolation == "vertex"
        np.testing.assert_allclose(fs.normals, self.vectors[:4])

    def test_explicit_normal_index(self, shapes):
        fs = shapes["per vertex indexed explicit"]
        np.testing.assert_allclose(fs.normals, self.vectors[[0, 0, 0, 3, 3, 3]])

    def test_normals_follow_the_transform(self, shapes):
        # rotating +z by 90 degrees about x gives -y; a scale along z must not tilt it
        np.testing.assert_allclose(shapes["rotated"].normals, [[0, -1, 0]] * 2, atol=1e-12)


def test_vertex_shapes():
    with pytest.warns(InventorWarning, match="dropped 1 face"):
        shapes = by_name(load_inventor(DATA / "shapes.iv"))
    grid = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [0, 2, 0], [1, 2, 0]])

    def check(name, expected):
        got = faces(shapes[name])
        assert len(got) == len(expected), name
        for face, indices in zip(got, expected, strict=True):
            np.testing.assert_allclose(face, grid[list(indices)], err_msg=name)

    check("faces", [(0, 1, 2), (3, 4, 5)])
    check("rest", [(2, 3, 4, 5)])
    check("strip", [(0, 1, 2), (2, 1, 3), (2, 3, 4), (4, 3, 5)])
    check("indexed strips", [(0, 1, 2), (2, 1, 3), (2, 3, 4), (4, 3, 5)])
    check("quads", [(0, 2, 3, 1), (2, 4, 5, 3)])
    check("mixed", [(0, 1, 3, 2), (2, 3, 4), (4, 3, 5)])
    check("degenerate", [(0, 1, 2), (3, 4, 5)])
    # points are compacted to those the faces use
    assert len(shapes["rest"].points) == 4


class TestPrimitives:
    @pytest.fixture(scope="class")
    @classmethod
    def facesets(cls) -> list[FaceSet]:
        return load("primitives.iv")

    def test_triangle_counts(self, facesets):
        assert [fs.triangle_count() for fs in facesets] == [12, 200, 48, 24, 64, 48, 12]

    def test_sizes_and_placement(self, facesets):
        cube, sphere, cylinder, cone, _, _, unit_cube = facesets
        np.testing.assert_allclose(cube.bounds()[0], [-1, -2, -3])
        np.testing.assert_allclose(cube.bounds()[1], [1, 2, 3])
        np.testing.assert_allclose(sphere.bounds()[1][1], 3)  # poles on Y
        np.testing.assert_allclose(np.linalg.norm(sphere.points - [10, 0, 0], axis=1), 3)
        lo, hi = cylinder.bounds()
        np.testing.assert_allclose([lo[1], hi[1]], [-2, 2])
        lo, hi = cone.bounds()  # bottom only: a flat disc at -height/2
        np.testing.assert_allclose([lo[1], hi[1]], [-1.5, -1.5])
        np.testing.assert_allclose(unit_cube.bounds()[1] - unit_cube.bounds()[0], [2, 2, 2])

    def test_primitive_records(self, facesets):
        cube, sphere, cylinder, cone = facesets[:4]
        assert cube.primitive["type"] == "Cube"
        assert cube.primitive["size"] == (2.0, 4.0, 6.0)
        assert sphere.primitive == {**sphere.primitive, "type": "Sphere", "radius": 3.0}
        np.testing.assert_allclose(sphere.primitive["matrix"][:3, 3], [10, 0, 0])
        assert cylinder.primitive["parts"] == ("SIDES", "TOP")
        assert cone.primitive["parts"] == ("BOTTOM",)
        assert cone.primitive["bottomRadius"] == 2.0

    def test_faces_point_outwards(self, facesets):
        for fs in facesets:
            centre = fs.primitive["matrix"][:3, 3]
            tri = fs.points[fs.triangulated()]
            normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
            outward = tri.mean(axis=1) - centre
            assert (np.einsum("ij,ij->i", normal, outward) > 0).all(), fs.primitive["type"]


def test_names_and_group_paths():
    facesets = load("names.iv")
    got = [(fs.name, fs.group_path) for fs in facesets]
    assert got == [
        ("arm", ("body", "arm")),
        ("hand", ("body", "hand")),
        ("body", ("body",)),
        ("thumb", ("body",)),
        ("grp", ("body", "grp")),
        ("body_1", ("body",)),
        ("Cube_0", ()),
        ("Cube_1", ()),
        ("arm_1", ()),
    ]


def test_ignored_values_keep_the_state():
    (cube,) = load("ignored.iv")
    assert cube.color == (1.0, 0.0, 0.0)
    np.testing.assert_allclose(cube.bounds()[0], [4, -1, -1])
    np.testing.assert_allclose(cube.bounds()[1], [6, 1, 1])


def test_unknown_and_unsupported_nodes_warn_by_name():
    with pytest.warns(InventorWarning) as record:
        facesets = load_inventor(DATA / "unknown.iv")
    text = "\n".join(str(w.message) for w in record)
    for name in ("Frobnicator", "NurbsSurface", "Text3", "IndexedLineSet"):
        assert name in text
    assert "Separator[0]/NurbsSurface[0]" in text
    # the unknown node's alternateRep stands in for it
    assert [fs.node_path for fs in facesets] == [
        "Separator[0]/Wrapper[0]/alternateRep:Cube",
        "Separator[0]/Sphere[0]",
    ]


def test_syntax_corners():
    with pytest.warns(InventorWarning, match="connection of field 'translation' ignored"):
        (tri,) = load_inventor(DATA / "syntax.iv")
    assert tri.name == "tri"
    np.testing.assert_allclose(faces(tri)[0], [[2, 0, 0], [3, 0, 0], [2, 1, 0]])
    with pytest.warns(InventorWarning):
        scene = read_inventor_scene(DATA / "syntax.iv")
    info = scene.roots[0].children[0]
    assert info.fields["string"] == 'a "quoted" word and a # that is no comment'


def test_lenient_lists_without_commas():
    (tri,) = load("lenient.iv")
    assert tri.triangle_count() == 1


def test_vrml1():
    with pytest.warns(InventorWarning) as record:
        facesets = load_inventor(DATA / "vrml1.wrl")
    assert read_inventor_scene(DATA / "vrml1.wrl").vrml
    assert [fs.name for fs in facesets] == ["Quad", "Cube_0", "Sphere_0"]
    quad = facesets[0]
    assert quad.color == (1.0, 0.0, 0.0)
    np.testing.assert_allclose(quad.bounds()[0], [0, 1, 0])
    assert facesets[2].primitive["radius"] == 2.0  # LOD: the first, most detailed child
    text = "\n".join(str(w.message) for w in record)
    assert "ExtendedMaterial" in text and "AsciiText" in text


def test_inventor_v1():
    (mesh,) = load("inventor_v1.iv")
    assert mesh.orientation == "rightHanded"
    assert mesh.triangle_count() == 2
    assert read_inventor_scene(DATA / "inventor_v1.iv").version == "1.0"


def test_node_kits():
    arm, body = load("kits.iv")
    assert arm.name == "arm" and body.name == "body"
    assert arm.group_path == ("body", "arm")
    assert arm.node_path == (
        "ShapeKit[0]/childList:NodeKitListPart/containerNode:Separator/ShapeKit[0]/shape:Sphere"
    )
    # the child kit inherits transform and appearance, not the localTransform
    np.testing.assert_allclose((arm.bounds()[0] + arm.bounds()[1]) / 2, [5, 10, 0], atol=1e-12)
    np.testing.assert_allclose(arm.bounds()[1] - arm.bounds()[0], [2, 2, 2], atol=1e-6)
    assert arm.color == (0.0, 1.0, 0.0)
    np.testing.assert_allclose(body.bounds()[1] - body.bounds()[0], [4, 4, 4])
    np.testing.assert_allclose(body.bounds()[0], [-2, 8, -2])


class TestFileInclude:
    def test_relative_ascii_and_binary_includes(self):
        part, leaf = load("include/main.iv")
        assert part.name == "part" and leaf.name == "leaf"
        assert part.node_path == "Separator[0]/File[0]/Separator[0]/Cube[0]"
        assert Path(part.source_file).name == "part.iv"
        assert Path(leaf.source_file).name == "leaf.iv"
        # the including file's translation applies; File does not separate
        np.testing.assert_allclose(part.bounds()[0], [0, -1, -1])
        np.testing.assert_allclose((leaf.bounds()[0] + leaf.bounds()[1]) / 2, [1, 5, 0], atol=1e-6)

    def test_vrml_inline(self):
        with pytest.warns(InventorWarning, match="skipped 1 WWWInline node"):
            (part,) = load_inventor(DATA / "include/inline.wrl")
        assert part.node_path == "Separator[0]/WWWInline[0]/Separator[0]/Cube[0]"

    def test_outside_the_folder_is_refused(self):
        with pytest.raises(InventorError) as info:
            load("include/escape.iv")
        message = str(info.value)
        where = "escape.iv:line 4:5: Separator[0]/File[0]: "
        assert where + "File names '../kits.iv' leads outside" in message
        assert "allow_outside=True" in message

    def test_outside_allowed_on_request(self):
        facesets = load("include/escape.iv", allow_outside=True)
        assert [fs.name for fs in facesets] == ["arm", "body"]
        assert facesets[0].node_path.startswith("Separator[0]/File[0]/ShapeKit[0]/")


@pytest.mark.parametrize(
    "name",
    ["kits", "primitives", "material_binding", "normal_binding", "shapes", "names", "use_def"],
)
def test_binary_fixture_matches_ascii(name):
    """The .bin.iv fixtures are ivcat -b renditions of the ASCII ones."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InventorWarning)
        ascii_sets = load_inventor(DATA / f"{name}.iv")
        binary_sets = load_inventor(DATA / f"{name}.bin.iv")
    assert read_inventor_scene(DATA / f"{name}.bin.iv").binary
    assert [fs.name for fs in ascii_sets] == [fs.name for fs in binary_sets]
    for a, b in zip(ascii_sets, binary_sets, strict=True):
        assert a.node_path == b.node_path and a.group_path == b.group_path
        np.testing.assert_array_equal(a.face_vertex_counts, b.face_vertex_counts)
        np.testing.assert_array_equal(a.face_vertex_indices, b.face_vertex_indices)
        np.testing.assert_allclose(a.points, b.points, rtol=1e-6, atol=1e-6)
        assert a.color == b.color and a.orientation == b.orientation
        assert a.colors_interpolation == b.colors_interpolation
        assert a.normals_interpolation == b.normals_interpolation


def test_file_object_input():
    data = (DATA / "primitives.iv").read_bytes()
    facesets = load_inventor(io.BytesIO(data))
    assert len(facesets) == 7
    assert facesets[0].source_file == "<stream>"
    with open(DATA / "kits.bin.iv", "rb") as f:
        assert [fs.name for fs in load_inventor(f)] == ["arm", "body"]


def test_read_inventor_scene_tree():
    scene = read_inventor_scene(DATA / "use_def.iv")
    assert scene.header == "#Inventor V2.1 ascii" and not scene.binary
    root = scene.roots[0]
    leg = root.children[0]
    assert leg.name == "leg" and root.children[2] is leg  # USE is the same node
    arm = root.children[5]
    assert arm.name == "arm+3" and arm.display_name == "arm"
    assert root.children[0].location == "line 4:5"
