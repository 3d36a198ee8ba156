"""Binding quality side by side with Blender 4.2's automatic weights (bone heat), on models with
artist weights nobody here wrote: CesiumMan, RiggedSimple, SimpleSkin (glTF, tests/data/gltf)
and MakeHuman (OBJ + .mhskel, scored against the .mhw; tests/data/makehuman).

Both sides get the same mesh and the same bones, weights stripped:

- **ours**: :func:`usd_artbody.binding.smooth.smooth_bind` (bone heat + deforming-bone
  detection), rigid faces the argmax of the field;
- **Blender**: the same glTF (``import_scene.gltf``) or OBJ (``wm.obj_import``, armature built
  from the same heads and tails), vertex groups removed, ``parent_set(type='ARMATURE_AUTO')``;
  once as imported and once with seams merged (``mesh.remove_doubles``) first — the better
  variant is the one compared. Blender runs in a subprocess (this file with
  ``--blender-worker``) so its state does not leak; its weights come back per vertex and are
  matched to ours by position.

Figures per model and side: face accuracy, area-weighted, neighbour-tolerant (the truth's
parent or child also counts), L1 (per vertex sum of |ours - artist| over joints, 0..2, mean),
unweighted vertices, seconds, peak memory (MiB, the process's max RSS for Blender, tracemalloc
for ours).

Run:  python benchmarks/bench_binding_quality.py [--quick] [--no-blender]
Last line:  RESULT binding_quality <model>=<ours face %> ...
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
GLTF = ROOT / "tests" / "data" / "gltf"
MH = ROOT / "tests" / "data" / "makehuman"
MODELS = ("CesiumMan", "RiggedSimple", "SimpleSkin", "MakeHuman")


# --- the models -------------------------------------------------------------------------------
def load_model(name: str) -> dict:
    """Mesh (FaceSet), bones (names, parents, heads, tails), artist weights (V x J)."""
    from pxr import Usd

    from usd_artbody.binding.preprocessing import skeleton_array
    from usd_artbody.kinematics.rig import Rig
    from usd_artbody.model.body_build import build_body

    if name == "MakeHuman":
        from usd_artbody.formats.makehuman import (
            obj_used_vertices,
            obj_vertices,
            read_mhskel,
            read_mhw,
        )
        from usd_artbody.formats.obj import load_obj

        obj = MH / "makehuman_body.obj"
        v = obj_vertices(obj)
        spec = read_mhskel(MH / "default.mhskel", v)
        stage = Usd.Stage.CreateInMemory()
        rig = Rig.from_body(build_body(stage, spec))
        (fs,) = load_obj(obj)
        artist = read_mhw(MH / "default_weights.mhw", list(rig.names), len(v))
        artist = artist[obj_used_vertices(obj)].astype(np.float64)
        source = obj
    else:
        from usd_artbody.formats.gltf import load_gltf_skin
        from usd_artbody.formats.gltf.skeleton import skeleton_spec_from_skin

        source = next(GLTF.glob(f"{name}.gl*"))
        sk = load_gltf_skin(source)
        stage = Usd.Stage.CreateInMemory()
        rig = Rig.from_body(build_body(stage, skeleton_spec_from_skin(sk, name)))
        to_rig = np.array([rig.names.index(n) for n in sk.joint_names])
        m = sk.meshes[0]
        fs = m.faceset
        artist = np.zeros((len(fs.points), rig.count))
        rows = np.repeat(np.arange(len(fs.points)), m.joints.shape[1])
        np.add.at(artist, (rows, to_rig[m.joints].reshape(-1)), m.weights.reshape(-1))
    sa = skeleton_array(rig)
    artist /= np.maximum(artist.sum(axis=1, keepdims=True), 1e-12)
    return {
        "name": name,
        "source": source,
        "faceset": fs,
        "names": list(rig.names),
        "parents": sa.parents,
        "origins": sa.origins,
        "ends": sa.ends,
        "artist": artist,
    }


def figures(model: dict, weights: np.ndarray, seconds: float, peak_mib: float) -> dict:
    """Scores of a (V x J) weight matrix against the artist's."""
    from usd_artbody.binding.bone_heat import face_joints
    from usd_artbody.binding.scoring import score

    fs, art = model["faceset"], model["artist"]
    k = min(8, art.shape[1])
    order = np.argsort(-art, axis=1)[:, :k]
    truth = face_joints(
        fs.face_vertex_counts,
        fs.face_vertex_indices,
        order,
        np.take_along_axis(art, order, axis=1),
    )
    ko = np.argsort(-weights, axis=1)[:, :k]
    kw = np.take_along_axis(weights, ko, axis=1)
    unweighted = kw.sum(axis=1) <= 0
    pred = face_joints(fs.face_vertex_counts, fs.face_vertex_indices, ko, kw)
    pred[pred < 0] = -1
    dead_faces = np.zeros(fs.face_count, dtype=bool)
    starts = np.concatenate(([0], np.cumsum(fs.face_vertex_counts)[:-1]))
    dead_faces = np.logical_and.reduceat(unweighted[fs.face_vertex_indices], starts)
    pred = np.where(dead_faces, len(model["names"]), pred)  # an unweighted face is never right
    parents = np.concatenate([model["parents"], [-1]])
    s = score(fs, pred, truth, parents)
    norm = weights / np.maximum(weights.sum(axis=1, keepdims=True), 1e-12)
    return {
        "faces": s.faces,
        "face": round(100 * s.face_accuracy, 1),
        "area": round(100 * s.area_accuracy, 1),
        "neighbour": round(100 * s.neighbour_accuracy, 1),
        "L1": round(float(np.abs(norm - art).sum(axis=1).mean()), 3),
        "unweighted": int(unweighted.sum()),
        "seconds": round(seconds, 2),
        "peakMiB": round(peak_mib, 1),
    }


