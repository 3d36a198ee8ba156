"""Physics consumers side by side: MuJoCo 4.0 and Newton 1.8 load the same UsdPhysics exports.

Each consumer runs in its own venv (``$ARTBODY_MUJOCO_PYTHON``, ``$ARTBODY_NEWTON_PYTHON``;
defaults ``.venvs/mujoco/bin/python`` and ``.venvs/newton/bin/python`` in the checkout), through
the tests' own check scripts (``tests/physics_mujoco_check.py``,
``tests/physics_newton_check.py``). Both get the same file (``--stacked-joints``: MuJoCo welds
generic joints, Newton merges stacked ones back into one D6), the same random in-limit poses
with our FK of them, and the same simulation: gravity, contacts off, from the rest pose, at
each solver's own step (MuJoCo's default 2 ms; Newton's Featherstone diverges at 1 ms, so
0.2 ms). Figures: load time (file -> compiled model, after the interpreter's import, which is
printed apart), FK error (position relative to the body's size, angle in degrees), the peak
and settled excursion of any limited DOF beyond its range.

Bodies: the zoo (every joint type, fixed base) and the demo human (pinned, with the consumer
tuning: armature 1e-3 kg·m², 5 ms MuJoCo limit time constant, Newton limit stiffness
1e4 N·m/rad); the full run adds the zoo with a free
root, robotcop and cubeMan (FK only). ``--quick``: 3 poses, 0.5 s of simulation.

Both must match our FK (MuJoCo <= 1e-6 of the size, Newton <= 1e-5: it is float32; <= 1e-3°)
or the run fails.

Run:  python benchmarks/physics_consumers.py [--quick]
Last line:  RESULT physics_consumers mujoco_fk_deg=<max> newton_fk_deg=<max>
            mujoco_load_s=<zoo> newton_load_s=<zoo> mujoco_excess_deg=<zoo> newton_excess_deg=<zoo>
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from pxr import Usd
from timing import fail, machine, require

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from tests import physics_bodies as pb  # noqa: E402
from usd_artbody.kinematics.rig import Rig  # noqa: E402
from usd_artbody.model.body import Body  # noqa: E402
from usd_artbody.physics import PhysicsOptions, export_physics  # noqa: E402

PYTHONS = {
    "mujoco": Path(
        os.environ.get("ARTBODY_MUJOCO_PYTHON", REPO / ".venvs" / "mujoco" / "bin" / "python")
    ),
    "newton": Path(
        os.environ.get("ARTBODY_NEWTON_PYTHON", REPO / ".venvs" / "newton" / "bin" / "python")
    ),
}
CHECKS = {
    "mujoco": REPO / "tests" / "physics_mujoco_check.py",
    "newton": REPO / "tests" / "physics_newton_check.py",
}
POS_TOL = {"mujoco": 1e-6, "newton": 1e-5}
ANG_TOL = 1e-3
DT = {"mujoco": None, "newton": 2e-4}  # None: the file's (MuJoCo's default 2 ms)
TUNED = PhysicsOptions(
    stacked_joints=True, armature=1e-3, limit_time_constant=0.005, limit_stiffness=1e4
)


def _cases(quick: bool) -> list[tuple[str, str, PhysicsOptions, dict | None]]:
    """(label, source body, options, simulation or None)."""
    seconds = 0.5 if quick else 1.0
    cases = [
        ("zoo", "zoo", PhysicsOptions(stacked_joints=True), {"seconds": seconds}),
        ("human20 pinned, tuned", "human20", TUNED, {"seconds": seconds, "pin_root": True}),
    ]
    if not quick:
        cases += [
            ("zoo, free root", "zoo_free", PhysicsOptions(stacked_joints=True), None),
            ("robotcop", "robotcop", PhysicsOptions(stacked_joints=True), None),
            ("cubeMan", "cubeMan", PhysicsOptions(stacked_joints=True), None),
        ]
    return cases


def _source(folder: Path, name: str) -> Path:
    if name == "zoo":
        return pb.write_zoo(folder)
    if name == "zoo_free":
        return pb.write_zoo(folder, fixed_base=False)
    if name == "human20":
        return pb.write_template(folder, name)
    return pb.write_inventor(folder, name)


def _run(consumer: str, requests: list[Path]) -> list[dict]:
    """The consumer's measurements, one dict per request (Newton: one interpreter for all)."""
    py = PYTHONS[consumer]
    batches = [requests] if consumer == "newton" else [[r] for r in requests]
    out = []
    for batch in batches:
        r = subprocess.run(
            [str(py), str(CHECKS[consumer]), *map(str, batch)],
            capture_output=True,
            text=True,
            timeout=1800,
            cwd=batch[0].parent,
        )
        if r.returncode:
            fail(f"{consumer} check failed: {r.stderr.strip().splitlines()[-1:]}")
        out += [json.loads(x) for x in r.stdout.splitlines() if x.startswith("{")]
    require(len(out) == len(requests), f"{consumer}: {len(out)} answers to {len(requests)}")
    return out


