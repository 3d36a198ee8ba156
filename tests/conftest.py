"""Shared fixtures and hooks: the stage guard, the CI rule that a skip is a failure, the CLI
fixtures. The helpers tests import are in tests/helpers.py."""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Generator
from pathlib import Path

import pytest

import usd_artbody  # noqa: F401  (registers the schema plugin)

# Re-exported: tests written before tests/helpers.py import these from tests.conftest.
from tests.helpers import (  # noqa: F401
    DATA,
    REPO,
    CliResult,
    run_cli,
    write_bound_human,
    write_mannequin,
)
from usd_artbody.stage import authoring

# -- the stage guard --------------------------------------------------------------------------
# Every USD file the tool's atomic writer (usd_artbody.stage.authoring.atomic_output: every saved
# stage, export-skel, the demo, ...) renames into place during a test (its fixtures included)
# is validated on the spot with usd_artbody.stage.validation.validate; any error fails that test.
# Stages a test writes itself with plain Usd/Sdf calls do not go through the writer. A test
# that makes the tool write an invalid stage on purpose says so: @pytest.mark.writes_invalid_stage.
GUARDED_SUFFIXES = (".usda", ".usdc", ".usdz", ".usd")
OPT_OUT = "writes_invalid_stage"
_guard: dict = {"item": None, "found": []}


def validate_written(target: Path) -> list[str]:
    """The validation errors of the stage file *target*, read afresh from disk.

    It is read from a copy beside it (same folder: its relative asset paths resolve alike)
    under a name no layer in Sdf's registry has, so what is checked is the bytes written,
    not a layer of the same name still held in memory.
    """
    from pxr import Usd

    from usd_artbody.stage.validation import validate

    fd, tmp = tempfile.mkstemp(prefix=".guard.", suffix=target.suffix, dir=target.parent)
    os.close(fd)
    try:
        shutil.copyfile(target, tmp)
        stage = Usd.Stage.Open(tmp)
        if stage is None:
            return [f"error: USD cannot open {target}"]
        issues = [str(i).replace(tmp, str(target)) for i in validate(stage)]
        del stage
        return [i.replace(os.path.basename(tmp), target.name) for i in issues]
    finally:
        os.unlink(tmp)


def _check_written(target: Path) -> None:
    item = _guard["item"]
    if target.suffix.lower() not in GUARDED_SUFFIXES:
        return
    if item is not None and item.get_closest_marker(OPT_OUT):
        return
    issues = validate_written(Path(target))
    if issues:
        _guard["found"].append((Path(target), issues))


def pytest_configure(config) -> None:
    config.addinivalue_line(
        "markers",
        f"{OPT_OUT}: the test makes the tool write a stage that fails validation on purpose "
        "(the stage guard does not check it)",
    )
    authoring._renamed_into_place = _check_written


def _guarded_phase(item, phase: str):
    _guard["item"], _guard["found"] = item, []
    try:
        result = yield
    finally:
        found, _guard["found"], _guard["item"] = _guard["found"], [], None
    if found:
        lines = [f"{path}: {issue}" for path, issues in found for issue in issues]
        pytest.fail(
            f"the stage guard: the tool wrote {len(found)} stage(s) that fail validation "
            f"(during {phase}):\n" + "\n".join(lines),
            pytrace=False,
        )
    return result


@pytest.hookimpl(wrapper=True)
def pytest_runtest_setup(item):
    return (yield from _guarded_phase(item, "setup"))


@pytest.hookimpl(wrapper=True)
def pytest_runtest_call(item):
    return (yield from _guarded_phase(item, "the test"))


@pytest.hookimpl(wrapper=True)
def pytest_runtest_teardown(item, nextitem):
    return (yield from _guarded_phase(item, "teardown"))


# -- in CI a skip is a failure ------------------------------------------------------------------
# A machine without an optional stack (hypothesis, PySide6, matplotlib, bvhio, bpy, ...) or the
# reference data (inventor-data) reports a clear skip: pytest.importorskip at the test module's
# top, a skipif, pytest.skip. CI installs all of them (.ci/run), so there a skip means a test
# that did not run: with the environment variable CI set (as CI services set it), every skip,
# of a test or of a whole module at collection, is reported as a failure instead.
CI_FALSE = ("", "0", "false", "no")


def in_ci() -> bool:
    """True when the environment variable ``CI`` is set to anything but empty, 0, false, no."""
    return os.environ.get("CI", "").strip().lower() not in CI_FALSE


def _skip_reason(longrepr: object) -> str:
    # A skip's longrepr is (path, line, "Skipped: reason"); anything else is shown as it is.
    if isinstance(longrepr, tuple) and len(longrepr) == 3:
        path, line, message = longrepr
        return f"{path}:{line}: {message}"
    return str(longrepr)


def _skip_fails_in_ci(report: pytest.TestReport | pytest.CollectReport) -> None:
    if report.skipped and getattr(report, "wasxfail", None) is None and in_ci():
        report.outcome = "failed"
        report.longrepr = (
            f"skipped in CI (CI={os.environ['CI']!r}), where every optional stack is "
            f"installed and must run: {_skip_reason(report.longrepr)}"
        )


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(
    item: pytest.Item, call: pytest.CallInfo[None]
) -> Generator[None, pytest.TestReport, pytest.TestReport]:
    report = yield
    _skip_fails_in_ci(report)
    return report


@pytest.hookimpl(wrapper=True)
def pytest_make_collect_report(
    collector: pytest.Collector,
) -> Generator[None, pytest.CollectReport, pytest.CollectReport]:
    report = yield
    _skip_fails_in_ci(report)
    return report


@pytest.fixture
def cli_run():
    return run_cli


@pytest.fixture
def human_stage(tmp_path: Path) -> Path:
    """A human20 body written to disk by the CLI."""
    path = tmp_path / "human.usda"
    r = run_cli("new", path)
    assert r.code == 0, r
    return path
