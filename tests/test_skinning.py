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


def test_posed_smooth_skins_match_pixars_bake(tmp_path) -> None:
    """Smooth skins posed by their weights at a time equal Pixar's UsdSkel bake of the same
    file (lbs.baked.usda, baked by UsdSkel.BakeSkinning), and one joint's weights read back."""
    from pathlib import Path

    from pxr import Usd, UsdGeom

    from tests.conftest import run_cli
    from usd_artbody.binding.smooth_skin import posed_smooth_skins

    data = Path(__file__).resolve().parent / "data" / "usdskel"
    assert run_cli("new", tmp_path / "body.usda", "--from", data / "lbs.usda").code == 0
    stage = Usd.Stage.Open(str(tmp_path / "body.usda"))
    pixar = Usd.Stage.Open(str(data / "lbs.baked.usda"))
    for t in (1.0, 10.0, 30.0):
        skins = posed_smooth_skins(stage, t)
        assert sorted(s.path.rsplit("/", 1)[1] for s in skins) == [
            "Mesh",
            "MeshWithFaceVaryingNormals",
            "MeshWithNormals",
        ]
        for s in skins:
            prim = pixar.GetPrimAtPath("/Root/" + s.path.rsplit("/", 1)[1])
            pts = np.array(UsdGeom.Mesh(prim).GetPointsAttr().Get(t), dtype=np.float64)
            xf = np.array(UsdGeom.XformCache(t).GetLocalToWorldTransform(prim)).T
            np.testing.assert_allclose(s.points, pts @ xf[:3, :3].T + xf[:3, 3], atol=1e-5)
    s = skins[0]
    w = s.joint_weight("joint2")
    manual = np.array(
        [
            sum(wt for j, wt in zip(ji, wi, strict=True) if s.joint_names[j] == "joint2")
            for ji, wi in zip(s.joint_indices, s.weights, strict=True)
        ]
    )
    np.testing.assert_allclose(w, manual)
    assert 0 < w.max() <= 1


def test_render_paints_one_joints_weights(tmp_path) -> None:
    """render --color weights --joint J: the skin's faces run from blue (weight 0) to red
    (weight 1) on the heat ramp; without --joint it is one clear error."""
    from pathlib import Path

    import matplotlib.image as mpimg
    from pxr import Usd

    from tests.conftest import run_cli
    from usd_artbody.errors import ArtBodyError
    from usd_artbody.stage.render import render

    data = Path(__file__).resolve().parent / "data" / "usdskel"
    assert run_cli("new", tmp_path / "body.usda", "--from", data / "lbs.usda").code == 0
    stage = Usd.Stage.Open(str(tmp_path / "body.usda"))
    out = render(
        stage, tmp_path / "w.png", time=10.0, color_by="weights", joint="joint1", skeleton=False
    )
    img = mpimg.imread(str(out))[..., :3]
    reddish = (img[..., 0] > 0.5) & (img[..., 2] < 0.3)
    bluish = (img[..., 2] > 0.4) & (img[..., 0] < 0.3)
    assert reddish.sum() > 50 and bluish.sum() > 50
    with pytest.raises(ArtBodyError, match="needs --joint"):
        render(stage, tmp_path / "x.png", color_by="weights")
    with pytest.raises(ArtBodyError, match="no joint 'nope'"):
        render(stage, tmp_path / "y.png", color_by="weights", joint="nope")
