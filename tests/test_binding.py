"""Skin-skeleton binding: each pass of the paper's pipeline on fixtures with known answers,
and the written stage (pieces under joints, provenance, nothing lost)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from pxr import Usd, UsdGeom

from tests.helpers import human_rig, write_facesets
from usd_artbody.binding.bind import BindOptions, bind_facesets
from usd_artbody.binding.grouping import bone_in_box
from usd_artbody.binding.overlapping import overlapping_test
from usd_artbody.binding.preprocessing import SkeletonArray, face_centres_and_areas, skeleton_array
from usd_artbody.binding.segmentation import calibrate, element_boxes
from usd_artbody.binding.split import choose_bind_flag, split_paper
from usd_artbody.commands import Editor
from usd_artbody.errors import ArtBodyError
from usd_artbody.kinematics.rig import Rig
from usd_artbody.model.body_build import build_body
from usd_artbody.model.faceset import FaceSet
from usd_artbody.stage.validation import validate
from usd_artbody.templates.sample_data import _HUMAN_PARTS, _faceset, capsule, procedural_human


def _paper_fixture() -> list[FaceSet]:
    """The mannequin, built like the paper's example (fig. 9): the upper body sits above the
    hips, and a collar (shoulder yoke) lies over the clavicles."""
    parts = {name: [(p0, p1, r0, r1)] for name, p0, p1, r0, r1 in _HUMAN_PARTS}
    parts["upper_body"] = [((0, 121, 0), (0, 146, 0), 16.0, 18.0)]
    parts["hips"] = [((0, 88, 0), (0, 119, 0), 16.5, 15.5)]
    parts["collar"] = [((-20, 146, 0), (20, 146, 0), 5.0, 5.0)]
    # The right shoulder is modelled as one faceset with the upper arm it carries.
    parts["r_shoulder"] += parts.pop("r_upper_arm")
    return [
        _faceset(n, [capsule(*v) for v in vs], None, "paper fixture") for n, vs in parts.items()
    ]


def test_eq3_calibration_per_axis() -> None:
    skel = SkeletonArray(
        ["a", "b"],
        np.array([1, 2]),
        np.array([-1, 0]),
        np.array([[0.0, 0, 0], [0, 1, 0]]),
        np.array([[0, 1, 0], [1, 2, 1]]),
    )
    pts = np.array([[10.0, 20, 30], [14, 28, 34], [10, 28, 30]])
    fs = FaceSet("g", pts, [3], [0, 1, 2])
    from usd_artbody.binding.preprocessing import faceset_array

    cal = calibrate(skel, faceset_array([fs]), "axis")
    # scl_x = (14 - 10) / (1 - 0), scl_y = (28 - 20) / (2 - 0), scl_z = (34 - 30) / 1
    np.testing.assert_allclose(cal.scale, [4, 4, 4])
    np.testing.assert_allclose(cal.apply([[0, 0, 0], [1, 2, 1]]), [[10, 20, 30], [14, 28, 34]])


def test_overlapping_test_eq4() -> None:
    f_lo = np.array([[0.0, 0, 0], [5, 5, 5]])
    f_hi = np.array([[1.0, 1, 1], [6, 6, 6]])
    s_lo = np.array([[0.5, 0.5, 0.5], [1.0001, 0, 0], [5.9, -1, 5.9]])
    s_hi = np.array([[2.0, 2, 2], [2, 1, 1], [7, 5.0, 7]])
    t = overlapping_test(f_lo, f_hi, s_lo, s_hi)
    assert t.tolist() == [[1, 0, 0], [0, 0, 1]]


def test_bone_in_box_fraction() -> None:
    o = np.array([[0.0, 0, 0], [0, 0, 0], [5, 5, 5]])
    e = np.array([[2.0, 0, 0], [0, 0, 0], [6, 5, 5]])
    frac = bone_in_box(o, e, np.array([-1.0, -1, -1]), np.array([1.0, 1, 1]))
    np.testing.assert_allclose(frac, [0.5, 1.0, 0.0])


def test_papers_grouping_example() -> None:
    """3.3.2: the upper body crosses seven skeleton elements and keeps the two spine ones; the
    right-shoulder element crosses four facesets and keeps only the shoulder faceset."""
    rig = human_rig()
    result = bind_facesets(_paper_fixture(), skeleton_array(rig))
    overlap = next(p for p in result.table.history if p.name == "overlapping test")
    grouped = next(p for p in result.table.history if p.name == "grouping test")
    el = result.table.elements
    body = overlap.rows.index("upper_body")
    crossed = [el[j] for j in np.nonzero(overlap.table[body])[0]]
    assert len(crossed) == 7, crossed
    assert [el[j] for j in np.nonzero(grouped.table[body])[0]] == ["spine", "chest"]
    j = el.index("r_shoulder")
    rows = [overlap.rows[i] for i in np.nonzero(overlap.table[:, j])[0]]
    assert len(rows) == 4, rows
    assert [grouped.rows[i] for i in np.nonzero(grouped.table[:, j])[0]] == ["r_shoulder"]


def test_connection_cases_and_split_rows() -> None:
    rig = human_rig()
    arm = {"l_arm": ["l_upper_arm", "l_forearm", "l_hand"]}
    fs = procedural_human(merge=arm)
    result = bind_facesets(fs, skeleton_array(rig))
    i = [f.name for f in fs].index("l_arm")
    assert result.cases[i] == 3
    split = next(s for s in result.splits if s["faceset"] == "l_arm")
    assert [p["element"] for p in split["pieces"]] == ["l_shoulder", "l_elbow", "l_wrist"]
    final = result.table.history[-1]
    assert final.table[i].sum() == 0  # the original row is reset...
    assert [r for r in final.rows if r.startswith("l_arm:")] == [  # ...one row per piece added
        "l_arm:l_shoulder",
        "l_arm:l_elbow",
        "l_arm:l_wrist",
    ]
    # The arm is cut at the (calibrated) elbow and wrist: each face goes to the link whose
    # span along the arm holds its centre.
    skel = result.skeleton
    elbow_x = skel.origins[skel.names.index("l_elbow"), 0]
    wrist_x = skel.origins[skel.names.index("l_wrist"), 0]
    x = face_centres_and_areas(fs[i])[0][:, 0]
    owner = np.array(skel.names)[result.face_elements(i)]
    assert np.all(x[owner == "l_shoulder"] <= elbow_x + 1.0)
    assert np.all(
        (x[owner == "l_elbow"] >= elbow_x - 1.0) & (x[owner == "l_elbow"] <= wrist_x + 1.0)
    )
    assert np.all(x[owner == "l_wrist"] >= wrist_x - 1.0)
    counts = result.case_counts()
    assert counts["split"] >= 1 and counts["one-to-one"] + counts["many-to-one"] >= 10


def test_paper_mode_bind_flags() -> None:
    rig = human_rig()
    skel = skeleton_array(rig)
    n = skel.names
    arm = np.array([n.index("l_shoulder"), n.index("l_elbow"), n.index("l_wrist")])
    leg = np.array([n.index("l_hip"), n.index("l_knee")])
    both_legs = np.array([n.index("l_hip"), n.index("r_hip")])
    assert choose_bind_flag(skel, arm) == 10  # arm links along X: test X
    assert choose_bind_flag(skel, leg) == 20  # leg links along Y: test Y
    assert choose_bind_flag(skel, both_legs) == 21  # side by side along Y: then test X
    centres = np.array([[0.09, 0.7, 0], [-0.09, 0.7, 0], [0.09, 0.3, 0]])
    assert split_paper(centres, skel, both_legs, 21).tolist() == [0, 1, 0]
    assert split_paper(centres[:1], skel, leg, 20).tolist() == [0]
    assert split_paper(np.array([[0.09, 0.3, 0]]), skel, leg, 20).tolist() == [1]


def test_paper_mode_flag_11_tests_y_after_x() -> None:
    """Two fingers side by side: links along X (test X) overlapping on X, so flag 11 — the
    elements matched along X are told apart along Y (the paper's reverse test)."""
    from usd_artbody.model.skeleton_spec import JointSpec, SkeletonSpec

    spec = SkeletonSpec(
        "Hand",
        [
            JointSpec("palm", None, (-0.5, 0.5, 0), "ball", tail=(0, 0.5, 0)),
            JointSpec("upper", "palm", (0, 1, 0), "revolute", "Z", tail=(1, 1, 0)),
            JointSpec("lower", "palm", (0.2, 0, 0), "revolute", "Z", tail=(1, 0, 0)),
        ],
    )
    stage = Usd.Stage.CreateInMemory()  # kept alive while the body is read
    skel = skeleton_array(Rig.from_body(build_body(stage, spec)))
    fingers = np.array([skel.names.index("upper"), skel.names.index("lower")])
    assert choose_bind_flag(skel, fingers) == 11
    centres = np.array(
        [
            [0.5, 0.9, 0.0],  # inside both X intervals: Y says upper
            [0.5, 0.1, 0.0],  # Y says lower
            [0.5, 0.6, 0.0],  # between them, nearer upper (y = 1) than lower (y = 0)
            [0.1, 0.4, 0.0],  # only upper's X interval [0, 1] holds x = 0.1: upper, whatever Y
        ]
    )
    assert split_paper(centres, skel, fingers, 11).tolist() == [0, 1, 0, 0]
    # With flag 10 (X only) the first three are ties on X, so Y plays no part.
    assert split_paper(centres[3:], skel, fingers, 10).tolist() == [0]


@pytest.mark.parametrize("mode", ["general", "paper"])
def test_bind_writes_pieces_under_joints(tmp_path: Path, mode: str) -> None:
    stage = Usd.Stage.CreateNew(str(tmp_path / "bound.usda"))
    ed = Editor(stage)
    ed.run("new-body", template="human20")
    fs = procedural_human(merge={"l_arm": ["l_upper_arm", "l_forearm", "l_hand"]})
    geo = tmp_path / "human.usda"
    write_facesets(geo, fs)
    r = ed.run("bind", geometry=str(geo), mode=mode)
    assert r.data["cases"]["split"] >= 1
    stage.Save()
    stage = Usd.Stage.Open(str(tmp_path / "bound.usda"))
    assert validate(stage) == []
    # Nothing lost: every source face appears in exactly one bound prim.
    seen: dict[str, list[int]] = {}
    for prim in stage.Traverse():
        if "ArtSkinAPI" in prim.GetAppliedSchemas():
            src = prim.GetAttribute("artbody:sourceFaceset").Get()
            seen.setdefault(src, []).extend(prim.GetAttribute("artbody:sourceFaceIndices").Get())
            assert "ArtJointAPI" in prim.GetParent().GetAppliedSchemas(), prim.GetPath()
    for f in fs:
        assert sorted(seen[f.name]) == list(range(f.face_count)), f.name
    # World points at rest equal the source geometry (pieces live in joint frames): compare
    # every bound face's world centre with its source face's.
    cache = UsdGeom.XformCache()
    by_name = {f.name: f for f in fs}
    for prim in stage.Traverse():
        if not prim.IsA(UsdGeom.Mesh):
            continue
        m = np.array(cache.GetLocalToWorldTransform(prim)).T
        mesh = UsdGeom.Mesh(prim)
        pts = np.array(mesh.GetPointsAttr().Get(), dtype=np.float64) @ m[:3, :3].T + m[:3, 3]
        piece = FaceSet(
            "p", pts, mesh.GetFaceVertexCountsAttr().Get(), mesh.GetFaceVertexIndicesAttr().Get()
        )
        src = by_name[prim.GetAttribute("artbody:sourceFaceset").Get()]
        idx = np.array(prim.GetAttribute("artbody:sourceFaceIndices").Get())
        np.testing.assert_allclose(
            face_centres_and_areas(piece)[0], face_centres_and_areas(src)[0][idx], atol=2e-4
        )
    # Undo restores the unbound body exactly.
    ed2 = Editor(stage)
    before = stage.GetRootLayer().ExportToString()
    ed2.run("bind", geometry=str(geo), mode=mode)
    ed2.undo()
    assert stage.GetRootLayer().ExportToString() == before


def test_no_overlap_and_bad_geometry_are_clear_errors() -> None:
    rig = human_rig()
    skel = skeleton_array(rig)
    far = FaceSet(
        "far", np.array([[100.0, 100, 100], [101, 100, 100], [100, 101, 100]]), [3], [0, 1, 2]
    )
    with pytest.raises(ArtBodyError, match="do not overlap at all"):
        bind_facesets([far], skel, BindOptions(calibration="none"))
    nan = FaceSet("nan", np.array([[0.0, 0, 0], [np.nan, 0, 0], [0, 1, 0]]), [3], [0, 1, 2])
    with pytest.raises(ArtBodyError, match="non-finite"):
        bind_facesets([nan], skel)
    empty = FaceSet("empty", np.zeros((0, 3)), [], [])
    with pytest.raises(ArtBodyError, match="has no faces"):
        bind_facesets([empty], skel)


def test_one_joint_skeleton_takes_everything() -> None:
    skel = SkeletonArray(
        ["root"], np.array([1]), np.array([-1]), np.zeros((1, 3)), np.array([[0.0, 1, 0]])
    )
    fs = procedural_human()
    result = bind_facesets(fs, skel, BindOptions(calibration="uniform"))
    assert all(p.element == 0 for p in result.pieces)
    assert sum(len(p.faces) for p in result.pieces) == sum(f.face_count for f in fs)


def test_degenerate_faces_are_bound_not_dropped() -> None:
    rig = human_rig()
    pts = np.array([[0, 1.2, 0], [0.05, 1.2, 0], [0.1, 1.2, 0], [0, 1.25, 0.01]])
    fs = FaceSet("thin", pts, [3, 3], [0, 1, 2, 0, 1, 3])  # first face has zero area
    result = bind_facesets([fs], skeleton_array(rig), BindOptions(calibration="none"))
    assert sorted(np.concatenate([p.faces for p in result.pieces]).tolist()) == [0, 1]
    _, a = face_centres_and_areas(fs)
    assert a[0] == 0.0


def test_element_boxes_thickness_documented() -> None:
    skel = SkeletonArray(
        ["a"], np.array([1]), np.array([-1]), np.zeros((1, 3)), np.array([[4.0, 0, 0]])
    )
    lo, hi, r = element_boxes(skel, 0.25, 0.02)
    assert r[0] == 1.0  # a quarter of the link length
    np.testing.assert_allclose(lo[0], [-1, -1, -1])
    np.testing.assert_allclose(hi[0], [5, 1, 1])


def test_bind_a_stage_from_artbody_import(tmp_path: Path) -> None:
    """GEOMETRY may be a stage written by 'artbody import' (the paper's step 1 then 3)."""
    from tests.helpers import run_cli

    geo = tmp_path / "geo.usda"
    fs = procedural_human()
    write_facesets(tmp_path / "src.usda", fs)
    assert run_cli("import", tmp_path / "src.usda", "-o", geo).code == 0
    out = tmp_path / "bound.usda"
    r = run_cli("bind", geo, "--skeleton", "human20", "-o", out)
    assert r.code == 0, r
    assert f"bound {len(fs)} facesets" in r.out
    assert validate(Usd.Stage.Open(str(out))) == []


def test_kept_usd_primitives_keep_their_size_and_axis(tmp_path: Path) -> None:
    """--keep-primitives on USD shapes: a Cube's one size, a Cylinder along Z stay what they
    were (the pieces' world boxes are the sources'), whether bound from the file or from the
    stage's Geom."""
    src = tmp_path / "shapes.usda"
    stage = Usd.Stage.CreateNew(str(src))
    UsdGeom.SetStageUpAxis(stage, "Y")
    cube = UsdGeom.Cube.Define(stage, "/Shapes/box")
    cube.CreateSizeAttr(0.1)
    cube.AddTranslateOp().Set((0.09, 0.75, 0.0))  # on the left thigh
    cyl = UsdGeom.Cylinder.Define(stage, "/Shapes/shin")
    cyl.CreateRadiusAttr(0.04)
    cyl.CreateHeightAttr(0.12)
    cyl.CreateAxisAttr("Z")
    cyl.AddTranslateOp().Set((-0.09, 0.3, 0.0))  # across the right shin
    stage.Save()

    def world_box(prim) -> np.ndarray:
        box = UsdGeom.Imageable(prim).ComputeWorldBound(0, "default").ComputeAlignedRange()
        return np.array([box.GetMin(), box.GetMax()])

    want = {p.GetName(): world_box(p) for p in stage.Traverse() if p.IsA(UsdGeom.Gprim)}
    for via_geom in (False, True):
        ed = Editor(Usd.Stage.CreateNew(str(tmp_path / f"bound{int(via_geom)}.usda")))
        if via_geom:
            ed.run("import", geometry=str(src), keep_primitives=True)
        ed.run("new-body", template="human20")
        geometry = None if via_geom else str(src)
        ed.run("bind", geometry=geometry, keep_primitives=True, no_calibrate=True)
        got = {
            p.GetName(): (p.GetTypeName(), world_box(p))
            for p in ed.stage.Traverse()
            if p.IsA(UsdGeom.Gprim)
        }
        assert {k: v[0] for k, v in got.items()} == {"box": "Cube", "shin": "Cylinder"}
        for name, box in want.items():
            np.testing.assert_allclose(got[name][1], box, atol=1e-5, err_msg=name)
        assert validate(ed.stage) == []
