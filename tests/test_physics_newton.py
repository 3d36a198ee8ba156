"""Newton 1.8 (``newton.ModelBuilder().add_usd``, CPU through warp) loads our UsdPhysics exports
and obeys them.

Newton lives in its own venv (``newton==1.8.0``, ~1 GB with warp and scipy): the interpreter
is ``$ARTBODY_NEWTON_PYTHON``, default ``<checkout>/.venvs/newton/bin/python`` (``.ci/run``
creates it). Missing: the tests fail under ``CI`` and skip, saying so, elsewhere. Warp compiles
its kernels on first use (~1 min on this machine) into ``$WARP_CACHE_PATH``; keep it cached.

All cases run in one Newton interpreter (its import costs ~5 s). Measured: ``eval_fk`` at
random in-limit poses equals our FK for every joint type, plain (D6 generic joints) and
stacked (Newton merges the 1-DOF joints into one D6), a free root, human20, robotcop and
cubeMan: positions ~1e-6 of the body's size (Newton computes in float32, so we allow 1e-5),
rotations ~3e-5° (allowed 1e-3°). Limits read back in radians equal ours to float32.
Featherstone's limits are penalty springs (builder default ``limit_ke`` 1e4, ``limit_kd`` 10;
UsdPhysics carries no limit stiffness): over 1 s at 0.2 ms (1 ms diverges) the zoo under
gravity leans on its limits by a static deflection, measured 4.6° at most (4.2° settled, the
root carrying the whole chain) and 0.038 of the size on the linear DOFs; with ``limit_ke``
1e5 the settled excess falls ~10x (0.37°), which is how we know the excess is the spring's
compliance and not a wrong limit. The human in centimetres needs its limit stiffness in SI
written out (``PhysicsOptions(limit_stiffness=...)``): Newton's default is in stage units.
"""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
from pxr import Usd

from tests import physics_bodies as pb
from usd_artbody.kinematics.rig import Rig
from usd_artbody.model import joint_types as jt
from usd_artbody.model.body import Body
from usd_artbody.physics import PhysicsOptions, export_physics

ROOT = Path(__file__).resolve().parents[1]
CHECK = Path(__file__).with_name("physics_newton_check.py")
NEWTON_PYTHON = Path(
    os.environ.get("ARTBODY_NEWTON_PYTHON", ROOT / ".venvs" / "newton" / "bin" / "python")
)
POS_TOL = 1e-5  # of the body's size (Newton is float32)
ANG_TOL = 1e-3  # degrees
LIMIT_TOL = 1e-6  # radians / stage units: float32 of our limits
SIM = {"seconds": 1.0, "dt": 2e-4}
OVERSHOOT_DEG = 6.0  # measured 4.6 with Newton's default limit_ke 1e4
OVERSHOOT_REL = 0.05  # of the size, linear DOFs; measured 0.038
STIFF_KE = 1e5

CASES: dict[str, tuple[str, PhysicsOptions, dict | None]] = {
    "zoo": ("zoo", PhysicsOptions(), SIM),
    "zoo_stiff": ("zoo", PhysicsOptions(), {**SIM, "limit_ke": STIFF_KE}),
    "zoo_stacked": ("zoo", PhysicsOptions(stacked_joints=True), None),
    "zoo_free": ("zoo_free", PhysicsOptions(), None),
    "human20": ("human20", PhysicsOptions(), None),
    "robotcop": ("robotcop", PhysicsOptions(), None),
    "cubeMan": ("cubeMan", PhysicsOptions(), None),
    "no_frames": ("zoo", PhysicsOptions(align_frames=False), None),
    "human_tuned": (
        "human20",
        PhysicsOptions(armature=1e-3, limit_stiffness=1e4),
        {**SIM, "pin_root": True},
    ),
}


@pytest.fixture(scope="module")
def newton_python() -> Path:
    if not NEWTON_PYTHON.exists():
        msg = (
            f"no Newton venv at {NEWTON_PYTHON} (set ARTBODY_NEWTON_PYTHON or run .ci/run; "
            "it is: python -m venv .venvs/newton && "
            '.venvs/newton/bin/pip install "newton==1.8.0" newton-usd-schemas scipy usd-core)'
        )
        if os.environ.get("CI"):
            pytest.fail(msg)
        pytest.skip(msg)
    return NEWTON_PYTHON


