"""Inverse kinematics: ours (``kinematics.ik``, damped least squares) vs the ikpy package.

One 7-DOF chain with limits (shoulder ball 3 + elbow revolute 1 + wrist universal 2 + hand
revolute 1; the chain of ``tests/test_ik.py``) is built as a body on a stage and, link for
link, as an ``ikpy.chain.Chain`` of ``URDFLink`` s (one per DOF: origin translation and rpy
orientation of the joint's rest frame on its first DOF, then the DOF's rotation axis; a fixed
last link to the hand's link end). The two chains' forward kinematics must agree on random
poses before anything is timed. Both solve the same random reachable targets (FK of random
in-limit poses) from the same start pose (the rest pose) for the hand's link end; success is
the same test for both: position error within 1e-4 of the chain length. Both are given that
number as their stopping tolerance (ours: ``tolerance``, the position error; ikpy: ``tol``, its
portable convergence tolerance, which scipy's ``least_squares`` applies as ``ftol``/``xtol``:
ikpy has no absolute-error stop). Both solvers are warmed on 10 other targets first; each
target is then solved once by each, timed by ``timing.measure``. Success rates are printed
side by side; the ratio is taken only on the targets both reached. Also timed: a trajectory
of smooth targets solved frame by frame with warm starts (``solve_trajectory``).

Run:  python benchmarks/bench_ik.py [--quick] [--targets N] [--frames F]
Last line:  RESULT ik ratio=<ikpy_median/ours_median on targets both reached>
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

import numpy as np
from pxr import Usd
from timing import machine, measure, require

import usd_artbody  # noqa: F401
from usd_artbody.kinematics.ik import Effector, IKSolver, solve_ik, solve_trajectory
from usd_artbody.kinematics.rig import Rig
from usd_artbody.kinematics.rotations import quat_to_euler
from usd_artbody.model.body_build import build_body
from usd_artbody.model.skeleton_spec import from_json

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from tests.helpers import ARM7, ARM7_HAND

# The 7-DOF chain of tests/test_ik.py, from the tests' one helper module.
HAND = ARM7_HAND


def ikpy_chain(rig: Rig, solver: IKSolver):
    """An ikpy chain equivalent to *rig* (one URDFLink per DOF, in the solver's column order,
    which is the product order of each joint's DOF factors)."""
    from ikpy.chain import Chain
    from ikpy.link import OriginLink, URDFLink

    links = [OriginLink()]
    seen: set[int] = set()
    off = rig.dof_offsets
    for col, dof in enumerate(solver.cols):
        j = int(np.searchsorted(off, dof, side="right") - 1)
        first = j not in seen
        seen.add(j)
        axis = np.zeros(3)
        axis[int(solver._col_axis[col])] = 1.0
        k = dof - off[j]
        lo, hi = rig.limits_min[j][k], rig.limits_max[j][k]
        links.append(
            URDFLink(
                name=f"{rig.names[j]}.{k}",
                origin_translation=rig.rest_translate[j] if first else np.zeros(3),
                origin_orientation=(
                    np.radians(quat_to_euler(rig.rest_orient[j], "XYZ")) if first else np.zeros(3)
                ),
                rotation=axis,
                bounds=(np.radians(lo), np.radians(hi)),
            )
        )
    links.append(
        URDFLink(
            name="hand_end",
            origin_translation=np.array([rig.link_lengths[HAND], 0.0, 0.0]),
            origin_orientation=np.zeros(3),
            joint_type="fixed",
        )
    )
    mask = [False] + [True] * len(solver.cols) + [False]
    return Chain(links, active_links_mask=mask, name="arm7")


def timed(solve, target: np.ndarray) -> tuple[float, np.ndarray]:
    """One solve of *target*, timed by ``timing.measure`` (the solvers are warmed before)."""
    out: list[np.ndarray] = []
    timing = measure(lambda: out.append(solve(target)), repeat=1, warmup=0)
    return timing.best, out[0]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="50 targets, 100 frames")
    ap.add_argument("--targets", type=int)
    ap.add_argument("--frames", type=int)
    ap.add_argument("--ikpy-frames", type=int, default=200, help="trajectory frames for ikpy")
    args = ap.parse_args(argv)
    n_targets = args.targets or (50 if args.quick else 1000)
    frames = args.frames or (100 if args.quick else 1000)
    import ikpy

    stage = Usd.Stage.CreateInMemory()
    rig = Rig.from_body(build_body(stage, from_json(ARM7)))
    solver = IKSolver(rig, [HAND])
    cols = solver.cols
    lo = np.concatenate(rig.limits_min)
    hi = np.concatenate(rig.limits_max)
    chain_length = float(np.linalg.norm(rig.rest_translate[1:], axis=1).sum())
    chain_length += float(rig.link_lengths[HAND])
    tol = 1e-4 * chain_length
    rng = np.random.default_rng(0)

    def hand_end(values: np.ndarray) -> np.ndarray:
        return rig.link_points(rig.fk(values))[1][..., HAND, :]

    chain = ikpy_chain(rig, solver)

    def to_ikpy(values: np.ndarray) -> np.ndarray:
        return np.concatenate([[0.0], np.radians(values[cols]), [0.0]])

    def from_ikpy(joints: np.ndarray) -> np.ndarray:
        out = np.zeros(rig.dof_offsets[-1])
        out[cols] = np.degrees(np.asarray(joints)[1:-1])
        return out

    # The two chains must agree before anything is timed.
    check = rng.uniform(lo, hi, size=(200, len(lo)))
    ours_fk = hand_end(check)
    theirs_fk = np.array([chain.forward_kinematics(to_ikpy(v))[:3, 3] for v in check])
    fk_err = float(np.abs(ours_fk - theirs_fk).max())
    print(machine())
    print(f"FK agreement ours vs ikpy on 200 random poses: max abs error {fk_err:.2e}")
    require(fk_err < 1e-9, f"the ikpy chain is not equivalent (FK differs by {fk_err:.2e})")

    poses = rng.uniform(lo, hi, size=(n_targets + 10, len(lo)))
    targets = hand_end(poses)
    warm, targets = targets[:10], targets[10:]
    start = np.zeros(len(lo))
    x0 = to_ikpy(start)

    def ours(t: np.ndarray) -> np.ndarray:
        return solve_ik(rig, start, Effector(HAND, t, point="end"), tolerance=tol).values

    def theirs(t: np.ndarray) -> np.ndarray:
        return from_ikpy(chain.inverse_kinematics(target_position=t, initial_position=x0, tol=tol))

    sides = {"ours DLS": ours, "ikpy": theirs}
    times = {k: np.empty(n_targets) for k in sides}
    errs = {k: np.empty(n_targets) for k in sides}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for name, solve in sides.items():
            for t in warm:
                solve(t)
            for i, t in enumerate(targets):
                times[name][i], values = timed(solve, t)
                errs[name][i] = np.linalg.norm(hand_end(values) - t)
                if name == "ours DLS":
                    inside = np.all(values >= lo - 1e-9) & np.all(values <= hi + 1e-9)
                    require(bool(inside), f"target {i}: ours exceeded a limit")
    ok = {k: errs[k] <= tol for k in sides}
    both = ok["ours DLS"] & ok["ikpy"]
    require(both.any(), "no target reached by both solvers")

    # Trajectory: a smooth path of reachable targets (FK of a smooth in-limit joint path).
    phase = np.linspace(0.0, 2.0 * np.pi, frames)[:, None]
    mid, amp = (lo + hi) / 2, (hi - lo) / 4
    path = mid + amp * np.sin(phase * (1.0 + np.arange(len(lo))) * 0.5 + np.arange(len(lo)))
    traj_targets = hand_end(path)
    solve_trajectory(rig, path[0], traj_targets[:10], joint=HAND, point="end", tolerance=tol)
    t0 = time.perf_counter()
    traj, traj_ok = solve_trajectory(
        rig, path[0], traj_targets, joint=HAND, point="end", tolerance=tol, return_reached=True
    )
    traj_s = time.perf_counter() - t0
    traj_err = np.linalg.norm(hand_end(traj) - traj_targets, axis=1)
    require(bool(np.all(traj_err[traj_ok] <= tol)), "trajectory: a reached frame is off target")
    nf = min(args.ikpy_frames, frames)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        x = to_ikpy(path[0])
        t0 = time.perf_counter()
        ikpy_traj_err = []
        for f in range(nf):
            x = chain.inverse_kinematics(
                target_position=traj_targets[f], initial_position=x, tol=tol
            )
            ikpy_traj_err.append(np.linalg.norm(hand_end(from_ikpy(x)) - traj_targets[f]))
        ikpy_traj_s = time.perf_counter() - t0

    ms = 1e3
    print(f"ikpy {ikpy.__version__}")
    print(
        f"7-DOF chain (ball + revolute + universal + revolute, limits), length "
        f"{chain_length:.4f}; {n_targets} random reachable targets from the rest pose; "
        f"stopping tolerance and success: error <= {tol:.2e} (1e-4 x length), both sides"
    )
    for name in sides:
        tt = times[name]
        print(
            f"  {name:8s} : success {ok[name].mean():7.2%}  median {np.median(tt) * ms:7.3f} ms"
            f"  mean {tt.mean() * ms:7.3f} ms  p90 {np.percentile(tt, 90) * ms:7.3f} ms"
        )
    a, b = times["ours DLS"][both], times["ikpy"][both]
    ratio = float(np.median(b) / np.median(a))
    print(
        f"  on the {both.sum()} targets both reached: ours median {np.median(a) * ms:.3f} ms, "
        f"ikpy {np.median(b) * ms:.3f} ms: ratio ikpy/ours {ratio:.1f}x (mean "
        f"{b.mean() / a.mean():.1f}x)"
    )
    print(
        f"trajectory, {frames} frames, warm starts: ours {traj_s / frames * ms:.4f} ms/frame, "
        f"reached {traj_ok.mean():.2%}; ikpy ({nf} frames, warm starts, same tol) "
        f"{ikpy_traj_s / nf * ms:.3f} ms/frame, reached "
        f"{np.mean(np.array(ikpy_traj_err) <= tol):.2%}"
    )
    med = float(np.median(times["ours DLS"]))
    print(
        f"targets: >= 99 % success ({ok['ours DLS'].mean():.1%}); median <= 1 ms "
        f"({med * ms:.3f}); >= 20x ikpy on targets both reached ({ratio:.1f}x: "
        f"{'met' if ratio >= 20 else 'NOT met'}); trajectory <= 0.1 ms/frame "
        f"({traj_s / frames * ms:.4f})"
    )
    print(f"RESULT ik ratio={ratio:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
