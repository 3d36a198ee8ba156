"""BVH: the reader against bvhio, bodies made from BVH files (FK identical to the file), the
fairmotion frame-100 check through a stage on disk, BVH -> stage -> BVH round trips, the
``motion`` retarget onto human20 (with undo), ``export-bvh``, and one-error fixtures.

Frame numbering: BVH frame k (counting motion lines from 0, as fairmotion and bvhio do) is
time code k; the issue's "frame 100" is fairmotion's ``get_pose_by_frame(100)``, time code 100.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from pxr import Sdf, Usd

from tests.helpers import DATA, run_cli
from usd_artbody.animation.bvh_motion import (
    apply_motion,
    body_from_bvh,
    bvh_from_body,
    load_name_map,
)
from usd_artbody.commands import Editor
from usd_artbody.errors import InputError, ModelError
from usd_artbody.formats.bvh import dumps_bvh, load_bvh, parse_bvh
from usd_artbody.kinematics.rig import Rig, read_local
from usd_artbody.kinematics.rotations import matrix_to_quat, quat_conj, quat_mul, quat_rotate
from usd_artbody.model.body import Body
from usd_artbody.model.body_build import build_body
from usd_artbody.model.skeleton_spec import load_template
from usd_artbody.stage.validation import validate

BVH = DATA / "bvh"
SINUSOIDAL = BVH / "fairmotion_sinusoidal.bvh"
BVHIO = BVH / "bvhio_example.bvh"
FEATURES = BVH / "features.bvh"  # odd channel orders, a non-root joint with positions, CRLF
MINIMAL = BVH / "minimal.bvh"

HUMAN_MAP = {
    "Hips": "pelvis",
    "Chest": "chest",
    "Head": "head",
    "LeftCollar": "l_clavicle",
    "LeftUpArm": "l_shoulder",
    "LeftLowArm": "l_elbow",
    "LeftHand": "l_wrist",
    "RightCollar": "r_clavicle",
    "RightUpArm": "r_shoulder",
    "RightLowArm": "r_elbow",
    "RightHand": "r_wrist",
    "LeftUpLeg": "l_hip",
    "LeftLowLeg": "l_knee",
    "LeftFoot": "l_ankle",
    "RightUpLeg": "r_hip",
    "RightLowLeg": "r_knee",
    "RightFoot": "r_ankle",
}


def _bvhio():
    return pytest.importorskip("bvhio", reason="bvhio is the reference reader: pip install bvhio")


def _stage_fk(body: Body, time: float) -> tuple[np.ndarray, np.ndarray, Rig]:
    """Body-space joint matrices at *time*, read back from the stage's xformOps."""
    rig = Rig.from_body(body, time)
    q, t = read_local(body, rig, time)
    return rig.world_matrices(q, t, space="body"), rig.rest_body_space()[0], rig


def _new_from(path: Path, tmp_path: Path) -> tuple[Usd.Stage, Body]:
    out = tmp_path / (path.stem + ".usda")
    r = run_cli("new", out, "--from", path)
    assert r.code == 0, r
    stage = Usd.Stage.Open(str(out))
    assert validate(stage) == []
    return stage, Body.find(stage)


