"""The CI rule of tests/conftest.py: with the environment variable CI set, a skip (of a test, or
of a whole module whose optional stack is missing) is a failure; without it, a clear skip."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import in_ci
from tests.helpers import REPO

# pytest with tests/conftest.py's hooks loaded as a plugin, and no repository configuration.
PYTEST = [
    sys.executable,
    "-m",
    "pytest",
    "-p",
    "tests.conftest",
    "-p",
    "no:cacheprovider",
    "-q",
    "-rA",
]

MISSING_STACK = """
import pytest

pytest.importorskip("artbody_probe_no_such_stack", reason="probe stack is not installed")


def test_never_collected():
    pass
"""

RUN_TIME = """
import pytest


def test_skips():
    pytest.skip("probe skipped at run time")


@pytest.mark.skipif(True, reason="probe skipif")
def test_skipif():
    pass


@pytest.mark.xfail(reason="probe expected failure", strict=True)
def test_xfails():
    assert False


def test_passes():
    pass
"""


def _run_probe(path: Path, source: str, ci: str | None) -> tuple[int, dict[str, int], str]:
    """pytest on the probe *source* written to *path*, with tests/conftest.py's hooks; returns
    the exit code, the final summary's counts and the output."""
    path.write_text(source)
    env = {k: v for k, v in os.environ.items() if k != "CI"}
    env["PYTHONPATH"] = str(REPO)
    if ci is not None:
        env["CI"] = ci
    r = subprocess.run(
        [*PYTEST, "--rootdir", str(path.parent), "-c", os.devnull, str(path)],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    last = r.stdout.strip().splitlines()[-1]
    counts = {word: int(n) for n, word in re.findall(r"(\d+) (\w+)", last)}
    return r.returncode, counts, r.stdout + r.stderr


def _ci_line(out: str, reason: str) -> str:
    """The line of *out* reporting the skip for *reason* as a CI failure."""
    return next(x for x in out.splitlines() if reason in x and "skipped in CI (CI='true')" in x)


@pytest.mark.slow
def test_a_missing_stack_skips_its_module_locally_and_stops_ci(tmp_path: Path) -> None:
    probe = tmp_path / "test_probe_missing_stack.py"
    code, counts, out = _run_probe(probe, MISSING_STACK, None)
    # Its one module skipped, nothing ran: pytest's exit code for "no tests collected".
    assert (code, counts) == (pytest.ExitCode.NO_TESTS_COLLECTED, {"skipped": 1}), out
    assert "probe stack is not installed" in out
    # In CI the module's skip is a collection error, which stops the run.
    code, counts, out = _run_probe(probe, MISSING_STACK, "true")
    assert (code, counts) == (pytest.ExitCode.INTERRUPTED, {"error": 1}), out
    assert "test_probe_missing_stack.py:4: Skipped" in _ci_line(out, "probe stack is not installed")


@pytest.mark.slow
def test_run_time_skips_are_skips_locally_and_failures_in_ci(tmp_path: Path) -> None:
    probe = tmp_path / "test_probe_run_time.py"
    code, counts, out = _run_probe(probe, RUN_TIME, None)
    assert (code, counts) == (pytest.ExitCode.OK, {"passed": 1, "skipped": 2, "xfailed": 1}), out
    # In CI the skip in the test fails it, the skipif (at setup) is an error; the expected
    # failure and the pass are untouched.
    code, counts, out = _run_probe(probe, RUN_TIME, "true")
    want = {"failed": 1, "error": 1, "passed": 1, "xfailed": 1}
    assert (code, counts) == (pytest.ExitCode.TESTS_FAILED, want), out
    _ci_line(out, "probe skipped at run time")
    _ci_line(out, "probe skipif")


@pytest.mark.parametrize(
    ("value", "expected"),
    [
        (None, False),
        ("", False),
        ("0", False),
        ("false", False),
        ("No", False),
        ("true", True),
        ("1", True),
        ("yes", True),
    ],
)
def test_ci_is_set_by_any_value_but_empty_zero_false_no(
    value: str | None, expected: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    if value is None:
        monkeypatch.delenv("CI", raising=False)
    else:
        monkeypatch.setenv("CI", value)
    assert in_ci() is expected
