"""The UsdSkel form: Pixar's own UsdSkel.BakeSkinning of our export reproduces the world
points of the rigid Xform form, at rest and at every time code."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from pxr import Gf, Sdf, Usd, UsdGeom, UsdSkel

from tests.helpers import run_cli, write_bound_human
from usd_artbody.commands import Editor
from usd_artbody.stage.validation import validate


def _xform_world_points(stage: Usd.Stage, time) -> dict[str, np.ndarray]:
    cache = UsdGeom.XformCache(time)
    out = {}
    for prim in stage.Traverse():
        if prim.IsA(UsdGeom.Mesh):
            m = np.array(cache.GetLocalToWorldTransform(prim)).T
            pts = np.array(UsdGeom.Mesh(prim).GetPointsAttr().Get(time), dtype=np.float64)
            out[prim.GetName()] = pts @ m[:3, :3].T + m[:3, 3]
    return out


@pytest.fixture
def bound_human(tmp_path: Path) -> Path:
    return write_bound_human(tmp_path)


def test_bake_skinning_reproduces_xform_form(bound_human: Path, tmp_path: Path) -> None:
    out = tmp_path / "skel.usda"
    r = run_cli("export-skel", bound_human, "-o", out)
    assert r.code == 0, r
    skel_stage = Usd.Stage.Open(str(out))
    assert validate(skel_stage) == []
    # Bake a copy with Pixar's C++ (it rewrites the file under test otherwise).
    baked_path = tmp_path / "baked.usda"
    shutil.copy(out, baked_path)
    baked = Usd.Stage.Open(str(baked_path))
    root = UsdSkel.Root(baked.GetDefaultPrim())
    assert UsdSkel.BakeSkinning(root, Gf.Interval(1, 3))
    xform = Usd.Stage.Open(str(bound_human))
    for t in (1.0, 2.0, 3.0):
        ref = _xform_world_points(xform, t)
        got = _xform_world_points(baked, t)
        assert set(got) == set(ref) and len(ref) >= 18
        for name, pts in ref.items():
            scale = max(1.0, float(np.abs(pts).max()))
            assert np.abs(got[name] - pts).max() <= 1e-5 * scale, (name, t)


def test_usdz_package(bound_human: Path, tmp_path: Path) -> None:
    out = tmp_path / "skel.usdz"
    assert run_cli("export-skel", bound_human, "-o", out).code == 0
    stage = Usd.Stage.Open(str(out))
    skel = UsdSkel.Skeleton(stage.GetPrimAtPath("/Human/Skel"))
    assert len(skel.GetJointsAttr().Get()) == 20
    assert validate(stage) == []


def test_usdskel_stage_as_skeleton_source(tmp_path: Path) -> None:
    """Pixar's lbs.usda: its Skeleton seeds a body (joints at their rest positions) and its own
    meshes bind to it without calibration (same file)."""
    src = Path(__file__).resolve().parent / "data" / "usdskel" / "lbs.usda"
    out = tmp_path / "body.usda"
    assert run_cli("new", out, "--from", src).code == 0
    from usd_artbody.kinematics.rig import Rig
    from usd_artbody.model.body import Body

    stage = Usd.Stage.Open(str(out))
    rig = Rig.from_body(Body.find(stage))
    origins, ends = rig.link_points(rig.fk(rig.rest_dofs()))
    np.testing.assert_allclose(origins, [[0, 0, 0], [1, 0, 0], [2, 0, 0]], atol=1e-6)
    np.testing.assert_allclose(ends[:2], [[1, 0, 0], [2, 0, 0]], atol=1e-6)
    rows = json.loads(run_cli("fk", out, "--json", "--time", "1").out)
    assert len(rows) == 3
    bound = tmp_path / "bound.usda"
    from usd_artbody.formats.usd.meshes import UsdMeshWarning

    r = run_cli("bind", src, "--skeleton", src, "-o", bound)  # each warning: one stderr line
    assert r.code == 0, r
    lines = r.err.splitlines()
    assert UsdMeshWarning.__name__ and all(ln.startswith("artbody: warning: ") for ln in lines), r
    # The curves are skipped; the 3-joint test skeleton does not reach most of its skin (the
    # fit check says so; the binding goes on).
    assert len(lines) == 2 and "skipped 1 BasisCurves prim(s), first /Root/Curves" in lines[0]
    assert "does not fit the skin" in lines[1]
    assert validate(Usd.Stage.Open(str(bound))) == []


def test_import_lbs_matches_pixars_baked_points() -> None:
    """Pixar's lbs.usda imported as a body: our joint transforms and our skinned points at
    time codes 1..30 equal the points Pixar's C++ baked into lbs.baked.usda (<= 1e-5)."""
    from usd_artbody.binding.skinning import lbs, lbs_numpy, skinning_matrices
    from usd_artbody.kinematics.rig import Rig, read_local
    from usd_artbody.stage.usdskel import import_usdskel

    data = Path(__file__).resolve().parent / "data" / "usdskel"
    src = Usd.Stage.Open(str(data / "lbs.usda"))
    baked = Usd.Stage.Open(str(data / "lbs.baked.usda"))
    dst = Usd.Stage.CreateInMemory()
    imp = import_usdskel(src, dst)
    assert imp.times == [float(t) for t in range(1, 31)]
    assert sorted(m.name for m in imp.meshes) == [
        "Mesh",
        "MeshWithFaceVaryingNormals",
        "MeshWithNormals",
    ]
    skel = UsdSkel.Skeleton(src.GetPrimAtPath("/Root/Skeleton"))
    cache = UsdSkel.Cache()
    cache.Populate(UsdSkel.Root(src.GetPrimAtPath("/Root")), Usd.PrimDefaultPredicate)
    query = cache.GetSkelQuery(skel)
    body = imp.body
    for t in imp.times:
        rig = Rig.from_body(body, t)
        q, tr = read_local(body, rig, t)
        world = rig.world_matrices(q, tr)
        # Joint origins equal UsdSkel's joint world positions.
        ref = np.array(
            [np.array(m).T for m in query.ComputeJointWorldTransforms(UsdGeom.XformCache(t))]
        )
        order = [rig.names.index(n) for n in ("joint1", "joint2", "joint3")]
        np.testing.assert_allclose(world[order][:, :3, 3], ref[:, :3, 3], atol=1e-5)
        skin = skinning_matrices(rig.world_matrices(q, tr, space="body"), imp.bind)
        for m in imp.meshes:
            ours = lbs(m.points, m.joint_indices, m.weights, skin)
            np.testing.assert_allclose(
                lbs_numpy(m.points, m.joint_indices, m.weights, skin), ours, atol=1e-5
            )
            ours_w = ours @ rig.root_matrix[:3, :3].T + rig.root_matrix[:3, 3]
            prim = baked.GetPrimAtPath(f"/Root/{m.name}")
            pts = np.array(UsdGeom.Mesh(prim).GetPointsAttr().Get(t), dtype=np.float64)
            xf = np.array(UsdGeom.XformCache(t).GetLocalToWorldTransform(prim)).T
            expected = pts @ xf[:3, :3].T + xf[:3, 3]
            assert np.abs(ours_w - expected).max() <= 1e-5 * max(1.0, np.abs(expected).max())


