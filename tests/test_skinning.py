"""Linear blend skinning in numpy, frame by frame and all frames at once, against Pixar's
``UsdSkel.SkinPointsLBS`` (through :func:`usd_artbody.binding.skinning.lbs`) frame by frame."""

from __future__ import annotations

import numpy as np
import pytest

from usd_artbody.binding.skinning import _FRAMES_AT_ONCE, lbs, lbs_numpy
from usd_artbody.kinematics.rotations import quat_normalize, rigid_matrix


@pytest.mark.parametrize("frames", [1, _FRAMES_AT_ONCE - 1, _FRAMES_AT_ONCE, 9])
def test_numpy_lbs_equals_pixars_frame_by_frame(frames: int) -> None:
    rng = np.random.default_rng(frames)
    n_points, n_joints, k = 3000, 23, 4
    pts = rng.normal(size=(n_points, 3))
    ji = rng.integers(0, n_joints, size=(n_points, k))
    ji[:5, 1] = ji[:5, 0]  # the same joint twice in one point's influences
    w = rng.random((n_points, k))
    w /= w.sum(axis=1, keepdims=True)
    skin = np.stack(
        [
            rigid_matrix(
                quat_normalize(rng.normal(size=(n_joints, 4))), rng.normal(size=(n_joints, 3))
            )
            for _ in range(frames)
        ]
    )
    ours = lbs_numpy(pts, ji, w, skin)
    assert ours.shape == (frames, n_points, 3)
    for f in range(frames):
        pixar = lbs(pts, ji, w, skin[f])
        np.testing.assert_allclose(ours[f], pixar, atol=2e-5)
    # One frame given as (n, 4, 4) gives (N, 3).
    np.testing.assert_allclose(lbs_numpy(pts, ji, w, skin[0]), ours[0], atol=1e-12)