def _same_rotation(a: np.ndarray, b: np.ndarray, atol: float) -> None:
    """Unit quaternions equal up to sign, component by component within *atol*."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    sign = np.where(np.sum(a * b, axis=-1, keepdims=True) < 0, -1.0, 1.0)
    np.testing.assert_allclose(a * sign, b, atol=atol)


# -- the reader --------------------------------------------------------------------------------
@pytest.mark.parametrize("path", [BVHIO, SINUSOIDAL, FEATURES], ids=lambda p: p.stem)
def test_parse_agrees_with_bvhio(path: Path) -> None:
    bvhio = _bvhio()
    ours = load_bvh(path)
    ref = bvhio.readAsBvh(str(path))
    layout = [j for j, _, _ in ref.Root.layout()]
    assert [j.Name for j in layout] == ours.names
    assert ref.FrameCount == ours.frame_count
    assert ref.FrameTime == pytest.approx(ours.frame_time, abs=1e-12)
    lq, lt = ours.local_transforms()
    for i, (rj, oj) in enumerate(zip(layout, ours.joints, strict=True)):
        assert list(rj.Channels) == list(oj.channels)
        np.testing.assert_allclose(list(rj.Offset), oj.offset, atol=1e-6)
        if oj.end_site is not None:
            np.testing.assert_allclose(list(rj.EndSite), oj.end_site, atol=1e-6)
        for f, key in enumerate(rj.Keyframes):
            np.testing.assert_allclose(list(key.Position), lt[f, i], atol=1e-4)
            r = key.Rotation
            _same_rotation(np.array([r.w, r.x, r.y, r.z]), lq[f, i], 1e-6)  # glm: float32
    # The raw numbers: bvhio keeps no table, so compare ours with the file's own text.
    text = path.read_text().splitlines()
    first = next(k for k, line in enumerate(text) if line.strip().startswith("Frame Time")) + 1
    rows = np.array([[float(v) for v in line.split()] for line in text[first:] if line.strip()])
    np.testing.assert_array_equal(ours.motion, rows)
    assert ours.motion.shape == (ref.FrameCount, ours.channel_count)


def test_bvhio_example_layout() -> None:
    b = load_bvh(BVHIO)
    assert len(b.joints) == 18 and b.frame_count == 2 and b.channel_count == 57
    assert b.frame_time == pytest.approx(0.033333)
    assert b.joints[0].channels[:3] == ("Xposition", "Yposition", "Zposition")
    assert b.joints[0].rotation_order == "YXZ"  # Zrotation Xrotation Yrotation, reversed
    np.testing.assert_array_equal(b.joints[b.index("Head")].end_site, [0, 3.87, 0])
    assert b.channel("LeftLowArm", "Xrotation")[1] == pytest.approx(-81.86)
    assert [b.joints[k].name for k in b.children(0)] == ["Chest", "LeftUpLeg", "RightUpLeg"]


def test_fk_of_the_reader_matches_bvhio(tmp_path: Path) -> None:
    bvhio = _bvhio()
    for path in (BVHIO, SINUSOIDAL, FEATURES):
        b = load_bvh(path)
        _, wp = b.world_transforms()
        root = bvhio.readAsHierarchy(str(path))
        for f in range(0, b.frame_count, max(1, b.frame_count // 7)):
            root.loadPose(f)
            ref = np.array([list(j.PositionWorld) for j, _, _ in root.layout()])
            np.testing.assert_allclose(wp[f], ref, atol=1e-3)


def test_features_several_roots_and_writer_round_trip() -> None:
    text = (
        "hierarchy\nROOT a {\n offset 1 2 3\n channels 3 Yrotation Xrotation Zrotation\n"
        " End Site { OFFSET 0 1 0 }\n}\nROOT b\n{\n OFFSET 4 5 6\n CHANNELS 0\n}\n"
        "MOTION\nFrames: 2\nFrame Time: 0.5\n10 20 30\n-1 -2 -3\n"
    )
    b = parse_bvh(text, "two_roots.bvh")
    assert b.names == ["a", "b"] and list(b.parents) == [-1, -1]
    assert b.joints[0].rotation_order == "ZXY"
    np.testing.assert_array_equal(b.motion, [[10, 20, 30], [-1, -2, -3]])
    again = parse_bvh(dumps_bvh(b), "again.bvh")
    assert again.names == b.names and again.frame_time == 0.5
    np.testing.assert_array_equal(again.motion, b.motion)
    np.testing.assert_array_equal(again.joints[1].offset, [4, 5, 6])
    np.testing.assert_array_equal(again.joints[0].end_site, [0, 1, 0])


# -- the body a BVH file makes -----------------------------------------------------------------
def test_sinusoidal_frame_100_through_the_stage(tmp_path: Path) -> None:
    """fairmotion's check: frame 100, joint child2 at (-8, 11, 5), read back from disk."""
    stage, body = _new_from(SINUSOIDAL, tmp_path)
    assert stage.GetTimeCodesPerSecond() == pytest.approx(60.0)
    assert stage.GetFramesPerSecond() == pytest.approx(60.0)
    assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (0.0, 119.0)
    assert [j.joint_type for j in body.joints()] == ["free", "ball", "ball", "ball"]
    world, _, rig = _stage_fk(body, 100.0)
    pos = world[:, :3, 3]
    np.testing.assert_allclose(pos[rig.index("base")], (-3, 6, 5), atol=1e-5)
    np.testing.assert_allclose(pos[rig.index("child2")], (-8, 11, 5), atol=1e-5)
    # child2 turns by its Xrotation: -80 on line 100 counted from 0, -79 on the next. Only
    # time code k = frame k (0-based) puts child3 where line 100's -80 degrees does.
    for t, angle in ((100.0, -80.0), (101.0, -79.0), (0.0, -90.0), (119.0, -61.0)):
        world, _, rig = _stage_fk(body, t)
        a = math.radians(angle)
        want = (-8.0, 11.0 + 3.0 * math.cos(a), 5.0 + 3.0 * math.sin(a))
        np.testing.assert_allclose(world[rig.index("child3"), :3, 3], want, atol=1e-5)
    assert load_bvh(SINUSOIDAL).channel("child2", "Xrotation")[100] == -80.0


