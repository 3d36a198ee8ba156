"""Every benchmark's ``--quick`` mode runs to its ``RESULT`` line and exits 0, so a benchmark
that breaks (an API moved, a peer missing, the two sides disagreeing) fails CI.

Each runs in a child process, as a user runs it (``python benchmarks/x.py --quick``), with this
checkout first on ``PYTHONPATH``. The benchmarks check their own agreement (ours against the
peer) and exit 1 with a ``FAIL`` line when it fails; here the ``RESULT`` line's figures are
also parsed and checked to be finite numbers in a plausible range.
"""

from __future__ import annotations

import math
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
BENCH = REPO / "benchmarks"

# name -> (figure in the RESULT line, lowest and highest plausible value)
CASES = {
    "bench_fk": ("arrays", 0.2, 100.0),
    "bench_inventor": ("robotcop_binary", 0.05, 50.0),
    "bench_authoring": ("ratio", 0.5, 100.0),
    "bench_ik": ("ratio", 1.0, 10_000.0),
    "bench_binding": ("cesiumman_face", 0.85, 1.0),
    "bench_skinning": ("ratio", 0.1, 100.0),
    "bench_scale": ("peak_gib", 0.01, 4.0),
    "fuzz": ("failures", 0.0, 0.0),
    "bench_binding_quality": ("CesiumMan", 91.5, 100.0),
    "bench_fileformat": ("cold_ratio", 0.0, 1.5),
    "bench_editor": ("pose_500k_ms", 0.0, 100.0),
    "physics_consumers": ("newton_fk_deg", 0.0, 1e-3),
}


def run_quick(name: str) -> subprocess.CompletedProcess:
    env = dict(
        os.environ, PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])
    )
    return subprocess.run(
        [sys.executable, str(BENCH / f"{name}.py"), "--quick"],
        capture_output=True,
        text=True,
        env=env,
        cwd=REPO,
        timeout=300,
    )


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(CASES))
def test_quick_mode_runs_and_agrees(name: str) -> None:
    proc = run_quick(name)
    assert proc.returncode == 0, proc.stderr[-2000:] or proc.stdout[-2000:]
    last = proc.stdout.strip().splitlines()[-1]
    figure, low, high = CASES[name]
    short = name.removeprefix("bench_")
    assert last.startswith(f"RESULT {short} "), last
    found = re.search(rf"\b{figure}=(\S+)", last)
    assert found, last
    value = float(found.group(1))
    assert math.isfinite(value) and low <= value <= high, last


def test_disagreement_exits_1_with_one_line(tmp_path: Path) -> None:
    """The shared helper's failure path: one ``FAIL`` line on stderr, exit status 1."""
    script = tmp_path / "disagree.py"
    script.write_text(
        "import sys\n"
        f"sys.path.insert(0, {str(BENCH)!r})\n"
        "from timing import require\n"
        "require(1 + 1 == 3, 'ours 2, peer 3')\n"
    )
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True)
    assert proc.returncode == 1
    assert proc.stderr.strip() == "FAIL ours 2, peer 3"


def test_timing_helper_same_runs_and_median() -> None:
    sys.path.insert(0, str(BENCH))
    try:
        from timing import Timing, measure
    finally:
        sys.path.remove(str(BENCH))
    calls: list[str] = []
    t = measure(lambda: calls.append("run"), repeat=5, warmup=2, setup=lambda: calls.append("s"))
    assert calls == ["s", "run"] * 7  # setup before every call, warm-ups not timed
    assert len(t.runs) == 5
    fixed = Timing((3.0, 1.0, 2.0, 5.0))
    assert (fixed.best, fixed.median) == (1.0, 2.5)
    assert Timing.from_json(fixed.to_json()) == fixed