def test_new_from_usdskel_and_export_round_trip(tmp_path: Path) -> None:
    """artbody new --from lbs.usda keeps the animation and the smooth skins; export-skel of
    that body, baked by Pixar, gives lbs.baked.usda's points again."""
    data = Path(__file__).resolve().parent / "data" / "usdskel"
    body_stage = tmp_path / "body.usda"
    assert run_cli("new", body_stage, "--from", data / "lbs.usda").code == 0
    stage = Usd.Stage.Open(str(body_stage))
    assert validate(stage) == []
    assert stage.GetStartTimeCode() == 1 and stage.GetEndTimeCode() == 30
    skin = [p.GetName() for p in stage.GetPrimAtPath("/Root/SmoothSkin").GetChildren()]
    assert sorted(skin) == ["Mesh", "MeshWithFaceVaryingNormals", "MeshWithNormals"]
    out = tmp_path / "skel.usda"
    assert run_cli("export-skel", body_stage, "-o", out).code == 0
    baked_copy = tmp_path / "ours_baked.usda"
    shutil.copy(out, baked_copy)
    ours = Usd.Stage.Open(str(baked_copy))
    assert UsdSkel.BakeSkinning(UsdSkel.Root(ours.GetDefaultPrim()), Gf.Interval(1, 30))
    pixar = Usd.Stage.Open(str(data / "lbs.baked.usda"))
    for t in (1.0, 10.0, 20.0, 30.0):
        got = _xform_world_points(ours, t)
        want = _xform_world_points(pixar, t)
        for name in skin:
            np.testing.assert_allclose(got[name], want[name], atol=1e-5)