def ours(model: dict) -> dict:
    from usd_artbody.binding.smooth import smooth_bind

    fs = model["faceset"]
    tracemalloc.start()
    t = time.perf_counter()
    res = smooth_bind(
        fs.points,
        fs.triangulated(),
        model["origins"],
        model["ends"],
        model["parents"],
        model["names"],
    )
    dt = time.perf_counter() - t
    peak = tracemalloc.get_traced_memory()[1] / 2**20
    tracemalloc.stop()
    out = figures(model, res.heat.dense(len(model["names"])).astype(np.float64), dt, peak)
    out["excluded"] = len(res.deforming.reasons)
    return out


# --- scale --------------------------------------------------------------------------------------
def body_163() -> object:
    """human20 plus 143 finger/toe/face joints in chains of four off the wrists, toes and head:
    163 joints, as many as MakeHuman's rig."""
    from usd_artbody.model.skeleton_spec import JointSpec, load_template

    spec = load_template("human20")
    pos = {j.name: np.array(j.position) for j in spec.joints}
    tails = {j.name: np.array(j.tail) for j in spec.joints if j.tail is not None}
    anchors = ["l_wrist", "r_wrist", "l_toe", "r_toe", "head"]
    k = 0
    while len(spec.joints) < 163:
        a = anchors[k % len(anchors)]
        base = tails.get(a, pos[a])
        direction = base - pos[a]
        direction = direction / max(np.linalg.norm(direction), 1e-9)
        start = base + np.array([0.0, 0.01 * (k % 5 - 2), 0.01 * (k % 3)])
        parent = a
        for s in range(4):
            if len(spec.joints) >= 163:
                break
            name = f"{a}_f{k}_{s}"
            p = start + direction * 0.025 * s
            spec.joints.append(
                JointSpec(name, parent, tuple(p), "ball", tail=tuple(p + direction * 0.025))
            )
            parent = name
        k += 1
    return spec


