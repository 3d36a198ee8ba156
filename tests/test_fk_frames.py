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