def test_smooth_weights_export(bound_human: Path, tmp_path: Path) -> None:
    """--smooth: at most 4 influences per point, normalised, blended near joints; Pixar's bake
    equals our own linear blend skinning of the exported weights point for point, and at rest
    it equals the rigid form."""
    out = tmp_path / "smooth.usda"
    assert run_cli("export-skel", bound_human, "-o", out, "--smooth").code == 0
    stage = Usd.Stage.Open(str(out))
    assert validate(stage) == []
    blended = 0
    for prim in stage.Traverse():
        if not prim.IsA(UsdGeom.Mesh):
            continue
        b = UsdSkel.BindingAPI(prim)
        k = b.GetJointIndicesPrimvar().GetElementSize()
        assert 1 <= k <= 4
        w = np.array(b.GetJointWeightsPrimvar().Get()).reshape(-1, k)
        assert np.all(w >= 0)
        np.testing.assert_allclose(w.sum(axis=1), 1.0, atol=1e-5)
        blended += int(np.sum((w > 0.01).sum(axis=1) > 1))
    assert blended > 100  # points near joints blend several links
    baked = tmp_path / "baked.usda"
    shutil.copy(out, baked)
    b_stage = Usd.Stage.Open(str(baked))
    assert UsdSkel.BakeSkinning(UsdSkel.Root(b_stage.GetDefaultPrim()), Gf.Interval(1, 3))
    # Our own linear blend skinning of the exported weights, with our joints' matrices (Rig,
    # not UsdSkel's), equals Pixar's bake point for point at every time code.
    from usd_artbody.binding.skinning import lbs_numpy, skinning_matrices
    from usd_artbody.kinematics.rig import Rig, read_local
    from usd_artbody.model.body import Body

    src = Usd.Stage.Open(str(bound_human))
    xform_rest = _xform_world_points(src, 1.0)  # time 1 is the rest pose
    body = Body.find(src)
    rig = Rig.from_body(body)
    bind = rig.fk(rig.rest_dofs(), space="body")
    skel = UsdSkel.Skeleton(stage.GetPrimAtPath("/Human/Skel"))
    assert list(skel.GetJointNamesAttr().Get()) == list(rig.names)  # same joint order
    compared = 0
    for t in (1.0, 2.0, 3.0):
        rig_t = Rig.from_body(body, t)
        q, tr = read_local(body, rig_t, t)
        skin = skinning_matrices(rig_t.world_matrices(q, tr, space="body"), bind)
        baked_pts = _xform_world_points(b_stage, t)
        for prim in stage.Traverse():
            if not prim.IsA(UsdGeom.Mesh):
                continue
            b = UsdSkel.BindingAPI(prim)
            k = b.GetJointIndicesPrimvar().GetElementSize()
            rest_pts = np.array(UsdGeom.Mesh(prim).GetPointsAttr().Get(), dtype=np.float64)
            ji = np.array(b.GetJointIndicesPrimvar().Get()).reshape(-1, k)
            jw = np.array(b.GetJointWeightsPrimvar().Get(), dtype=np.float64).reshape(-1, k)
            assert ji.shape == jw.shape == (len(rest_pts), k)
            ours = lbs_numpy(rest_pts, ji, jw, skin)
            ours = ours @ rig_t.root_matrix[:3, :3].T + rig_t.root_matrix[:3, 3]
            want = baked_pts[prim.GetName()]
            scale = max(1.0, float(np.abs(want).max()))
            assert np.abs(ours - want).max() <= 1e-5 * scale, (prim.GetName(), t)
            if t == 1.0:  # at rest, smooth skinning changes nothing: the rigid Xform form
                assert np.abs(want - xform_rest[prim.GetName()]).max() <= 1e-5 * scale
            elif np.abs(want - xform_rest[prim.GetName()]).max() > 1e-3:
                compared += 1
    assert compared >= 6  # the posed times do move the skin


CUBEMAN = Path("/usr/share/inventor/data/models/robots/cubeMan.iv")


