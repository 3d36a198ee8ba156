"""Every example runs (each on real data) and writes a valid stage."""

from __future__ import annotations

import runpy
import sys
from pathlib import Path

import numpy as np
import pytest
from pxr import Usd

from tests.helpers import REPO
from usd_artbody.stage.validation import validate

pytest.importorskip(
    "matplotlib", reason="the examples' pictures need matplotlib: pip install -e .[render]"
)


def _run(script: Path, *args: str) -> None:
    argv = sys.argv
    sys.argv = [str(script), *args]
    try:
        runpy.run_path(str(script), run_name="__main__")
    finally:
        sys.argv = argv


def test_robotcop_example(tmp_path: Path, capsys) -> None:
    if not Path("/usr/share/inventor/data/models/robots/robotcop.iv").is_file():
        pytest.fail("inventor-data is not installed")
    _run(REPO / "examples" / "robotcop" / "robotcop.py", str(tmp_path))
    assert "bound 90 facesets" in capsys.readouterr().out
    stage = Usd.Stage.Open(str(tmp_path / "robotcop.usda"))
    assert validate(stage) == []
    assert stage.GetEndTimeCode() == 24
    assert (tmp_path / "robotcop.png").stat().st_size > 10_000
    # It walks: at the keyed frames each ankle is on its stepping curve (placed by IK), and
    # the feet stay level (their links keep the rest pitch within 2 degrees).
    import json
    import math

    from tests.helpers import run_cli

    sys.path.insert(0, str(REPO / "examples" / "robotcop"))
    try:
        from robotcop import step_target
    finally:
        sys.path.pop(0)
    path = tmp_path / "robotcop.usda"
    rest = {j["name"]: j for j in json.loads(run_cli("fk", path, "--json").out)}
    seen = set()
    for f in (0, 6, 12, 18):
        at = {j["name"]: j for j in json.loads(run_cli("fk", path, "--time", str(f), "--json").out)}
        for side, phase in (("l", 0.0), ("r", math.pi)):
            ankle, _ = step_target(side, f, phase)
            np.testing.assert_allclose(at[f"{side}_ankle"]["origin"], ankle, atol=1.0)  # mm
            # pitch: the foot's link in the side (Y, Z) plane
            foot = np.subtract(at[f"{side}_ankle"]["end"], at[f"{side}_ankle"]["origin"])[1:]
            foot0 = np.subtract(rest[f"{side}_ankle"]["end"], rest[f"{side}_ankle"]["origin"])[1:]
            cos = foot @ foot0 / np.linalg.norm(foot) / np.linalg.norm(foot0)
            assert cos > math.cos(math.radians(2)), (f, side)
            seen.add(round(at[f"{side}_ankle"]["origin"][1]))
    assert max(seen) - min(seen) > 200  # the feet travel forward and back


def test_cesiumman_example(tmp_path: Path, capsys) -> None:
    _run(REPO / "examples" / "cesiumman" / "rebind.py", str(tmp_path))
    out = capsys.readouterr().out
    assert "4672 faces: face accuracy 92.2%" in out
    assert validate(Usd.Stage.Open(str(tmp_path / "cesiumman.usda"))) == []


