"""Forward kinematics against hand-computed answers and against USD's own XformCache."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from pxr import Gf, Usd, UsdGeom

from tests.helpers import planar_arm
from usd_artbody.kinematics import fk
from usd_artbody.kinematics.rig import Rig, read_local
from usd_artbody.kinematics.rotations import (
    euler_to_quat,
    quat_normalize,
    quat_to_euler,
    quat_to_matrix,
    rigid_matrix,
)
from usd_artbody.model import joint_types as jt
from usd_artbody.model.body import Body
from usd_artbody.model.body_build import build_body
from usd_artbody.model.skeleton_spec import from_json


def test_three_link_planar_arm_hand_computed() -> None:
    stage = Usd.Stage.CreateInMemory()
    body = build_body(stage, from_json(planar_arm()))
    rig = Rig.from_body(body)
    assert list(rig.link_lengths) == [1.0, 2.0, 3.0]
    t1, t2, t3 = 30.0, 45.0, -60.0
    world = rig.fk(np.array([t1, t2, t3]))
    origin, end = rig.link_points(world)
    r = math.radians
    # Hand computation: each link of length L turns by the sum of the angles before it.
    p1 = (math.cos(r(t1)), math.sin(r(t1)))
    p2 = (p1[0] + 2 * math.cos(r(t1 + t2)), p1[1] + 2 * math.sin(r(t1 + t2)))
    p3 = (p2[0] + 3 * math.cos(r(t1 + t2 + t3)), p2[1] + 3 * math.sin(r(t1 + t2 + t3)))
    np.testing.assert_allclose(origin[1], [*p1, 0], atol=1e-12)
    np.testing.assert_allclose(origin[2], [*p2, 0], atol=1e-12)
    np.testing.assert_allclose(end[2], [*p3, 0], atol=1e-12)
    # And the same pose authored on the stage reads back through USD's XformCache.
    for j, v in zip(body.joints(), (t1, t2, t3), strict=True):
        j.set_dof_values([v])
    cache = UsdGeom.XformCache()
    m = np.array(cache.GetLocalToWorldTransform(body.joint("c").prim)).T
    np.testing.assert_allclose((m @ [3, 0, 0, 1])[:3], [*p3, 0], atol=1e-6)


def _random_tree(stage: Usd.Stage, rng: np.random.Generator, n: int) -> tuple[Body, dict]:
    body = Body.create(stage, "Random")
    joints = []
    values = {}
    for i in range(n):
        parent = None if i == 0 else joints[int(rng.integers(0, i))]
        jtype = str(rng.choice(jt.JOINT_TYPES))
        axis = str(rng.choice(["X", "Y", "Z"]))
        order = str(rng.choice(["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"]))
        j = body.add_joint(
            parent,
            f"j{i}",
            joint_type=jtype,
            axis=axis,
            rotation_order=order,
            rest_translate=rng.normal(size=3),
            rest_orient=quat_normalize(rng.normal(size=4)),
            link_length=float(rng.uniform(0.1, 2)),
        )
        v = rng.uniform(-80, 80, size=jt.dof_count(jtype))
        j.set_dof_values(v)
        joints.append(j)
        values[f"j{i}"] = v
    return body, values


@pytest.mark.parametrize("n,seed", [(1, 0), (7, 1), (50, 2), (200, 3)])
def test_random_trees_match_xform_cache(n: int, seed: int, tmp_path: Path) -> None:
    rng = np.random.default_rng(seed)
    stage = Usd.Stage.CreateNew(str(tmp_path / "random.usda"))
    body, by_name = _random_tree(stage, rng, n)
    body.prim.GetAttribute("xformOp:translate").Set(Gf.Vec3d(1, -2, 3))
    body.prim.GetAttribute("xformOp:scale").Set(Gf.Vec3f(2, 2, 2))
    stage.Save()
    stage = Usd.Stage.Open(str(tmp_path / "random.usda"))  # read back from disk
    body = Body.find(stage)
    rig = Rig.from_body(body)
    cache = UsdGeom.XformCache()
    ref = np.array(
        [np.array(cache.GetLocalToWorldTransform(stage.GetPrimAtPath(p))).T for p in rig.paths]
    )
    q, t = read_local(body, rig)
    ours = rig.world_matrices(q, t)
    scale = np.abs(ref).max()
    assert np.abs(ours - ref).max() <= 1e-6 * scale
    # From the DOF values themselves (not the float-rounded stage values): float32 accuracy.
    values = np.concatenate([by_name[name] for name in rig.names])
    from_dofs = rig.fk(values)
    assert np.abs(from_dofs - ref).max() <= 1e-4 * scale
    # The compiled path equals the per-joint reference, for one pose and for many.
    qd, td = rig.local_from_dofs(values)
    reference = rig.world_matrices(qd, td)
    np.testing.assert_allclose(from_dofs, reference, atol=1e-9 * scale)
    batch = np.stack([values, values * 0.5, np.zeros_like(values)])
    qb, tb = rig.local_from_dofs(batch)
    np.testing.assert_allclose(rig.fk(batch), rig.world_matrices(qb, tb), atol=1e-9 * scale)
    # DOF values read back from the stage reproduce the pose.
    back = rig.dofs_from_local(q, t)
    np.testing.assert_allclose(rig.fk(back), ref, atol=1e-4 * scale)


def test_rigid_propagation_equals_matrices() -> None:
    rng = np.random.default_rng(5)
    n, frames = 60, 17
    parents = np.array([-1] + [int(rng.integers(0, i)) for i in range(1, n)])
    q = quat_normalize(rng.normal(size=(frames, n, 4)))
    t = rng.normal(size=(frames, n, 3))
    root_q = quat_normalize(rng.normal(size=4))
    root_t = rng.normal(size=3)
    root = rigid_matrix(root_q, root_t)
    root[:3, :3] *= 1.5
    ref = fk.propagate_matrices(parents, rigid_matrix(q, t), root)
    for dtype, tol in ((np.float64, 1e-10), (np.float32, 1e-4)):
        wq, wt = fk.propagate_rigid(
            parents,
            q.transpose(2, 1, 0).astype(dtype),
            t.transpose(2, 1, 0).astype(dtype),
            root_q,
            root_t,
            1.5,
        )
        assert wq.dtype == dtype
        rot = quat_to_matrix(wq.transpose(2, 1, 0).astype(np.float64)) * 1.5
        np.testing.assert_allclose(rot, ref[..., :3, :3], atol=tol * 10)
        np.testing.assert_allclose(wt.transpose(2, 1, 0), ref[..., :3, 3], atol=tol * 10)


@pytest.mark.parametrize("order", ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"])
def test_euler_order_matches_usdgeom_rotate_ops(order: str) -> None:
    rng = np.random.default_rng(hash(order) % 1000)
    angles = rng.uniform(-85, 85, size=3)
    stage = Usd.Stage.CreateInMemory()
    x = UsdGeom.Xform.Define(stage, "/X")
    op = x.AddXformOp(getattr(UsdGeom.XformOp, f"TypeRotate{order}"))
    op.Set(Gf.Vec3f(*map(float, angles)))
    ref = np.array(x.GetLocalTransformation(Usd.TimeCode.Default())).T[:3, :3]
    np.testing.assert_allclose(quat_to_matrix(euler_to_quat(angles, order)), ref, atol=1e-6)
    np.testing.assert_allclose(
        quat_to_euler(euler_to_quat(angles, order), order), angles, atol=1e-9
    )


@pytest.mark.parametrize("jtype", jt.JOINT_TYPES)
@pytest.mark.parametrize("axis", ["X", "Y", "Z"])
def test_dof_round_trip(jtype: str, axis: str) -> None:
    rng = np.random.default_rng(7)
    values = rng.uniform(-80, 80, size=(50, jt.dof_count(jtype)))
    rest_t = rng.normal(size=3)
    rest_q = quat_normalize(rng.normal(size=4))
    q, t = jt.local_from_dofs(jtype, axis, "ZXY", rest_t, rest_q, values)
    back = jt.dofs_from_local(jtype, axis, "ZXY", rest_t, rest_q, q, t)
    np.testing.assert_allclose(back, values, atol=1e-9)


def test_revolute_dof_is_rotation_about_its_axis() -> None:
    q, t = jt.local_from_dofs("revolute", "Y", "XYZ", [1, 2, 3], [1, 0, 0, 0], [[90.0]])
    np.testing.assert_allclose(quat_to_matrix(q[0]) @ [1, 0, 0], [0, 0, -1], atol=1e-12)
    np.testing.assert_allclose(t[0], [1, 2, 3])
    _, t = jt.local_from_dofs("prismatic", "Z", "XYZ", [0, 0, 0], [1, 0, 0, 0], [[2.5]])
    np.testing.assert_allclose(t[0], [0, 0, 2.5])
    assert [d.name for d in jt.dofs_of("universal", "Z")] == ["rotZ", "rotX"]
    assert [d.name for d in jt.dofs_of("free")] == [
        "transX",
        "transY",
        "transZ",
        "rotX",
        "rotY",
        "rotZ",
    ]
    assert jt.dofs_of("fixed") == ()


def test_limits_clamp_or_raise() -> None:
    from usd_artbody.errors import LimitError

    lo, hi = np.array([-10.0, 0.0]), np.array([10.0, 5.0])
    np.testing.assert_allclose(jt.apply_limits([20, -1], lo, hi, "clamp"), [10, 0])
    with pytest.raises(LimitError, match="rotY = -1 is outside"):
        jt.apply_limits([5, -1], lo, hi, "raise", names=("rotX", "rotY"))
    np.testing.assert_allclose(jt.apply_limits([5, 1], lo, hi, "raise"), [5, 1])


def test_template_json_is_the_documented_format() -> None:
    from importlib import resources

    for name in ("human20", "quadruped"):
        data = json.loads(
            resources.files("usd_artbody.templates").joinpath(f"{name}.json").read_text()
        )
        spec = from_json(data, name)
        assert spec.to_json()["joints"][0]["name"] == data["joints"][0]["name"]
    assert (
        len(
            from_json(
                json.loads(
                    resources.files("usd_artbody.templates").joinpath("human20.json").read_text()
                )
            ).joints
        )
        == 20
    )