@pytest.fixture
def bound_cubeman(tmp_path: Path) -> Path:
    """cubeMan bound with --keep-primitives (its 19 Cubes stay implicit prims under joints),
    at rest at time 1 and posed at time 2, the body moved and turned."""
    if not CUBEMAN.exists():
        pytest.skip("inventor-data is not installed")
    path = tmp_path / "cubeman.usda"
    ed = Editor(Usd.Stage.CreateNew(str(path)))
    ed.run("new-body", from_file=str(CUBEMAN))
    ed.run("bind", geometry=str(CUBEMAN), no_calibrate=True, keep_primitives=True)
    for joint, values in (
        ("abdomen", [10, 20, -5]),
        ("lt_shoulder", [0, 30, 40]),
        ("lt_lower_arm", [-35, 10, 0]),
        ("rt_thigh", [25, 0, 10]),
        ("neck", [0, -20, 15]),
    ):
        ed.run("pose", joint=joint, values=[0, 0, 0], time=1)
        ed.run("pose", joint=joint, values=values, time=2)
    ed.run("set-root", translate=[0.3, 0.1, -0.2], rotate=[0, 40, 10])
    ed.stage.SetStartTimeCode(1)
    ed.stage.SetEndTimeCode(2)
    ed.stage.Save()
    return path


def test_bake_skinning_reproduces_kept_primitives(bound_cubeman: Path, tmp_path: Path) -> None:
    """Implicit prims kept under joints are tessellated into skinned Meshes: Pixar's bake of
    the export has the Xform form's world boxes of those prims (BBoxCache) and their
    tessellated world points, at rest and posed."""
    from usd_artbody.formats.usd.meshes import read_prim_facesets

    xform = Usd.Stage.Open(str(bound_cubeman))
    cubes = [p for p in xform.Traverse() if p.IsA(UsdGeom.Cube)]
    assert len(cubes) == 19
    out = tmp_path / "skel.usda"
    assert run_cli("export-skel", bound_cubeman, "-o", out).code == 0
    assert validate(Usd.Stage.Open(str(out))) == []
    baked_path = tmp_path / "baked.usda"
    shutil.copy(out, baked_path)
    baked = Usd.Stage.Open(str(baked_path))
    assert UsdSkel.BakeSkinning(UsdSkel.Root(baked.GetDefaultPrim()), Gf.Interval(1, 2))
    for t in (1.0, 2.0):
        got = _xform_world_points(baked, t)
        bbox = UsdGeom.BBoxCache(t, [UsdGeom.Tokens.default_], useExtentsHint=False)
        for prim in cubes:
            pts = got[prim.GetName()]
            box = bbox.ComputeWorldBound(prim).ComputeAlignedRange()
            want = np.array([box.GetMin(), box.GetMax()])
            scale = max(1.0, float(np.abs(want).max()))
            have = np.array([pts.min(axis=0), pts.max(axis=0)])
            assert np.abs(have - want).max() <= 1e-5 * scale, (prim.GetName(), t, have, want)
            (fs,) = read_prim_facesets(xform, prim, t)
            assert np.abs(pts - fs.points).max() <= 1e-5 * scale, (prim.GetName(), t)


@pytest.fixture
def one_mesh_arm(tmp_path: Path) -> Path:
    """The 7-DOF arm (tests.helpers.ARM7) whose skin is ONE closed tube from the shoulder to the
    hand's tip, under the shoulder joint; at rest at time 1, posed at 2 and 3."""
    from tests.helpers import ARM7
    from usd_artbody.kinematics.rig import Rig
    from usd_artbody.model.body_build import build_body
    from usd_artbody.model.skeleton_spec import from_json
    from usd_artbody.templates.sample_data import capsule

    path = tmp_path / "arm.usda"
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    body = build_body(stage, from_json(ARM7))
    rig = Rig.from_body(body)
    pts, polys = capsule((0, 0, 0), (0.75, 0, 0), 0.07, 0.04, around=12, along=40)
    local = np.linalg.inv(rig.fk(rig.rest_dofs(), space="body")[0])
    pts = np.asarray(pts, float) @ local[:3, :3].T + local[:3, 3]
    mesh = UsdGeom.Mesh.Define(stage, Sdf.Path(rig.paths[0]).AppendChild("skin"))
    mesh.CreatePointsAttr([Gf.Vec3f(*map(float, p)) for p in pts])
    mesh.CreateFaceVertexCountsAttr([len(f) for f in polys])
    mesh.CreateFaceVertexIndicesAttr([int(i) for f in polys for i in f])
    ed = Editor(stage)
    names = list(rig.names)
    for t, (a, b, c) in {1: (0, 0, 0), 2: (30, 50, 20), 3: (-20, 80, -30)}.items():
        ed.run("pose", joint=names[0], values=[0, a, c], time=t)
        ed.run("pose", joint=names[1], values=[b], time=t)
        ed.run("pose", joint=names[2], values=[c, 0], time=t)
    stage.SetStartTimeCode(1)
    stage.SetEndTimeCode(3)
    stage.Save()
    return path


