"""Inverse kinematics (kinematics.ik): accuracy, limits, priorities, pinned joints, reach.

Every result is checked with the rig's own forward kinematics (``Rig.fk``), not with the
solver's internal one. ikpy is not needed here (the benchmark compares against it).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from pxr import Gf, Usd

from tests.helpers import ARM7, ARM7_HAND, planar_arm
from usd_artbody.errors import ModelError
from usd_artbody.kinematics.ik import (
    Effector,
    IKResult,
    IKSolver,
    _Problem,
    solve_ik,
    solve_trajectory,
)
from usd_artbody.kinematics.rig import Rig
from usd_artbody.kinematics.rotations import matrix_to_quat, quat_normalize, quat_to_matrix
from usd_artbody.model import joint_types as jt
from usd_artbody.model.body import Body
from usd_artbody.model.body_build import build_body
from usd_artbody.model.skeleton_spec import from_json, load_template

HAND = ARM7_HAND  # the 7-DOF arm's hand (tests.helpers.ARM7)
# CCD converges linearly: it is held to a looser bound than DLS (documented in the report).
CCD_BOUND = 1e-3  # x chain length
CCD_RATE = 0.95


@pytest.fixture(scope="module")
def arm() -> tuple[Usd.Stage, Rig]:
    stage = Usd.Stage.CreateInMemory()
    return stage, Rig.from_body(build_body(stage, from_json(ARM7)))


@pytest.fixture(scope="module")
def human() -> tuple[Usd.Stage, Rig]:
    stage = Usd.Stage.CreateInMemory()
    return stage, Rig.from_body(build_body(stage, load_template("human20")))


def _limits(rig: Rig) -> tuple[np.ndarray, np.ndarray]:
    n = int(rig.dof_offsets[-1])
    lo, hi = np.full(n, -np.inf), np.full(n, np.inf)
    off = rig.dof_offsets
    for i in range(rig.count):
        if rig.limits_min[i].size:
            lo[off[i] : off[i + 1]] = rig.limits_min[i]
            hi[off[i] : off[i + 1]] = rig.limits_max[i]
    return lo, hi


def _within_limits(rig: Rig, values: np.ndarray) -> bool:
    lo, hi = _limits(rig)
    return bool(np.all(values >= lo) and np.all(values <= hi))


def _arm_length(rig: Rig) -> float:
    return float(np.linalg.norm(rig.rest_translate[1:], axis=1).sum() + rig.link_lengths[HAND])


def _hand_end(rig: Rig, values: np.ndarray) -> np.ndarray:
    return rig.link_points(rig.fk(values))[1][..., HAND, :]


def _random_poses(rig: Rig, rng: np.random.Generator, count: int) -> np.ndarray:
    lo, hi = _limits(rig)
    lo = np.where(np.isfinite(lo), lo, -60.0)
    hi = np.where(np.isfinite(hi), hi, 60.0)
    return rng.uniform(lo, hi, size=(count, len(lo)))


def _angle_deg(q_a: np.ndarray, q_b: np.ndarray) -> float:
    """The angle between two orientations, accurate for small angles too."""
    r = quat_to_matrix(quat_normalize(q_a)).T @ quat_to_matrix(quat_normalize(q_b))
    v = 0.5 * np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    return math.degrees(math.atan2(float(np.linalg.norm(v)), 0.5 * (np.trace(r) - 1.0)))


# -- the 7-DOF chain -----------------------------------------------------------------------------
def test_dls_1000_random_reachable_targets(arm) -> None:
    _, rig = arm
    rng = np.random.default_rng(1)
    poses = _random_poses(rig, rng, 1000)
    targets = _hand_end(rig, poses)
    length = _arm_length(rig)
    start = rig.rest_dofs()
    errors = np.empty(len(targets))
    for i, t in enumerate(targets):
        r = solve_ik(rig, start, Effector(HAND, t, point="end"))
        assert _within_limits(rig, r.values), f"target {i}: a limit was exceeded"
        errors[i] = np.linalg.norm(_hand_end(rig, r.values) - t)
        # The reported error is the true one.
        assert abs(r.position_error[0] - errors[i]) < 1e-9
    rate = float(np.mean(errors <= 1e-4 * length))
    print(f"DLS: {rate:.1%} of 1000 targets within 1e-4 x chain length")
    assert rate >= 0.99


def test_ccd_subset_looser_bound(arm) -> None:
    _, rig = arm
    rng = np.random.default_rng(2)
    poses = _random_poses(rig, rng, 60)
    targets = _hand_end(rig, poses)
    length = _arm_length(rig)
    ok = 0
    for t in targets:
        r = solve_ik(
            rig, None, Effector(HAND, t, point="end"), method="ccd", tolerance=CCD_BOUND * length
        )
        assert _within_limits(rig, r.values)
        err = np.linalg.norm(_hand_end(rig, r.values) - t)
        assert r.reached == (err <= CCD_BOUND * length + 1e-12)
        ok += r.reached
    print(f"CCD: {ok / len(targets):.1%} within {CCD_BOUND:g} x chain length")
    assert ok / len(targets) >= CCD_RATE


def test_limits_never_exceeded_even_when_they_block_the_target(arm) -> None:
    _, rig = arm
    rng = np.random.default_rng(3)
    lo, hi = _limits(rig)
    # Start poses outside the limits (clamped first), targets all over the reach sphere,
    # many of them impossible with these limits.
    for _ in range(100):
        start = rng.uniform(lo - 60, hi + 60)
        target = rng.normal(size=3)
        target *= rng.uniform(0.1, 0.74) / np.linalg.norm(target)
        for method in ("dls", "ccd"):
            r = solve_ik(
                rig,
                start,
                Effector(HAND, target, point="end"),
                method=method,
                max_iterations=60,
                restarts=1,
            )
            assert _within_limits(rig, r.values)


def test_orientation_targets(arm) -> None:
    _, rig = arm
    rng = np.random.default_rng(4)
    poses = _random_poses(rig, rng, 150)
    world = rig.fk(poses)
    targets = rig.link_points(world)[1][:, HAND]
    quats = matrix_to_quat(world[:, HAND, :3, :3])
    ok = 0
    for t, q in zip(targets, quats, strict=True):
        r = solve_ik(rig, None, Effector(HAND, t, orientation=q, point="end"))
        assert _within_limits(rig, r.values)
        w = rig.fk(r.values)[HAND]
        p_err = np.linalg.norm(w[:3, :3] @ [rig.link_lengths[HAND], 0, 0] + w[:3, 3] - t)
        a_err = _angle_deg(matrix_to_quat(w[:3, :3]), q)
        if r.reached:
            assert p_err <= 1e-5 * _arm_length(rig) + 1e-12
            assert a_err <= 1e-3 + 1e-9
            np.testing.assert_allclose(r.error[0], [p_err, a_err], atol=1e-7)
        ok += r.reached
    print(f"orientation targets: {ok / len(targets):.1%} reached")
    assert ok / len(targets) >= 0.99


def test_orientation_only_rotation_of_the_frame(arm) -> None:
    # A quaternion target not normalised and of either sign is the same target.
    _, rig = arm
    pose = np.array([10.0, -20, 30, -40, 15, -10, 5])
    w = rig.fk(pose)[HAND]
    q = matrix_to_quat(w[:3, :3])
    t = w[:3, 3]
    r = solve_ik(rig, None, Effector(HAND, t, orientation=-3.0 * q))
    assert r.reached
    assert _angle_deg(matrix_to_quat(rig.fk(r.values)[HAND][:3, :3]), q) <= 1e-3 + 1e-9


def test_pinned_joint_keeps_its_values(arm) -> None:
    _, rig = arm
    rng = np.random.default_rng(5)
    start = rig.rest_dofs()
    start[3] = -60.0  # elbow
    poses = _random_poses(rig, rng, 50)
    poses[:, 3] = -60.0
    for t in _hand_end(rig, poses):
        r = solve_ik(rig, start, Effector(HAND, t, point="end"), pinned={"elbow"})
        assert r.values[3] == -60.0
        assert r.reached, r.message


def test_root_limits_the_moving_joints(arm) -> None:
    _, rig = arm
    rng = np.random.default_rng(6)
    start = np.array([20.0, -30.0, 40.0, -10, 0, 0, 0])
    poses = _random_poses(rig, rng, 30)
    poses[:, :3] = start[:3]
    for t in _hand_end(rig, poses):
        r = solve_ik(rig, start, Effector(HAND, t, point="end"), root="elbow")
        np.testing.assert_array_equal(r.values[:3], start[:3])
        assert r.reached, r.message


def test_unreachable_straight_reach_is_the_closest_pose(arm) -> None:
    _, rig = arm
    length = _arm_length(rig)
    target = np.array([1.2, 0.0, 0.0])  # straight along the rest direction, beyond reach
    r = solve_ik(rig, None, Effector(HAND, target, point="end"))
    assert isinstance(r, IKResult)
    assert not r.reached
    assert _within_limits(rig, r.values)
    gap = np.linalg.norm(_hand_end(rig, r.values) - target)
    assert abs(gap - (1.2 - length)) <= 1e-5 * length  # the arm is straight
    assert abs(r.position_error[0] - gap) < 1e-9
    assert f"target is {1.2 - length:.6g} beyond reach of joints shoulder..hand" in r.message
    assert f"(chain length {length:.6g})" in r.message


def test_blocked_by_limits_reports_the_error(arm) -> None:
    _, rig = arm
    # Behind the shoulder: the ball's Y limit (80 degrees) cannot swing the arm there.
    target = np.array([-0.5, 0.0, 0.3])
    r = solve_ik(rig, None, Effector(HAND, target, point="end"))
    assert not r.reached
    assert _within_limits(rig, r.values)
    assert "hand: position error" in r.message and "beyond reach" not in r.message
    assert r.position_error[0] < np.linalg.norm(_hand_end(rig, rig.rest_dofs()) - target)


def test_two_effectors_on_one_chain_with_priorities(arm) -> None:
    # The wrist origin and the hand end from two different poses conflict: the higher
    # priority is reached as well as alone, the lower one gets what is left.
    _, rig = arm
    rng = np.random.default_rng(7)
    length = _arm_length(rig)
    for _ in range(3):
        pa, pb = _random_poses(rig, rng, 2)
        t_wrist = rig.link_points(rig.fk(pa))[0][2]
        t_hand = _hand_end(rig, pb)
        hi_wrist = solve_ik(
            rig,
            None,
            [Effector(2, t_wrist, priority=1), Effector(HAND, t_hand, point="end")],
        )
        hi_hand = solve_ik(
            rig,
            None,
            [Effector(2, t_wrist), Effector(HAND, t_hand, point="end", priority=1)],
        )
        assert hi_wrist.position_error[0] <= 1e-5 * length
        assert hi_hand.position_error[1] <= 1e-5 * length
        w = rig.link_points(rig.fk(hi_wrist.values))[0][2]
        assert np.linalg.norm(w - t_wrist) <= 1e-5 * length
        assert np.linalg.norm(_hand_end(rig, hi_hand.values) - t_hand) <= 1e-5 * length


# -- the planar 3-link arm -----------------------------------------------------------------------
@pytest.fixture(scope="module")
def planar() -> tuple[Usd.Stage, Rig]:
    """The planar 3-link arm (link lengths 1, 2, 3), its elbow b bending one way only."""
    stage = Usd.Stage.CreateInMemory()
    return stage, Rig.from_body(build_body(stage, from_json(planar_arm(b_limits=[[0, 180]]))))


def test_planar_arm_hand_computed(planar) -> None:
    _, rig = planar
    # Joint c's origin on a 2-link arm (lengths 1 and 2) with b bending one way only has one
    # solution: the law of cosines.
    x, y = 1.5, 1.8
    r = solve_ik(rig, None, Effector("c", [x, y, 0.0]), tolerance=1e-10)
    assert r.reached
    q2 = math.acos((x * x + y * y - 1 - 4) / (2 * 1 * 2))
    q1 = math.atan2(y, x) - math.atan2(2 * math.sin(q2), 1 + 2 * math.cos(q2))
    np.testing.assert_allclose(r.values[:2], np.degrees([q1, q2]), atol=1e-6)
    assert r.values[2] == 0.0  # c does not move its own origin: untouched
    # The link end of the 3-link arm at a known point: FK of the result is the target.
    target = np.array([2.0, 4.0, 0.0])
    r = solve_ik(rig, None, Effector("c", target, point="end"), tolerance=1e-10)
    assert r.reached
    np.testing.assert_allclose(rig.link_points(rig.fk(r.values))[1][2], target, atol=1e-9)
    # Pose (90, -90, 0) is hand-computable: end at (3 + 2, 1) — but b's limit forbids -90,
    # so the solver must find the other elbow.
    r = solve_ik(rig, None, Effector("c", [5.0, 1.0, 0.0], point="end"), tolerance=1e-10)
    assert r.reached and r.values[1] >= 0.0


def test_planar_arm_unreachable(planar) -> None:
    _, rig = planar
    r = solve_ik(rig, None, Effector("c", [0.0, 8.0, 0.0], point="end"))
    assert not r.reached
    end = rig.link_points(rig.fk(r.values))[1][2]
    np.testing.assert_allclose(np.linalg.norm(end - [0, 8, 0]), 8.0 - 6.0, atol=1e-5)
    np.testing.assert_allclose(end, [0, 6, 0], atol=1e-2)
    assert r.message.startswith("target is 2 beyond reach of joints a..c (chain length 6)")


# -- several effectors on the human --------------------------------------------------------------
def _human_pose(rig: Rig, rng: np.random.Generator) -> np.ndarray:
    values = _random_poses(rig, rng, 1)[0] * 0.6
    values[:6] = 0.0  # the pelvis (free) stays
    return rig.clamp(values)


def _ends(rig: Rig, values: np.ndarray) -> np.ndarray:
    return rig.link_points(rig.fk(values))[1]


def test_both_hands_reached_with_pelvis_pinned(human) -> None:
    _, rig = human
    rng = np.random.default_rng(8)
    lw, rw = rig.index("l_wrist"), rig.index("r_wrist")
    for _ in range(10):
        ends = _ends(rig, _human_pose(rig, rng))
        r = solve_ik(
            rig,
            None,
            [Effector(lw, ends[lw], point="end"), Effector(rw, ends[rw], point="end")],
            pinned={"pelvis"},
        )
        assert r.reached, r.message
        np.testing.assert_array_equal(r.values[:6], 0.0)
        assert _within_limits(rig, r.values)
        got = _ends(rig, r.values)
        assert np.linalg.norm(got[lw] - ends[lw]) <= 1e-4
        assert np.linalg.norm(got[rw] - ends[rw]) <= 1e-4


def test_conflicting_hands_priorities_and_weights(human) -> None:
    _, rig = human
    lw, rw = rig.index("l_wrist"), rig.index("r_wrist")
    # Each hand alone can reach its target (the torso leaning its way), not both at once.
    t_left, t_right = np.array([0.95, 1.3, 0.0]), np.array([-0.95, 1.3, 0.0])
    tol = 1e-5

    def solve(**kw) -> IKResult:
        left = Effector(lw, t_left, point="end", priority=kw.get("pl", 0), weight=kw.get("wl", 1))
        right = Effector(rw, t_right, point="end", priority=kw.get("pr", 0))
        r = solve_ik(rig, None, [left, right], pinned={"pelvis"}, tolerance=tol)
        assert _within_limits(rig, r.values)
        return r

    same = solve()
    assert not same.reached  # the two cannot both be reached
    assert min(same.position_error) > 10 * tol
    left_first = solve(pl=1)
    assert left_first.position_error[0] <= tol
    assert left_first.position_error[1] > 10 * tol
    assert "r_wrist: position error" in left_first.message
    right_first = solve(pr=1)
    assert right_first.position_error[1] <= tol
    assert right_first.position_error[0] > 10 * tol
    # Weights within one level trade the errors off.
    heavy_left = solve(wl=100.0)
    assert heavy_left.position_error[0] < 0.2 * heavy_left.position_error[1]
    assert heavy_left.position_error[0] < same.position_error[0]


def test_hand_reaches_while_foot_stays_planted(human) -> None:
    # The pelvis is free (it moves too); the foot, first priority, stays where it is.
    _, rig = human
    lw, la = rig.index("l_wrist"), rig.index("l_ankle")
    origins, ends = rig.link_points(rig.fk(None))
    foot = origins[la]
    for dy in (-0.3, -0.5, -0.7):
        target = ends[lw] + [0.0, dy, 0.25]
        r = solve_ik(rig, None, [Effector(lw, target, point="end"), Effector(la, foot, priority=1)])
        assert r.reached, r.message
        o2, e2 = rig.link_points(rig.fk(r.values))
        assert np.linalg.norm(o2[la] - foot) <= 1e-4
        assert np.linalg.norm(e2[lw] - target) <= 1e-4
        assert np.abs(r.values[:3]).max() > 1e-3  # the pelvis moved


# -- joint types, body transform, Jacobian -------------------------------------------------------
def _mixed_body(stage: Usd.Stage, rng: np.random.Generator) -> Body:
    body = Body.create(stage, "Mixed")
    types = ["free", "prismatic", "cylindrical", "ball", "fixed", "universal", "revolute"]
    parent = None
    for i, jtype in enumerate(types):
        parent = body.add_joint(
            parent,
            f"j{i}",
            joint_type=jtype,
            axis=["X", "Y", "Z"][i % 3],
            rotation_order="ZXY",
            rest_translate=rng.normal(size=3) * 0.5 if i else np.zeros(3),
            rest_orient=quat_normalize(rng.normal(size=4)),
            link_length=0.4,
        )
    return body


def test_jacobian_matches_finite_differences_for_every_joint_type() -> None:
    rng = np.random.default_rng(9)
    stage = Usd.Stage.CreateInMemory()
    rig = Rig.from_body(_mixed_body(stage, rng))
    last = rig.count - 1
    solver = IKSolver(rig, [last, 3])
    eff = [
        Effector(last, np.zeros(3), orientation=[1, 0, 0, 0], point="end"),
        Effector(3, np.ones(3), point=(0.1, 0.2, 0.3)),
    ]
    prob = _Problem(solver, None, eff, None, 1e-3, 1e-4)
    theta = rng.uniform(-50, 50, size=len(solver.cols))
    kin = prob.kin(theta)
    # Internal FK equals Rig.fk.
    values = rig.rest_dofs()
    values[solver.cols] = theta
    world = rig.fk(values)
    np.testing.assert_allclose(
        kin.points[0], world[last, :3, :3] @ [0.4, 0, 0] + world[last, :3, 3], atol=1e-12
    )
    np.testing.assert_allclose(
        kin.points[1], world[3, :3, :3] @ [0.1, 0.2, 0.3] + world[3, :3, 3], atol=1e-12
    )
    # Position rows per radian (rotations) or unit (slides); orientation rows x chain length.
    num = np.zeros((6, len(theta)))
    for k in range(len(theta)):
        d = np.zeros_like(theta)
        d[k] = 1e-6 / (math.radians(1.0) if solver._col_rot[k] else 1.0)
        plus, minus = prob.kin(theta + d), prob.kin(theta - d)
        num[:3, k] = (plus.points[0] - minus.points[0]) / 2e-6
        num[3:, k] = (plus.points[1] - minus.points[1]) / 2e-6
    np.testing.assert_allclose(kin.jac[:6], num, atol=1e-6)
    # Orientation rows: the world angular velocity of the effector frame.
    for k in range(len(theta)):
        d = np.zeros_like(theta)
        d[k] = 1e-6 / (math.radians(1.0) if solver._col_rot[k] else 1.0)
        r_plus, r_minus = prob.kin(theta + d).frames[0], prob.kin(theta - d).frames[0]
        w = (r_plus - r_minus) / 2e-6 @ kin.frames[0].T
        omega = np.array([w[2, 1], w[0, 2], w[1, 0]]) * prob.lay.length_b
        np.testing.assert_allclose(kin.jac[6:9, k], omega, atol=1e-5)


def test_every_joint_type_and_a_scaled_moved_body() -> None:
    rng = np.random.default_rng(10)
    stage = Usd.Stage.CreateInMemory()
    body = _mixed_body(stage, rng)
    body.prim.GetAttribute("xformOp:translate").Set(Gf.Vec3d(1, -2, 3))
    body.prim.GetAttribute("xformOp:scale").Set(Gf.Vec3f(2, 2, 2))
    rig = Rig.from_body(body)
    assert not np.allclose(rig.root_matrix, np.eye(4))
    last = rig.count - 1
    n = int(rig.dof_offsets[-1])
    ok = 0
    for _ in range(20):
        pose = rng.uniform(-60, 60, size=n)
        pose[:7] = 0.0  # j0 (free) and j1 (prismatic) are above the root
        world = rig.fk(pose)
        target = rig.link_points(world)[1][last]
        q = matrix_to_quat(world[last, :3, :3] / 2.0)
        r = solve_ik(rig, None, Effector(last, target, orientation=q, point="end"), root=2)
        np.testing.assert_array_equal(r.values[:7], 0.0)  # above the root: untouched
        if r.reached:
            w = rig.fk(r.values)[last]
            assert np.linalg.norm(w[:3, :3] @ [0.4, 0, 0] + w[:3, 3] - target) <= 1e-4
            assert _angle_deg(matrix_to_quat(w[:3, :3] / 2.0), q) <= 1e-3 + 1e-9
        ok += r.reached
    assert ok >= 18


def test_non_uniform_body_scale_is_refused() -> None:
    stage = Usd.Stage.CreateInMemory()
    rig = Rig.from_body(build_body(stage, from_json(ARM7)))
    rig = dataclasses.replace(rig, root_matrix=np.diag([1.0, 2.0, 1.0, 1.0]))
    with pytest.raises(ModelError, match="uniform scale"):
        solve_ik(rig, None, Effector(HAND, [0.5, 0, 0]))


# -- trajectories --------------------------------------------------------------------------------
def test_trajectory_warm_starts(arm) -> None:
    _, rig = arm
    lo, hi = _limits(rig)
    frames = 1000
    phase = np.linspace(0.0, 2.0 * np.pi, frames)[:, None]
    path = (lo + hi) / 2 + (hi - lo) / 4 * np.sin(phase * (1.0 + np.arange(7)) * 0.5)
    targets = _hand_end(rig, path)
    values, ok = solve_trajectory(
        rig, path[0], targets, joint="hand", point="end", return_reached=True
    )
    assert values.shape == (frames, 7)
    assert ok.all()
    assert np.linalg.norm(_hand_end(rig, values) - targets, axis=1).max() <= 1e-5 * 0.76
    assert all(_within_limits(rig, v) for v in values)
    # Warm starts keep the motion continuous: no frame jumps to another branch.
    assert np.abs(np.diff(values, axis=0)).max() < 5.0
    only = solve_trajectory(rig, path[0], targets[:5], joint=HAND, point="end")
    assert isinstance(only, np.ndarray) and only.shape == (5, 7)


def test_trajectory_of_effector_lists(arm) -> None:
    _, rig = arm
    lo, hi = _limits(rig)
    phase = np.linspace(0.0, 1.0, 60)[:, None]
    path = (lo + hi) / 2 + (hi - lo) / 5 * np.sin(phase * (1.0 + np.arange(7)))
    world = rig.fk(path)
    frames = [
        [
            Effector(
                "hand",
                rig.link_points(w)[1][HAND],
                orientation=matrix_to_quat(w[HAND, :3, :3]),
                point="end",
            ),
            Effector("elbow", w[1, :3, 3], priority=1),
        ]
        for w in world
    ]
    values, ok = solve_trajectory(rig, path[0], frames, return_reached=True)
    assert ok.all()
    got = rig.fk(values)
    np.testing.assert_allclose(got[:, 1, :3, 3], world[:, 1, :3, 3], atol=1e-5)
    rot_err = np.abs(got[:, HAND, :3, :3] - world[:, HAND, :3, :3]).max()
    assert rot_err < 1e-4


# -- bad requests --------------------------------------------------------------------------------
def test_bad_requests(arm, human) -> None:
    _, rig = arm
    _, hrig = human
    eff = Effector(HAND, [0.5, 0.0, 0.0], point="end")
    with pytest.raises(ModelError, match="unknown IK method"):
        solve_ik(rig, None, eff, method="fabrik")  # type: ignore[arg-type]
    with pytest.raises(ModelError, match="no joint named"):
        solve_ik(rig, None, Effector("nose", [0, 0, 0]))
    with pytest.raises(ModelError, match="out of range"):
        solve_ik(rig, None, Effector(9, [0, 0, 0]))
    with pytest.raises(ModelError, match="values0 must have shape"):
        solve_ik(rig, np.zeros(3), eff)
    with pytest.raises(ModelError, match="not an ancestor"):
        solve_ik(hrig, None, Effector("l_wrist", [0, 0, 0]), root="r_elbow")
    with pytest.raises(ModelError, match="no joint can move"):
        solve_ik(rig, None, eff, pinned={0, 1, 2, 3})
    with pytest.raises(ModelError, match="zero quaternion"):
        solve_ik(rig, None, Effector(HAND, [0.5, 0, 0], orientation=[0, 0, 0, 0]))
    with pytest.raises(ModelError, match="weight"):
        solve_ik(rig, None, Effector(HAND, [0.5, 0, 0], weight=-1.0))
    with pytest.raises(ModelError, match="3 finite numbers"):
        solve_ik(rig, None, Effector(HAND, [np.nan, 0, 0]))
    with pytest.raises(ModelError, match="'end'"):
        solve_ik(rig, None, Effector(HAND, [0.5, 0, 0], point="tip"))
    with pytest.raises(ModelError, match="at least one effector"):
        solve_ik(rig, None, [])
    with pytest.raises(ModelError, match="tolerances must be positive"):
        solve_ik(rig, None, eff, tolerance=0.0)
    with pytest.raises(ModelError, match="joint="):
        solve_trajectory(rig, None, np.zeros((3, 3)))


def test_start_pose_already_on_target_is_kept(arm) -> None:
    _, rig = arm
    pose = np.array([10.0, 20, -30, -50, 10, 5, -20])
    r = solve_ik(rig, pose, Effector(HAND, _hand_end(rig, pose), point="end"))
    assert r.reached and r.iterations == 0
    np.testing.assert_array_equal(r.values, pose)


def test_solver_reuse_matches_solve_ik(arm) -> None:
    _, rig = arm
    solver = IKSolver(rig, ["hand"])
    assert solver.dof_count == 7
    t = _hand_end(rig, np.array([30.0, 10, 20, -70, 20, -10, 10]))
    a = solver.solve(None, [Effector("hand", t, point="end")])
    b = solve_ik(rig, None, Effector(HAND, t, point="end"))
    np.testing.assert_array_equal(a.values, b.values)
    assert a.reached and jt.dof_count("ball") == 3
    # The rest frames are really not aligned (the chain is not a trivially straight one).
    assert not np.allclose(quat_to_matrix(rig.rest_orient[1]), np.eye(3))