def _fmt(x: float | None, spec: str) -> str:
    if x is None:
        return "-"
    return "diverged" if not math.isfinite(x) else format(x, spec)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="3 poses, 0.5 s of simulation")
    args = parser.parse_args(argv)
    print(machine())
    for consumer, py in PYTHONS.items():
        if not py.exists():
            fail(f"no {consumer} venv at {py} (set ARTBODY_{consumer.upper()}_PYTHON)")
    cases = _cases(args.quick)
    results: dict[str, list[dict]] = {}
    with tempfile.TemporaryDirectory(prefix="artbody_consumers_") as tmp:
        folder = Path(tmp)
        sources: dict[str, Path] = {}
        requests: dict[str, list[Path]] = {"mujoco": [], "newton": []}
        for n, (_label, src_name, opts, sim) in enumerate(cases):
            if src_name not in sources:
                sources[src_name] = _source(folder, src_name)
            out = folder / f"case{n}.physics.usda"
            report = export_physics(sources[src_name], out, opts).to_dict()
            stage = Usd.Stage.Open(str(sources[src_name]))
            rig = Rig.from_body(Body.find(stage))
            poses = pb.consumer_poses(rig, report, pb.random_poses(rig, 3 if args.quick else 20))
            for consumer in requests:
                s = None
                if sim is not None:
                    s = dict(sim)
                    if DT[consumer]:
                        s["dt"] = DT[consumer]
                req = {"usda": str(out), "poses": poses, "size": pb.body_size(rig), "simulate": s}
                path = folder / f"case{n}.{consumer}.json"
                path.write_text(json.dumps(req), encoding="utf-8")
                requests[consumer].append(path)
        for consumer in requests:
            results[consumer] = _run(consumer, requests[consumer])
    first = {c: results[c][0] for c in results}
    print(
        f"mujoco {first['mujoco'].get('mujoco', '?')}: import {first['mujoco']['import_s']:.2f} s;"
        f" newton {first['newton']['newton']} (warp {first['newton']['warp']}, CPU): import "
        f"{first['newton']['import_s']:.2f} s"
    )
    head = (
        f"{'body':24s} {'consumer':8s} {'load s':>7s} {'FK pos/size':>11s} {'FK deg':>9s} "
        f"{'dt ms':>6s} {'peak deg':>9s} {'settled':>8s} {'sim s':>6s}"
    )
    print(head)
    print("-" * len(head))
    for n, (label, *_rest) in enumerate(cases):
        for consumer in ("mujoco", "newton"):
            r = results[consumer][n]
            sim = "sim_steps" in r
            finite = bool(r.get("sim_finite", True))
            peak = r.get("sim_limit_excess_deg") if sim else None
            settled = r.get("sim_final_excess_deg") if sim else None
            if sim and not finite:
                peak = settled = math.inf
            print(
                f"{label:24s} {consumer:8s} {r['load_s']:7.2f} {r['fk_pos_err_rel']:11.1e} "
                f"{r['fk_ang_err_deg']:9.1e} "
                f"{_fmt(r.get('sim_dt', 0) * 1e3 if sim else None, '6.1f'):>6s} "
                f"{_fmt(peak, '9.2f'):>9s} {_fmt(settled, '8.2f'):>8s} "
                f"{_fmt(r.get('sim_s') if sim else None, '6.1f'):>6s}"
            )
            require(
                r["fk_pos_err_rel"] <= POS_TOL[consumer] and r["fk_ang_err_deg"] <= ANG_TOL,
                f"{consumer} FK of {label} differs from ours: {r['fk_pos_err_rel']:.2e} of "
                f"the size, {r['fk_ang_err_deg']:.2e} deg at {r['fk_worst_body']}",
            )
    zoo = {c: results[c][0] for c in results}
    for c in zoo:
        require(bool(zoo[c]["sim_finite"]), f"{c}: the zoo's simulation diverged")
    fk = {c: max(r["fk_ang_err_deg"] for r in results[c]) for c in results}
    print(
        f"RESULT physics_consumers mujoco_fk_deg={fk['mujoco']:.2e} "
        f"newton_fk_deg={fk['newton']:.2e} mujoco_load_s={zoo['mujoco']['load_s']:.3f} "
        f"newton_load_s={zoo['newton']['load_s']:.3f} "
        f"mujoco_excess_deg={zoo['mujoco']['sim_limit_excess_deg']:.2f} "
        f"newton_excess_deg={zoo['newton']['sim_limit_excess_deg']:.2f}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