def _write(folder: Path, name: str) -> Path:
    if name == "zoo":
        return pb.write_zoo(folder)
    if name == "zoo_free":
        return pb.write_zoo(folder, fixed_base=False)
    if name == "human20":
        return pb.write_template(folder, name)
    return pb.write_inventor(folder, name)


def expected_limits(rig: Rig, report: dict) -> dict[str, dict[str, list[float]]]:
    """Our limits as the physics DOFs' (radians / stage units), by joint prim path and token;
    unlimited DOFs omitted."""
    index = {n: i for i, n in enumerate(rig.names)}
    out: dict[str, dict[str, list[float]]] = {}
    for j in report["joints"]:
        i = index[j["name"]]
        lo, hi = rig.limits_min[i], rig.limits_max[i]
        if not j["dofs"] or not lo.size:
            continue
        names = [d.name for d in jt.dofs_of(rig.types[i], rig.axes[i])]
        per = {}
        for dof in j["dofs"]:
            k = names.index(dof["dof"])
            a, b = (lo[k], hi[k]) if dof["sign"] > 0 else (-hi[k], -lo[k])
            if dof["dof"].startswith("rot"):
                a, b = np.radians(a), np.radians(b)
            per[dof["physics"]] = [float(a), float(b)]
        out[j["path"]] = per
    return out