@pytest.mark.parametrize("path", [BVHIO, SINUSOIDAL, FEATURES], ids=lambda p: p.stem)
def test_stage_fk_is_the_files_fk_every_frame(path: Path, tmp_path: Path) -> None:
    _stage, body = _new_from(path, tmp_path)  # the stage must outlive its prims
    b = load_bvh(path)
    wq, wp = b.world_transforms()
    names = [j.name for j in body.joints()]
    assert len(names) == len(b.joints)
    for f in range(b.frame_count):
        world, rest_q, _ = _stage_fk(body, float(f))
        np.testing.assert_allclose(world[:, :3, 3], wp[f], atol=1e-4)
        # World orientation relative to the joint frame's rest = the BVH world rotation.
        g = matrix_to_quat(world[:, :3, :3])
        _same_rotation(quat_mul(g, quat_conj(rest_q)), wq[f], 1e-6)  # quatf on the stage
    # Links: +X toward the End Site for leaves that have one.
    rig = Rig.from_body(body)
    rq, rp = rig.rest_body_space()
    for i, j in enumerate(b.joints):
        if j.end_site is not None and not b.children(i):
            end = rp[i] + rig.link_lengths[i] * quat_rotate(rq[i], np.array([1.0, 0.0, 0.0]))
            np.testing.assert_allclose(end, b.rest_positions()[i] + j.end_site, atol=1e-5)


def test_features_names_types_orders(tmp_path: Path) -> None:
    _, body = _new_from(FEATURES, tmp_path)
    joints = body.joints()
    assert [j.name for j in joints] == ["mixamorig_Hips", "Spine", "Head", "Arm", "Hand", "Leg"]
    # The root and the joint with position channels are free; the rest ball.
    assert [j.joint_type for j in joints] == ["free", "ball", "ball", "free", "ball", "ball"]
    assert [j.rotation_order for j in joints] == ["ZYX", "ZYX", "XZY", "XYZ", "YXZ", "ZXY"]
    assert body.name == "features"  # the file stem, spelt as in the file name


# -- round trips -------------------------------------------------------------------------------
@pytest.mark.parametrize("path", [BVHIO, SINUSOIDAL, FEATURES], ids=lambda p: p.stem)
def test_round_trip_bvh_stage_bvh_keeps_every_channel(path: Path, tmp_path: Path) -> None:
    stage, _ = _new_from(path, tmp_path)
    out = tmp_path / "out.bvh"
    r = run_cli("export-bvh", stage.GetRootLayer().realPath, "-o", out)
    assert r.code == 0, r
    assert f"{len(load_bvh(path).joints)} joints" in r.out
    src, back = load_bvh(path), load_bvh(out)
    assert back.frame_count == src.frame_count
    assert back.frame_time == pytest.approx(src.frame_time, rel=1e-9)
    assert len(back.joints) == len(src.joints)
    worst = 0.0
    for a, b in zip(src.joints, back.joints, strict=True):
        assert b.parent == a.parent
        np.testing.assert_allclose(b.offset, a.offset, atol=1e-4)
        if a.end_site is not None:
            np.testing.assert_allclose(b.end_site, a.end_site, atol=1e-4)
        assert sorted(b.channels) == sorted(a.channels)
        rot = [c for c in a.channels if c.endswith("rotation")]
        assert [c for c in b.channels if c.endswith("rotation")] == rot  # same order
        for c in a.channels:
            d = np.abs(src.channel(a.name, c) - back.channel(b.name, c))
            worst = max(worst, float(d.max()))
    assert worst < 1e-4, worst
    if path != FEATURES:  # standard layouts come back column for column
        np.testing.assert_allclose(back.motion, src.motion, atol=1e-4)


