"""Progress of long work: one line per finished step on stderr, with --progress (or on a
terminal), in the order of the paper's passes; nothing without it, nothing for work done within
a second."""

from __future__ import annotations

import io
import re
from pathlib import Path

import pytest

from tests.helpers import REPO, run_cli
from usd_artbody import progress

ROBOTCOP = Path("/usr/share/inventor/data/models/robots/robotcop.iv")


def test_bind_reports_each_pass(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(progress, "QUIET_SECONDS", 0.0)  # every step, however quick
    if not ROBOTCOP.is_file():
        pytest.fail("inventor-data is not installed")
    out = tmp_path / "rc.usda"
    skel = REPO / "examples" / "robotcop" / "robotcop_skeleton.json"
    args = ["bind", ROBOTCOP, "--skeleton", skel, "--no-calibrate", "-o", out]
    r = run_cli("--progress", *args)
    assert r.code == 0, r
    lines = r.err.strip().splitlines()
    assert all(re.match(r"\[ *\d+\.\d+s\] ", line) for line in lines), lines
    steps = [line.split("] ", 1)[1] for line in lines]
    expected = [
        "read 90 facesets (11,222 triangles) from robotcop.iv",
        "binding: overlapping test (eq. 4), 90 facesets x 20 elements",
        "binding: grouping test",
        "binding: connection test, case 1: 3, case 2: 84, case 3: 3",
        "binding: faceset split, 3 split, 96 pieces",
        "wrote 96 pieces under the joints",
        f"saved {out}",
    ]
    assert len(steps) == len(expected), steps
    for got, want in zip(steps, expected, strict=True):
        assert got.startswith(want), (got, want)
    # Without --progress (stderr is not a terminal here) nothing is printed; same result.
    quiet = tmp_path / "quiet.usda"
    r = run_cli(*args[:-1], quiet)
    assert r.code == 0 and r.err == "", r
    assert quiet.read_text() == out.read_text()


def test_quick_work_prints_no_progress(tmp_path: Path) -> None:
    r = run_cli("--progress", "new", tmp_path / "h.usda")
    assert r.code == 0 and r.err == "", r  # saved well within a second: no line


def test_lines_held_back_until_a_second(monkeypatch: pytest.MonkeyPatch) -> None:
    clock = iter([100.0, 100.2, 100.7, 101.5, 103.0])  # made, then four reports
    monkeypatch.setattr(progress.time, "perf_counter", lambda: next(clock))
    out = io.StringIO()
    emit = progress.stderr_reporter(out)
    emit("read")
    emit("overlapping")
    assert out.getvalue() == ""  # 0.7 s so far: nothing yet
    emit("grouping")  # 1.5 s: the held lines come out with their own times, then this one
    emit("saved")
    assert out.getvalue().splitlines() == [
        "[   0.2s] read",
        "[   0.7s] overlapping",
        "[   1.5s] grouping",
        "[   3.0s] saved",
    ]
