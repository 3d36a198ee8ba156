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
