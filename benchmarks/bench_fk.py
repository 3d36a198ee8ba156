"""Forward kinematics: ours vs Pixar's UsdSkel, two pairs doing the same work.

1. **From in-memory arrays.** The same random local rotations and translations of a 100-joint
   tree over F frames, as a client holds them: numpy ``(F, n, 4)`` quaternions (x, y, z, w,
   UsdSkel's order) and ``(F, n, 3)`` translations, float32. UsdSkel's compute on its best
   path: ``UsdSkel.MakeTransforms`` + ``UsdSkel.ConcatJointTransforms`` frame by frame, from
   ``Vt`` arrays made beforehand (untimed, its native input). Ours:
   ``kinematics.fk.propagate_rigid_frames`` from the numpy arrays, the conversion to our
   structure-of-arrays layout included.
2. **End to end from each side's own animated stage.** UsdSkel: a Skeleton + SkelAnimation
   (time-sampled arrays), ``SkeletonQuery.ComputeJointSkelTransforms`` frame by frame. Ours: a
   body of the same tree whose joints carry ``xformOp:orient`` / ``xformOp:translate`` time
   samples (written by ``animation.keys.write_samples``), read back by
   ``animation.keys.read_samples`` (per attribute, the strongest spec's whole time-sample map
   in one ``GetInfo("timeSamples")`` call) and propagated by ``propagate_rigid_frames``.

Both sides of a pair are timed by ``timing.measure`` (same warm-up and runs; median and best)
and must agree (world rotation and position of every joint on sampled frames). Also timed, for
the record: one 20-joint pose through ``Rig`` (target <= 30 us). Target (issue 2): ours >= 5x.

Run:  python benchmarks/bench_fk.py [--quick] [--joints N] [--frames F]
Last line:  RESULT fk arrays=<usdskel/ours> stage=<usdskel/ours>
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
from pxr import Sdf, Usd, UsdGeom, UsdSkel, Vt
from timing import machine, measure, pair, repeats, require

from usd_artbody.animation.keys import read_samples, write_samples
from usd_artbody.kinematics import fk
from usd_artbody.kinematics.rig import Rig
from usd_artbody.kinematics.rotations import quat_normalize, quat_to_matrix
from usd_artbody.model.body_build import build_body
from usd_artbody.model.skeleton_spec import JointSpec, SkeletonSpec, load_template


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


def joint_paths(parents: np.ndarray) -> list[str]:
    names: list[str] = []
    for i, p in enumerate(parents):
        names.append(f"j{i}" if p < 0 else f"{names[p]}/j{i}")
    return names


def usdskel_stage(parents: np.ndarray, qxyzw: np.ndarray, t: np.ndarray) -> Usd.Stage:
    """Skeleton + SkelAnimation with per-frame rotation/translation arrays (scales constant)."""
    frames, n = qxyzw.shape[:2]
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.SetStageUpAxis(stage, "Y")
    root = UsdSkel.Root.Define(stage, "/Root")
    stage.SetDefaultPrim(root.GetPrim())
    names = Vt.TokenArray(joint_paths(parents))
    skel = UsdSkel.Skeleton.Define(stage, "/Root/Skel")
    skel.CreateJointsAttr(names)
    eye = Vt.Matrix4dArray.FromNumpy(np.tile(np.eye(4), (n, 1, 1)))
    skel.CreateBindTransformsAttr(eye)
    skel.CreateRestTransformsAttr(eye)
    anim = UsdSkel.Animation.Define(stage, "/Root/Skel/Anim")
    anim.CreateJointsAttr(names)
    rot = anim.CreateRotationsAttr().GetPath()
    tr = anim.CreateTranslationsAttr().GetPath()
    anim.CreateScalesAttr().Set(Vt.Vec3hArray.FromNumpy(np.ones((n, 3), dtype=np.float16)))
    layer = stage.GetRootLayer()
    with Sdf.ChangeBlock():
        for f in range(frames):
            layer.SetTimeSample(rot, f, Vt.QuatfArray.FromNumpy(qxyzw[f]))
            layer.SetTimeSample(tr, f, Vt.Vec3fArray.FromNumpy(t[f]))
    UsdSkel.BindingAPI.Apply(skel.GetPrim()).CreateAnimationSourceRel().SetTargets([anim.GetPath()])
    stage.SetStartTimeCode(0)
    stage.SetEndTimeCode(frames - 1)
    return stage


def our_stage(parents: np.ndarray, qxyzw: np.ndarray, t: np.ndarray) -> tuple[Usd.Stage, Rig]:
    """A body of the same tree, its joints' local transforms as time samples."""
    frames = qxyzw.shape[0]
    spec = SkeletonSpec(
        "Bench",
        [
            JointSpec(f"j{i}", None if p < 0 else f"j{p}", (0.0, 0.0, 0.0), "ball")
            for i, p in enumerate(parents)
        ],
    )
    stage = Usd.Stage.Open(Sdf.Layer.CreateAnonymous(".usda"))
    body = build_body(stage, spec)
    rig = Rig.from_body(body)
    index = [int(name[1:]) for name in rig.names]  # the body may order joints otherwise
    write_samples(
        body.layer,
        [Sdf.Path(p) for p in rig.paths],
        np.arange(frames, dtype=np.float64),
        qxyzw[:, index][..., [3, 0, 1, 2]],
        t[:, index],
    )
    return stage, rig