def test_export_a_keyed_human20_and_read_it_back(human_stage: Path, tmp_path: Path) -> None:
    """A body that never was BVH (revolute, universal joints): its FK survives export and
    re-import as a body."""
    keyed = tmp_path / "keyed.usda"
    assert run_cli("key", human_stage, "l_elbow", "-60", "--time", "0", "-o", keyed).code == 0
    for args in (
        ("l_elbow", "-10", "--time", "4"),
        ("l_wrist", "20", "10", "--time", "4"),
        ("r_hip", "10", "-40", "5", "--time", "2"),
        ("pelvis", "0.1", "0", "0.2", "0", "30", "0", "--time", "4"),
    ):
        assert run_cli("key", keyed, *args, "--in-place", "--no-backup").code == 0
    out = tmp_path / "exported.bvh"
    r = run_cli("export-bvh", keyed, "-o", out)
    assert r.code == 0, r
    b = load_bvh(out)
    assert b.frame_count == 5 and b.frame_time == pytest.approx(1 / 24)
    assert b.joints[0].channels[:3] == ("Xposition", "Yposition", "Zposition")
    keyed_stage = Usd.Stage.Open(str(keyed))
    assert validate(keyed_stage) == []
    src = Body.find(keyed_stage)
    stage2, body2 = _new_from(out, tmp_path)
    assert stage2.GetDefaultPrim().GetName() == "exported"  # the stem's own spelling
    for t in range(5):
        w1, _, _ = _stage_fk(src, float(t))
        w2, _, _ = _stage_fk(body2, float(t))
        np.testing.assert_allclose(w2[:, :3, 3], w1[:, :3, 3], atol=1e-5)


def test_body_from_bvh_api_and_no_motion_export(tmp_path: Path) -> None:
    stage = Usd.Stage.Open(Sdf.Layer.CreateAnonymous(".usda"))
    body = body_from_bvh(stage, MINIMAL, "Arm", start=10.0, meters_per_unit=0.01)
    assert body.name == "Arm" and stage.GetTimeCodesPerSecond() == pytest.approx(25.0)
    assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (10.0, 11.0)
    world, _, rig = _stage_fk(body, 11.0)
    a = math.radians(20.0)
    np.testing.assert_allclose(world[rig.index("arm"), :3, 3], (1, 1, 0), atol=1e-6)
    end = world[rig.index("arm")] @ np.array([rig.link_lengths[1], 0, 0, 1])
    np.testing.assert_allclose(end[:3], (1 + math.cos(a), 1 + math.sin(a), 0), atol=1e-5)
    assert rig.types == ["free", "ball"] and rig.link_lengths[1] == pytest.approx(1.0)
    assert validate(stage) == []
    # A body without animation exports one frame of its default pose.
    still = Usd.Stage.Open(Sdf.Layer.CreateAnonymous(".usda"))
    b = bvh_from_body(build_body(still, load_template("human20")))
    assert b.frame_count == 1 and len(b.joints) == 20
    np.testing.assert_allclose(b.motion[0, :3], (0, 1, 0), atol=1e-6)
    np.testing.assert_allclose(b.motion[0, 3:], 0, atol=1e-4)


# -- retargeting -------------------------------------------------------------------------------
def _world_delta(body: Body, time: float) -> tuple[np.ndarray, np.ndarray, Rig]:
    world, rest_q, rig = _stage_fk(body, time)
    return quat_mul(matrix_to_quat(world[:, :3, :3]), quat_conj(rest_q)), world[:, :3, 3], rig


