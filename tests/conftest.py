"""Shared fixtures: in-process CLI runs and stage helpers (real stages on disk)."""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

import pytest

import usd_artbody  # noqa: F401  (registers the schema plugin)
from usd_artbody.frontends import cli

REPO = Path(__file__).resolve().parents[1]
DATA = Path(__file__).resolve().parent / "data"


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

    from usd_artbody.authoring import save_layer
    from usd_artbody.mesh_authoring import author_facesets
    from usd_artbody.sample_data import procedural_human

    layer = Sdf.Layer.CreateAnonymous(".usda")
    stage = Usd.Stage.Open(layer)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 0.01)
    author_facesets(stage, Sdf.Path("/Mannequin"), procedural_human())
    stage.SetDefaultPrim(stage.GetPrimAtPath("/Mannequin"))
    return save_layer(layer, folder / name)
