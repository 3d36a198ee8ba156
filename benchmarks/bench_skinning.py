"""Linear blend skinning of a 100k-point mesh (4 influences, 100 joints): our numpy LBS
(``skinning.lbs_numpy``) and our ``skinning.lbs`` (which calls ``UsdSkel.SkinPointsLBS``)
against Pixar's ``UsdSkel.SkinPointsLBS`` called directly, same inputs, results checked equal.
Target (issue 5): within 2x of Pixar's C++, or call it directly where it is the right tool.

Run:  python benchmarks/bench_skinning.py
Last line:  RESULT skinning ratio=<numpy/pixar>
"""

from __future__ import annotations

import time

import numpy as np
from pxr import Gf, UsdSkel, Vt

from usd_artbody.binding.skinning import lbs, lbs_numpy
from usd_artbody.kinematics.rotations import quat_normalize, rigid_matrix


def best(fn, repeat: int = 7) -> float:
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return min(out)


def main() -> None:
    rng = np.random.default_rng(0)
    n_points, n_joints, k = 100_000, 100, 4
    pts = rng.normal(size=(n_points, 3)).astype(np.float32)
    ji = rng.integers(0, n_joints, size=(n_points, k))
    w = rng.random((n_points, k))
    w /= w.sum(axis=1, keepdims=True)
    skin = rigid_matrix(
        quat_normalize(rng.normal(size=(n_joints, 4))), rng.normal(size=(n_joints, 3))
    )
    xf = Vt.Matrix4dArray.FromNumpy(np.ascontiguousarray(skin.transpose(0, 2, 1)))
    jia = Vt.IntArray.FromNumpy(ji.reshape(-1).astype(np.int32))
    jwa = Vt.FloatArray.FromNumpy(w.reshape(-1).astype(np.float32))

    def pixar():
        p = Vt.Vec3fArray.FromNumpy(pts)
        UsdSkel.SkinPointsLBS(Gf.Matrix4d(1), xf, jia, jwa, k, p)
        return p

    ref = np.asarray(pixar())
    np.testing.assert_allclose(lbs_numpy(pts, ji, w, skin), ref, atol=2e-5)
    np.testing.assert_allclose(lbs(pts, ji, w, skin), ref, atol=1e-6)
    t_pixar = best(pixar)
    t_numpy = best(lambda: lbs_numpy(pts, ji, w, skin))
    t_ours = best(lambda: lbs(pts, ji, w, skin))
    print(f"{n_points:,} points x {k} influences, {n_joints} joints, one frame")
    print(f"  UsdSkel.SkinPointsLBS (Pixar C++)   : {t_pixar * 1e3:7.2f} ms")
    print(
        f"  ours, numpy (skinning.lbs_numpy)    : {t_numpy * 1e3:7.2f} ms  "
        f"({t_numpy / t_pixar:.2f}x Pixar)"
    )
    print(
        f"  ours, skinning.lbs (calls Pixar's)  : {t_ours * 1e3:7.2f} ms  "
        f"({t_ours / t_pixar:.2f}x Pixar, array conversions included)"
    )
    print(f"RESULT skinning ratio={t_numpy / t_pixar:.2f}")


if __name__ == "__main__":
    main()
