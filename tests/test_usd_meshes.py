"""USD Mesh prims, GeomSubsets and implicit shapes as FaceSets, on stages written to disk."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from pxr import Gf, Sdf, Usd, UsdGeom, Vt

from usd_artbody.errors import InputError
from usd_artbody.formats.tessellate import USD
from usd_artbody.formats.usd.meshes import (
    UsdMeshError,
    UsdMeshWarning,
    load_usd_meshes,
)

# a unit quad (face 0) and a triangle (face 1) sharing an edge, plus an unused point
POINTS = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (2, 0, 0), (9, 9, 9)]
COUNTS = [4, 3]
INDICES = [0, 1, 2, 3, 1, 4, 2]


def _faces(fs) -> list[list[int]]:
    out, pos = [], 0
    for count in fs.face_vertex_counts:
        out.append(fs.face_vertex_indices[pos : pos + count].tolist())
        pos += count
    return out


def _mesh(stage: Usd.Stage, path: str, points=POINTS, counts=COUNTS, indices=INDICES):
    mesh = UsdGeom.Mesh.Define(stage, path)
    mesh.CreatePointsAttr([Gf.Vec3f(*p) for p in points])
    mesh.CreateFaceVertexCountsAttr(counts)
    mesh.CreateFaceVertexIndicesAttr(indices)
    return mesh


def _reopen(stage: Usd.Stage, path: Path) -> Path:
    stage.GetRootLayer().Export(str(path))
    return path


def test_mesh_in_world_space_with_primvars(tmp_path: Path):
    stage = Usd.Stage.CreateInMemory()
    world = UsdGeom.Xform.Define(stage, "/World")
    world.AddTranslateOp().Set(Gf.Vec3d(1, 2, 3))
    mesh = _mesh(stage, "/World/Body")
    mesh.AddRotateZOp().Set(90.0)  # (x, y, z) -> (-y, x, z)
    mesh.CreateDisplayColorPrimvar(UsdGeom.Tokens.uniform).Set([(1, 0, 0), (0, 0, 1)])
    mesh.CreateNormalsAttr([(0, 0, 1)] * 7)
    mesh.SetNormalsInterpolation(UsdGeom.Tokens.faceVarying)
    (fs,) = load_usd_meshes(_reopen(stage, tmp_path / "a.usda"))
    expected = [(-y + 1, x + 2, z + 3) for x, y, z in POINTS]
    np.testing.assert_allclose(fs.points, expected, atol=1e-12)  # unused point kept
    np.testing.assert_array_equal(fs.face_vertex_counts, COUNTS)
    np.testing.assert_array_equal(fs.face_vertex_indices, INDICES)
    assert fs.name == "Body" and fs.node_path == "/World/Body" and fs.group_path == ("World",)
    assert fs.source_file == str(tmp_path / "a.usda")
    assert fs.color == (1.0, 0.0, 0.0)
    assert fs.colors_interpolation == "uniform"
    np.testing.assert_array_equal(fs.colors, [[1, 0, 0], [0, 0, 1]])
    assert fs.normals_interpolation == "faceVarying"
    np.testing.assert_allclose(fs.normals, [[0, 0, 1]] * 7, atol=1e-12)
    assert fs.orientation == "rightHanded" and fs.primitive is None


def test_subsets_split_a_mesh(tmp_path: Path):
    stage = Usd.Stage.CreateInMemory()
    # four faces: a quad, two triangles, a quad
    points = [(x, y, 0) for y in (0, 1) for x in (0, 1, 2, 3)]
    counts = [4, 3, 3, 4]
    indices = [0, 1, 5, 4, 1, 2, 6, 1, 6, 5, 2, 3, 7, 6]
    mesh = _mesh(stage, "/Split", points, counts, indices)
    colors = mesh.CreateDisplayColorPrimvar(UsdGeom.Tokens.vertex)
    colors.Set([(k / 8, 0, 0) for k in range(8)])
    imageable = UsdGeom.Imageable(mesh.GetPrim())
    UsdGeom.Subset.CreateGeomSubset(imageable, "right", "face", Vt.IntArray([3, 0]), "parts")
    UsdGeom.Subset.CreateGeomSubset(imageable, "middle", "face", Vt.IntArray([2]), "parts")
    right, middle, rest = load_usd_meshes(_reopen(stage, tmp_path / "s.usda"))
    assert [f.name for f in (right, middle, rest)] == ["right", "middle", "Split"]
    assert [f.node_path for f in (right, middle, rest)] == [
        "/Split:right",
        "/Split:middle",
        "/Split",
    ]
    assert right.group_path == ("Split",) and rest.group_path == ()
    # faces in subset order: face 0 of "right" is mesh face 3, face 1 is mesh face 0
    np.testing.assert_array_equal(right.face_vertex_counts, [4, 4])
    used = [0, 1, 2, 3, 4, 5, 6, 7]
    np.testing.assert_array_equal(right.points, np.array(points, dtype=float)[used])
    assert _faces(right) == [[2, 3, 7, 6], [0, 1, 5, 4]]
    # the middle triangle uses mesh points 1, 5, 6: kept in mesh order
    np.testing.assert_array_equal(middle.points, [[1, 0, 0], [1, 1, 0], [2, 1, 0]])
    assert _faces(middle) == [[0, 2, 1]]
    np.testing.assert_allclose(middle.colors, [[1 / 8, 0, 0], [5 / 8, 0, 0], [6 / 8, 0, 0]])
    # the remainder: the face in no subset
    assert _faces(rest) == [[0, 1, 2]]
    np.testing.assert_array_equal(rest.points, [[1, 0, 0], [2, 0, 0], [2, 1, 0]])


def test_subset_family_choice(tmp_path: Path):
    stage = Usd.Stage.CreateInMemory()
    mesh = _mesh(stage, "/M")
    imageable = UsdGeom.Imageable(mesh.GetPrim())
    UsdGeom.Subset.CreateGeomSubset(imageable, "quad", "face", Vt.IntArray([0]), "materialBind")
    UsdGeom.Subset.CreateGeomSubset(imageable, "tri", "face", Vt.IntArray([1]), "other")
    path = _reopen(stage, tmp_path / "f.usda")
    with pytest.warns(UsdMeshWarning, match="materialBind"):
        names = [f.name for f in load_usd_meshes(path)]
    assert names == ["quad", "M"]
    assert [f.name for f in load_usd_meshes(path, subset_family="other")] == ["tri", "M"]


def test_mirror_flips_orientation(tmp_path: Path):
    stage = Usd.Stage.CreateInMemory()
    right = _mesh(stage, "/Right")
    right.AddScaleOp().Set(Gf.Vec3f(-1, 1, 1))
    left = _mesh(stage, "/Left")
    left.CreateOrientationAttr(UsdGeom.Tokens.leftHanded)
    both = _mesh(stage, "/Both")
    both.CreateOrientationAttr(UsdGeom.Tokens.leftHanded)
    both.AddScaleOp().Set(Gf.Vec3f(1, 1, -2))
    a, b, c = load_usd_meshes(_reopen(stage, tmp_path / "m.usda"))
    assert (a.orientation, b.orientation, c.orientation) == (
        "leftHanded",
        "leftHanded",
        "rightHanded",
    )
    np.testing.assert_allclose(a.points[:, 0], [-p[0] for p in POINTS])


def test_time_samples_and_indexed_normals(tmp_path: Path):
    stage = Usd.Stage.CreateInMemory()
    mesh = _mesh(stage, "/T")
    points = mesh.GetPointsAttr()
    points.Set([Gf.Vec3f(*p) for p in POINTS], 1.0)
    points.Set([Gf.Vec3f(p[0], p[1], 5) for p in POINTS], 2.0)
    op = mesh.AddTranslateOp()
    op.Set(Gf.Vec3d(0, 0, 0), 1.0)
    op.Set(Gf.Vec3d(10, 0, 0), 2.0)
    normals = UsdGeom.PrimvarsAPI(mesh.GetPrim()).CreatePrimvar(
        "normals", Sdf.ValueTypeNames.Normal3fArray, UsdGeom.Tokens.uniform
    )
    normals.Set([(0, 0, 1), (0, 1, 0)])
    normals.SetIndices(Vt.IntArray([1, 0]))
    path = _reopen(stage, tmp_path / "t.usda")
    (at1,) = load_usd_meshes(path, 1.0)
    (at2,) = load_usd_meshes(path, Usd.TimeCode(2.0))
    np.testing.assert_allclose(at1.points, POINTS)
    np.testing.assert_allclose(at2.points, [(x + 10, y, 5) for x, y, _ in POINTS])
    assert at1.normals_interpolation == "uniform"
    np.testing.assert_allclose(at1.normals, [[0, 1, 0], [0, 0, 1]])


def test_instances_are_read_per_instance(tmp_path: Path):
    stage = Usd.Stage.CreateInMemory()
    _mesh(stage, "/Proto/Geo")
    stage.GetPrimAtPath("/Proto").SetSpecifier(Sdf.SpecifierClass)
    for k, x in enumerate((0.0, 5.0)):
        inst = UsdGeom.Xform.Define(stage, f"/Inst{k}")
        inst.AddTranslateOp().Set(Gf.Vec3d(x, 0, 0))
        inst.GetPrim().GetReferences().AddInternalReference("/Proto")
        inst.GetPrim().SetInstanceable(True)
    a, b = load_usd_meshes(_reopen(stage, tmp_path / "i.usda"))
    assert (a.node_path, b.node_path) == ("/Inst0/Geo", "/Inst1/Geo")
    assert (a.name, b.name) == ("Geo", "Geo_1")
    np.testing.assert_allclose(b.points - a.points, [[5, 0, 0]] * len(POINTS))


def _outward(fs, centre) -> bool:
    """Every face's Newell normal points away from ``centre``."""
    for face in _faces(fs):
        p = fs.points[face]
        normal = np.cross(p, np.roll(p, -1, axis=0)).sum(axis=0)
        if normal @ (p.mean(axis=0) - centre) <= 0:
            return False
    return True


