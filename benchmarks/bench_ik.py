"""Inverse kinematics: ours (``kinematics.ik``, damped least squares) vs the ikpy package.

One 7-DOF chain with limits (shoulder ball 3 + elbow revolute 1 + wrist universal 2 + hand
revolute 1; the chain of ``tests/test_ik.py``) is built as a body on a stage and, link for
link, as an ``ikpy.chain.Chain`` of ``URDFLink`` s (one per DOF: origin translation and rpy
orientation of the joint's rest frame on its first DOF, then the DOF's rotation axis; a fixed
last link to the hand's link end). The two chains' forward kinematics must agree on random
poses before anything is timed. Both solve the same random reachable targets (FK of random
in-limit poses) from the same start pose (the rest pose) for the hand's link end; success is
the same test for both: position error within 1e-4 of the chain length. Ours is given that
tolerance; ikpy runs with its defaults (``least_squares``, scipy tolerances). Also timed: a
trajectory of smooth targets solved frame by frame with warm starts (``solve_trajectory``).

Run:  python benchmarks/bench_ik.py [--targets N] [--frames F]
Last line:  RESULT ik ratio=<ikpy_median/ours_median>
"""

from __future__ import annotations

import argparse
import os
import platform
import time
import warnings

import numpy as np
from pxr import Usd

import usd_artbody  # noqa: F401
from usd_artbody.kinematics.ik import Effector, IKSolver, solve_ik, solve_trajectory
from usd_artbody.kinematics.rig import Rig
from usd_artbody.kinematics.rotations import quat_to_euler
from usd_artbody.model.body_build import build_body
from usd_artbody.model.skeleton_spec import from_json

# The 7-DOF chain of tests/test_ik.py.
ARM7 = {
    "name": "Arm7",
    "joints": [
        {
            "name": "shoulder",
            "parent": None,
            "type": "ball",
            "position": [0, 0, 0],
            "limits": [[-90, 90], [-80, 80], [-90, 90]],
        },
        {
            "name": "elbow",
            "parent": "shoulder",
            "type": "revolute",
            "axis": "Y",
            "position": [0.3, 0, 0.02],
            "limits": [[-150, 0]],
        },
        {
            "name": "wrist",
            "parent": "elbow",
            "type": "universal",
            "axis": "Y",
            "position": [0.55, 0, 0],
            "limits": [[-70, 70], [-40, 40]],
        },
        {
            "name": "hand",
            "parent": "wrist",
            "type": "revolute",
            "axis": "Z",
            "position": [0.65, 0, 0],
            "tail": [0.75, 0, 0],
            "limits": [[-45, 45]],
        },
    ],
}
HAND = 3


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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--targets", type=int, default=1000)
    ap.add_argument("--frames", type=int, default=1000)
    ap.add_argument("--ikpy-frames", type=int, default=200, help="trajectory frames for ikpy")
    args = ap.parse_args()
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
    print(f"FK agreement ours vs ikpy on 200 random poses: max abs error {fk_err:.2e}")
    assert fk_err < 1e-9, "the ikpy chain is not equivalent"

    poses = rng.uniform(lo, hi, size=(args.targets, len(lo)))
    targets = hand_end(poses)
    start = np.zeros(len(lo))

    # Ours.
    solve_ik(rig, start, Effector(HAND, targets[0], point="end"), tolerance=tol)  # warm cache
    ours_t = np.empty(args.targets)
    ours_err = np.empty(args.targets)
    within = True
    for i, t in enumerate(targets):
        t0 = time.perf_counter()
        r = solve_ik(rig, start, Effector(HAND, t, point="end"), tolerance=tol)
        ours_t[i] = time.perf_counter() - t0
        ours_err[i] = np.linalg.norm(hand_end(r.values) - t)
        within &= bool(np.all(r.values >= lo) & np.all(r.values <= hi))
    assert within, "a limit was exceeded"

    # ikpy.
    x0 = to_ikpy(start)
    ikpy_t = np.empty(args.targets)
    ikpy_err = np.empty(args.targets)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for i, t in enumerate(targets):
            t0 = time.perf_counter()
            joints = chain.inverse_kinematics(target_position=t, initial_position=x0)
            ikpy_t[i] = time.perf_counter() - t0
            ikpy_err[i] = np.linalg.norm(hand_end(from_ikpy(joints)) - t)

    # Trajectory: a smooth path of reachable targets (FK of a smooth in-limit joint path).
    frames = args.frames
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
    jump = float(np.abs(np.diff(traj, axis=0)).max())
    nf = min(args.ikpy_frames, frames)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        x = to_ikpy(path[0])
        t0 = time.perf_counter()
        ikpy_traj_err = []
        for f in range(nf):
            x = chain.inverse_kinematics(target_position=traj_targets[f], initial_position=x)
            ikpy_traj_err.append(np.linalg.norm(hand_end(from_ikpy(x)) - traj_targets[f]))
        ikpy_traj_s = time.perf_counter() - t0

    ms = 1e3
    ratio = float(np.median(ikpy_t) / np.median(ours_t))
    print(
        f"machine: {platform.machine()}, {os.cpu_count()} cores, python "
        f"{platform.python_version()}, numpy {np.__version__}, ikpy {ikpy.__version__}, "
        f"usd {'.'.join(map(str, Usd.GetVersion()))}"
    )
    print(
        f"7-DOF chain (ball + revolute + universal + revolute, limits), length "
        f"{chain_length:.4f}; {args.targets} random reachable targets from the rest pose; "
        f"success: error <= {tol:.2e} (1e-4 x length)"
    )
    for name, times, errs in (("ours DLS", ours_t, ours_err), ("ikpy    ", ikpy_t, ikpy_err)):
        print(
            f"  {name} : success {np.mean(errs <= tol):7.2%}  median "
            f"{np.median(times) * ms:7.3f} ms  mean {np.mean(times) * ms:7.3f} ms  p90 "
            f"{np.percentile(times, 90) * ms:7.3f} ms"
        )
    print(f"  ratio ikpy/ours (median): {ratio:.1f}x; (mean): {ikpy_t.mean() / ours_t.mean():.1f}x")
    print(
        f"trajectory, {frames} frames, warm starts: ours {traj_s / frames * ms:.4f} ms/frame, "
        f"reached {traj_ok.mean():.2%} (max error {traj_err.max():.2e}, largest DOF change "
        f"between frames {jump:.2f}); ikpy ({nf} frames, warm starts) "
        f"{ikpy_traj_s / nf * ms:.3f} ms/frame, within tolerance "
        f"{np.mean(np.array(ikpy_traj_err) <= tol):.2%}"
    )
    print(f"RESULT ik ratio={ratio:.1f}")


if __name__ == "__main__":
    main()
