"""``fk.propagate_rigid_frames`` (frame-major input, either quaternion order) and
``fk.rigid_to_matrices`` against the 4x4 matrix propagation (``fk.propagate_matrices``, which
tests/test_kinematics.py checks against USD's ``UsdGeom.XformCache``)."""

from __future__ import annotations

import numpy as np
import pytest

from usd_artbody.kinematics import fk
from usd_artbody.kinematics.rotations import quat_normalize, quat_to_matrix

PARENTS = np.array([-1, 0, 1, 2, 1, 4, 0, 6, 7, -1, 9])


def reference(q_wxyz: np.ndarray, t: np.ndarray) -> np.ndarray:
    local = np.zeros((*q_wxyz.shape[:2], 4, 4))
    local[..., :3, :3] = quat_to_matrix(q_wxyz)
    local[..., :3, 3] = t
    local[..., 3, 3] = 1
    return fk.propagate_matrices(PARENTS, local)


@pytest.mark.parametrize("frames", [7, 200])  # the per-level and the joint-by-joint paths
@pytest.mark.parametrize("scalar_first", [True, False])
@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_frames_layout_matches_matrix_propagation(frames, scalar_first, dtype) -> None:
    rng = np.random.default_rng(frames)
    q = quat_normalize(rng.normal(size=(frames, len(PARENTS), 4)))
    t = rng.normal(size=(frames, len(PARENTS), 3))
    given = q if scalar_first else q[..., [1, 2, 3, 0]]
    wq, wt = fk.propagate_rigid_frames(
        PARENTS, given.astype(dtype), t.astype(dtype), scalar_first=scalar_first
    )
    assert wq.shape == (4, len(PARENTS), frames) and wq.dtype == dtype
    got = fk.rigid_to_matrices(wq, wt)
    want = reference(q.astype(dtype).astype(np.float64), t.astype(dtype).astype(np.float64))
    atol = 2e-5 if dtype == np.float32 else 1e-12
    np.testing.assert_allclose(got, want, atol=atol)


def test_frames_layout_refuses_children_before_parents() -> None:
    q = np.tile([1.0, 0, 0, 0], (100, 2, 1))
    with pytest.raises(ValueError, match="parents must come before"):
        fk.propagate_rigid_frames(np.array([1, -1]), q, np.zeros((100, 2, 3)))


def _sampled_body(frames: int, rng: np.random.Generator):
    """A 4-joint chain whose local transforms are time samples at 0..frames-1."""
    from pxr import Sdf, Usd

    from usd_artbody.animation.keys import write_samples
    from usd_artbody.kinematics.rig import Rig
    from usd_artbody.model.body_build import build_body
    from usd_artbody.model.skeleton_spec import JointSpec, SkeletonSpec

    spec = SkeletonSpec(
        "Chain",
        [JointSpec(f"j{i}", f"j{i - 1}" if i else None, (1.0, 0, 0), "ball") for i in range(4)],
    )
    stage = Usd.Stage.Open(Sdf.Layer.CreateAnonymous(".usda"))
    body = build_body(stage, spec)
    rig = Rig.from_body(body)
    q = quat_normalize(rng.normal(size=(frames, rig.count, 4)))
    t = rng.normal(size=(frames, rig.count, 3))
    paths = [Sdf.Path(p) for p in rig.paths]
    write_samples(body.layer, paths, np.arange(frames, dtype=np.float64), q, t)
    return stage, body, rig


def _per_time(stage, paths, times) -> tuple[np.ndarray, np.ndarray]:
    """The reference: ``Usd.Attribute.Get`` at every time, one joint at a time."""
    from usd_artbody.model.body import Joint

    q = np.empty((len(times), len(paths), 4))
    t = np.empty((len(times), len(paths), 3))
    for j, p in enumerate(paths):
        joint = Joint(stage.GetPrimAtPath(p))
        for f, time in enumerate(times):
            q[f, j], t[f, j] = joint.local_transform(float(time))
    return q, t


def test_read_local_frames_equals_per_time_reads_and_fk() -> None:
    from usd_artbody.animation.keys import read_local_frames
    from usd_artbody.kinematics.rig import read_local

    stage, body, rig = _sampled_body(30, np.random.default_rng(3))
    times, q, t = read_local_frames(body, rig)
    np.testing.assert_array_equal(times, np.arange(30.0))
    want_q, want_t = _per_time(stage, rig.paths, times)
    np.testing.assert_array_equal(q, want_q)
    np.testing.assert_array_equal(t, want_t)
    # ... and FK over the frames read in bulk is FK of read_local at one of them
    wq, wt = fk.propagate_rigid_frames(rig.parents, q, t)
    q7, t7 = read_local(body, rig, 7.0)
    one_q, one_t = fk.propagate_rigid(rig.parents, q7.T[:, :, None], t7.T[:, :, None])
    np.testing.assert_allclose(wq[:, :, 7], one_q[:, :, 0], atol=1e-12)
    np.testing.assert_allclose(wt[:, :, 7], one_t[:, :, 0], atol=1e-12)


def test_read_samples_through_a_layer_offset_and_mixed_times() -> None:
    """Samples in a sublayer reached with an offset (times scaled and shifted), one joint
    sampled at other times (USD interpolates it at the union), one joint not sampled (its
    default): every value is what ``Usd.Attribute.Get`` gives at the stage's times."""
    from pxr import Gf, Sdf, Usd

    from usd_artbody.animation.keys import read_samples

    _stage, body, rig = _sampled_body(5, np.random.default_rng(4))  # keeps the layer alive
    a, b, c = (Sdf.Path(p) for p in rig.paths[:3])
    layer = body.layer
    orient_b = b.AppendProperty("xformOp:orient")
    for time in layer.ListTimeSamplesForPath(orient_b):
        layer.EraseTimeSample(orient_b, time)
    layer.SetTimeSample(orient_b, 0.5, Gf.Quatf(1, 0, 0, 0))
    layer.SetTimeSample(orient_b, 3.5, Gf.Quatf(0, 0, 0, 1))
    translate_c = c.AppendProperty("xformOp:translate")
    for time in layer.ListTimeSamplesForPath(translate_c):
        layer.EraseTimeSample(translate_c, time)
    layer.GetAttributeAtPath(translate_c).default = Gf.Vec3d(1, 2, 3)

    root = Sdf.Layer.CreateAnonymous(".usda")
    root.subLayerPaths.append(layer.identifier)
    root.subLayerOffsets[0] = Sdf.LayerOffset(10, 2)  # stage time = 10 + 2 * layer time
    shifted = Usd.Stage.Open(root)
    times, q, t = read_samples(shifted, [a, b, c])
    np.testing.assert_array_equal(times, [10.0, 11.0, 12.0, 14.0, 16.0, 17.0, 18.0])
    want_q, want_t = _per_time(shifted, [a, b, c], times)
    np.testing.assert_allclose(q, want_q, atol=1e-7)
    np.testing.assert_allclose(t, want_t, atol=1e-12)
    np.testing.assert_array_equal(t[:, 2], np.tile([1.0, 2, 3], (7, 1)))
