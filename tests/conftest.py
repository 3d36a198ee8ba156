"""Shared fixtures: in-process CLI runs and stage helpers (real stages on disk)."""

from __future__ import annotations

import contextlib
import io
import os
import shutil
import tempfile
from pathlib import Path

import pytest

import usd_artbody  # noqa: F401  (registers the schema plugin)
from usd_artbody.frontends import cli
from usd_artbody.stage import authoring

REPO = Path(__file__).resolve().parents[1]
DATA = Path(__file__).resolve().parent / "data"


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


class CliResult:
    def __init__(self, code: int, out: str, err: str) -> None:
        self.code, self.out, self.err = code, out, err

    def __repr__(self) -> str:
        return f"CliResult({self.code}, out={self.out[:200]!r}, err={self.err[:200]!r})"


def run_cli(*args: str | Path) -> CliResult:
    """Run ``artbody ARGS`` in this process; returns exit code and captured output."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = cli.main([str(a) for a in args])
        except SystemExit as e:  # argparse usage errors and --help
            code = int(e.code or 0)
    return CliResult(code, out.getvalue(), err.getvalue())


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


def write_mannequin(folder: Path, name: str = "mannequin.usda") -> Path:
    """The demo's geometry (18 closed parts of a standing human, centimetres, Y up) as a USD
    file in *folder*, as ``artbody demo`` writes it."""
    from pxr import Sdf, Usd, UsdGeom

    from usd_artbody.stage.authoring import save_layer
    from usd_artbody.stage.mesh_authoring import author_facesets
    from usd_artbody.templates.sample_data import procedural_human

    layer = Sdf.Layer.CreateAnonymous(".usda")
    stage = Usd.Stage.Open(layer)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 0.01)
    author_facesets(stage, Sdf.Path("/Mannequin"), procedural_human())
    stage.SetDefaultPrim(stage.GetPrimAtPath("/Mannequin"))
    return save_layer(layer, folder / name)


def write_bound_human(folder: Path) -> Path:
    """``folder/bound.usda``: human20 bound to the procedural human (left arm one faceset, so
    it splits), posed at time codes 1 (rest), 2 and 3, its root moved and turned; the
    geometry it was bound from is ``folder/geo.usda``."""
    from pxr import Sdf, Usd, UsdGeom

    from usd_artbody.commands import Editor
    from usd_artbody.stage.mesh_authoring import author_facesets
    from usd_artbody.templates.sample_data import procedural_human

    geo = folder / "geo.usda"
    g = Usd.Stage.CreateNew(str(geo))
    UsdGeom.SetStageUpAxis(g, "Y")
    author_facesets(
        g,
        Sdf.Path("/Geom"),
        procedural_human(merge={"l_arm": ["l_upper_arm", "l_forearm", "l_hand"]}),
    )
    g.SetDefaultPrim(g.GetPrimAtPath("/Geom"))
    g.Save()
    path = folder / "bound.usda"
    stage = Usd.Stage.CreateNew(str(path))
    ed = Editor(stage)
    ed.run("new-body", template="human20")
    ed.run("bind", geometry=str(geo))
    for t, (elbow, shoulder, spine) in enumerate([(0, 0, 0), (-60, 20, 10), (-120, 45, -15)]):
        ed.run("pose", joint="l_elbow", values=[elbow], time=t + 1)
        ed.run("pose", joint="l_shoulder", values=[0, shoulder, shoulder], time=t + 1)
        ed.run("pose", joint="spine", values=[spine, 0, spine], time=t + 1)
    ed.run("set-root", translate=[0.5, 0, 0], rotate=[0, 30, 0])
    stage.SetStartTimeCode(1)
    stage.SetEndTimeCode(3)
    stage.Save()
    return path