def scale(triangles: int) -> dict:
    """The rigid bind of one generated skin (a capsule per link, one mesh) x 163 joints: time
        (best of 2) and peak memory (tracemalloc, and the process's max RSS), per rigid path. The
    generated chains of small bones at the limbs' ends are found to be helper rigs (their heads
    on the skin): ``heatAllBones`` turns detection off so every one of the 163 bones is solved."""
    from pxr import Usd

    from usd_artbody.binding.bind import BindOptions, bind_facesets
    from usd_artbody.binding.preprocessing import skeleton_array
    from usd_artbody.kinematics.rig import Rig
    from usd_artbody.model.body_build import build_body
    from usd_artbody.model.faceset import FaceSet
    from usd_artbody.templates.sample_data import tube_mesh

    stage = Usd.Stage.CreateInMemory()
    rig = Rig.from_body(build_body(stage, body_163()))
    skel = skeleton_array(rig)
    parts = tube_mesh(skel.origins, skel.ends, [list(range(rig.count))], triangles)
    (fs,) = parts
    fs = FaceSet("skin", fs.points, fs.face_vertex_counts, fs.face_vertex_indices)
    out = {"joints": rig.count, "triangles": fs.triangle_count(), "points": len(fs.points)}
    for label, rigid, detect in (
        ("heat", "heat", True),
        ("heatAllBones", "heat", False),  # every bone a heat source: 163 solves
        ("pipeline", "pipeline", True),
    ):
        opts = BindOptions(calibration="none", rigid=rigid, detect=detect)
        best = np.inf
        for _ in range(2):
            t = time.perf_counter()
            result = bind_facesets([fs], skel, opts)
            best = min(best, time.perf_counter() - t)
        tracemalloc.start()
        bind_facesets([fs], skel, opts)
        peak = tracemalloc.get_traced_memory()[1] / 2**20
        tracemalloc.stop()
        out[label] = {
            "seconds": round(best, 2),
            "peakMiB": round(peak, 1),
            "maxRssMiB": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
            "pieces": len(result.pieces),
            "path": result.paths[0]["path"],
        }
    return out


# --- Blender ----------------------------------------------------------------------------------
def blender(model: dict, merge: bool) -> dict | None:
    """Blender's automatic weights in a subprocess; None when bpy is missing."""
    with tempfile.TemporaryDirectory() as tmp:
        job = {
            "source": str(model["source"]),
            "merge": merge,
            "out": str(Path(tmp) / "weights.npz"),
            "bones": None,
        }
        if model["name"] == "MakeHuman":
            job["bones"] = [
                [n, o.tolist(), e.tolist(), (model["names"][p] if p >= 0 else None)]
                for n, o, e, p in zip(
                    model["names"], model["origins"], model["ends"], model["parents"], strict=True
                )
            ]
        spec = Path(tmp) / "job.json"
        spec.write_text(json.dumps(job))
        r = subprocess.run(
            [sys.executable, __file__, "--blender-worker", str(spec)],
            capture_output=True,
            text=True,
            timeout=1800,
        )
        if r.returncode == 3:
            return None
        if r.returncode != 0 or not Path(job["out"]).exists():
            tail = (r.stderr or r.stdout).strip().splitlines()[-3:]
            return {"error": " | ".join(tail)}
        got = np.load(job["out"], allow_pickle=False)
        pts, groups, w = got["points"], [str(g) for g in got["groups"]], got["weights"]
        seconds, peak = float(got["seconds"]), float(got["peak_mib"])
    # Blender's vertices -> ours, by position (Blender merges or splits vertices at will).
    from scipy.spatial import cKDTree

    _, near = cKDTree(pts).query(model["faceset"].points)
    mine = np.zeros((len(near), len(model["names"])))
    col = {n: i for i, n in enumerate(model["names"])}
    for g, name in enumerate(groups):
        if name in col:
            mine[:, col[name]] += w[near, g]
    return figures(model, mine, seconds, peak)