def test_implicit_shapes(tmp_path: Path):
    stage = Usd.Stage.CreateInMemory()
    cube = UsdGeom.Cube.Define(stage, "/Shapes/Box")
    cube.CreateSizeAttr(3.0)
    cube.AddTranslateOp().Set(Gf.Vec3d(1, 0, 0))
    cube.CreateDisplayColorPrimvar().Set([(0, 1, 0)])
    UsdGeom.Sphere.Define(stage, "/Shapes/Ball").CreateRadiusAttr(0.5)
    cyl = UsdGeom.Cylinder.Define(stage, "/Shapes/Rod")
    cyl.CreateRadiusAttr(0.25)
    cyl.CreateHeightAttr(2.0)
    cyl.CreateAxisAttr("X")
    cone = UsdGeom.Cone.Define(stage, "/Shapes/Hat")
    cone.CreateRadiusAttr(1.0)
    cone.CreateHeightAttr(4.0)
    cone.CreateAxisAttr("Y")
    cone.AddTranslateOp().Set(Gf.Vec3d(0, 10, 0))
    UsdGeom.Capsule.Define(stage, "/Shapes/Pill")
    with pytest.warns(UsdMeshWarning, match="skipped 1 Capsule"):
        box, ball, rod, hat = load_usd_meshes(_reopen(stage, tmp_path / "p.usda"))

    assert box.primitive["type"] == "Cube" and box.primitive["size"] == 3.0
    np.testing.assert_array_equal(box.primitive["matrix"][:, 3], [1, 0, 0, 1])  # column-vector
    assert len(box.points) == 8 and list(box.face_vertex_counts) == [4] * 6
    lo, hi = box.bounds()
    np.testing.assert_allclose(lo, [-0.5, -1.5, -1.5])
    np.testing.assert_allclose(hi, [2.5, 1.5, 1.5])
    assert box.color == (0.0, 1.0, 0.0) and box.group_path == ("Shapes",)
    assert _outward(box, [1, 0, 0])

    assert ball.primitive == {"type": "Sphere", "radius": 0.5, "matrix": ball.primitive["matrix"]}
    n_faces = USD.sphere_slices * USD.sphere_bands
    assert ball.face_count == n_faces == 288
    assert len(ball.points) == 2 + USD.sphere_slices * (USD.sphere_bands - 1) == 266
    np.testing.assert_allclose(np.linalg.norm(ball.points, axis=1), 0.5)
    assert _outward(ball, [0, 0, 0])

    assert rod.primitive["axis"] == "X" and rod.primitive["height"] == 2.0
    assert (
        rod.face_count == 3 * USD.cylinder_sides and len(rod.points) == 2 * USD.cylinder_sides + 2
    )
    np.testing.assert_allclose(rod.points[:, 0].min(), -1.0)
    np.testing.assert_allclose(rod.points[:, 0].max(), 1.0)
    np.testing.assert_allclose(np.hypot(rod.points[:-2, 1], rod.points[:-2, 2]), 0.25)
    assert _outward(rod, [0, 0, 0])

    assert hat.primitive["axis"] == "Y" and hat.face_count == 2 * USD.cylinder_sides
    apex = hat.points[USD.cylinder_sides]
    np.testing.assert_allclose(apex, [0, 12, 0])  # +height/2 along Y, moved by 10
    np.testing.assert_allclose(hat.points[: USD.cylinder_sides, 1], 8.0)
    assert _outward(hat, [0, 9, 0])
    np.testing.assert_allclose(
        hat.primitive["matrix"], np.array(Gf.Matrix4d().SetTranslate((0, 10, 0))).T
    )