def test_motion_cli_onto_human20_with_a_name_map(human_stage: Path, tmp_path: Path) -> None:
    names = tmp_path / "names.json"
    names.write_text(json.dumps(HUMAN_MAP))
    out = tmp_path / "moving.usda"
    r = run_cli("motion", human_stage, BVHIO, "--map", names, "-o", out)
    assert r.code == 0, r
    assert "2 frame(s)" in r.out and "17 joint(s)" in r.out
    stage = Usd.Stage.Open(str(out))
    assert validate(stage) == []
    assert stage.GetTimeCodesPerSecond() == pytest.approx(1 / 0.033333)
    assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (0.0, 1.0)
    body = Body.find(stage)
    src = load_bvh(BVHIO)
    wq, wp = src.world_transforms()
    scale = 0.98 / 35.71  # hip heights: pelvis above the toes / Hips above LeftFoot
    checked = 0
    for f in range(2):
        delta, pos, rig = _world_delta(body, float(f))
        np.testing.assert_allclose(pos[rig.index("pelvis")], scale * wp[f, 0], atol=1e-6)
        for bname, jname in HUMAN_MAP.items():
            j = body.joint(jname)
            v = j.dof_values(f)
            lo, hi = j.limits
            if lo.size == 0:
                inside = True
            else:  # limits hold; joints that reached one cannot follow the source exactly
                assert np.all(v >= lo - 1e-4) and np.all(v <= hi + 1e-4)
                inside = bool(np.all((v > lo + 1e-3) & (v < hi - 1e-3)))
            if j.joint_type in ("ball", "free") and inside:
                _same_rotation(delta[rig.index(jname)], wq[f, src.index(bname)], 1e-6)
                checked += 1
    assert checked == 10  # pelvis, head, hips (and the clavicles at frame 0): not clamped


def test_motion_transfers_world_rotations_exactly_without_limits(tmp_path: Path) -> None:
    spec = load_template("human20")
    for j in spec.joints:
        j.limits = None
    stage = Usd.Stage.Open(Sdf.Layer.CreateAnonymous(".usda"))
    body = build_body(stage, spec)
    res = apply_motion(body, BVHIO, HUMAN_MAP)
    assert res.clamped == 0 and res.frames == 2 and len(res.pairs) == 17
    assert res.scale == pytest.approx(0.98 / 35.71)
    assert res.unmatched == ["Neck"]
    src = load_bvh(BVHIO)
    wq, _ = src.world_transforms()
    for f in range(2):
        delta, _, rig = _world_delta(body, float(f))
        for bname, jname in HUMAN_MAP.items():
            k = rig.index(jname)
            if rig.types[k] in ("ball", "free"):
                _same_rotation(delta[k], wq[f, src.index(bname)], 1e-6)
        # spine is unmapped: it stays at rest relative to the pelvis.
        i, p = rig.index("spine"), rig.index("pelvis")
        _same_rotation(delta[i], delta[p], 1e-6)
    assert validate(stage) == []


def test_motion_on_the_same_skeleton_is_the_bvh_body(tmp_path: Path) -> None:
    """Retargeting onto a skeleton of the same proportions changes nothing: scale 1, and
    the result is the body a BVH file makes with its motion."""
    from usd_artbody.formats.skeleton_sources import skeleton_spec_of

    made = Usd.Stage.Open(Sdf.Layer.CreateAnonymous(".usda"))
    ref = body_from_bvh(made, BVHIO)
    bare = Usd.Stage.Open(Sdf.Layer.CreateAnonymous(".usda"))
    body = build_body(bare, skeleton_spec_of(str(BVHIO)))
    res = apply_motion(bare, BVHIO, start=0.0)
    assert res.scale == pytest.approx(1.0) and len(res.pairs) == 18
    for f in range(2):
        w1, _, _ = _stage_fk(ref, float(f))
        w2, _, _ = _stage_fk(body, float(f))
        np.testing.assert_allclose(w2, w1, atol=1e-5)
    assert validate(made) == [] and validate(bare) == []


