"""UsdPhysics export checked by usd-core's own physics parser and validators, mass properties
against hand-computed solids and trimesh, and the bad-input messages."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import trimesh
from pxr import Usd, UsdGeom, UsdPhysics

from tests import physics_bodies as pb
from usd_artbody.errors import ArtBodyError
from usd_artbody.kinematics.rig import Rig
from usd_artbody.kinematics.rotations import quat_to_matrix
from usd_artbody.model.body import Body
from usd_artbody.physics import PhysicsExportError, PhysicsOptions, export_physics
from usd_artbody.physics import mass_properties as mp
from usd_artbody.physics.joint_mapping import aligned_dofs
from usd_artbody.stage.validation import validate

KIND = {
    "revolute": UsdPhysics.ObjectType.RevoluteJoint,
    "prismatic": UsdPhysics.ObjectType.PrismaticJoint,
    "fixed": UsdPhysics.ObjectType.FixedJoint,
    "cylindrical": UsdPhysics.ObjectType.D6Joint,
    "universal": UsdPhysics.ObjectType.D6Joint,
    "ball": UsdPhysics.ObjectType.D6Joint,
    "free": UsdPhysics.ObjectType.D6Joint,
}
D6_AXIS = {
    "transX": UsdPhysics.JointDOF.TransX,
    "transY": UsdPhysics.JointDOF.TransY,
    "transZ": UsdPhysics.JointDOF.TransZ,
    "rotX": UsdPhysics.JointDOF.RotX,
    "rotY": UsdPhysics.JointDOF.RotY,
    "rotZ": UsdPhysics.JointDOF.RotZ,
}


def _parse(path: Path) -> dict:
    stage = Usd.Stage.Open(str(path))
    # the newer name where it exists (same result keys), else the deprecated one
    load = getattr(UsdPhysics, "UsdPhysicsLoadStageFromPrimRange", None) or (
        UsdPhysics.LoadUsdPhysicsFromRange
    )
    return {k: dict(zip(v[0], v[1], strict=True)) for k, v in load(stage, ["/"]).items()}


@pytest.fixture(scope="module")
def sources(tmp_path_factory) -> dict[str, Path]:
    f = tmp_path_factory.mktemp("phys_src")
    return {
        "zoo": pb.write_zoo(f),
        "zoo_free": pb.write_zoo(f, fixed_base=False),
        "human20": pb.write_template(f, "human20"),
        "quadruped": pb.write_template(f, "quadruped"),
        "robotcop": pb.write_inventor(f, "robotcop"),
        "cubeMan": pb.write_inventor(f, "cubeMan"),
    }


@pytest.mark.parametrize("name", ["zoo", "zoo_free", "human20", "quadruped", "robotcop", "cubeMan"])
def test_parser_reads_back_our_body(sources, tmp_path, name):
    out = tmp_path / "out.usda"
    report = export_physics(sources[name], out)
    json.dumps(report.to_dict())  # JSON-able
    src = Usd.Stage.Open(str(sources[name]))
    body = Body.find(src)
    rig = Rig.from_body(body)
    parsed = _parse(out)
    bodies = parsed[UsdPhysics.ObjectType.RigidBody]
    out_path = {p: p.replace(str(body.path), "/" + body.name, 1) for p in rig.paths}
    assert sorted(str(p) for p in bodies) == sorted(out_path.values())
    joints = {}
    for kind in (
        UsdPhysics.ObjectType.RevoluteJoint,
        UsdPhysics.ObjectType.PrismaticJoint,
        UsdPhysics.ObjectType.FixedJoint,
        UsdPhysics.ObjectType.D6Joint,
    ):
        for desc in parsed.get(kind, {}).values():
            joints[str(desc.body1)] = (kind, desc)
    for i, p in enumerate(rig.paths):
        child = out_path[p]
        if rig.parents[i] < 0 and rig.types[i] == "free":
            assert child not in joints  # a floating root: no joint
            continue
        kind, desc = joints[child]
        assert kind == KIND[rig.types[i]], p
        parent = "" if rig.parents[i] < 0 else out_path[rig.paths[rig.parents[i]]]
        assert str(desc.body0) == parent
        dofs = aligned_dofs(rig.types[i], rig.axes[i], rig.rotation_orders[i])
        lo, hi = rig.limits_min[i], rig.limits_max[i]
        if kind in (UsdPhysics.ObjectType.RevoluteJoint, UsdPhysics.ObjectType.PrismaticJoint):
            assert desc.axis == UsdPhysics.Axis.X
            if lo.size:
                want = dofs[0].limits(lo[0], hi[0])
                assert (desc.limit.lower, desc.limit.upper) == pytest.approx(want, abs=1e-4)
        elif kind == UsdPhysics.ObjectType.D6Joint:
            lims = {x.first: (x.second.lower, x.second.upper) for x in desc.jointLimits}
            for k, d in enumerate(dofs):
                if lo.size:
                    want = d.limits(lo[k], hi[k])
                    assert lims[D6_AXIS[d.token]] == pytest.approx(want, abs=1e-4), (p, d)
            free = {D6_AXIS[d.token] for d in dofs}
            for dof, (a, b) in lims.items():
                if dof not in free:
                    assert a > b  # locked
        # the joint frame in the parent: the rest frame turned by qAlign, X onto our first axis
        if dofs and kind != UsdPhysics.ObjectType.FixedJoint and rig.parents[i] >= 0:
            r0 = quat_to_matrix(
                np.array(
                    [
                        desc.localPose0Orientation.GetReal(),
                        *desc.localPose0Orientation.GetImaginary(),
                    ]
                )
            )
            r_rest = quat_to_matrix(rig.rest_orient[i])
            x_dof = next(d for d in dofs if d.axis == "X")  # the DOF the aligned X' carries
            axis = np.eye(3)["XYZ".index(x_dof.source[-1])]
            np.testing.assert_allclose(r0[:, 0] * x_dof.sign, r_rest @ axis, atol=1e-6)
            np.testing.assert_allclose(
                list(desc.localPose0Position),
                rig.rest_translate[i],
                atol=1e-5 * max(1.0, np.abs(rig.rest_translate[i]).max()),
            )
    arts = parsed[UsdPhysics.ObjectType.Articulation]
    roots = [out_path[p] for i, p in enumerate(rig.paths) if rig.parents[i] < 0]
    assert sorted(str(p) for p in arts) == sorted(roots)
    scene = next(iter(parsed[UsdPhysics.ObjectType.Scene].values()))
    up = UsdGeom.GetStageUpAxis(src)
    assert list(scene.gravityDirection) == ([0, 0, -1] if up == "Z" else [0, -1, 0])
    mpu = UsdGeom.GetStageMetersPerUnit(src)
    assert scene.gravityMagnitude == pytest.approx(9.80665 / mpu, rel=1e-6)


@pytest.mark.parametrize("name", ["zoo", "human20", "quadruped", "robotcop", "cubeMan"])
@pytest.mark.parametrize("stacked", [False, True])
def test_physics_validators_report_no_errors(sources, tmp_path, name, stacked):
    out = tmp_path / "out.usda"
    export_physics(sources[name], out, PhysicsOptions(stacked_joints=stacked))
    issues = validate(Usd.Stage.Open(str(out)))
    assert [str(i) for i in issues] == []


def test_physics_validators_do_run_on_exports(tmp_path, sources):
    """The validators are not vacuous: a second articulation root nested in the first and a
    joint to a missing body are errors."""
    out = tmp_path / "out.usda"
    export_physics(sources["zoo"], out)
    stage = Usd.Stage.Open(str(out))
    UsdPhysics.ArticulationRootAPI.Apply(stage.GetPrimAtPath("/Zoo/root/slide"))
    joint = stage.GetPrimAtPath("/Zoo/root/slide/cyl/PhysicsJoint")
    joint.GetRelationship("physics:body0").SetTargets(["/Zoo/nothing"])
    names = {i.validator for i in validate(stage)}
    assert {"NestedArticulation", "JointInvalidPrimRel"} <= names, names


def test_masses_from_boxes_match_hand_computation(sources, tmp_path):
    out = tmp_path / "out.usda"
    report = export_physics(sources["zoo"], out, PhysicsOptions(density=500.0))
    by_name = {b["name"]: b for b in report.bodies}
    m = 500.0 * 0.4 * 0.1 * 0.1
    ix, iyz = m * (0.1**2 + 0.1**2) / 12, m * (0.4**2 + 0.1**2) / 12
    stage = Usd.Stage.Open(str(out))
    for name in ("root", "slide", "weld"):
        b = by_name[name]
        assert b["mass_kg"] == pytest.approx(m, rel=1e-6)  # float32 points
        assert sorted(b["diagonal_inertia"]) == pytest.approx(sorted([ix, iyz, iyz]), rel=1e-6)
        assert b["center_of_mass"] == pytest.approx([0.2, 0, 0], abs=1e-7)
        api = UsdPhysics.MassAPI(stage.GetPrimAtPath(b["path"]))
        assert api.GetMassAttr().Get() == pytest.approx(m, rel=1e-6)
    tip = by_name["tip"]
    assert tip["default_body"]
    r = 0.03
    assert tip["mass_kg"] == pytest.approx(500.0 * 4 / 3 * math.pi * r**3, rel=1e-9)
    assert any("tip: no bound geometry" in w for w in report.warnings)


def test_kilograms_and_metres_per_unit(tmp_path, sources):
    """A centimetre stage: the same water density gives kg from cm³ (1 g per cm³)."""
    out = tmp_path / "out.usda"
    report = export_physics(sources["human20"], out)
    assert report.meters_per_unit == 0.01
    stage = Usd.Stage.Open(str(out))
    for b in report.bodies:
        for piece in b["pieces"]:
            assert piece["method"] in ("closed", "convexHull")
        mass = UsdPhysics.MassAPI(stage.GetPrimAtPath(b["path"])).GetMassAttr().Get()
        assert mass == pytest.approx(b["mass_kg"], rel=1e-6)  # kilogramsPerUnit 1
    # a closed part: its mass is its volume in cm³ times 1 g/cm³
    closed = [(b, p) for b in report.bodies for p in b["pieces"] if p["method"] == "closed"]
    assert closed
    b, piece = closed[0]
    src = Usd.Stage.Open(str(sources["human20"]))
    mesh = UsdGeom.Mesh(src.GetPrimAtPath(piece["piece"]))
    pts = np.asarray(mesh.GetPointsAttr().Get(), dtype=np.float64)
    from usd_artbody.model.faceset import fan_triangles

    tri = fan_triangles(mesh.GetFaceVertexCountsAttr().Get(), mesh.GetFaceVertexIndicesAttr().Get())
    tm = trimesh.Trimesh(pts, tri, process=True)
    if len(b["pieces"]) == 1:
        assert b["mass_kg"] == pytest.approx(abs(tm.volume) * 1e-3, rel=1e-6)
    assert 40 < report.total_mass < 200  # a human of water


def test_closed_mesh_integrals_match_trimesh_and_analytic():
    rng = np.random.default_rng(3)
    box = trimesh.creation.box(extents=(0.3, 0.5, 0.7))
    box.apply_transform(trimesh.transformations.random_rotation_matrix(rng.random(3)))
    box.apply_translation((1, -2, 0.5))
    got = mp.closed_mesh_properties(box.vertices, box.faces, density=2.0)
    ref = box.copy()
    ref.density = 2.0
    assert got.mass == pytest.approx(ref.mass, rel=1e-10)
    np.testing.assert_allclose(got.center, ref.center_mass, atol=1e-12)
    np.testing.assert_allclose(got.inertia, ref.moment_inertia, atol=1e-12)
    d, q = got.principal()
    m = 2.0 * 0.3 * 0.5 * 0.7
    want = sorted(
        [m * (0.5**2 + 0.7**2) / 12, m * (0.3**2 + 0.7**2) / 12, m * (0.3**2 + 0.5**2) / 12]
    )
    assert sorted(d) == pytest.approx(want, rel=1e-9)
    r = quat_to_matrix(q)
    np.testing.assert_allclose(r @ np.diag(d) @ r.T, got.inertia, atol=1e-12)
    assert np.linalg.det(r) == pytest.approx(1.0)
    sphere = trimesh.creation.icosphere(subdivisions=5, radius=0.2)
    s = mp.closed_mesh_properties(sphere.vertices, sphere.faces)
    assert s.volume == pytest.approx(4 / 3 * math.pi * 0.2**3, rel=2e-3)
    np.testing.assert_allclose(np.diag(s.inertia), 0.4 * s.mass * 0.04, rtol=4e-3)
    # inside-out: the same solid
    flipped = mp.closed_mesh_properties(box.vertices, box.faces[:, ::-1], density=2.0)
    assert flipped.mass == pytest.approx(got.mass)


def test_open_pieces_fall_back_to_the_convex_hull():
    box = trimesh.creation.box(extents=(1, 2, 3))
    res = mp.piece_properties(box.vertices, box.faces[:-1], 1.0)  # one triangle missing
    assert res.method == "convexHull"
    assert res.properties.volume == pytest.approx(6.0)
    split = trimesh.creation.box(extents=(1, 1, 1))
    v = split.vertices[split.faces].reshape(-1, 3)  # every triangle its own vertices
    res = mp.piece_properties(v, np.arange(len(v)).reshape(-1, 3), 1.0)
    assert res.method == "closed"  # welded back together
    flat = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], dtype=float)
    res = mp.piece_properties(flat, np.array([[0, 1, 2], [1, 3, 2]]), 1.0)
    assert res.method == "zeroVolume" and res.properties.mass == 0


def test_combine_uses_parallel_axes():
    a = mp.sphere_properties(0.1, 1000.0, np.array([1.0, 0, 0]))
    b = mp.sphere_properties(0.1, 1000.0, np.array([-1.0, 0, 0]))
    c = mp.combine([a, b])
    assert c.mass == pytest.approx(2 * a.mass)
    np.testing.assert_allclose(c.center, 0, atol=1e-15)
    i0 = 0.4 * a.mass * 0.01
    np.testing.assert_allclose(
        np.diag(c.inertia), [2 * i0, 2 * i0 + 2 * a.mass, 2 * i0 + 2 * a.mass]
    )


def test_report_lists_hull_fallbacks(sources, tmp_path):
    report = export_physics(sources["robotcop"], tmp_path / "out.usda")
    assert report.fallbacks
    assert all(
        any(f in w and "convex hull" in w for w in report.warnings) for f in report.fallbacks
    )


def _body_with(tmp_path: Path, **joint) -> Path:
    stage = Usd.Stage.CreateInMemory()
    body = Body.create(stage, "B", up_axis="Z")
    if joint:
        body.add_joint(None, "j", **joint)
    path = tmp_path / "b.usda"
    stage.GetRootLayer().Export(str(path))
    return path


def test_body_with_no_joints_is_refused(tmp_path):
    with pytest.raises(PhysicsExportError, match=r"b\.usda: /B: the body has no joints"):
        export_physics(_body_with(tmp_path), tmp_path / "out.usda")
    assert not (tmp_path / "out.usda").exists()


@pytest.mark.parametrize("lim", [([-180.0], [90.0]), ([-90.0], [190.0])])
def test_limits_at_180_degrees_are_refused(tmp_path, lim):
    src = _body_with(tmp_path, joint_type="revolute", axis="Z", limits=lim)
    with pytest.raises(PhysicsExportError, match=r"b\.usda: /B/j: rotZ limits .* ±180°"):
        export_physics(src, tmp_path / "out.usda")
    assert not (tmp_path / "out.usda").exists()


def test_full_turn_limits_become_free_with_a_warning(tmp_path):
    src = _body_with(tmp_path, joint_type="revolute", axis="Z", limits=([-180.0], [180.0]))
    report = export_physics(src, tmp_path / "out.usda")
    assert any("full turn" in w for w in report.warnings)
    (desc,) = _parse(tmp_path / "out.usda")[UsdPhysics.ObjectType.RevoluteJoint].values()
    assert math.isinf(desc.limit.lower) or not desc.limit.enabled


def test_zero_volume_piece_is_no_collider_and_said(tmp_path):
    stage = Usd.Stage.CreateInMemory()
    body = Body.create(stage, "B", up_axis="Z")
    j = body.add_joint(None, "j", joint_type="revolute", axis="Z")
    quad = UsdGeom.Mesh.Define(stage, j.path.AppendChild("card"))
    quad.CreatePointsAttr([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)])
    quad.CreateFaceVertexCountsAttr([4])
    quad.CreateFaceVertexIndicesAttr([0, 1, 2, 3])
    src = tmp_path / "card.usda"
    stage.GetRootLayer().Export(str(src))
    report = export_physics(src, tmp_path / "out.usda")
    assert any("card: encloses no volume" in w for w in report.warnings)
    assert report.bodies[0]["default_body"]
    out = Usd.Stage.Open(str(tmp_path / "out.usda"))
    assert not out.GetPrimAtPath("/B/j/card").HasAPI(UsdPhysics.CollisionAPI)
    assert validate(out) == []


def test_bad_options_are_one_line_errors(sources, tmp_path):
    with pytest.raises(ArtBodyError, match="--collision 'hull'"):
        export_physics(sources["zoo"], tmp_path / "o.usda", PhysicsOptions(collision="hull"))
    with pytest.raises(ArtBodyError, match="--density -1"):
        export_physics(sources["zoo"], tmp_path / "o.usda", PhysicsOptions(density=-1))


def test_collision_approximation_and_drives(sources, tmp_path):
    out = tmp_path / "out.usda"
    export_physics(
        sources["zoo"], out, PhysicsOptions(collision="convexDecomposition", drives=True)
    )
    stage = Usd.Stage.Open(str(out))
    mesh = stage.GetPrimAtPath("/Zoo/root/skin")
    assert UsdPhysics.MeshCollisionAPI(mesh).GetApproximationAttr().Get() == "convexDecomposition"
    joint = stage.GetPrimAtPath("/Zoo/root/PhysicsJoint")
    drive = UsdPhysics.DriveAPI(joint, "angular")
    assert drive and drive.GetTargetPositionAttr().Get() == pytest.approx(0.0)


def test_export_physics_command(sources, tmp_path):
    import usd_artbody.commands.physics_commands  # noqa: F401  (registers export-physics)
    from usd_artbody.commands import Editor

    stage = Usd.Stage.Open(str(sources["zoo"]))
    before = stage.GetRootLayer().ExportToString()
    out = tmp_path / "cmd.usda"
    r = Editor(stage).run(
        "export-physics",
        output=str(out),
        density=1000.0,
        collision="convexHull",
        stacked_joints=True,
        drives=False,
    )
    assert r.data["total_mass_kg"] == pytest.approx(
        7 * 4.0 + 1000 * 4 / 3 * math.pi * 0.03**3, rel=1e-6
    )
    assert len(_parse(out)[UsdPhysics.ObjectType.RevoluteJoint]) > 2
    assert stage.GetRootLayer().ExportToString() == before  # the body's stage is untouched


@pytest.mark.parametrize(("name", "mpu"), [("human20", 0.01), ("robotcop", 0.001), ("zoo", 1.0)])
def test_consumer_tuning_in_stage_units(sources, tmp_path, name, mpu):
    """armature (kg·m² for rotational joints, kg for slides), Newton's limit stiffness and the
    MuJoCo limit time constant land on every moving joint prim, in the stage's units; validators
    stay quiet; without the options nothing of them is written."""
    out = tmp_path / "tuned.usda"
    opts = PhysicsOptions(
        stacked_joints=True, armature=2e-3, limit_time_constant=0.004, limit_stiffness=500.0
    )
    report = export_physics(sources[name], out, opts).to_dict()
    assert report["meters_per_unit"] == pytest.approx(mpu)
    stage = Usd.Stage.Open(str(out))
    moving = [j for j in report["joints"] if j["dofs"]]
    assert moving
    for j in moving:
        prim = stage.GetPrimAtPath(j["path"])
        rot = j["dofs"][0]["physics"].startswith("rot")
        want = 2e-3 / (mpu * mpu) if rot else 2e-3
        assert prim.GetAttribute("newton:armature").Get() == pytest.approx(want, rel=1e-6)
        # effort per degree for angular DOFs (the Newton schema's unit)
        ks = 500.0 / (mpu * mpu) * math.pi / 180 if rot else 500.0
        assert prim.GetAttribute("newton:limitStiffness").Get() == pytest.approx(ks, rel=1e-6)
        assert list(prim.GetAttribute("mjc:solreflimit").Get()) == [0.004, 1.0]
        # usd-core does not know these schemas: read the authored apiSchemas list op
        authored = prim.GetMetadata("apiSchemas").GetAddedOrExplicitItems()
        assert {"NewtonJointAPI", "MjcJointAPI"} <= set(authored)
    assert [str(i) for i in validate(stage)] == []
    plain = tmp_path / "plain.usda"
    export_physics(sources[name], plain, PhysicsOptions(stacked_joints=True))
    text = plain.read_text(encoding="utf-8")
    assert "newton:armature" not in text and "mjc:" not in text
    with pytest.raises(ArtBodyError, match="armature -1"):
        export_physics(sources[name], tmp_path / "o.usda", PhysicsOptions(armature=-1))