def test_open_stage_is_accepted():
    stage = Usd.Stage.CreateInMemory()
    _mesh(stage, "/A")
    (fs,) = load_usd_meshes(stage)
    assert fs.source_file == stage.GetRootLayer().identifier


@pytest.mark.parametrize(
    ("counts", "indices", "fragment"),
    [
        ([4, 3], [0, 1, 2, 3, 1, 4, 7], "out of range"),
        ([4, 4], INDICES, "add up to 8"),
        ([4, 2, 1], INDICES, "has 2 vertices"),
    ],
)
def test_malformed_meshes(tmp_path: Path, counts, indices, fragment):
    stage = Usd.Stage.CreateInMemory()
    _mesh(stage, "/World/Bad", POINTS, counts, indices)
    path = _reopen(stage, tmp_path / "bad.usda")
    with pytest.raises(UsdMeshError, match=fragment) as info:
        load_usd_meshes(path)
    assert isinstance(info.value, InputError)
    assert info.value.path == str(path) and info.value.node == "/World/Bad"


def test_bad_subset_index(tmp_path: Path):
    stage = Usd.Stage.CreateInMemory()
    mesh = _mesh(stage, "/M")
    UsdGeom.Subset.CreateGeomSubset(
        UsdGeom.Imageable(mesh.GetPrim()), "s", "face", Vt.IntArray([5])
    )
    with pytest.raises(UsdMeshError, match="subset face index") as info:
        load_usd_meshes(_reopen(stage, tmp_path / "b.usda"))
    assert info.value.node == "/M/s"


def test_unreadable_files(tmp_path: Path):
    junk = tmp_path / "junk.usda"
    junk.write_text("#usda 1.0\n( this is not usd\n")
    with pytest.raises(UsdMeshError, match="cannot open") as info:
        load_usd_meshes(junk)
    assert info.value.path == str(junk)
    with pytest.raises(UsdMeshError, match="no such file"):
        load_usd_meshes(tmp_path / "missing.usda")


def test_wrong_sized_primvar_is_dropped(tmp_path: Path):
    stage = Usd.Stage.CreateInMemory()
    mesh = _mesh(stage, "/M")
    mesh.CreateDisplayColorPrimvar(UsdGeom.Tokens.vertex).Set([(1, 0, 0)] * 2)
    with pytest.warns(UsdMeshWarning, match="displayColor has 2 values"):
        (fs,) = load_usd_meshes(_reopen(stage, tmp_path / "w.usda"))
    assert fs.color is None and fs.colors is None