def _blender_worker(job_path: str) -> int:
    """Inside the subprocess: import, strip, merge (maybe), bone heat, write the weights."""
    try:
        import bpy
    except ImportError:
        return 3
    job = json.loads(Path(job_path).read_text())
    bpy.ops.wm.read_factory_settings(use_empty=True)
    src = job["source"]
    if src.endswith(".obj"):
        # No axis conversion: Blender's coordinates are the file's, like the bones we give.
        bpy.ops.wm.obj_import(filepath=src, forward_axis="Y", up_axis="Z")
        mesh = next(o for o in bpy.context.scene.objects if o.type == "MESH")
        arm_data = bpy.data.armatures.new("Armature")
        arm = bpy.data.objects.new("Armature", arm_data)
        bpy.context.scene.collection.objects.link(arm)
        bpy.context.view_layer.objects.active = arm
        bpy.ops.object.mode_set(mode="EDIT")
        made = {}
        for name, head, tail, parent in job["bones"]:
            b = arm_data.edit_bones.new(name)
            b.head, b.tail = head, tail
            if parent is not None:
                b.parent = made[parent]
            made[name] = b
        bpy.ops.object.mode_set(mode="OBJECT")
        to_file = np.eye(3)
    else:
        bpy.ops.import_scene.gltf(filepath=src)
        mesh = next(o for o in bpy.context.scene.objects if o.type == "MESH")
        arm = next(o for o in bpy.context.scene.objects if o.type == "ARMATURE")
        to_file = np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], float)  # Blender Z-up -> glTF
    for mod in list(mesh.modifiers):
        mesh.modifiers.remove(mod)
    keep = mesh.matrix_world.copy()
    mesh.parent = None  # unparented, the mesh keeps its place in the world
    mesh.matrix_world = keep
    mesh.vertex_groups.clear()
    bpy.ops.object.select_all(action="DESELECT")
    if job["merge"]:
        bpy.context.view_layer.objects.active = mesh
        mesh.select_set(True)
        bpy.ops.object.mode_set(mode="EDIT")
        bpy.ops.mesh.select_all(action="SELECT")
        bpy.ops.mesh.remove_doubles(threshold=1e-5)
        bpy.ops.object.mode_set(mode="OBJECT")
        bpy.ops.object.select_all(action="DESELECT")
    t = time.perf_counter()
    mesh.select_set(True)
    arm.select_set(True)
    bpy.context.view_layer.objects.active = arm
    bpy.ops.object.parent_set(type="ARMATURE_AUTO")
    seconds = time.perf_counter() - t
    # Mesh-local coordinates, back in the file's axes: the space our points are in (a glTF
    # skin's mesh space, the OBJ's own).
    co = np.array([v.co for v in mesh.data.vertices], float)
    groups = [g.name for g in mesh.vertex_groups]
    w = np.zeros((len(co), max(1, len(groups))))
    for v in mesh.data.vertices:
        for g in v.groups:
            w[v.index, g.group] = g.weight
    np.savez(
        job["out"],
        points=co @ to_file.T,
        groups=np.array(groups or ["-"]),
        weights=w,
        seconds=seconds,
        peak_mib=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    )
    sys.stdout.flush()
    os._exit(0)  # bpy 4.2 can crash tearing down after a glTF import; the weights are written


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="CesiumMan only")
    ap.add_argument("--no-blender", action="store_true", help="our side only")
    ap.add_argument("--json", help="write the figures to this file")
    ap.add_argument(
        "--scale",
        type=int,
        metavar="TRIANGLES",
        help="instead: the rigid bind of a generated TRIANGLES-triangle skin x 163 joints",
    )
    ap.add_argument("--blender-worker", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.blender_worker:
        return _blender_worker(a.blender_worker)
    if a.scale:
        got = scale(a.scale)
        print(json.dumps(got))
        print(
            f"RESULT binding_scale heat={got['heat']['seconds']} "
            f"pipeline={got['pipeline']['seconds']}"
        )
        return 0
    rows = {}
    for name in ("CesiumMan",) if a.quick else MODELS:
        model = load_model(name)
        row = {"ours": ours(model)}
        if not a.no_blender:
            for merge in (False, True):
                got = blender(model, merge)
                if got is None:
                    print("bpy is not importable here: Blender side skipped", file=sys.stderr)
                    break
                row["blender_merged" if merge else "blender"] = got
        rows[name] = row
        for side, f in row.items():
            print(f"{name:13s} {side:15s} {json.dumps(f)}", flush=True)
    if a.json:
        Path(a.json).write_text(json.dumps(rows, indent=1))
    print("RESULT binding_quality " + " ".join(f"{n}={r['ours']['face']}" for n, r in rows.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
