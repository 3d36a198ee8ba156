"""Keyframes: curves per span, baked to time samples that USD interpolates into the same
curve, read back from the stage."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from pxr import Usd

from tests.helpers import new_human, run_cli
from usd_artbody.animation.interpolation import JointKeys, evaluate
from usd_artbody.animation.keys import read_keys, sample_times
from usd_artbody.commands import Editor
from usd_artbody.errors import ModelError
from usd_artbody.model.body import Body
from usd_artbody.stage.validation import validate


def _human(tmp_path: Path) -> Editor:
    return new_human(tmp_path / "k.usda")


def test_linear_keys_are_sparse_and_usd_slerps_them(tmp_path: Path) -> None:
    ed = _human(tmp_path)
    ed.run("key", joint="l_elbow", values=[0], time=1)
    ed.run("key", joint="l_elbow", values=[-90], time=11)
    j = ed.body.joint("l_elbow")
    attr = j.prim.GetAttribute("xformOp:orient")
    assert attr.GetTimeSamples() == [1.0, 11.0]  # USD's own interpolation draws the span
    for t, expected in ((1, 0), (6, -45), (8.5, -67.5), (11, -90), (20, -90)):
        assert j.dof_values(t) == pytest.approx([expected], abs=1e-4)
    assert ed.stage.GetStartTimeCode() == 1 and ed.stage.GetEndTimeCode() == 11


def test_ball_joint_linear_span_is_slerp(tmp_path: Path) -> None:
    ed = _human(tmp_path)
    ed.run("key", joint="l_shoulder", values=[0, 0, 0], time=0)
    ed.run("key", joint="l_shoulder", values=[80, 60, 40], time=10)
    j = ed.body.joint("l_shoulder")
    keys = read_keys(j)
    for t in (2.5, 5, 7.5):
        from_usd = j.dof_values(t)  # USD's slerp of the two samples, decomposed
        ours = evaluate(keys, np.array([t]), j.joint_type, j.axis, j.rotation_order)[0]
        np.testing.assert_allclose(from_usd, ours, atol=1e-3)


def test_held_and_cubic_spans_are_baked_per_frame(tmp_path: Path) -> None:
    ed = _human(tmp_path)
    ed.run("key", joint="l_knee", values=[10], time=0, interpolation="held")
    ed.run("key", joint="l_knee", values=[100], time=5, interpolation="cubic")
    ed.run("key", joint="l_knee", values=[40], time=10, interpolation="cubic")
    ed.run("key", joint="l_knee", values=[90], time=12)
    j = ed.body.joint("l_knee")
    samples = j.prim.GetAttribute("xformOp:orient").GetTimeSamples()
    assert [0, 1, 2, 3, 4] == [t for t in samples if t < 4.5]  # held: every frame
    assert 4.999 <= samples[5] < 5  # and one just before the step
    assert {5, 6, 7, 8, 9, 10, 11, 12} <= set(samples)
    for t in (0, 1, 4):
        assert j.dof_values(t) == pytest.approx([10], abs=1e-4)
    assert j.dof_values(5) == pytest.approx([100], abs=1e-4)
    # Catmull-Rom at frame 7, by hand: tangents m5 = (40-10)/10, m10 = (90-100)/7.
    h, u = 5.0, 0.4
    m0, m1 = (40 - 10) / (10 - 0) * h, (90 - 100) / (12 - 5) * h
    h00, h10 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u
    h01, h11 = -2 * u**3 + 3 * u**2, u**3 - u**2
    expected = h00 * 100 + h10 * m0 + h01 * 40 + h11 * m1
    assert j.dof_values(7) == pytest.approx([expected], abs=1e-3)
    # The keys read back are the same curve.
    keys = read_keys(j)
    assert keys.times.tolist() == [0, 5, 10, 12]
    assert keys.interpolation == ["held", "cubic", "cubic", "linear"]
    np.testing.assert_allclose(keys.values[:, 0], [10, 100, 40, 90], atol=1e-5)


def test_big_rotations_are_baked_not_slerped_the_short_way(tmp_path: Path) -> None:
    ed = _human(tmp_path)
    ed.run("set", joint="spine", type="revolute", axis="Y")
    ed.run("key", joint="spine", values=[0], time=0)
    ed.run("key", joint="spine", values=[270], time=9)
    j = ed.body.joint("spine")
    assert len(j.prim.GetAttribute("xformOp:orient").GetTimeSamples()) == 10
    assert j.dof_values(3) == pytest.approx([90], abs=1e-3)  # 270 * 3/9, not -30


def test_key_without_values_keys_the_current_pose_and_unkey(tmp_path: Path) -> None:
    ed = _human(tmp_path)
    ed.run("key", joint="l_elbow", values=[-20], time=0)
    ed.run("key", joint="l_elbow", values=[-60], time=10)
    r = ed.run("key", joint="l_elbow", time=5)
    assert r.data["values"] == pytest.approx([-40], abs=1e-6)
    ed.run("unkey", joint="l_elbow", time=10)
    keys = read_keys(ed.body.joint("l_elbow"))
    assert keys.times.tolist() == [0, 5]
    with pytest.raises(ModelError, match="no key at time 7"):
        ed.run("unkey", joint="l_elbow", time=7)
    before = ed.layer.ExportToString()
    ed.run("key", joint="l_elbow", values=[5], time=3)  # clamped into [-150, 0]
    assert read_keys(ed.body.joint("l_elbow")).values[1].tolist() == [0.0]
    ed.undo()
    assert ed.layer.ExportToString() == before


def test_raw_time_samples_read_as_linear_keys(tmp_path: Path) -> None:
    ed = _human(tmp_path)
    j = ed.body.joint("l_elbow")
    j.set_dof_values([-30], time=2)  # plain samples, as another tool would write them
    j.set_dof_values([-70], time=4)
    keys = read_keys(j)
    assert keys.times.tolist() == [2, 4] and keys.interpolation == ["linear", "linear"]
    np.testing.assert_allclose(keys.values[:, 0], [-30, -70], atol=1e-4)


def test_key_cli_round_trip(human_stage: Path, tmp_path: Path) -> None:
    out = tmp_path / "a.usda"
    assert run_cli("key", human_stage, "l_knee", "30", "--time", "2", "-o", out).code == 0
    assert (
        run_cli(
            "key", out, "l_knee", "90", "--time", "6", "--interpolation", "cubic", "--in-place"
        ).code
        == 0
    )
    assert run_cli("key", out, "l_knee", "--time", "4", "--in-place").code == 0
    assert run_cli("time-range", out, "0", "24", "--fps", "30", "--in-place").code == 0
    stage = Usd.Stage.Open(str(out))
    assert stage.GetTimeCodesPerSecond() == 30 and stage.GetEndTimeCode() == 24
    keys = read_keys(Body.find(stage).joint("l_knee"))
    assert keys.times.tolist() == [2, 4, 6]
    assert validate(stage) == []
    r = run_cli("key", out, "l_knee", "1", "2", "--time", "1", "-o", tmp_path / "x.usda")
    assert r.code == 1 and "takes 1 value" in r.err


def test_sample_plan_unit() -> None:
    keys = JointKeys(
        np.array([0.0, 4.0, 8.0]), np.array([[0.0], [10.0], [20.0]]), ["linear", "held", "linear"]
    )
    assert sample_times(keys, "revolute", "Y", "XYZ").tolist() == [0, 4, 5, 6, 7, 7.999, 8]
