"""export-gltf: metres and Y up whatever the stage's, 0 errors from the Khronos validator,
and import-rig of the export gives the same joints and animated points."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from pxr import Sdf, Usd, UsdGeom

from tests.gltf_reference import Gltf
from tests.helpers import REPO, run_cli, write_bound_human
from tests.test_import_rig import check_rig_stage, write_unusual
from usd_artbody.kinematics.rotations import up_axis_turn
from usd_artbody.stage.render import gather

VALIDATOR = REPO / ".ci" / "node_modules"
GLTF = Path(__file__).resolve().parent / "data" / "gltf"


def _validate(path: Path) -> dict:
    if shutil.which("node") is None or not (VALIDATOR / "gltf-validator").is_dir():
        pytest.skip("needs node and `npm install gltf-validator` in .ci/ (see .ci/run)")
    out = subprocess.run(
        ["node", str(REPO / "tests" / "gltf_validate.js"), str(VALIDATOR), str(path)],
        capture_output=True, text=True, check=True, timeout=120,
    )  # fmt: skip
    return json.loads(out.stdout)


def test_bound_human_in_centimetres_z_up(tmp_path: Path) -> None:
    stage_path = write_bound_human(tmp_path)
    layer = Sdf.Layer.FindOrOpen(str(stage_path))
    layer.pseudoRoot.SetInfo("upAxis", "Z")  # the same stage read as Z up, centimetres
    layer.pseudoRoot.SetInfo("metersPerUnit", 0.01)
    layer.Save()
    out = tmp_path / "human.glb"
    r = run_cli("export-gltf", stage_path, "-o", out)
    assert r.code == 0, r.err
    assert "Z up, 0.01 m/unit" in r.out
    report = _validate(out)
    assert report["errors"] == 0, report["messages"]
    ref = Gltf(out)
    conv = up_axis_turn("Z", "Y") * 0.01
    stage = Usd.Stage.Open(str(stage_path))
    assert UsdGeom.GetStageUpAxis(stage) == "Z"
    for code in (2.0, 3.0):
        ours = np.concatenate([g.points for g in gather(stage, code, "display")]) @ conv.T
        t = (code - stage.GetStartTimeCode()) / stage.GetTimeCodesPerSecond()
        theirs = ref.skinned_points(0, t)
        np.testing.assert_allclose(
            np.sort(theirs, axis=0), np.sort(ours, axis=0), atol=1e-5 * np.ptp(ours, axis=0).max()
        )
    assert len(ref.json["materials"]) >= 2  # the pieces' display colours


@pytest.mark.parametrize("name", ["CesiumMan.glb", "Unusual.gltf"])
def test_round_trip(tmp_path: Path, name: str) -> None:
    src = GLTF / name if name != "Unusual.gltf" else write_unusual(tmp_path / name)
    first = tmp_path / "first.usda"
    assert run_cli("import-rig", src, "-o", first).code == 0
    out = tmp_path / "out.glb"
    r = run_cli("export-gltf", first, "-o", out)
    assert r.code == 0, r.err
    assert _validate(out)["errors"] == 0
    again = tmp_path / "again.usda"
    assert run_cli("import-rig", out, "-o", again).code == 0
    # the re-import matches our export's own glTF evaluation, and that matches the source's
    check_rig_stage(again, Gltf(out), 0)
    a, b = Gltf(src), Gltf(out)
    for t in a.key_times(0):
        pa, pb = a.skinned_points(0, float(t)), b.skinned_points(0, float(t))
        np.testing.assert_allclose(pb, pa, atol=1e-5 * np.ptp(pa, axis=0).max())
