"""Forward kinematics: ours (batched over frames) vs Pixar's UsdSkel (per frame).

A 100-joint tree with a 10,000-frame animation is authored once as UsdSkel (Skeleton +
SkelAnimation, time-sampled arrays). UsdSkel's ``SkeletonQuery.ComputeJointWorldTransforms``
then runs frame by frame (as a client of UsdSkel would); ours propagates all frames at once
from the same local transforms (``kinematics.fk.propagate_rigid``, float32 and float64). Both
must agree. Also timed: one 20-joint pose (the human20 template) through ``Rig``.

Run:  python benchmarks/bench_fk.py [--frames N]
Last line:  RESULT fk ratio=<usdskel_time/ours>
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, UsdSkel, Vt

import usd_artbody  # noqa: F401
from usd_artbody.kinematics import fk
from usd_artbody.kinematics.rig import Rig
from usd_artbody.kinematics.rotations import quat_normalize, quat_to_matrix
from usd_artbody.model.body_build import build_body
from usd_artbody.model.skeleton_spec import load_template


def make_tree(n: int, rng: np.random.Generator) -> np.ndarray:
    """A humanoid-like tree: chains of 3-8 joints branching off earlier joints."""
    parents = [-1]
    while len(parents) < n:
        start = int(rng.integers(0, len(parents)))
        for _ in range(int(rng.integers(3, 9))):
            if len(parents) >= n:
                break
            parents.append(start)
            start = len(parents) - 1
    return np.array(parents)


def author_usdskel(path: str, parents: np.ndarray, q: np.ndarray, t: np.ndarray) -> Usd.Stage:
    """Skeleton + SkelAnimation with per-frame rotation/translation/scale arrays."""
    frames, n = q.shape[:2]
    stage = Usd.Stage.CreateNew(path)
    UsdGeom.SetStageUpAxis(stage, "Y")
    root = UsdSkel.Root.Define(stage, "/Root")
    stage.SetDefaultPrim(root.GetPrim())
    names = []
    for i, p in enumerate(parents):
        names.append(f"j{i}" if p < 0 else f"{names[p]}/j{i}")
    skel = UsdSkel.Skeleton.Define(stage, "/Root/Skel")
    skel.CreateJointsAttr(Vt.TokenArray(names))
    eye = Gf.Matrix4d(1)
    skel.CreateBindTransformsAttr(Vt.Matrix4dArray([eye] * n))
    skel.CreateRestTransformsAttr(Vt.Matrix4dArray([eye] * n))
    anim = UsdSkel.Animation.Define(stage, "/Root/Skel/Anim")
    anim.CreateJointsAttr(Vt.TokenArray(names))
    rot = anim.CreateRotationsAttr()
    tr = anim.CreateTranslationsAttr()
    sc = anim.CreateScalesAttr()
    sc.Set(Vt.Vec3hArray.FromNumpy(np.ones((n, 3), dtype=np.float16)))
    layer = stage.GetRootLayer()
    qxyzw = np.ascontiguousarray(q[..., [1, 2, 3, 0]].astype(np.float32))
    t32 = np.ascontiguousarray(t.astype(np.float32))
    with Sdf.ChangeBlock():
        for f in range(frames):
            layer.SetTimeSample(rot.GetPath(), f, Vt.QuatfArray.FromNumpy(qxyzw[f]))
            layer.SetTimeSample(tr.GetPath(), f, Vt.Vec3fArray.FromNumpy(t32[f]))
    UsdSkel.BindingAPI.Apply(skel.GetPrim()).CreateAnimationSourceRel().SetTargets([anim.GetPath()])
    stage.SetStartTimeCode(0)
    stage.SetEndTimeCode(frames - 1)
    stage.Save()
    return stage


def usdskel_world(stage: Usd.Stage, frames: int) -> tuple[float, np.ndarray]:
    cache = UsdSkel.Cache()
    root = UsdSkel.Root(stage.GetPrimAtPath("/Root"))
    cache.Populate(root, Usd.PrimDefaultPredicate)
    query = cache.GetSkelQuery(UsdSkel.Skeleton(stage.GetPrimAtPath("/Root/Skel")))
    xf = UsdGeom.XformCache()
    out = []
    t0 = time.perf_counter()
    for f in range(frames):
        xf.SetTime(f)
        out.append(query.ComputeJointWorldTransforms(xf))
    elapsed = time.perf_counter() - t0
    return elapsed, np.array([np.array(m) for m in out[:: max(1, frames // 200)]])


def timings(fn, repeat: int = 5) -> list[float]:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return times


def best_of(fn, repeat: int = 5) -> float:
    return min(timings(fn, repeat))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--joints", type=int, default=100)
    ap.add_argument("--frames", type=int, default=10_000)
    ap.add_argument("--out", default="/tmp/bench_fk_usdskel.usdc")
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    n, frames = args.joints, args.frames
    parents = make_tree(n, rng)
    q = quat_normalize(rng.normal(size=(frames, n, 4)))
    t = rng.normal(size=(frames, n, 3))
    stage = author_usdskel(args.out, parents, q, t)
    # Both sides from the same float32 data.
    q = q.astype(np.float32).astype(np.float64)
    t = t.astype(np.float32).astype(np.float64)

    usd_s, usd_sample = usdskel_world(stage, frames)

    lv = fk.levels(parents)
    soa = {
        dt: (
            np.ascontiguousarray(q.transpose(2, 1, 0).astype(dt)),
            np.ascontiguousarray(t.transpose(2, 1, 0).astype(dt)),
        )
        for dt in (np.float32, np.float64)
    }
    ours = {}
    results = {}
    for dt, (qq, tt) in soa.items():
        ours[dt] = best_of(lambda qq=qq, tt=tt: fk.propagate_rigid(parents, qq, tt, level_index=lv))
        results[dt] = fk.propagate_rigid(parents, qq, tt, level_index=lv)
    # Layout conversion from (frames, joints, 4) as a client would hold it, for the record.
    convert = best_of(
        lambda: (
            np.ascontiguousarray(q.transpose(2, 1, 0).astype(np.float32)),
            np.ascontiguousarray(t.transpose(2, 1, 0).astype(np.float32)),
        )
    )

    # Agreement with UsdSkel on sampled frames (Gf matrices are row-vector: transpose).
    step = max(1, frames // 200)
    worst = 0.0
    for dt, (wq, wt) in results.items():
        rot = quat_to_matrix(wq[:, :, ::step].transpose(2, 1, 0).astype(np.float64))
        pos = wt[:, :, ::step].transpose(2, 1, 0)
        ref = usd_sample.transpose(0, 1, 3, 2)
        err = max(np.abs(rot - ref[..., :3, :3]).max(), np.abs(pos - ref[..., :3, 3]).max())
        scale = np.abs(ref[..., :3, 3]).max()
        print(
            f"agreement {np.dtype(dt).name}: max abs error {err:.2e} (positions up to {scale:.1f})"
        )
        worst = max(worst, err / scale)
    assert worst < 1e-4, "ours and UsdSkel disagree"

    # One 20-joint pose through the Rig (human20 template), from DOF values and from locals.
    hstage = Usd.Stage.CreateInMemory()
    rig = Rig.from_body(build_body(hstage, load_template("human20")))
    values = rig.clamp(rng.uniform(-40, 40, size=rig.dof_offsets[-1]))
    hq, ht = rig.local_from_dofs(values)
    one_local = best_of(lambda: rig.world_matrices(hq, ht), 200)
    dofs_times = timings(lambda: rig.fk(values), 2000)
    one_dofs, one_dofs_median = min(dofs_times), float(np.median(dofs_times))
    dm, rounds = rig._compiled()
    one_fast = best_of(lambda: dm.world_matrices_one(rounds, values, None), 2000)
    hsoa = (np.ascontiguousarray(hq.T[:, :, None]), np.ascontiguousarray(ht.T[:, :, None]))
    one_rigid = best_of(lambda: fk.propagate_rigid(rig.parents, *hsoa), 200)

    per = lambda s: s / frames * 1e6  # noqa: E731
    print(
        f"machine: {platform.machine()}, {os.cpu_count()} cores, numpy {np.__version__}, "
        f"usd {'.'.join(map(str, Usd.GetVersion()))}"
    )
    print(f"{n} joints x {frames} frames")
    print(f"  UsdSkel ComputeJointWorldTransforms per frame : {per(usd_s):8.2f} us/frame")
    print(
        f"  ours propagate_rigid float32 (all frames)     : {per(ours[np.float32]):8.2f} us/frame"
    )
    print(
        f"  ours propagate_rigid float64 (all frames)     : {per(ours[np.float64]):8.2f} us/frame"
    )
    print(f"  (layout conversion (F,n,4)->(4,n,F) float32   : {per(convert):8.2f} us/frame)")
    print("one 20-joint pose (human20):")
    print(f"  Rig.world_matrices from local transforms      : {one_local * 1e6:8.1f} us")
    print(
        f"  Rig.fk from DOF values (world matrices copy)  : {one_dofs * 1e6:8.1f} us best, "
        f"{one_dofs_median * 1e6:.1f} us median of 2000"
    )
    print(f"  DofMap.world_matrices_one (Rig.fk's core)     : {one_fast * 1e6:8.1f} us")
    print(f"  propagate_rigid, one frame                    : {one_rigid * 1e6:8.1f} us")
    ratio = usd_s / ours[np.float32]
    print(f"ratio usdskel/ours (float32): {ratio:.2f}; float64: {usd_s / ours[np.float64]:.2f}")
    print(f"RESULT fk ratio={ratio:.2f}")


if __name__ == "__main__":
    main()