def test_legodog_example(tmp_path: Path, capsys) -> None:
    model = Path("/usr/share/inventor/data/models/toys/legoDog.iv")
    if not model.is_file():
        pytest.fail("inventor-data is not installed")
    _run(REPO / "examples" / "legodog" / "legodog.py", str(tmp_path))
    assert "bound 86 facesets" in capsys.readouterr().out
    stage = Usd.Stage.Open(str(tmp_path / "legodog.usda"))
    assert validate(stage) == []
    assert stage.GetEndTimeCode() == 16
    bound: dict[str, set[str]] = {}
    for prim in stage.Traverse():
        if "ArtSkinAPI" in prim.GetAppliedSchemas():
            joint = prim.GetParent()
            assert "ArtJointAPI" in joint.GetAppliedSchemas()
            name = prim.GetAttribute("artbody:sourceFaceset").Get()
            bound.setdefault(name, set()).add(joint.GetName())
    from usd_artbody.formats.inventor.reader import load_inventor

    facesets = load_inventor(model)
    assert set(bound) == {f.name for f in facesets}
    # The ten 2x4 bricks (the facesets wider than 2 cm; each is followed by its studs), read
    # off the model by hand: bottom layer four flat legs, the belly and the tail; two body
    # bricks above; two head bricks stacked on the front one.
    bricks = {
        "Cube_0": "l_front_leg",
        "Cube_9": "r_front_leg",
        "Cube_54": "l_hind_leg",
        "Cube_18": "r_hind_leg",
        "Cube_27": "tail",
        "Cube_72": "chest",
        "Cube_45": "pelvis",
        "Cube_36": "chest",
        "Cube_63": "head",
        "Cube_81": "head",
    }
    boxes = {}
    for f in facesets:
        lo, hi = f.points.min(0), f.points.max(0)
        if (hi - lo).max() > 0.02:
            boxes[f.name] = (lo, hi)
    assert set(boxes) == set(bricks)
    for name, joint in bricks.items():
        assert bound[name] == {joint}, name
    # A stud should move with its own brick, or with the brick it is pushed into (its centre
    # inside that brick's box): both are right for a rigid toy.
    wrong = []
    order = sorted(bricks, key=lambda n: int(n.split("_")[1]))
    for f in facesets:
        if f.name in bricks:
            continue
        index = int(f.name.split("_")[1])
        own = max((b for b in order if int(b.split("_")[1]) < index), key=lambda b: int(b[5:]))
        centre = (f.points.min(0) + f.points.max(0)) / 2
        inside = {b for b, (lo, hi) in boxes.items() if np.all(centre > lo) and np.all(centre < hi)}
        allowed = {bricks[own]} | {bricks[b] for b in inside}
        assert len(bound[f.name]) == 1
        if not bound[f.name] <= allowed:
            wrong.append((f.name, own, *bound[f.name]))
    # Measured: 74 of the 76 studs; the two that are not sit on the pelvis brick 6 mm behind
    # the chest joint, where both link boxes reach them (docs/binding.md: small facesets at a
    # joint go with the element whose core holds more of them).
    studs = len(facesets) - len(bricks)
    assert studs == 76 and len(wrong) <= 2, wrong


def test_bvh_example(tmp_path: Path, capsys) -> None:
    _run(REPO / "examples" / "bvh" / "apply_bvh.py", str(tmp_path))
    out = capsys.readouterr().out
    assert "mapped 17 joints" in out
    stage = Usd.Stage.Open(str(tmp_path / "human_with_clip.usda"))
    assert validate(stage) == []
    from usd_artbody.formats.bvh import load_bvh

    exported = load_bvh(tmp_path / "human20.bvh")
    assert len(exported.joints) == 20


def test_cubeman_example(tmp_path: Path, capsys) -> None:
    if not Path("/usr/share/inventor/data/models/robots/cubeMan.iv").is_file():
        pytest.fail("inventor-data is not installed")
    _run(REPO / "examples" / "cubeman" / "cubeman.py", str(tmp_path))
    out = capsys.readouterr().out
    assert "bound 19 facesets" in out and "ik lt_hand" in out
    stage = Usd.Stage.Open(str(tmp_path / "cubeman.usda"))
    assert validate(stage) == []
    import json

    from tests.helpers import run_cli

    rows = json.loads(run_cli("fk", tmp_path / "cubeman.usda", "--json").out)
    hand = next(r for r in rows if r["name"] == "lt_hand")
    assert ": reached;" in out
    assert max(abs(a - b) for a, b in zip(hand["end"], [0.15, 0.95, 0.25], strict=True)) < 1e-4
