"""The codeless schema: generated output is current, registered on import, and resolves after
a non-editable install in a fresh process."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from pxr import Usd

import usd_artbody
from tests.helpers import REPO
from usd_artbody.model import schema as S


def test_generated_schema_is_current(tmp_path: Path) -> None:
    # Only this test of the module needs jinja2 (usdGenSchema's templates): it skips alone.
    pytest.importorskip("jinja2", reason="usdGenSchema needs jinja2: pip install -e .[test]")
    sys.path.insert(0, str(REPO / "schemas"))
    try:
        import regenerate
    finally:
        sys.path.pop(0)
    regenerate.regenerate(tmp_path)
    for name in ("generatedSchema.usda", "plugInfo.json"):
        fresh = (tmp_path / name).read_text()
        shipped = (S.PLUGIN_DIR / name).read_text()
        assert fresh == shipped, f"{name} is stale: run python schemas/regenerate.py"


def test_plugin_is_resource_only() -> None:
    info = json.loads((S.PLUGIN_DIR / "plugInfo.json").read_text())
    (plugin,) = info["Plugins"]
    assert plugin["Type"] == "resource" and "LibraryPath" not in plugin
    assert set(plugin["Info"]["Types"]) == {
        "ArtBodyArtBodyRootAPI",
        "ArtBodyArtJointAPI",
        "ArtBodyArtSkinAPI",
    }


def test_schemas_registered_with_fallbacks() -> None:
    reg = Usd.SchemaRegistry()
    joint = reg.FindAppliedAPIPrimDefinition("ArtJointAPI")
    assert joint is not None
    assert joint.GetAttributeFallbackValue("artbody:jointType") == "ball"
    assert joint.GetAttributeFallbackValue("artbody:axis") == "X"
    assert joint.GetAttributeFallbackValue("artbody:linkLength") == 0.0
    tokens = joint.GetSchemaAttributeSpec("artbody:jointType").GetInfo("allowedTokens")
    assert list(tokens) == list(S.JOINT_TYPES)
    root = reg.FindAppliedAPIPrimDefinition("ArtBodyRootAPI")
    assert root.GetAttributeFallbackValue("artbody:nextJointId") == 1
    skin = reg.FindAppliedAPIPrimDefinition("ArtSkinAPI")
    assert "artbody:sourceFaceIndices" in skin.GetPropertyNames()


def test_apply_api_gives_attributes() -> None:
    stage = Usd.Stage.CreateInMemory()
    prim = stage.DefinePrim("/J", "Xform")
    prim.ApplyAPI("ArtJointAPI")
    assert "ArtJointAPI" in prim.GetAppliedSchemas()
    assert prim.GetAttribute("artbody:rotationOrder").Get() == "XYZ"
    assert usd_artbody.__version__


@pytest.mark.slow
def test_schema_resolves_after_non_editable_install(tmp_path: Path) -> None:
    """pip install (not editable) into a folder, then a fresh interpreter finds the schema."""
    src = tmp_path / "src"
    shutil.copytree(
        REPO,
        src,
        ignore=shutil.ignore_patterns(".git", "build", "*.egg-info", "__pycache__", "tests"),
    )
    target = tmp_path / "site"
    cmd = [
        sys.executable,
        "-m",
        "pip",
        "install",
        "--quiet",
        "--no-deps",
        "--target",
        str(target),
        str(src),
    ]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    if r.returncode != 0:
        pytest.fail(f"pip install failed:\n{r.stdout}\n{r.stderr}")
    probe = (
        "import usd_artbody, json; from pxr import Usd;"
        "d = Usd.SchemaRegistry().FindAppliedAPIPrimDefinition('ArtJointAPI');"
        "print(json.dumps({'file': usd_artbody.__file__,"
        " 'type': d.GetAttributeFallbackValue('artbody:jointType'),"
        " 'id': d.GetAttributeFallbackValue('artbody:id')}))"
    )
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONPATH"] = str(target)
    r = subprocess.run(
        [sys.executable, "-c", probe],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=env,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert Path(out["file"]).resolve().is_relative_to(target.resolve())
    assert out["type"] == "ball" and out["id"] == 0
