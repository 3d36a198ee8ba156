"""The README's command tours run as written (in a fresh folder, with the repository's
examples/ beside them) and leave valid stages."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from pxr import Usd

from tests.helpers import REPO
from usd_artbody.stage.validation import validate

pytest.importorskip("matplotlib", reason="the tour renders: pip install -e .[render]")


def _blocks_after(heading_text: str) -> list[str]:
    text = (REPO / "README.md").read_text()
    start = text.index(heading_text)
    end = text.find("\n## ", start + len(heading_text))
    part = text[start : end if end > 0 else len(text)]
    return re.findall(r"```sh\n(.*?)```", part, flags=re.S)


@pytest.mark.slow
@pytest.mark.parametrize("heading", ["## A short tour"])
def test_readme_tour_runs(heading: str, tmp_path: Path) -> None:
    if not Path("/usr/share/inventor/data/models/robots/robotcop.iv").is_file():
        pytest.fail("inventor-data is not installed")
    blocks = _blocks_after(heading)
    assert len(blocks) == 2, "the tour and the binding walk-through"
    (tmp_path / "examples").symlink_to(REPO / "examples")
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}:{os.environ['PATH']}")
    for block in blocks:
        r = subprocess.run(
            ["bash", "-e", "-c", block], cwd=tmp_path, env=env, capture_output=True, text=True
        )
        assert r.returncode == 0, (block, r.stdout[-2000:], r.stderr[-2000:])
    for name in ("human.usda", "bent.usda", "moved.usda", "robotcop.usda"):
        stage = Usd.Stage.Open(str(tmp_path / name))
        assert validate(stage) == [], name
    robot = Usd.Stage.Open(str(tmp_path / "robotcop.usda"))
    pieces = [p for p in robot.Traverse() if p.HasAttribute("artbody:sourceFaceIndices")]
    assert len(pieces) >= 90
    assert robot.GetDefaultPrim().GetPath() == "/robotcop"  # the file name, as spelt
    assert not robot.GetPrimAtPath("/robotcop/Geom")  # the imported meshes became the pieces
    for name in ("robotcop.usdz", "robotcop12.glb", "robotcop.png", "report.txt"):
        assert (tmp_path / name).stat().st_size > 0, name


@pytest.mark.slow
def test_readme_hand_it_on_runs(tmp_path: Path) -> None:
    """The README's hand-on block as written: import-rig, export-gltf, export-physics, check."""
    (block,) = _blocks_after("## Hand it on")
    (tmp_path / "tests").symlink_to(REPO / "tests")
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}:{os.environ['PATH']}")
    r = subprocess.run(
        ["bash", "-e", "-c", block], cwd=tmp_path, env=env, capture_output=True, text=True
    )
    assert r.returncode == 0, (r.stdout[-2000:], r.stderr[-2000:])
    assert (tmp_path / "cesium_out.glb").read_bytes()[:4] == b"glTF"
    rig = Usd.Stage.Open(str(tmp_path / "cesium.usda"))
    assert rig.GetPrimAtPath("/CesiumMan") and rig.GetEndTimeCode() > rig.GetStartTimeCode()
    physics = Usd.Stage.Open(str(tmp_path / "ragdoll_physics.usda"))
    assert any(p.GetTypeName() == "PhysicsRevoluteJoint" for p in physics.Traverse())
