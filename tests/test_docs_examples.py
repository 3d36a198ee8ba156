"""Docs and examples stay true: the CLI reference is current, examples run."""

from __future__ import annotations

import runpy
import sys
from pathlib import Path

import numpy as np
from pxr import Usd

from tests.helpers import REPO
from usd_artbody.frontends.cli_reference import render
from usd_artbody.stage.validation import validate


def test_cli_reference_is_current() -> None:
    assert (REPO / "docs" / "cli.md").read_text() == render(), (
        "docs/cli.md is stale: python -m usd_artbody.frontends.cli_reference > docs/cli.md"
    )


def test_pose_arm_example(tmp_path: Path, capsys) -> None:
    out = tmp_path / "arm.usda"
    argv = sys.argv
    sys.argv = ["pose_arm.py", str(out)]
    try:
        runpy.run_path(str(REPO / "examples" / "pose_arm.py"), run_name="__main__")
    finally:
        sys.argv = argv
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 3
    # Frame 1: straight arm along +X from the shoulder at (0, 1.4, 0): wrist link end 0.72.
    assert lines[0] == "frame  1: wrist end at [0.72, 1.4, 0.0]"
    stage = Usd.Stage.Open(str(out))
    assert validate(stage) == []
    assert stage.GetEndTimeCode() == 24
    # Frame 24: elbow bent 150 degrees forward, forearm + hand (0.42 m) folded back.
    end = np.array(eval(lines[2].split(" at ")[1]))
    a = np.radians(150)
    expected = [0.3 + 0.42 * np.cos(a), 1.4, 0.42 * np.sin(a)]
    np.testing.assert_allclose(end, expected, atol=1e-4)
