"""The binding's options through the command registry and the CLI: ``--rigid``,
``--smooth-method``, ``--exclude`` / ``--include`` (repeatable), ``--no-detect``, ``--strict``,
``bind --smooth-skin``, and ``render --color-by weights --joint J`` on the smooth skin written.

References: the pieces written under each joint are counted on the stage and compared with the
faceset's face count; the skin's weights are read back from the stage; the fit check's warning
is the CLI's one stderr line."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import trimesh
from pxr import Usd, UsdGeom

from tests.helpers import new_human, run_cli, write_facesets
from usd_artbody.commands import Editor
from usd_artbody.commands.registry import get, parse_words
from usd_artbody.frontends.script import format_command
from usd_artbody.model import schema as S
from usd_artbody.model.faceset import FaceSet
from usd_artbody.templates.sample_data import capsule, procedural_human

ARM = ["l_upper_arm", "l_forearm", "l_hand"]


@pytest.fixture
def arm_case(tmp_path: Path) -> tuple[Path, Path, int]:
    """(stage with human20, centimetre geometry whose left arm is one closed tube from the
    shoulder to the finger tips, its faces)."""
    facesets = [f for f in procedural_human(around=8, along=4) if f.name not in ARM]
    pts, polys = capsule((22, 141, 0), (86, 141, 0), 5.0, 2.0, around=12, along=32)
    counts = np.array([len(f) for f in polys])
    facesets.append(FaceSet("l_arm", np.asarray(pts, float), counts, np.concatenate(polys)))
    geo = write_facesets(tmp_path / "geo.usda", facesets, meters_per_unit=0.01)
    stage = tmp_path / "human.usda"
    new_human(stage).stage.Save()
    faces = next(f.face_count for f in facesets if f.name == "l_arm")
    return stage, geo, faces


def _report(stage: Path, geo: Path, *flags: str) -> dict:
    r = run_cli("bind-report", stage, geo, "--json", *flags)
    assert r.code == 0, r
    return json.loads(r.out)


def _arm_path(report: dict) -> dict:
    return next(p for p in report["paths"] if p["faceset"] == "l_arm")


def _faces_under_joints(path: Path, source: str) -> dict[str, int]:
    """Faces of the pieces cut from faceset *source*, per joint name (from the stage)."""
    stage = Usd.Stage.Open(str(path))
    out: dict[str, int] = {}
    for prim in stage.Traverse():
        attr = prim.GetAttribute(S.SOURCE_FACESET)
        if not prim.IsA(UsdGeom.Mesh) or not attr or attr.Get() != source:
            continue
        joint = prim.GetParent()
        while joint and not joint.GetAttribute(S.JOINT_ID):
            joint = joint.GetParent()
        if not joint:  # not under a joint (the smooth skin)
            continue
        n = len(UsdGeom.Mesh(prim).GetFaceVertexCountsAttr().Get())
        out[joint.GetName()] = out.get(joint.GetName(), 0) + n
    return out


def test_rigid_and_smooth_method_choose_the_path(arm_case) -> None:
    stage, geo, _ = arm_case
    assert _arm_path(_report(stage, geo, "--rigid", "heat"))["path"] == "bone heat"
    assert _arm_path(_report(stage, geo, "--rigid", "pipeline"))["path"] == "pipeline"
    distance = _report(stage, geo, "--rigid", "heat", "--smooth-method", "distance")
    assert _arm_path(distance)["path"] == "inverse distance"
    assert distance["options"]["smoothMethod"] == "distance"
    # The hand's bone (l_wrist) ends at the finger tips: detection leaves it out, --no-detect
    # keeps it.
    detected = _arm_path(_report(stage, geo, "--rigid", "heat"))["nonDeforming"]
    assert detected == {"l_wrist": "wholly outside the skin"}
    no_detect = _report(stage, geo, "--rigid", "heat", "--no-detect")
    assert no_detect["options"]["detect"] is False and _arm_path(no_detect)["nonDeforming"] == {}


def test_exclude_is_repeatable_and_include_puts_back(arm_case, tmp_path: Path) -> None:
    stage, geo, faces = arm_case
    plain, out = tmp_path / "plain.usda", tmp_path / "excl.usda"
    assert run_cli("bind", stage, geo, "--rigid", "heat", "-o", plain).code == 0
    before = _faces_under_joints(plain, "l_arm")
    assert sum(before.values()) == faces and before.get("l_elbow", 0) > 0
    r = run_cli(
        "bind", stage, geo, "--rigid", "heat", "--exclude", "l_elb*", "--exclude", "l_wrist",
        "-o", out, "--record", tmp_path / "rec.txt",
    )  # fmt: skip
    assert r.code == 0, r
    after = _faces_under_joints(out, "l_arm")
    assert sum(after.values()) == faces  # every face still bound, none to an excluded bone
    assert "l_elbow" not in after and "l_wrist" not in after
    assert after["l_shoulder"] > before["l_shoulder"]  # the elbow's faces went up the arm
    both = _arm_path(_report(stage, geo, "--rigid", "heat", "--no-detect", "--exclude", "l_elb*",
                             "--exclude", "l_wrist"))  # fmt: skip
    assert both["nonDeforming"] == {
        "l_elbow": "excluded by pattern",
        "l_wrist": "excluded by pattern",
    }
    back = _report(stage, geo, "--rigid", "heat", "--no-detect", "--exclude", "l_*", "--include",
                   "l_elbow")  # fmt: skip
    assert set(_arm_path(back)["nonDeforming"]) == {"l_shoulder", "l_wrist"}
    # The recorded line replays to the same stage.
    line = (tmp_path / "rec.txt").read_text().strip()
    assert "--exclude=l_elb* --exclude=l_wrist" in line.replace("'", "")
    replay = tmp_path / "replay.usda"
    assert run_cli("run", stage, tmp_path / "rec.txt", "-o", replay).code == 0
    assert _faces_under_joints(replay, "l_arm") == after


def test_python_and_script_forms_of_patterns(arm_case) -> None:
    stage, geo, _ = arm_case
    ed = Editor(Usd.Stage.Open(str(stage)))
    one = ed.run("bind-report", geometry=str(geo), rigid="heat", exclude="l_wrist")
    assert one.data["options"]["exclude"] == ["l_wrist"]
    assert "l_wrist" in _arm_path(one.data)["nonDeforming"]
    params = {"geometry": str(geo), "exclude": ["a b", "-x*"], "include": ["jaw"]}
    line = format_command("bind-report", params)
    words = __import__("shlex").split(line)[1:]
    back = parse_words(get("bind-report"), words)
    assert back["exclude"] == ["a b", "-x*"] and back["include"] == ["jaw"]
    r = run_cli("bind-report", stage, geo, "--exclude", "")
    assert r.code == 1 and r.err.count("\n") == 1 and "--exclude" in r.err, r


def _far_sphere_geometry(folder: Path) -> Path:
    """The mannequin in metres (on the template skeleton, no calibration needed) and beside it
    a dense sphere 1.5 m away: much of the skin is far from every link."""
    facesets = procedural_human(around=8, along=4)
    for f in facesets:
        f.points = f.points * 0.01
    ball = trimesh.creation.icosphere(subdivisions=4, radius=0.2)
    ball.apply_translation([1.5, 1.0, 0.0])
    facesets.append(
        FaceSet(
            "ball",
            np.asarray(ball.vertices),
            np.full(len(ball.faces), 3),
            np.asarray(ball.faces).reshape(-1),
        )
    )
    return write_facesets(folder / "far.usda", facesets, meters_per_unit=1.0)


def test_fit_warning_and_strict(tmp_path: Path) -> None:
    geo = _far_sphere_geometry(tmp_path)
    stage = tmp_path / "human.usda"
    new_human(stage).stage.Save()
    r = run_cli("bind-report", stage, geo, "--no-calibrate")
    assert r.code == 0, r
    assert r.err.startswith("artbody: warning: ") and r.err.count("\n") == 1, r
    assert "does not fit the skin" in r.err
    out = tmp_path / "strict.usda"
    before = geo.read_bytes()
    r = run_cli("bind", stage, geo, "--no-calibrate", "--strict", "-o", out)
    assert r.code == 1 and r.err.count("\n") == 1, r
    assert r.err.startswith("artbody bind: error: ") and "--strict" in r.err
    assert not out.exists() and geo.read_bytes() == before


def test_smooth_skin_and_weights_picture(arm_case, tmp_path: Path) -> None:
    pytest.importorskip("matplotlib", reason="the render extra (matplotlib) is not installed")
    from PIL import Image

    stage, geo, faces = arm_case
    out = tmp_path / "smooth.usda"
    assert run_cli("bind", stage, geo, "--rigid", "heat", "--smooth-skin", "-o", out).code == 0
    s = Usd.Stage.Open(str(out))
    skin = s.GetPrimAtPath(f"/Human/{S.SMOOTH_SKIN}")
    meshes = [p for p in skin.GetChildren() if p.IsA(UsdGeom.Mesh)] if skin else []
    assert meshes, "no smooth skin written"
    arm = next(m for m in meshes if len(UsdGeom.Mesh(m).GetFaceVertexCountsAttr().Get()) == faces)
    k = int(arm.GetAttribute(S.SKIN_INFLUENCES).Get())
    w = np.asarray(arm.GetAttribute(S.SKIN_JOINT_WEIGHTS).Get()).reshape(-1, k)
    np.testing.assert_allclose(w.sum(axis=1), 1.0, atol=1e-5)
    assert _faces_under_joints(out, "l_arm") == {}  # no rigid arm pieces beside it

    def red_share(joint: str) -> float:
        png = tmp_path / f"{joint}.png"
        r = run_cli(
            "render", out, "-o", png, "--color-by", "weights", "--joint", joint, "--no-skeleton"
        )
        assert r.code == 0, r
        px = np.asarray(Image.open(png).convert("RGB"), dtype=float) / 255
        red = (px[..., 0] > 0.7) & (px[..., 1] < 0.3) & (px[..., 2] < 0.3)
        return float(red.mean())

    assert red_share("l_elbow") > 0.002  # the forearm's weight 1 shows red
    assert red_share("head") < 0.2 * red_share("l_elbow")  # head has no weight on the arm
    r = run_cli("render", out, "-o", tmp_path / "x.png", "--color-by", "weights")
    assert r.code == 1 and r.err.count("\n") == 1 and "--joint" in r.err, r
    r = run_cli("render", out, "-o", tmp_path / "y.png", "--color-by", "weights", "--joint", "nope")
    assert r.code == 1 and r.err.count("\n") == 1 and "nope" in r.err, r