def ours_from_stage(
    stage: Usd.Stage, rig: Rig, order: np.ndarray, frames: int
) -> tuple[np.ndarray, np.ndarray]:
    """Read every joint's orient/translate samples (``animation.keys.read_samples``: one
    ``GetInfo("timeSamples")`` per attribute), propagate in the rig's joint order, and return
    world (4, n, F) / (3, n, F) with joint ``jI`` in column I (``order``: rig index of each)."""
    times, q, t = read_samples(stage, rig.paths)
    require(len(times) == frames, f"read {len(times)} frames, wrote {frames}")
    wq, wt = fk.propagate_rigid_frames(rig.parents, q.astype(np.float32), t.astype(np.float32))
    return np.take(wq, order, axis=1), np.take(wt, order, axis=1)


def usdskel_query(stage: Usd.Stage) -> UsdSkel.SkeletonQuery:
    cache = UsdSkel.Cache()
    cache.Populate(UsdSkel.Root(stage.GetPrimAtPath("/Root")), Usd.PrimDefaultPredicate)
    return cache.GetSkelQuery(UsdSkel.Skeleton(stage.GetPrimAtPath("/Root/Skel")))


def disagreement(wq: np.ndarray, wt: np.ndarray, ref: list, frames: np.ndarray) -> float:
    """Largest difference, relative to the largest position, between our world (Q, T) and
    UsdSkel's row-vector matrices ``ref`` (one per frame in *frames*)."""
    m = np.array([np.array(r) for r in ref]).transpose(0, 1, 3, 2)  # column-vector
    rot = quat_to_matrix(wq[:, :, frames].transpose(2, 1, 0).astype(np.float64))
    pos = wt[:, :, frames].transpose(2, 1, 0)
    scale = np.abs(m[..., :3, 3]).max()
    return max(np.abs(rot - m[..., :3, :3]).max(), np.abs(pos - m[..., :3, 3]).max() / scale)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="30 joints x 300 frames, 3 runs")
    ap.add_argument("--joints", type=int)
    ap.add_argument("--frames", type=int)
    args = ap.parse_args(argv)
    n = args.joints or (30 if args.quick else 100)
    frames = args.frames or (300 if args.quick else 2000)
    repeat = repeats(args.quick)
    rng = np.random.default_rng(0)
    parents = make_tree(n, rng)
    qxyzw = quat_normalize(rng.normal(size=(frames, n, 4))).astype(np.float32)
    t = rng.normal(size=(frames, n, 3)).astype(np.float32)
    print(machine())
    print(f"{n} joints x {frames} frames, float32 inputs; times per frame")
    check = np.unique(np.linspace(0, frames - 1, min(frames, 200)).astype(int))

    # 1. From in-memory arrays.
    topo = UsdSkel.Topology(Vt.IntArray(parents.tolist()))
    vt_q = [Vt.QuatfArray.FromNumpy(qxyzw[f]) for f in range(frames)]
    vt_t = [Vt.Vec3fArray.FromNumpy(t[f]) for f in range(frames)]
    vt_s = Vt.Vec3hArray.FromNumpy(np.ones((n, 3), dtype=np.float16))
    make, concat = UsdSkel.MakeTransforms, UsdSkel.ConcatJointTransforms

    def peer_arrays() -> list:
        return [concat(topo, make(a, b, vt_s)) for a, b in zip(vt_t, vt_q, strict=True)]

    def ours_arrays() -> tuple[np.ndarray, np.ndarray]:
        return fk.propagate_rigid_frames(parents, qxyzw, t, scalar_first=False)

    peer_a = measure(peer_arrays, repeat=repeat)
    ours_a = measure(ours_arrays, repeat=repeat)
    ref = peer_arrays()
    wq, wt = ours_arrays()
    err_a = disagreement(wq, wt, [ref[f] for f in check], check)
    require(err_a < 1e-5, f"fk from arrays: ours and UsdSkel disagree ({err_a:.2e})")
    us = 1e6
    ratio_a = pair(
        "1. from in-memory arrays (MakeTransforms + ConcatJointTransforms vs "
        "propagate_rigid_frames, layout conversion included)",
        ours_a,
        peer_a,
        "UsdSkel",
        per=frames,
        unit="us/frame",
        scale=us,
    )
    print(f"    agreement: {err_a:.1e} (rotation entries; positions relative to the largest)")
    record = measure(lambda: fk.rigid_to_matrices(*ours_arrays()), repeat=repeat)
    print(
        f"    for the record, ours then 4x4 matrices (F, n, 4, 4): median "
        f"{record.median / frames * us:.3f} us/frame"
    )

    # 2. End to end from each side's own stage.
    skel_stage = usdskel_stage(parents, qxyzw, t)
    query = usdskel_query(skel_stage)
    stage, rig = our_stage(parents, qxyzw, t)
    skel_tf = query.ComputeJointSkelTransforms

    def peer_stage() -> list:
        return [skel_tf(f) for f in range(frames)]

    peer_b = measure(peer_stage, repeat=repeat)
    order = np.argsort([int(name[1:]) for name in rig.names])  # rig index of joint jI
    ours_b = measure(lambda: ours_from_stage(stage, rig, order, frames), repeat=repeat)
    ref = peer_stage()
    wq, wt = ours_from_stage(stage, rig, order, frames)
    err_b = disagreement(wq, wt, [ref[f] for f in check], check)
    require(err_b < 1e-5, f"fk from stages: ours and UsdSkel disagree ({err_b:.2e})")
    ratio_b = pair(
        "2. end to end from each side's animated stage (SkeletonQuery.ComputeJointSkelTransforms "
        "vs keys.read_samples + propagate_rigid_frames)",
        ours_b,
        peer_b,
        "UsdSkel",
        per=frames,
        unit="us/frame",
        scale=us,
    )
    print(f"    agreement: {err_b:.1e}")

    # One 20-joint pose through the Rig (human20), for the record (target <= 30 us).
    hstage = Usd.Stage.CreateInMemory()  # kept alive while the rig's prims are read
    hrig = Rig.from_body(build_body(hstage, load_template("human20")))
    values = hrig.clamp(rng.uniform(-40, 40, size=hrig.dof_offsets[-1]))
    one = measure(lambda: hrig.fk(values), repeat=200 if args.quick else 2000)
    print(
        f"one 20-joint pose, Rig.fk from DOF values: median {one.median * us:.1f} us, best "
        f"{one.best * us:.1f} us ({len(one.runs)} runs)"
    )
    print(f"target: ours >= 5x UsdSkel: arrays {ratio_a:.2f}x, stage {ratio_b:.2f}x")
    print(f"RESULT fk arrays={ratio_a:.2f} stage={ratio_b:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
