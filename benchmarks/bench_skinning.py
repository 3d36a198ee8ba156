"""Linear blend skinning of a 100k-point mesh (4 influences, 100 joints): our numpy LBS
(``skinning.lbs_numpy``) and our ``skinning.lbs`` (which calls ``UsdSkel.SkinPointsLBS``)
against Pixar's ``UsdSkel.SkinPointsLBS`` called directly, same inputs, results checked equal.
Target (issue 5): within 2x of Pixar's C++, or call it directly where it is the right tool.

Both sides timed by ``timing.measure`` (same warm-up and runs; medians and best).

Run:  python benchmarks/bench_skinning.py [--quick]
Last line:  RESULT skinning ratio=<numpy/pixar>
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
from pxr import Gf, UsdSkel, Vt
from timing import machine, measure, pair, repeats, require

from usd_artbody.binding.skinning import lbs, lbs_numpy
from usd_artbody.kinematics.rotations import quat_normalize, rigid_matrix


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="10,000 points, 3 runs")
    args = ap.parse_args(argv)
    repeat = repeats(args.quick)
    rng = np.random.default_rng(0)
    n_points, n_joints, k = (10_000 if args.quick else 100_000), 100, 4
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
    err_numpy = float(np.abs(lbs_numpy(pts, ji, w, skin) - ref).max())
    err_ours = float(np.abs(lbs(pts, ji, w, skin) - ref).max())
    require(err_numpy <= 2e-5, f"lbs_numpy and SkinPointsLBS differ by {err_numpy:.2e}")
    require(err_ours <= 1e-6, f"lbs and SkinPointsLBS differ by {err_ours:.2e}")
    t_pixar = measure(pixar, repeat=repeat)
    t_numpy = measure(lambda: lbs_numpy(pts, ji, w, skin), repeat=repeat)
    t_ours = measure(lambda: lbs(pts, ji, w, skin), repeat=repeat)
    print(machine())
    print(f"{n_points:,} points x {k} influences, {n_joints} joints, one frame")
    ratio = pair(
        "ours numpy (lbs_numpy) vs UsdSkel.SkinPointsLBS",
        t_numpy,
        t_pixar,
        "Pixar",
        unit="ms",
        scale=1e3,
    )
    pair(
        "ours skinning.lbs (calls Pixar's, array conversions included) vs SkinPointsLBS",
        t_ours,
        t_pixar,
        "Pixar",
        unit="ms",
        scale=1e3,
    )
    print(f"agreement: numpy {err_numpy:.1e}, lbs {err_ours:.1e}")
    print(f"RESULT skinning ratio={1 / ratio:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