@pytest.fixture(scope="module")
def newton(newton_python, tmp_path_factory) -> dict[str, dict]:
    """Every case exported, posed by our FK, and measured by Newton in one interpreter."""
    folder = tmp_path_factory.mktemp("newton")
    sources: dict[str, Path] = {}
    requests, meta = [], {}
    for case, (src_name, opts, sim) in CASES.items():
        if src_name not in sources:
            sources[src_name] = _write(folder, src_name)
        src = sources[src_name]
        out = folder / f"{case}.physics.usda"
        report = export_physics(src, out, opts).to_dict()
        stage = Usd.Stage.Open(str(src))
        rig = Rig.from_body(Body.find(stage))
        values = pb.random_poses(rig, 6, seed=11)
        req = {
            "usda": str(out),
            "poses": pb.consumer_poses(rig, report, values),
            "size": pb.body_size(rig),
            "simulate": sim,
        }
        path = folder / f"{case}.request.json"
        path.write_text(json.dumps(req), encoding="utf-8")
        requests.append(str(path))
        meta[case] = {"report": report, "expected_limits": expected_limits(rig, report)}
    env = dict(os.environ)  # WARP_CACHE_PATH, if set, is where warp keeps compiled kernels
    r = subprocess.run(
        [str(newton_python), str(CHECK), *requests],
        capture_output=True,
        text=True,
        timeout=900,
        cwd=folder,
        env=env,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    lines = [ln for ln in r.stdout.splitlines() if ln.startswith("{")]
    assert len(lines) == len(CASES), r.stdout[-3000:]
    out = {}
    for case, line in zip(CASES, lines, strict=True):
        out[case] = {**json.loads(line), **meta[case], "stderr": r.stderr}
    return out


@pytest.mark.parametrize(
    "case", ["zoo", "zoo_stacked", "zoo_free", "human20", "robotcop", "cubeMan"]
)
def test_eval_fk_equals_ours(newton, case):
    res = newton[case]
    report = res["report"]
    assert res["newton"] == "1.8.0"
    assert res["nbody"] == len(report["bodies"])
    assert set(res["bodies"]) == {b["path"] for b in report["bodies"]}
    # every physics joint prim is loaded (stacked ones merged into one Newton joint per body)
    assert {j["path"] for j in report["joints"]} <= set(res["joints"])
    assert res["fk_pos_err_rel"] <= POS_TOL, res["fk_worst_body"]
    assert res["fk_ang_err_deg"] <= ANG_TOL, res["fk_worst_body"]


def test_every_joint_type_keeps_its_dofs(newton):
    """The plain zoo: one Newton joint per body; its DOF count is our joint type's."""
    res = newton["zoo"]
    counts = {path: sum(j["dof_dim"]) for path, j in res["joints"].items()}
    n_dofs = {j["path"]: len(j["dofs"]) for j in res["report"]["joints"]}
    assert counts == {p: n_dofs[p] for p in counts}
    assert sorted(n_dofs.values()) == [0, 1, 1, 1, 2, 2, 3, 3]
    # cubeMan's unlimited balls stay three free rotations (Newton locks unauthored D6 axes)
    cube = newton["cubeMan"]
    balls = [j for j in cube["report"]["joints"] if j["type"] == "ball"]
    assert balls and all(sum(cube["joints"][j["path"]]["dof_dim"]) == 3 for j in balls)


@pytest.mark.parametrize("case", ["zoo", "zoo_stacked", "human20"])
def test_limits_read_back_in_radians(newton, case):
    res = newton[case]
    want = res["expected_limits"]
    assert want  # the case has limited joints
    for path, per in want.items():
        for token, (lo, hi) in per.items():
            got_lo, got_hi = res["limits"][path][token]
            assert got_lo == pytest.approx(lo, abs=LIMIT_TOL), (path, token)
            assert got_hi == pytest.approx(hi, abs=LIMIT_TOL), (path, token)


def test_gravity_and_masses(newton):
    res = newton["zoo"]
    assert res["gravity"] == pytest.approx([0, 0, -9.80665], rel=1e-6)
    for b in res["report"]["bodies"]:
        assert res["body_mass"][b["path"]] == pytest.approx(b["mass_kg"], rel=1e-5)


def test_featherstone_keeps_every_joint_type_within_limits(newton):
    res = newton["zoo"]
    assert res["sim_finite"] and res["sim_reached_a_limit"]
    assert res["sim_limited_dofs"] == 13  # every limited DOF of the zoo watched
    assert res["sim_limit_excess_deg"] <= OVERSHOOT_DEG, res["sim_worst_joint"]
    assert res["sim_limit_excess_rel"] <= OVERSHOOT_REL, res["sim_worst_joint"]


def test_limit_excess_is_the_penalty_springs_compliance(newton):
    """Ten times Newton's limit stiffness: the settled excess shrinks by more than 5x."""
    soft, stiff = newton["zoo"], newton["zoo_stiff"]
    assert stiff["sim_limit_ke"] == STIFF_KE and soft["sim_limit_ke"] == 1e4
    assert stiff["sim_finite"] and stiff["sim_reached_a_limit"]
    assert stiff["sim_final_excess_deg"] * 5 <= soft["sim_final_excess_deg"]
    assert stiff["sim_final_excess_deg"] <= 1.0


def test_negative_control_without_axis_frames_fails(newton):
    res = newton["no_frames"]
    assert res["fk_ang_err_deg"] > 1.0 or res["fk_pos_err_rel"] > 1e-3


def test_human_in_centimetres_holds_with_limit_stiffness_in_si(newton):
    """1e4 N·m/rad written as newton:limitStiffness on the centimetre human reaches Newton as
    1e8 kg·cm²/s² per radian (its own default, 1e4 in stage units, is 10⁴ times softer: the
    pinned human then runs ~500° through its limits); with it Featherstone holds every limit
    of the pinned human over 1 s: measured peak 5.1°, settled 2.8° (the spine carrying the
    upper body on a spring)."""
    res = newton["human_tuned"]
    assert res["report"]["meters_per_unit"] == pytest.approx(0.01)
    assert res["sim_limit_ke"] == pytest.approx(1e8, rel=1e-6)
    assert res["sim_finite"] and res["sim_reached_a_limit"]
    assert res["sim_limited_dofs"] == 41
    assert res["sim_limit_excess_deg"] <= 8.0, res["sim_worst_joint"]
    assert res["sim_final_excess_deg"] <= 4.0, res["sim_worst_joint"]
