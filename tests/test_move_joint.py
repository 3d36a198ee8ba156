"""`move`: a joint's place over the geometry changes, its subtree follows, its pose, limits and
id stay; checked against FK before and after, by hand."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tests.helpers import run_cli


def _fk(stage: Path) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    r = run_cli("fk", stage, "--json")
    assert r.code == 0, r
    return {j["name"]: (np.array(j["origin"]), np.array(j["end"])) for j in json.loads(r.out)}


@pytest.fixture
def posed(tmp_path: Path) -> Path:
    stage = tmp_path / "h.usda"
    assert run_cli("new", stage).code == 0
    assert run_cli("pose", stage, "l_elbow", "-40", "--in-place").code == 0
    return stage


def test_move_at_a_world_point_puts_the_origin_there_and_the_subtree_follows(posed: Path) -> None:
    before = _fk(posed)
    target = before["l_elbow"][0] + np.array([0.0, 0.05, -0.02])
    r = run_cli("move", posed, "l_elbow", "--at", *map(str, target), "--in-place", "--json")
    assert r.code == 0, r
    after = _fk(posed)
    np.testing.assert_allclose(after["l_elbow"][0], target, atol=1e-6)
    delta = target - before["l_elbow"][0]
    for name in ("l_elbow", "l_wrist"):  # the subtree moves rigidly: the same shift
        for k in (0, 1):
            np.testing.assert_allclose(after[name][k] - before[name][k], delta, atol=1e-6)
    for name in ("l_shoulder", "r_elbow", "pelvis"):  # nothing else moves
        np.testing.assert_allclose(after[name][0], before[name][0], atol=1e-9)
    r = run_cli("info", posed, "--json")
    elbow = next(j for j in json.loads(r.out)["joints"] if j["name"] == "l_elbow")
    assert elbow["id"] == 7 and [d["value"] for d in elbow["dofs"]] == pytest.approx([-40.0])


def test_move_by_offset_in_the_parent_frame_and_undo_restores_the_file(posed: Path) -> None:
    text = posed.read_bytes()
    r = run_cli("move", posed, "#8", "--offset", "0.3", "0", "0", "--in-place", "--json")
    assert r.code == 0, r
    assert json.loads(r.out)["restTranslate"] == [0.3, 0.0, 0.0]
    after = _fk(posed)
    # The wrist now sits 0.3 along its parent's (the posed elbow's) +X from the elbow origin.
    elbow_o, elbow_end = after["l_elbow"]
    along = (elbow_end - elbow_o) / np.linalg.norm(elbow_end - elbow_o)
    np.testing.assert_allclose(after["l_wrist"][0], elbow_o + 0.3 * along, atol=1e-6)
    assert run_cli("undo", posed).code == 0
    assert posed.read_bytes() == text


def test_move_needs_exactly_one_place(posed: Path) -> None:
    r = run_cli("move", posed, "l_elbow", "--in-place")
    assert r.code == 1 and r.err.count("\n") == 1 and "--at X Y Z or --offset X Y Z" in r.err
    r = run_cli(
        "move", posed, "l_elbow", "--at", "0", "0", "0", "--offset", "1", "0", "0", "--in-place"
    )
    assert r.code == 1 and "--at X Y Z or --offset X Y Z" in r.err
