"""artbody demo: the paper's experiment on built-in data, end to end."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
from pxr import Usd, UsdGeom

from tests.helpers import run_cli
from usd_artbody.stage.validation import validate

pytest.importorskip(
    "matplotlib", reason="the demo's pictures need matplotlib: pip install -e .[render]"
)


ROOT = Path(__file__).resolve().parents[1]


def _ragdoll_example():
    """examples/ragdoll/ragdoll.py as a module."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("ragdoll", ROOT / "examples/ragdoll/ragdoll.py")
    assert spec and spec.loader
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_demo_writes_everything(tmp_path: Path) -> None:
    out = tmp_path / "demo"
    r = run_cli("demo", "-o", out)
    assert r.code == 0, r
    assert "artbody: note:" not in r.err, r
    for name in (
        "mannequin.usda",
        "demo.usda",
        "demo.usdz",
        "binding_report.txt",
        "binding_report.json",
        "candidate_table.png",
        "demo.png",
        "walk.gif",
        "demo_physics.usda",
    ):
        assert (out / name).stat().st_size > 0, name
    stage = Usd.Stage.Open(str(out / "demo.usda"))
    assert validate(stage) == []
    # Units: the stage is in the mannequin's centimetres (it states them), so the physics
    # export's water-density masses are kilograms of the mannequin's own volume, not 10^6 x.
    assert UsdGeom.GetStageMetersPerUnit(stage) == pytest.approx(0.01)
    _check_physics_mass(out)
    assert validate(Usd.Stage.Open(str(out / "demo.usdz"))) == []
    assert stage.GetEndTimeCode() == 72 and stage.GetTimeCodesPerSecond() == 24
    report = json.loads((out / "binding_report.json").read_text())
    assert report["calibration"]["mode"] == "axis"
    assert sum(report["cases"].values()) == 18
    # The walk moves the body forward: the pelvis travels 0.7 m per 24-frame cycle
    # (the skeleton is calibrated into the mannequin's centimetres, about 100x).
    pelvis = stage.GetPrimAtPath("/Human/pelvis")
    z0 = np.array(UsdGeom.XformCache(0).GetLocalToWorldTransform(pelvis))[3, :3]
    z1 = np.array(UsdGeom.XformCache(24).GetLocalToWorldTransform(pelvis))[3, :3]
    assert 60 < z1[2] - z0[2] < 80
    assert "done" in r.out
    # The IK reach: at frame 60 the right hand's link end is on its target.
    line = next(ln for ln in r.out.splitlines() if "ik r_wrist" in ln)
    assert ": reached;" in line
    # The reach starts at the walk's end: before it, the chain joints the walk never keys
    # (clavicle, wrist) are at rest, not held at their reach keys.
    from usd_artbody.model.body import Body

    body = Body.find(stage)
    for name in ("r_clavicle", "r_wrist"):
        np.testing.assert_allclose(body.joint(name).dof_values(0), 0, atol=1e-6)
        np.testing.assert_allclose(body.joint(name).dof_values(48), 0, atol=1e-6)
        assert np.abs(body.joint(name).dof_values(60)).max() > 1  # moved by the reach
    # The ragdoll example on the demo's physics export, in the MuJoCo venv.
    ragdoll = _ragdoll_example()
    python, why = ragdoll.mujoco_python()
    if python is None:
        msg = f"{why} (set ARTBODY_MUJOCO_PYTHON or run .ci/run)"
        if os.environ.get("CI"):
            pytest.fail(msg)
        pytest.skip(msg)
    assert ragdoll.main(str(out)) == 0
    _check_ragdoll(out)


