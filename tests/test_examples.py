"""Every example runs (each on real data) and writes a valid stage."""

from __future__ import annotations

import runpy
import sys
from pathlib import Path

import pytest
from pxr import Usd

from usd_artbody.validation import validate

REPO = Path(__file__).resolve().parents[1]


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


def test_cesiumman_example(tmp_path: Path, capsys) -> None:
    _run(REPO / "examples" / "cesiumman" / "rebind.py", str(tmp_path))
    out = capsys.readouterr().out
    assert "4672 faces: face accuracy 92.0%" in out
    assert validate(Usd.Stage.Open(str(tmp_path / "cesiumman.usda"))) == []


def test_legodog_example(tmp_path: Path, capsys) -> None:
    if not Path("/usr/share/inventor/data/models/toys/legoDog.iv").is_file():
        pytest.fail("inventor-data is not installed")
    _run(REPO / "examples" / "legodog" / "legodog.py", str(tmp_path))
    assert "bound 86 facesets" in capsys.readouterr().out
    stage = Usd.Stage.Open(str(tmp_path / "legodog.usda"))
    assert validate(stage) == []
    assert stage.GetEndTimeCode() == 16


def test_bvh_example(tmp_path: Path, capsys) -> None:
    _run(REPO / "examples" / "bvh" / "apply_bvh.py", str(tmp_path))
    out = capsys.readouterr().out
    assert "mapped 17 joints" in out
    stage = Usd.Stage.Open(str(tmp_path / "human_with_clip.usda"))
    assert validate(stage) == []
    from usd_artbody.readers.bvh import load_bvh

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

    from tests.conftest import run_cli

    rows = json.loads(run_cli("fk", tmp_path / "cubeman.usda", "--json").out)
    hand = next(r for r in rows if r["name"] == "lt_hand")
    assert ": reached;" in out
    assert max(abs(a - b) for a, b in zip(hand["end"], [0.15, 0.95, 0.25], strict=True)) < 1e-4
