"""Binding speed on generated humanoid meshes: whole binding time (``bind_facesets``: every
pass from preprocessing to the split), and for scale the time to write the result to a stage.

Cases (issue 4): a 1,000,000-triangle humanoid mesh in a few facesets on a 100-joint skeleton
(target <= 2 s), and a 500,000-triangle one on 21 joints (target <= 0.3 s); the time should
grow linearly with faces (a 250k and a 2M case show it). For scale, measured on this machine
and quoted in the issue: Blender 4.2's envelope weights take 0.87 s and its automatic weights
28 s on a 500k-triangle mesh with 21 bones.

Run:  python benchmarks/bench_binding.py
Last line:  RESULT binding seconds=<1M x 100 case>
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from pxr import Usd

import usd_artbody  # noqa: F401
from usd_artbody.binding.bind import BindOptions, bind_facesets
from usd_artbody.binding.preprocessing import skeleton_array
from usd_artbody.kinematics.rig import Rig
from usd_artbody.model.body_build import build_body
from usd_artbody.model.skeleton_spec import JointSpec, SkeletonSpec, load_template
from usd_artbody.templates.sample_data import tube_mesh


def human_with_fingers(extra: int) -> SkeletonSpec:
    """human20 plus chains of finger/toe joints hanging off the wrists and toes (*extra*)."""
    spec = load_template("human20")
    anchors = ["l_wrist", "r_wrist", "l_toe", "r_toe", "head"]
    pos = {j.name: np.array(j.position) for j in spec.joints}
    tails = {j.name: np.array(j.tail) for j in spec.joints if j.tail is not None}
    k = 0
    while k < extra:
        for a in anchors:
            if k >= extra:
                break
            base = tails.get(a, pos[a])
            direction = base - pos[a]
            direction = direction / max(np.linalg.norm(direction), 1e-9)
            parent = a
            start = base + np.array([0.0, 0.01 * (k % 5 - 2), 0.01 * (k % 3)])
            for s in range(4):
                if k >= extra:
                    break
                name = f"{a}_f{k}"
                p = start + direction * 0.025 * s
                spec.joints.append(
                    JointSpec(
                        name, parent, tuple(p), "revolute", "Y", tail=tuple(p + direction * 0.025)
                    )
                )
                parent = name
                k += 1
    return spec


def case(spec: SkeletonSpec, triangles: int, groups: int) -> tuple[float, float, int]:
    stage = Usd.Stage.CreateInMemory()
    body = build_body(stage, spec)
    rig = Rig.from_body(body)
    skel = skeleton_array(rig)
    # A few facesets, as a modeller would cut a body: torso and head, each arm, each leg.
    limbs = ["l_clavicle", "r_clavicle", "l_hip", "r_hip"]
    group_of = []
    for i in range(rig.count):
        k, g = i, 0
        while k >= 0:
            if rig.names[k] in limbs:
                g = 1 + limbs.index(rig.names[k])
                break
            k = rig.parents[k]
        group_of.append(g % groups)
    members = [[i for i in range(rig.count) if group_of[i] == g] for g in range(groups)]
    facesets = tube_mesh(skel.origins, skel.ends, members, triangles)
    tris = sum(f.triangle_count() for f in facesets)
    opts = BindOptions(calibration="none")
    bind_facesets(facesets, skel, opts)  # warm up
    best = np.inf
    for _ in range(3):
        t0 = time.perf_counter()
        result = bind_facesets(facesets, skel, opts)
        best = min(best, time.perf_counter() - t0)
    # Write to a stage, once, for the record.
    from usd_artbody.binding.stage_writer import write_binding

    t0 = time.perf_counter()
    write_binding(stage, body, result)
    write = time.perf_counter() - t0
    c = result.case_counts()
    print(f"    ({len(facesets)} facesets -> {len(result.pieces)} pieces; cases {c})")
    return best, write, tris


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small sizes only")
    args = ap.parse_args()
    big = human_with_fingers(80)
    small = human_with_fingers(1)
    assert len(big.joints) == 100 and len(small.joints) == 21
    sizes = [
        (small, 500_000, 4, "500k x 21"),
        (big, 250_000, 5, "250k x 100"),
        (big, 1_000_000, 5, "1M x 100"),
        (big, 2_000_000, 5, "2M x 100"),
    ]
    if args.quick:
        sizes = [(small, 50_000, 4, "50k x 21"), (big, 100_000, 5, "100k x 100")]
    results = {}
    for spec, tris, groups, label in sizes:
        t, w, n = case(spec, tris, groups)
        results[label] = t
        print(
            f"{label:>11}: {n:>9,} triangles, {len(spec.joints):>3} joints: binding {t:7.3f} s"
            f"  ({t / n * 1e6:.3f} us/triangle); writing the stage {w:6.2f} s"
        )
    key = "1M x 100" if "1M x 100" in results else list(results)[-1]
    print(f"RESULT binding seconds={results[key]:.3f}")


if __name__ == "__main__":
    main()