def _check_ragdoll(out: Path) -> None:
    """demo_ragdoll.usda: MuJoCo's first frame is the export's rest pose (our XformCache of
    demo_physics.usda), and in 2 s the ragdoll collapses onto the floor: its head below half of
    its standing height at some frame, never above it, no mesh point more than 2 % of that height
    under the lowest rest point (the floor)."""
    from PIL import Image

    rest = Usd.Stage.Open(str(out / "demo_physics.usda"))
    sim = Usd.Stage.Open(str(out / "demo_ragdoll.usda"))
    end = sim.GetEndTimeCode()
    assert end == 48 and Image.open(out / "ragdoll.gif").n_frames == 49
    meshes = [p.GetPath() for p in rest.Traverse() if p.IsA(UsdGeom.Mesh)]
    assert len(meshes) >= 18

    def world_points(stage: Usd.Stage, time: float) -> dict[str, np.ndarray]:
        cache = UsdGeom.XformCache(time)
        got = {}
        for path in meshes:
            prim = stage.GetPrimAtPath(path)
            m = np.array(cache.GetLocalToWorldTransform(prim)).T
            pts = np.array(UsdGeom.Mesh(prim).GetPointsAttr().Get(), dtype=np.float64)
            got[str(path)] = pts @ m[:3, :3].T + m[:3, 3]
        return got

    at_rest = world_points(rest, Usd.TimeCode.Default())
    first, last = world_points(sim, 0), world_points(sim, end)
    allp = np.concatenate(list(at_rest.values()))
    height = float(allp[:, 1].max() - allp[:, 1].min())  # Y up
    for path, pts in at_rest.items():
        np.testing.assert_allclose(first[path], pts, atol=1e-4 * height, err_msg=path)
    floor = float(allp[:, 1].min())
    head = next(p for p in last if p.endswith("/head/head"))
    heads, lowest = [], []
    for t in range(int(end) + 1):
        pts = world_points(sim, t)
        heads.append(float(pts[head][:, 1].max()) - floor)
        lowest.append(min(float(p[:, 1].min()) for p in pts.values()) - floor)
    assert min(heads) < height / 2  # it collapsed
    assert max(heads) <= heads[0] + 1e-3 * height  # and never rose above its standing height
    assert min(lowest) > -0.02 * height  # the floor held it


def test_ragdoll_skipped_without_mujoco(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys
) -> None:
    """No MuJoCo: one line says why (a missing venv), exit 1, nothing written."""
    ragdoll = _ragdoll_example()
    missing = tmp_path / "none" / "python"
    monkeypatch.setenv("ARTBODY_MUJOCO_PYTHON", str(missing))
    assert ragdoll.mujoco_python() == (None, f"no MuJoCo venv at {missing}")
    assert ragdoll.main(str(tmp_path)) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(missing) in err
    assert not (tmp_path / "ragdoll.gif").exists()


def _check_physics_mass(out: Path) -> None:
    """demo_physics.usda's total mass against the mannequin's volume of water measured here by
    trimesh (closed parts, cm³ -> kg); the convex hulls of the split pieces and the default
    bodies of the toes add a little, never a factor."""
    import trimesh
    from pxr import UsdPhysics

    from usd_artbody.formats.table import load_geometry

    litres = 0.0
    for fs in load_geometry(str(out / "mannequin.usda")):
        litres += abs(trimesh.Trimesh(fs.points, fs.triangulated(), process=True).volume) * 1e-3
    phys = Usd.Stage.Open(str(out / "demo_physics.usda"))
    assert validate(phys) == []
    mass = sum(
        UsdPhysics.MassAPI(p).GetMassAttr().Get() or 0.0
        for p in phys.Traverse()
        if p.HasAPI(UsdPhysics.MassAPI)
    )
    kg_per_unit = UsdPhysics.GetStageKilogramsPerUnit(phys)
    assert litres * 1.0 <= mass * kg_per_unit <= litres * 1.25, (mass, litres)


def test_demo_without_matplotlib(tmp_path: Path, monkeypatch) -> None:
    import sys

    # As after a plain 'pip install usd-artbody' (no render extra): matplotlib cannot import.
    for name in [m for m in sys.modules if m == "matplotlib" or m.startswith("matplotlib.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    out = tmp_path / "demo"
    r = run_cli("demo", "-o", out)
    assert r.code == 0, r
    assert r.err == 'artbody: note: pictures need matplotlib: pip install "usd-artbody[render]"\n'
    for name in (
        "mannequin.usda",
        "demo.usda",
        "demo.usdz",
        "binding_report.json",
        "demo_physics.usda",
    ):
        assert (out / name).stat().st_size > 0, name
    assert not list(out.glob("*.png")) and not list(out.glob("*.gif"))
    assert validate(Usd.Stage.Open(str(out / "demo.usda"))) == []
    # 'render' says the same in one line.
    r = run_cli("render", out / "demo.usda", "-o", tmp_path / "p.png")
    assert r.code == 1 and r.err.count("\n") == 1 and "usd-artbody[render]" in r.err, r
