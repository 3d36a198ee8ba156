"""The Blender side of ``bench_binding.py``: Blender 4.2's own skin weights through ``bpy``, in
a child process (bpy ships its own USD build, which must not share a process with usd-core's
``pxr``).

Reads a mesh (points, face vertex counts and indices) and a skeleton (bone heads, tails,
parents, names) from an ``.npz``, builds a mesh object and an armature, and times
``bpy.ops.object.parent_set`` with ``type='ARMATURE_ENVELOPE'`` (envelope weights) and
``type='ARMATURE_AUTO'`` (bone heat) with the same helper as our side (``timing.measure``:
same warm-up and runs), each run on a fresh copy of the mesh object (made untimed). Writes the
timings (JSON) and each method's per-face bone (the bone with the largest summed vertex weight
over the face, -1 where no vertex has a weight) to the output ``.npz``.

Run (by bench_binding.py):  python benchmarks/blender_peer.py IN.npz OUT.npz --repeat N
"""

from __future__ import annotations

import argparse
import json
import sys

import bpy  # type: ignore[import-not-found]
import numpy as np
from timing import WARMUP, measure

METHODS = {"envelope": "ARMATURE_ENVELOPE", "bone_heat": "ARMATURE_AUTO"}


def make_mesh(points: np.ndarray, counts: np.ndarray, indices: np.ndarray):
    mesh = bpy.data.meshes.new("Skin")
    mesh.vertices.add(len(points))
    mesh.vertices.foreach_set("co", points.astype(np.float32).ravel())
    mesh.loops.add(len(indices))
    mesh.loops.foreach_set("vertex_index", indices.astype(np.int32))
    mesh.polygons.add(len(counts))
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int32)
    mesh.polygons.foreach_set("loop_start", starts)
    mesh.update(calc_edges=True)
    return mesh


def make_armature(heads, tails, parents, names):
    arm = bpy.data.armatures.new("Skeleton")
    obj = bpy.data.objects.new("Skeleton", arm)
    bpy.context.scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode="EDIT")
    bones = []
    for head, tail, parent, name in zip(heads, tails, parents, names, strict=True):
        bone = arm.edit_bones.new(str(name))
        bone.head = tuple(head)
        bone.tail = tuple(tail)
        if parent >= 0:
            bone.parent = bones[parent]
        bones.append(bone)
    bpy.ops.object.mode_set(mode="OBJECT")
    return obj


def face_bones(obj, counts: np.ndarray, indices: np.ndarray, names: list[str]) -> np.ndarray:
    """Per face, the bone with the largest summed vertex weight (-1: no weight at all)."""
    column = {g.index: names.index(g.name) for g in obj.vertex_groups if g.name in names}
    weights = np.zeros((len(obj.data.vertices), len(names)))
    for v in obj.data.vertices:
        for g in v.groups:
            if g.group in column:
                weights[v.index, column[g.group]] = g.weight
    face_of_corner = np.repeat(np.arange(len(counts)), counts)
    acc = np.zeros((len(counts), len(names)))
    np.add.at(acc, face_of_corner, weights[indices])
    best = np.argmax(acc, axis=1)
    best[acc.max(axis=1) <= 0] = -1
    return best


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("input")
    parser.add_argument("output")
    parser.add_argument("--repeat", type=int, required=True)
    parser.add_argument("--warmup", type=int, default=WARMUP)
    parser.add_argument("--methods", default=",".join(METHODS))
    args = parser.parse_args(argv)
    data = np.load(args.input)
    names = [str(n) for n in data["names"]]
    counts, indices = data["counts"], data["indices"]
    bpy.ops.wm.read_factory_settings(use_empty=True)
    mesh = make_mesh(data["points"], counts, indices)
    armature = make_armature(data["heads"], data["tails"], data["parents"], names)
    layer = bpy.context.view_layer
    state: dict[str, object] = {}

    def fresh() -> None:
        old = state.get("obj")
        if old is not None:
            bpy.data.objects.remove(old, do_unlink=True)
        obj = bpy.data.objects.new("Skin", mesh.copy())
        bpy.context.scene.collection.objects.link(obj)
        bpy.ops.object.select_all(action="DESELECT")
        obj.select_set(True)
        armature.select_set(True)
        layer.objects.active = armature
        state["obj"] = obj

    report, faces = {}, {}
    for method in args.methods.split(","):
        timing = measure(
            lambda m=method: bpy.ops.object.parent_set(type=METHODS[m]),
            repeat=args.repeat,
            warmup=args.warmup,
            setup=fresh,
        )
        report[method] = timing.to_json()
        faces[method] = face_bones(state["obj"], counts, indices, names)
    np.savez(args.output, report=json.dumps(report), **faces)
    return 0


if __name__ == "__main__":
    sys.exit(main())