def test_motion_on_a_z_up_stage_and_start_time(tmp_path: Path) -> None:
    spec = load_template("human20")
    for j in spec.joints:
        j.limits = None
    # The same human lying in Z-up: positions (x, y, z) -> (x, -z, y).
    spec.up_axis = "Z"
    spec.forward = (0.0, -1.0, 0.0)
    for j in spec.joints:
        x, y, z = j.position
        j.position = (x, -z, y)
        if j.tail is not None:
            x, y, z = j.tail
            j.tail = (x, -z, y)
    stage = Usd.Stage.Open(Sdf.Layer.CreateAnonymous(".usda"))
    body = build_body(stage, spec)
    res = apply_motion(body, BVHIO, HUMAN_MAP, start=5.0, scale=0.5)
    assert res.scale == 0.5 and list(res.times) == [5.0, 6.0]
    assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (5.0, 6.0)
    src = load_bvh(BVHIO)
    wq, wp = src.world_transforms()
    conv = np.array([math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0, 0.0])  # Y-up -> Z-up
    _, pos, rig = _world_delta(body, 6.0)
    x, y, z = wp[1, 0]
    np.testing.assert_allclose(pos[rig.index("pelvis")], 0.5 * np.array([x, -z, y]), atol=1e-6)
    delta, _, _ = _world_delta(body, 6.0)
    k = rig.index("l_hip")
    want = quat_mul(quat_mul(conv, wq[1, src.index("LeftUpLeg")]), quat_conj(conv))
    _same_rotation(delta[k], want, 1e-6)
    assert validate(stage) == []


def test_motion_undo_restores_the_layer_text(human_stage: Path, tmp_path: Path) -> None:
    names = tmp_path / "names.json"
    names.write_text(json.dumps(HUMAN_MAP))
    stage = Usd.Stage.Open(str(human_stage))
    ed = Editor(stage)
    before = ed.layer.ExportToString()
    result = ed.run("motion", bvh=str(BVHIO), map=str(names))
    after = ed.layer.ExportToString()
    assert after != before and result.data["frames"] == 2 and result.data["clamped"] > 0
    assert "artbody:keys:times" in after and "timeCodesPerSecond = 30.0003" in after
    ed.undo()
    assert ed.layer.ExportToString() == before
    ed.redo()
    assert ed.layer.ExportToString() == after
    assert validate(stage) == []


def test_new_body_from_bvh_undo(tmp_path: Path) -> None:
    stage = Usd.Stage.Open(Sdf.Layer.CreateAnonymous(".usda"))
    ed = Editor(stage)
    before = ed.layer.ExportToString()
    r = ed.run("new-body", from_file=str(SINUSOIDAL), name="Wave")
    assert r.data == {"body": "/Wave", "joints": 4}
    assert stage.GetEndTimeCode() == 119.0
    assert validate(stage) == []
    ed.undo()
    assert ed.layer.ExportToString() == before


def test_motion_errors(human_stage: Path, tmp_path: Path) -> None:
    stage = Usd.Stage.Open(str(human_stage))
    ed = Editor(stage)
    with pytest.raises(ModelError, match=r"no joint of .* matches"):
        ed.run("motion", bvh=str(BVHIO))
    with pytest.raises(ModelError, match="'Tail'"):
        apply_motion(stage, BVHIO, {"Tail": "pelvis"})
    with pytest.raises(ModelError, match="'wing'"):
        apply_motion(stage, BVHIO, {"Hips": "wing"})
    with pytest.raises(ModelError, match="several"):
        apply_motion(stage, BVHIO, {"Hips": "pelvis", "Chest": "pelvis"})
    bad = tmp_path / "bad.json"
    bad.write_text('{"Hips": "pelvis",\n "Chest" "chest"}')
    with pytest.raises(InputError) as e:
        load_name_map(bad)
    assert str(bad) in str(e.value) and "line 2" in str(e.value)
    bad.write_text('["Hips"]')
    with pytest.raises(InputError, match="one JSON object"):
        load_name_map(bad)
    r = run_cli("motion", human_stage, BVH / "errors" / "too_few_numbers.bvh", "-o", tmp_path / "x")
    assert r.code == 1 and "too_few_numbers.bvh:line 20" in r.err
    assert not (tmp_path / "x").exists()


