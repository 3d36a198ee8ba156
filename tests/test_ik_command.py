"""artbody ik: the command over the solver, on stages written to disk and read back."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from pxr import Usd

from tests.helpers import run_cli
from usd_artbody.animation.keys import read_keys
from usd_artbody.commands import Editor
from usd_artbody.model.body import Body
from usd_artbody.stage.validation import validate


def _end(stage_path: Path, joint: str, time: str | None = None) -> np.ndarray:
    args = ["fk", stage_path, "--json"] + (["--time", time] if time else [])
    rows = json.loads(run_cli(*args).out)
    return np.array(next(r["end"] for r in rows if r["name"] == joint))


def test_ik_reaches_and_writes(human_stage: Path, tmp_path: Path) -> None:
    out = tmp_path / "ik.usda"
    r = run_cli(
        "ik",
        human_stage,
        "--effector",
        "r_wrist",
        "--target",
        "-0.4",
        "1.6",
        "0.3",
        "--root",
        "r_clavicle",
        "-o",
        out,
    )
    assert r.code == 0 and "reached" in r.out, r
    np.testing.assert_allclose(_end(out, "r_wrist"), [-0.4, 1.6, 0.3], atol=1e-4)
    assert validate(Usd.Stage.Open(str(out))) == []
    # The rest of the body did not move.
    np.testing.assert_allclose(_end(out, "l_wrist"), _end(human_stage, "l_wrist"), atol=1e-9)


def test_ik_unreachable_reports_closest(human_stage: Path, tmp_path: Path) -> None:
    out = tmp_path / "far.usda"
    r = run_cli(
        "ik",
        human_stage,
        "--effector",
        "r_wrist",
        "--target",
        "-3",
        "1.45",
        "0",
        "--root",
        "r_clavicle",
        "-o",
        out,
    )
    # Not reached: exit 1, one line, nothing written.
    assert r.code == 1 and r.out == "" and not out.exists(), r
    assert r.err.count("\n") == 1 and "not reached" in r.err and "--closest" in r.err, r
    # --closest keeps the closest pose; --json is the Result: reached, error, iterations.
    r = run_cli(
        "ik",
        human_stage,
        "--effector",
        "r_wrist",
        "--target",
        "-3",
        "1.45",
        "0",
        "--root",
        "r_clavicle",
        "-o",
        out,
        "--closest",
        "--json",
    )
    assert r.code == 0, r
    data = json.loads(r.out)
    assert data["reached"] is False and data["iterations"] > 0
    assert data["moved"] == ["r_clavicle", "r_shoulder", "r_elbow", "r_wrist"]
    end = _end(out, "r_wrist")
    # The error is the distance left between the link end and the target.
    assert data["error"] == pytest.approx(np.linalg.norm(end - [-3, 1.45, 0]), abs=1e-6)
    # Fully stretched toward the target: the arm's reach from the clavicle joint.
    assert end[0] < -0.8


def test_ik_key_at_time_and_undo(tmp_path: Path) -> None:
    stage = Usd.Stage.CreateNew(str(tmp_path / "k.usda"))
    ed = Editor(stage)
    ed.run("new-body", template="human20")
    before = ed.layer.ExportToString()
    r = ed.run("ik", effector="l_toe", target=[0.2, 0.3, 0.3], root="l_hip", time=10, key=True)
    assert r.data["moved"]
    body = Body.find(stage)
    assert read_keys(body.joint("l_knee")).times.tolist() == [10.0]
    ed.undo()
    assert ed.layer.ExportToString() == before
