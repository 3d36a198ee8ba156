"""MuJoCo 4.0's own USD importer loads our UsdPhysics exports and obeys them.

MuJoCo lives in its own venv (``mujoco[usd]==4.0.0`` pins usd-core 25.11): the interpreter is
``$ARTBODY_MUJOCO_PYTHON``, default ``<checkout>/.venvs/mujoco/bin/python`` (``.ci/run``
creates it). Missing: the tests fail under ``CI`` and skip, saying so, elsewhere.

Measured: MuJoCo's ``mj_kinematics`` at random in-limit poses equals our FK (positions to
1e-6 of the body's size, rotations to 1e-3°); a limited joint pushed by gravity stays within
its range up to MuJoCo's soft-limit tolerance: limits are soft constraints (default solref
0.02 s), a 0.5 m arm falling 50° onto its limit overshoots ~2.9° on impact and settles
within 0.1°, so we allow 4° of overshoot and 0.5° once settled.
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
from usd_artbody.model.body import Body
from usd_artbody.physics import PhysicsOptions, export_physics

ROOT = Path(__file__).resolve().parents[1]
CHECK = Path(__file__).with_name("physics_mujoco_check.py")
MUJOCO_PYTHON = Path(
    os.environ.get("ARTBODY_MUJOCO_PYTHON", ROOT / ".venvs" / "mujoco" / "bin" / "python")
)
POS_TOL = 1e-6  # of the body's size
ANG_TOL = 1e-3  # degrees
OVERSHOOT_DEG = 4.0
SETTLED_DEG = 0.5


@pytest.fixture(scope="module")
def mujoco_python() -> Path:
    if not MUJOCO_PYTHON.exists():
        msg = (
            f"no MuJoCo venv at {MUJOCO_PYTHON} (set ARTBODY_MUJOCO_PYTHON or run .ci/run; "
            "it is: python -m venv .venvs/mujoco && "
            '.venvs/mujoco/bin/pip install "mujoco[usd]==4.0.0")'
        )
        if os.environ.get("CI"):
            pytest.fail(msg)
        pytest.skip(msg)
    return MUJOCO_PYTHON


def run_mujoco(
    py: Path,
    folder: Path,
    src: Path,
    opts: PhysicsOptions,
    *,
    poses: int = 6,
    simulate: dict | None = None,
    one_dof: bool = False,
) -> dict:
    """Export *src*, give MuJoCo random in-limit poses and our FK of them; its measurements."""
    out = folder / f"{src.stem}.{'stacked' if opts.stacked_joints else 'plain'}.usda"
    report = export_physics(src, out, opts).to_dict()
    stage = Usd.Stage.Open(str(src))
    rig = Rig.from_body(Body.find(stage))
    values = pb.random_poses(rig, poses, seed=7)
    if one_dof:
        values = pb.one_dof_only(rig, values)
    req = {
        "usda": str(out),
        "poses": pb.consumer_poses(rig, report, values),
        "size": pb.body_size(rig),
        "simulate": simulate,
    }
    req_path = folder / f"{out.stem}.request.json"
    req_path.write_text(json.dumps(req), encoding="utf-8")
    r = subprocess.run(
        [str(py), str(CHECK), str(req_path)],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=folder,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    res = json.loads(r.stdout.strip().splitlines()[-1])
    res["report"] = report
    res["stderr"] = r.stderr
    return res


@pytest.fixture(scope="module")
def bodies(tmp_path_factory) -> dict[str, Path]:
    f = tmp_path_factory.mktemp("mj_bodies")
    return {
        "zoo": pb.write_zoo(f),
        "zoo_free": pb.write_zoo(f, fixed_base=False),
        "pendulum": pb.write_pendulum(f),
        "human20": pb.write_template(f, "human20"),
        "robotcop": pb.write_inventor(f, "robotcop"),
        "cubeMan": pb.write_inventor(f, "cubeMan"),
    }


@pytest.mark.parametrize("name", ["zoo", "zoo_free", "human20", "robotcop", "cubeMan"])
def test_stacked_joints_fk_equals_ours(mujoco_python, bodies, tmp_path, name):
    res = run_mujoco(mujoco_python, tmp_path, bodies[name], PhysicsOptions(stacked_joints=True))
    n_dof_joints = sum(len(j["dofs"]) for j in res["report"]["joints"] if j["dofs"])
    free_roots = sum(1 for j in res["joints"].values() if j["type"] == 0)
    assert res["njnt"] == n_dof_joints + free_roots  # nothing welded
    assert res["nbody"] == len(res["report"]["bodies"]) + 1  # + the world
    assert res["fk_pos_err_rel"] <= POS_TOL, res["fk_worst_body"]
    assert res["fk_ang_err_deg"] <= ANG_TOL, res["fk_worst_body"]
    masses = {b["path"]: b["mass_kg"] for b in res["report"]["bodies"]}
    kpu = res["report"]["kilograms_per_unit"]
    for path, m in res["body_mass"].items():
        assert m == pytest.approx(masses[path] / kpu, rel=1e-5)


def test_plain_export_loads_and_welds_only_multi_dof_joints(mujoco_python, bodies, tmp_path):
    res = run_mujoco(mujoco_python, tmp_path, bodies["zoo"], PhysicsOptions(), one_dof=True)
    kinds = [j["kind"] for j in res["report"]["joints"]]
    assert res["njnt"] == kinds.count("PhysicsRevoluteJoint") + kinds.count("PhysicsPrismaticJoint")
    assert res["stderr"].count("Unsupported joint type") == kinds.count("PhysicsJoint")
    assert res["fk_pos_err_rel"] <= POS_TOL and res["fk_ang_err_deg"] <= ANG_TOL


def test_limits_and_gravity_pendulum(mujoco_python, bodies, tmp_path):
    res = run_mujoco(
        mujoco_python, tmp_path, bodies["pendulum"], PhysicsOptions(), simulate={"seconds": 2.0}
    )
    (joint,) = res["joints"].values()
    assert np.degrees(joint["range"]) == pytest.approx([-30.0, 50.0], abs=1e-4)
    assert res["gravity"] == pytest.approx([0, 0, -9.80665], rel=1e-6)
    assert res["sim_reached_a_limit"]  # gravity really pushed it onto the limit
    assert res["sim_limit_excess_deg"] <= OVERSHOOT_DEG
    assert res["sim_final_excess_deg"] <= SETTLED_DEG


def test_limits_hold_in_every_joint_type(mujoco_python, bodies, tmp_path):
    res = run_mujoco(
        mujoco_python,
        tmp_path,
        bodies["zoo"],
        PhysicsOptions(),
        simulate={"seconds": 2.0},
        one_dof=True,
    )
    assert res["sim_finite"] and res["sim_reached_a_limit"]
    assert res["sim_limit_excess_deg"] <= OVERSHOOT_DEG, res["sim_worst_joint"]
    assert res["sim_limit_excess_rel"] <= 0.01, res["sim_worst_joint"]


def test_negative_control_without_axis_frames_fails(mujoco_python, bodies, tmp_path):
    res = run_mujoco(
        mujoco_python,
        tmp_path,
        bodies["zoo"],
        PhysicsOptions(stacked_joints=True, align_frames=False),
    )
    assert res["fk_ang_err_deg"] > 1.0 or res["fk_pos_err_rel"] > 1e-3


# Consumer tuning for the humanoids (see docs/physics.md): a rotor inertia on every DOF steadies
# the light end links, a 5 ms limit time constant (MuJoCo's default is 20 ms) stiffens the soft
# limits. Measured at MuJoCo's default 2 ms step over 2 s, root pinned: untuned, the human's arms
# overshoot by 21.4 deg and robotcop diverges; tuned, peaks of 4.6 deg (human20) and 3.5 deg
# (robotcop), settled within 0.03 deg and 0.23 deg. Peaks of swinging chains vary by a few
# degrees with the poses met on the way, so we allow 6 deg.
TUNED = PhysicsOptions(stacked_joints=True, armature=1e-3, limit_time_constant=0.005)
HUMAN_OVERSHOOT_DEG = 6.0


@pytest.mark.parametrize("name", ["human20", "robotcop"])
def test_tuned_humanoids_stay_within_limits(mujoco_python, bodies, tmp_path, name):
    res = run_mujoco(
        mujoco_python,
        tmp_path,
        bodies[name],
        TUNED,
        poses=1,
        simulate={"seconds": 2.0, "pin_root": True},
    )
    assert res["timestep"] == pytest.approx(0.002)
    assert res["sim_finite"] and res["sim_reached_a_limit"]
    assert res["sim_limited_joints"] >= 40
    assert res["sim_limit_excess_deg"] <= HUMAN_OVERSHOOT_DEG, res["sim_worst_joint"]
    assert res["sim_final_excess_deg"] <= SETTLED_DEG, res["sim_worst_joint"]
    assert res["fk_pos_err_rel"] <= POS_TOL  # the tuning leaves the kinematics alone
