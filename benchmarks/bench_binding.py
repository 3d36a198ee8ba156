"""Binding: ours (``bind_facesets``) on generated humanoid meshes, and against Blender 4.2's
envelope and bone-heat weights on the same meshes in the same run.

Speed (issue 4): whole binding time (every pass from preprocessing to the split) of a
1,000,000-triangle humanoid mesh in a few facesets on a 100-joint skeleton (target <= 2 s) and
a 500,000-triangle one on 21 joints (target <= 0.3 s); a 250k and a 2M case show the growth;
the time to write the result to a stage is shown for the record.

Against Blender: ``bpy.ops.object.parent_set(type='ARMATURE_ENVELOPE' | 'ARMATURE_AUTO')`` run
by ``blender_peer.py`` in a child process (bpy must not share a process with pxr), on the same
mesh and the same bones (heads at the joints, tails at our link ends), timed by the same helper
(same warm-up and runs) as ours. Meshes: CesiumMan (tests/data/gltf; its artist weights are
the truth, scored per face as in tests/test_binding_quality.py) and the 500k x 21 tube mesh
(no truth: the share of faces each Blender method puts on the same bone as ours).

Run:  python benchmarks/bench_binding.py [--quick] [--no-blender]
Last line:  RESULT binding seconds=<1M x 100 case> cesiumman_face=<ours face accuracy>
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from pxr import Usd
from timing import Timing, fail, machine, measure, pair, repeats, require

import usd_artbody  # noqa: F401
from usd_artbody.binding.bind import BindOptions, bind_facesets
from usd_artbody.binding.preprocessing import SkeletonArray, skeleton_array
from usd_artbody.binding.scoring import Score, face_truth, score
from usd_artbody.formats.gltf import load_gltf_skin
from usd_artbody.formats.gltf.skeleton import skeleton_spec_from_skin
from usd_artbody.kinematics.rig import Rig
from usd_artbody.model.body_build import build_body
from usd_artbody.model.faceset import FaceSet
from usd_artbody.model.skeleton_spec import JointSpec, SkeletonSpec, load_template
from usd_artbody.templates.sample_data import tube_mesh

HERE = Path(__file__).resolve().parent
CESIUMMAN = HERE.parent / "tests" / "data" / "gltf" / "CesiumMan.glb"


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


def tube_case(spec: SkeletonSpec, triangles: int, groups: int):
    """The tube humanoid of *spec* cut into facesets (torso and head, each arm, each leg):
    (stage, body, rig, skeleton array, facesets)."""
    stage = Usd.Stage.CreateInMemory()
    body = build_body(stage, spec)
    rig = Rig.from_body(body)
    skel = skeleton_array(rig)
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
    return stage, body, rig, skel, tube_mesh(skel.origins, skel.ends, members, triangles)


def case(spec: SkeletonSpec, triangles: int, groups: int, repeat: int) -> tuple[Timing, float, int]:
    """Our binding time, the time to write it to a stage (once), the triangle count."""
    from usd_artbody.binding.stage_writer import write_binding

    stage, body, _, skel, facesets = tube_case(spec, triangles, groups)
    tris = sum(f.triangle_count() for f in facesets)
    opts = BindOptions(calibration="none")
    timing = measure(lambda: bind_facesets(facesets, skel, opts), repeat=repeat)
    result = bind_facesets(facesets, skel, opts)
    t0 = time.perf_counter()
    write_binding(stage, body, result)
    write = time.perf_counter() - t0
    c = result.case_counts()
    print(f"    ({len(facesets)} facesets -> {len(result.pieces)} pieces; cases {c})")
    return timing, write, tris


def merged(facesets: list[FaceSet]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One mesh (points, counts, indices) of all *facesets*, in order."""
    offsets = np.cumsum([0] + [len(f.points) for f in facesets])
    points = np.concatenate([f.points for f in facesets])
    counts = np.concatenate([f.face_vertex_counts for f in facesets])
    indices = np.concatenate(
        [f.face_vertex_indices + o for f, o in zip(facesets, offsets, strict=False)]
    )
    return points, counts, indices


def blender(
    mesh: tuple[np.ndarray, np.ndarray, np.ndarray], skel: SkeletonArray, names, repeat: int
) -> tuple[dict[str, Timing], dict[str, np.ndarray]]:
    """Blender's envelope and bone-heat weights on *mesh* with bones along *skel*'s links:
    timings and per-face bones (see blender_peer.py)."""
    heads = np.asarray(skel.origins, dtype=np.float64)
    tails = np.asarray(skel.ends, dtype=np.float64).copy()
    extent = float(np.ptp(mesh[0], axis=0).max())
    short = np.linalg.norm(tails - heads, axis=1) < 1e-4 * extent  # Blender drops 0-length bones
    tails[short] += np.array([0.0, 0.0, 1e-2 * extent])
    with tempfile.TemporaryDirectory() as tmp:
        src, out = Path(tmp) / "in.npz", Path(tmp) / "out.npz"
        np.savez(
            src,
            points=mesh[0],
            counts=mesh[1],
            indices=mesh[2],
            heads=heads,
            tails=tails,
            parents=np.asarray(skel.parents),
            names=np.array(names),
        )
        env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(HERE), *sys.path]))
        proc = subprocess.run(
            [
                sys.executable,
                str(HERE / "blender_peer.py"),
                str(src),
                str(out),
                "--repeat",
                str(repeat),
            ],
            capture_output=True,
            text=True,
            env=env,
        )
        if proc.returncode != 0:
            last = (proc.stderr.strip().splitlines() or ["no output"])[-1]
            fail(f"Blender peer (blender_peer.py) failed: {last}")
        data = np.load(out)
        report = json.loads(str(data["report"]))
        timings = {k: Timing.from_json(v) for k, v in report.items()}
        return timings, {k: data[k] for k in report}


