"""Progress of long work: one line per finished step on stderr, with --progress (or on a
terminal), in the order of the paper's passes; nothing without it."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from tests.helpers import REPO, run_cli

ROBOTCOP = Path("/usr/share/inventor/data/models/robots/robotcop.iv")


def test_bind_reports_each_pass(tmp_path: Path) -> None:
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