# -- bad input ---------------------------------------------------------------------------------
ERRORS = [
    ("unclosed_brace.bvh", 3, "unbalanced braces"),
    ("extra_brace.bvh", 16, "unbalanced braces: an unexpected '}'"),
    ("unknown_keyword.bvh", 8, "unknown keyword 'OFSET'"),
    ("channel_count.bvh", 9, "CHANNELS says 3 but lists 2"),
    ("unknown_channel.bvh", 9, "unknown channel 'Wrotation'"),
    ("bad_offset.bvh", 8, "OFFSET needs 3 numbers, got 2"),
    ("too_few_numbers.bvh", 20, "frame 1 has 8 number(s), expected 9 (too few)"),
    ("too_many_numbers.bvh", 19, "frame 0 has 10 number(s), expected 9 (too many)"),
    ("not_a_number.bvh", 20, "'2O' is not a number"),
    ("nan_value.bvh", 20, "'nan' is not a finite number"),
    ("missing_motion.bvh", 15, "missing MOTION"),
    ("frame_count.bvh", 20, "'Frames: 3' but only 2 frame line(s)"),
    ("extra_frame.bvh", 21, "'Frames: 2' but there are 3 frame lines"),
    ("bad_frame_time.bvh", 18, "'Frame Time:' needs a number > 0"),
    ("duplicate_name.bvh", 6, "duplicate joint name 'root'"),
    ("not_bvh.bvh", 1, "expected HIERARCHY"),
]


@pytest.mark.parametrize(("name", "line", "text"), ERRORS, ids=[e[0] for e in ERRORS])
def test_bad_input_names_file_and_line(name: str, line: int, text: str) -> None:
    path = BVH / "errors" / name
    with pytest.raises(InputError) as e:
        load_bvh(path)
    msg = str(e.value)
    assert msg.startswith(f"{path}:line {line}: "), msg
    assert text in msg
    assert e.value.location == f"line {line}"


def test_every_error_fixture_is_tested() -> None:
    assert sorted(p.name for p in (BVH / "errors").glob("*.bvh")) == sorted(e[0] for e in ERRORS)


def test_cli_new_from_bad_bvh_says_where(tmp_path: Path) -> None:
    out = tmp_path / "x.usda"
    r = run_cli("new", out, "--from", BVH / "errors" / "channel_count.bvh")
    assert r.code == 1
    assert "channel_count.bvh:line 9: arm: CHANNELS says 3 but lists 2" in r.err
    assert not out.exists()
    r = run_cli("new", out, "--from", tmp_path / "missing.bvh")
    assert r.code == 1 and "missing.bvh" in r.err


def test_big_motion_parses_vectorised(tmp_path: Path) -> None:
    """3000 frames x 40 joints: the motion block is one numpy conversion."""
    import time

    rng = np.random.default_rng(1)
    b = parse_bvh(MINIMAL.read_text(), "m.bvh")
    joints = [b.joints[0]] + [
        type(b.joints[1])(f"j{i}", i - 1, rng.normal(size=3), b.joints[1].channels)
        for i in range(1, 40)
    ]
    big = type(b)(joints, 1 / 30, rng.uniform(-170, 170, size=(3000, 6 + 3 * 39)))
    path = tmp_path / "big.bvh"
    path.write_text(dumps_bvh(big))
    t0 = time.perf_counter()
    back = load_bvh(path)
    elapsed = time.perf_counter() - t0
    np.testing.assert_allclose(back.motion, big.motion, atol=5e-7)
    assert elapsed < 2.0, elapsed


def test_new_from_bvh_takes_units_and_warns_on_an_absurd_figure(tmp_path: Path) -> None:
    """A centimetre BVH read at the default 1 m/unit is a 72 m figure: a warning naming the
    file; --meters-per-unit 0.01 makes the same numbers a 0.72 m stage, and the message says
    what was assumed."""
    src = BVH / "bvhio_example.bvh"
    r = run_cli("new", tmp_path / "a.usda", "--from", src)
    assert r.code == 0 and "read as Y up, 1 m/unit" in r.out, r
    assert f"warning: {src}: the skeleton is 72.3 m across" in r.err, r
    r = run_cli("new", tmp_path / "b.usda", "--from", src, "--meters-per-unit", "0.01")
    assert r.code == 0 and "read as Y up, 0.01 m/unit" in r.out and "warning" not in r.err, r
    stage = Usd.Stage.Open(str(tmp_path / "b.usda"))
    assert stage.GetMetadata("metersPerUnit") == 0.01
    stage_a = Usd.Stage.Open(str(tmp_path / "a.usda"))
    joints_a = Body.find(stage_a).joints()
    joints_b = Body.find(stage).joints()
    assert len(joints_a) == len(joints_b) == 18  # the same numbers, only the unit differs