def scored(fs: FaceSet, predicted: np.ndarray, truth: np.ndarray, parents: np.ndarray) -> Score:
    """:func:`score`, faces without any weight (-1) counted as misses."""
    n = len(parents)
    ext = np.append(np.asarray(parents), -2)  # index n: a bone that matches nothing
    return score(fs, np.where(predicted < 0, n, predicted), truth, ext)


def against_blender(quick: bool, repeat: int) -> float:
    """CesiumMan scored against its artist weights, and a tube humanoid, ours vs Blender."""
    sk = load_gltf_skin(CESIUMMAN)
    stage = Usd.Stage.CreateInMemory()
    rig = Rig.from_body(build_body(stage, skeleton_spec_from_skin(sk, "CesiumMan")))
    skel = skeleton_array(rig)
    m = sk.meshes[0]
    fs = m.faceset
    to_rig = np.array([rig.names.index(n) for n in sk.joint_names])
    truth = to_rig[face_truth(fs, m.joints, m.weights, len(sk.joint_names))]
    opts = BindOptions(calibration="none")
    t_ours = measure(lambda: bind_facesets([fs], skel, opts), repeat=repeat)
    ours_faces = bind_facesets([fs], skel, opts).face_elements(0)
    b_times, b_faces = blender(merged([fs]), skel, rig.names, repeat)
    print(f"CesiumMan, {fs.face_count:,} faces, {rig.count} joints, scored against artist weights")
    s_ours = scored(fs, ours_faces, truth, rig.parents)
    print(f"    ours              : {s_ours}")
    for k in b_faces:
        print(f"    Blender {k:10s}: {scored(fs, b_faces[k], truth, rig.parents)}")
    for k, t in b_times.items():
        pair(f"  time, ours vs Blender {k}", t_ours, t, f"Blender {k}", unit="ms", scale=1e3)

    tris = 20_000 if quick else 500_000
    _, _, trig, tskel, facesets = tube_case(human_with_fingers(1), tris, 4)
    t_ours = measure(lambda: bind_facesets(facesets, tskel, opts), repeat=repeat)
    result = bind_facesets(facesets, tskel, opts)
    ours_faces = np.concatenate([result.face_elements(i) for i in range(len(facesets))])
    mesh = merged(facesets)
    b_times, b_faces = blender(mesh, tskel, trig.names, repeat)
    n_tri = sum(f.triangle_count() for f in facesets)
    print(f"tube humanoid, {len(mesh[1]):,} faces ({n_tri:,} triangles), {trig.count} joints")
    for k in b_faces:
        same = float(np.mean(b_faces[k] == ours_faces))
        unweighted = float(np.mean(b_faces[k] < 0))
        print(
            f"    Blender {k:10s}: {same:.1%} of faces on the same bone as ours, "
            f"{unweighted:.1%} without any weight"
        )
    for k, t in b_times.items():
        if np.mean(b_faces[k] < 0) > 0.5:  # a failed solve is no fair time to compare with
            print(
                f"  time, Blender {k}: median {t.median:.3f} s, but it left most faces without "
                "weights (failed): not compared"
            )
            continue
        pair(f"  time, ours vs Blender {k}", t_ours, t, f"Blender {k}", unit="s")
    return s_ours.face_accuracy


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small sizes, 3 runs")
    ap.add_argument("--no-blender", action="store_true", help="our speed cases only")
    args = ap.parse_args(argv)
    repeat = repeats(args.quick) if args.quick else 3
    big = human_with_fingers(80)
    small = human_with_fingers(1)
    require(len(big.joints) == 100 and len(small.joints) == 21, "skeleton sizes changed")
    sizes = [
        (small, 500_000, 4, "500k x 21"),
        (big, 250_000, 5, "250k x 100"),
        (big, 1_000_000, 5, "1M x 100"),
        (big, 2_000_000, 5, "2M x 100"),
    ]
    if args.quick:
        sizes = [(small, 50_000, 4, "50k x 21"), (big, 100_000, 5, "100k x 100")]
    print(machine())
    results = {}
    for spec, tris, groups, label in sizes:
        t, w, n = case(spec, tris, groups, repeat)
        results[label] = t.median
        print(
            f"{label:>11}: {n:>9,} triangles, {len(spec.joints):>3} joints: binding median "
            f"{t.median:7.3f} s, best {t.best:7.3f} s ({t.median / n * 1e6:.3f} us/triangle); "
            f"writing the stage {w:6.2f} s"
        )
    key = "1M x 100" if "1M x 100" in results else list(results)[-1]
    face = float("nan")
    if not args.no_blender:
        require(
            importlib.util.find_spec("bpy") is not None, "bpy missing: pip install -e .[blender]"
        )
        face = against_blender(args.quick, repeat)
    print(f"RESULT binding seconds={results[key]:.3f} cesiumman_face={face:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