def test_smooth_export_of_one_mesh_skin_is_bone_heat(one_mesh_arm: Path, tmp_path: Path) -> None:
    """A skin of one mesh gets bone-heat weights over its triangles (every joint a bone): the
    exported weights are bone heat computed here on the exported points, they blend across
    the elbow, and Pixar's BakeSkinning of them equals our linear blend skinning."""
    from usd_artbody.binding.bone_heat import bone_heat
    from usd_artbody.binding.skinning import lbs_numpy, skinning_matrices
    from usd_artbody.kinematics.rig import Rig, read_local
    from usd_artbody.model.body import Body
    from usd_artbody.model.faceset import fan_triangles

    out = tmp_path / "smooth.usda"
    r = run_cli("export-skel", one_mesh_arm, "-o", out, "--smooth")
    assert r.code == 0, r
    stage = Usd.Stage.Open(str(out))
    assert validate(stage) == []
    meshes = [p for p in stage.Traverse() if p.IsA(UsdGeom.Mesh)]
    assert len(meshes) == 1
    prim = meshes[0]
    b = UsdSkel.BindingAPI(prim)
    k = b.GetJointIndicesPrimvar().GetElementSize()
    m = UsdGeom.Mesh(prim)
    rest = np.array(m.GetPointsAttr().Get(), dtype=np.float64)
    ji = np.array(b.GetJointIndicesPrimvar().Get()).reshape(-1, k)
    jw = np.array(b.GetJointWeightsPrimvar().Get(), dtype=np.float64).reshape(-1, k)
    np.testing.assert_allclose(jw.sum(axis=1), 1.0, atol=1e-5)
    src = Usd.Stage.Open(str(one_mesh_arm))
    body = Body.find(src)
    rig = Rig.from_body(body)
    bind = rig.fk(rig.rest_dofs(), space="body")
    o, e = rig.link_points(bind)
    tris = fan_triangles(
        np.array(m.GetFaceVertexCountsAttr().Get()), np.array(m.GetFaceVertexIndicesAttr().Get())
    )
    # The reference from the source mesh's points in body space (the export's float32 points
    # differ in the last bits, and heat weights follow them).
    skin_src = UsdGeom.Mesh(src.GetPrimAtPath(Sdf.Path(rig.paths[0]).AppendChild("skin")))
    src_pts = np.array(skin_src.GetPointsAttr().Get(), dtype=np.float64)
    src_pts = src_pts @ bind[0][:3, :3].T + bind[0][:3, 3]
    np.testing.assert_allclose(src_pts, rest, atol=1e-6)
    ref = bone_heat(src_pts, tris, o, e, influences=4, parents=np.asarray(rig.parents))
    dense = np.zeros((len(rest), rig.count))
    np.add.at(dense, (np.arange(len(rest))[:, None], ji), jw)
    want = np.zeros_like(dense)
    np.add.at(want, (np.arange(len(rest))[:, None], ref.indices), ref.weights)
    np.testing.assert_allclose(dense, want, atol=1e-5)
    elbow = rig.names.index(rig.names[1])
    blended = (dense[:, 0] > 0.05) & (dense[:, elbow] > 0.05)
    assert blended.sum() >= 12  # at least a ring of the tube blends shoulder and elbow
    baked = tmp_path / "baked.usda"
    shutil.copy(out, baked)
    b_stage = Usd.Stage.Open(str(baked))
    assert UsdSkel.BakeSkinning(UsdSkel.Root(b_stage.GetDefaultPrim()), Gf.Interval(1, 3))
    moved = 0
    for t in (1.0, 2.0, 3.0):
        rig_t = Rig.from_body(body, t)
        q, tr = read_local(body, rig_t, t)
        skin = skinning_matrices(rig_t.world_matrices(q, tr, space="body"), bind)
        ours = lbs_numpy(rest, ji, jw, skin)
        ours = ours @ rig_t.root_matrix[:3, :3].T + rig_t.root_matrix[:3, 3]
        got = _xform_world_points(b_stage, t)[prim.GetName()]
        assert np.abs(ours - got).max() <= 1e-5, t
        moved += int(np.abs(got - rest).max() > 0.05)
    assert moved == 2  # times 2 and 3 bend the arm
