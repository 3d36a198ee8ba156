"""The validators catch what they are for: each broken stage below (written to disk and read
back) gives its error, and the valid one gives none. Without this, ``validate(stage) == []``
in the other tests would also hold if a validator never ran."""

from __future__ import annotations

from pathlib import Path

import pytest
from pxr import Usd, UsdGeom, Vt

from tests.helpers import run_cli, write_mannequin
from usd_artbody.commands import Editor
from usd_artbody.stage.validation import validate


@pytest.fixture(scope="module")
def bound(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("validators")
    geo = write_mannequin(folder)
    path = folder / "bound.usda"
    ed = Editor(Usd.Stage.CreateNew(str(path)))
    ed.run("new-body", template="human20")
    ed.run("bind", geometry=str(geo))
    ed.run("pose", joint="l_knee", values=[40], time=5)
    ed.stage.Save()
    assert validate(Usd.Stage.Open(str(path))) == []
    return path


def _broken(bound: Path, tmp_path: Path, edit) -> list[str]:
    """Copy the valid stage, break it with *edit(layer, stage)*, save, reopen, validate."""
    path = tmp_path / "broken.usda"
    path.write_bytes(bound.read_bytes())
    stage = Usd.Stage.Open(str(path))
    edit(stage.GetRootLayer(), stage)
    stage.GetRootLayer().Save()
    return [f"{i.validator}: {i.message}" for i in validate(Usd.Stage.Open(str(path)))]


def _joint(stage: Usd.Stage, name: str) -> Usd.Prim:
    return next(p for p in stage.Traverse() if p.GetName() == name)


def test_a_duplicate_joint_id(bound: Path, tmp_path: Path) -> None:
    def edit(layer, stage):
        jid = _joint(stage, "l_knee").GetAttribute("artbody:id").Get()
        _joint(stage, "r_knee").GetAttribute("artbody:id").Set(jid)

    found = _broken(bound, tmp_path, edit)
    assert any("JointIdDuplicate" in f and "is used by" in f for f in found), found


def test_an_id_at_or_above_next_joint_id(bound: Path, tmp_path: Path) -> None:
    def edit(layer, stage):
        _joint(stage, "head").GetAttribute("artbody:id").Set(999)

    found = _broken(bound, tmp_path, edit)
    assert any("is not below artbody:nextJointId" in f for f in found), found


def test_limits_out_of_order_and_miscounted(bound: Path, tmp_path: Path) -> None:
    def edit(layer, stage):
        knee = _joint(stage, "l_knee")
        knee.GetAttribute("artbody:limits:min").Set(Vt.FloatArray([90.0]))
        knee.GetAttribute("artbody:limits:max").Set(Vt.FloatArray([10.0]))
        _joint(stage, "r_knee").GetAttribute("artbody:limits:min").Set(Vt.FloatArray([0, 0]))

    found = _broken(bound, tmp_path, edit)
    assert any("min exceeds its max" in f for f in found), found
    assert any("has 1 DOF(s) but 2 min / 1 max" in f for f in found), found


def test_a_pose_outside_the_limits_at_a_time(bound: Path, tmp_path: Path) -> None:
    def edit(layer, stage):
        # 170 degrees about Y at time 5, past the knee's 150.
        orient = _joint(stage, "l_knee").GetAttribute("xformOp:orient")
        rest = orient.Get(Usd.TimeCode.Default())
        import math

        from pxr import Gf

        bend = Gf.Quatf(math.cos(math.radians(85)), Gf.Vec3f(0, math.sin(math.radians(85)), 0))
        orient.Set(rest * bend, 5)

    found = _broken(bound, tmp_path, edit)
    assert any(f.startswith("PoseOutsideLimits: rotY") and "at time 5" in f for f in found), found


def test_a_skin_face_not_traceable(bound: Path, tmp_path: Path) -> None:
    def edit(layer, stage):
        piece = next(
            p
            for p in stage.Traverse()
            if p.IsA(UsdGeom.Mesh) and p.GetAttribute("artbody:sourceFaceIndices").HasValue()
        )
        attr = piece.GetAttribute("artbody:sourceFaceIndices")
        idx = list(attr.Get())
        attr.Set(Vt.IntArray(idx[:-1]))

    found = _broken(bound, tmp_path, edit)
    assert any(f.startswith("SkinNotTraceable") and "but 287 artbody" in f for f in found), found


def test_usdskel_export_broken(bound: Path, tmp_path: Path) -> None:
    skel = tmp_path / "skel.usda"
    assert run_cli("export-skel", bound, "-o", skel).code == 0
    assert validate(Usd.Stage.Open(str(skel))) == []
    stage = Usd.Stage.Open(str(skel))
    sk = next(p for p in stage.Traverse() if p.GetTypeName() == "Skeleton")
    joints = list(sk.GetAttribute("joints").Get())
    sk.GetAttribute("joints").Set(Vt.TokenArray([joints[1], joints[0], *joints[2:]]))  # child first
    stage.GetRootLayer().Save()
    found = [f"{i.validator}: {i.message}" for i in validate(Usd.Stage.Open(str(skel)))]
    assert any(f.startswith("SkelTopology") for f in found), found


def test_pixars_own_validators_run(tmp_path: Path) -> None:
    """A stage without upAxis, metersPerUnit and defaultPrim: usd-core's metadata checkers."""
    path = tmp_path / "bare.usda"
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.Xform.Define(stage, "/A")
    stage.Save()
    found = [i.validator for i in validate(Usd.Stage.Open(str(path)))]
    assert {"MissingMetersPerUnitMetadata", "MissingUpAxisMetadata", "MissingDefaultPrim"} <= set(
        found
    ), found
    r = run_cli("check", path)
    assert r.code == 1 and "MissingUpAxisMetadata" in r.out + r.err, r
