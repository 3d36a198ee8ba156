"""MakeHuman's skeleton (``.mhskel``) and weights (``.mhw``) files, on the base mesh's OBJ.

Both are JSON (MakeHuman 1.1, ``makehuman/data/rigs``):

- ``.mhskel``: ``bones[name] = {"head": J, "tail": J, "parent": name|null, ...}`` and
  ``joints[J] = [vertex, ...]``; a joint's position is the **mean of the listed base-mesh
  vertices** (MakeHuman's own rule, so the skeleton follows any morph of the mesh). Unlike a
  BVH, every bone has a real tail.
- ``.mhw``: ``weights[bone] = [[vertex, weight], ...]`` on the base mesh's vertex order; a bone
  absent from it has no weights (MakeHuman's non-deforming helpers).

The base mesh (``base.obj``, hm08) is in decimetres, Y up. :func:`read_mhskel` makes the
project's :class:`~usd_artbody.model.skeleton_spec.SkeletonSpec`: one joint per bone at its
head, ``tail`` at the bone's tail (so the link runs along the bone with its real length),
parents before children, the root ``free`` and the others ``ball``. Bone names become valid
USD identifiers by :func:`joint_name` (``pelvis.L`` -> ``pelvis_L``); :func:`read_mhw` maps the
file's bone names the same way.

In the format table (:mod:`usd_artbody.formats.table`) ``.mhskel`` gives a skeleton
(:func:`read_skeleton`) and ``.mhw`` weights (:func:`read_weights`). Neither file holds a
position, so both need the base mesh's OBJ; :func:`base_mesh_of` finds it beside the file, by
a fixed rule (no search elsewhere): ``<stem>.obj``, then ``base.obj``, then the folder's only
``.obj``; with ``allow_outside`` also MakeHuman's own layout ``../3dobjs/base.obj``.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from pxr import Tf

from usd_artbody.errors import InputError
from usd_artbody.model.skeleton_spec import JointSpec, SkeletonSpec

METERS_PER_UNIT = 0.1
"""MakeHuman's base mesh is modelled in decimetres."""


def _json(path: str | os.PathLike[str], what: str) -> dict[str, Any]:
    p = Path(path)
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise InputError(f"cannot read the {what} file ({exc.strerror})", str(p)) from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"not a {what} JSON file ({exc})", str(p)) from None
    if not isinstance(data, dict):
        raise InputError(f"not a {what} file (the top level is not an object)", str(p))
    return data


def obj_vertices(path: str | os.PathLike[str]) -> np.ndarray:
    """Every ``v`` statement of an OBJ file, in file order, (V, 3) float64 (used or not: the
    MakeHuman files index the base mesh's full vertex list)."""
    p = Path(path)
    try:
        lines = p.read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError as exc:
        raise InputError(f"cannot read the OBJ file ({exc.strerror})", str(p)) from None
    rows = []
    for n, line in enumerate(lines, 1):
        if line.startswith("v "):
            parts = line.split()
            try:
                rows.append((float(parts[1]), float(parts[2]), float(parts[3])))
            except (IndexError, ValueError):
                raise InputError(f"bad vertex {line.strip()!r}", str(p), f"line {n}") from None
    return np.array(rows, dtype=np.float64).reshape(-1, 3)


def obj_faces(path: str | os.PathLike[str]) -> tuple[np.ndarray, np.ndarray]:
    """Every ``f`` statement of an OBJ file, all groups as one mesh: (F,) corner counts and the
    corners' 0-based file vertex indices (negative OBJ indices resolved)."""
    p = Path(path)
    try:
        lines = p.read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError as exc:
        raise InputError(f"cannot read the OBJ file ({exc.strerror})", str(p)) from None
    counts: list[int] = []
    corners: list[int] = []
    count = 0
    for n, line in enumerate(lines, 1):
        if line.startswith("v "):
            count += 1
        elif line.startswith("f "):
            toks = line.split()[1:]
            try:
                ids = [int(tok.split("/")[0]) for tok in toks]
            except ValueError:
                raise InputError(f"bad face {line.strip()!r}", str(p), f"line {n}") from None
            ids = [i - 1 if i > 0 else count + i for i in ids]
            if len(ids) < 3 or min(ids) < 0 or max(ids) >= count:
                raise InputError(
                    f"bad face {line.strip()!r} ({count} vertices so far)", str(p), f"line {n}"
                )
            counts.append(len(ids))
            corners.extend(ids)
    return np.array(counts, dtype=np.int64), np.array(corners, dtype=np.int64)


def obj_used_vertices(path: str | os.PathLike[str]) -> np.ndarray:
    """Sorted file indices (0-based) of the vertices an OBJ's faces use: the order in which
    :func:`usd_artbody.formats.obj.load_obj` keeps a single-group file's points."""
    return np.unique(obj_faces(path)[1])


def joint_name(bone: str) -> str:
    """The joint (prim) name of a MakeHuman bone: a valid USD identifier."""
    return Tf.MakeValidIdentifier(bone)


def _topological(bones: dict[str, Any], source: str) -> list[str]:
    """Bone names with parents before children (file order kept among siblings)."""
    order: list[str] = []
    placed: set[str] = set()
    pending = list(bones)
    while pending:
        rest = []
        for name in pending:
            parent = bones[name].get("parent")
            if parent is None or parent in placed:
                order.append(name)
                placed.add(name)
            else:
                rest.append(name)
        if len(rest) == len(pending):
            bad = rest[0]
            parent = bones[bad].get("parent")
            why = "is not a bone" if parent not in bones else "makes a cycle"
            raise InputError(f"parent {parent!r} {why}", source, None, f"bones/{bad}")
        pending = rest
    return order


def read_mhskel(
    path: str | os.PathLike[str], vertices: np.ndarray, name: str = "MakeHuman"
) -> SkeletonSpec:
    """A ``.mhskel`` as a skeleton spec, joints placed on *vertices* (the base mesh's full vertex
    list, e.g. :func:`obj_vertices` of ``base.obj``), in the mesh's units (decimetres, Y up:
    ``metersPerUnit`` 0.1)."""
    source = str(path)
    data = _json(path, "MakeHuman skeleton (.mhskel)")
    bones, joints = data.get("bones"), data.get("joints")
    if not isinstance(bones, dict) or not bones:
        raise InputError("no 'bones' object", source)
    if not isinstance(joints, dict):
        raise InputError("no 'joints' object", source)
    v = np.asarray(vertices, dtype=np.float64)
    cache: dict[str, tuple[float, float, float]] = {}

    def place(joint: Any, node: str) -> tuple[float, float, float]:
        if joint in cache:
            return cache[joint]
        ids = joints.get(joint)
        if not isinstance(ids, list) or not ids:
            raise InputError(f"joint {joint!r} lists no vertices", source, None, node)
        try:
            idx = np.asarray(ids, dtype=np.int64)
        except (TypeError, ValueError):
            raise InputError(
                f"joint {joint!r}: vertex indices expected", source, None, node
            ) from None
        if idx.min() < 0 or idx.max() >= len(v):
            raise InputError(
                f"joint {joint!r} lists vertex {int(idx.max())}, the mesh has {len(v)}",
                source,
                None,
                node,
            )
        cache[joint] = tuple(v[idx].mean(axis=0).tolist())
        return cache[joint]

    for bname, bone in bones.items():
        if not isinstance(bone, dict) or "head" not in bone or "tail" not in bone:
            raise InputError("a bone needs 'head' and 'tail'", source, None, f"bones/{bname}")
    spec = SkeletonSpec(name, [], "Y", METERS_PER_UNIT, (0.0, 0.0, 1.0))
    for bname in _topological(bones, source):
        bone = bones[bname]
        parent = bone.get("parent")
        spec.joints.append(
            JointSpec(
                joint_name(bname),
                None if parent is None else joint_name(parent),
                place(bone["head"], f"bones/{bname}/head"),
                "free" if parent is None else "ball",
                tail=place(bone["tail"], f"bones/{bname}/tail"),
            )
        )
    return spec


def read_mhw(path: str | os.PathLike[str], joint_names: list[str], vertex_count: int) -> np.ndarray:
    """A ``.mhw`` as a (vertex_count x len(joint_names)) float32 weight matrix, rows on the base
    mesh's vertex order, columns on *joint_names* (bones named by :func:`joint_name`); a bone
    of the file not in *joint_names* is an error, a joint without weights a zero column."""
    source = str(path)
    data = _json(path, "MakeHuman weights (.mhw)")
    weights = data.get("weights")
    if not isinstance(weights, dict):
        raise InputError("no 'weights' object", source)
    column = {n: i for i, n in enumerate(joint_names)}
    out = np.zeros((vertex_count, len(joint_names)), dtype=np.float32)
    for bone, pairs in weights.items():
        bone = joint_name(bone)
        if bone not in column:
            raise InputError(
                "weights for a bone the skeleton lacks", source, None, f"weights/{bone}"
            )
        try:
            arr = np.asarray(pairs, dtype=np.float64).reshape(-1, 2)
        except (TypeError, ValueError):
            raise InputError(
                "[vertex, weight] pairs expected", source, None, f"weights/{bone}"
            ) from None
        idx = arr[:, 0].astype(np.int64)
        if len(idx) and (idx.min() < 0 or idx.max() >= vertex_count):
            raise InputError(
                f"vertex {int(idx.max())} out of range (the mesh has {vertex_count})",
                source,
                None,
                f"weights/{bone}",
            )
        np.add.at(out[:, column[bone]], idx, arr[:, 1].astype(np.float32))
    return out


def base_mesh_of(path: str | os.PathLike[str], allow_outside: bool = False) -> Path:
    """The base mesh OBJ a ``.mhskel`` or ``.mhw`` file is placed on: in its folder
    ``<stem>.obj``, else ``base.obj``, else the folder's only ``.obj``; with *allow_outside*,
    last MakeHuman's layout ``../3dobjs/base.obj`` (``data/rigs`` beside ``data/3dobjs``).

    Raises
    ------
    InputError
        No such OBJ, or several in the folder and none of the names above.
    """
    p = Path(path)
    folder = p.parent
    for cand in (folder / f"{p.stem}.obj", folder / "base.obj"):
        if cand.is_file():
            return cand
    objs = sorted(q for q in folder.glob("*.obj") if q.is_file())
    if len(objs) == 1:
        return objs[0]
    if allow_outside and (folder.parent / "3dobjs" / "base.obj").is_file():
        return folder.parent / "3dobjs" / "base.obj"
    found = f"{len(objs)} OBJ files ({', '.join(q.name for q in objs)})" if objs else "no OBJ"
    raise InputError(
        f"needs MakeHuman's base mesh beside it ({p.stem}.obj, base.obj or the folder's only "
        f".obj; --allow-outside adds ../3dobjs/base.obj); the folder has {found}",
        str(p),
    )


def read_skeleton(path: str | os.PathLike[str], *, allow_outside: bool = False) -> SkeletonSpec:
    """The format table's skeleton reader: :func:`read_mhskel` on the base mesh
    :func:`base_mesh_of` finds, named after the file (decimetres, Y up)."""
    from usd_artbody.progress import report

    obj = base_mesh_of(path, allow_outside)
    report(f"MakeHuman skeleton {Path(path).name}: joints placed on {obj.name}")
    return read_mhskel(path, obj_vertices(obj), Tf.MakeValidIdentifier(Path(path).stem))


@dataclass(frozen=True)
class MakeHumanWeights:
    """A ``.mhw`` on its base mesh: ``weights[v, j]`` of the OBJ's vertex *v* (file order) for
    joint ``joint_names[j]`` (the file's bones, by :func:`joint_name`, in file order)."""

    source_file: str
    mesh_file: str
    joint_names: list[str]
    weights: np.ndarray


def read_weights(path: str | os.PathLike[str], *, allow_outside: bool = False) -> MakeHumanWeights:
    """The format table's weights reader: a ``.mhw`` onto the base mesh :func:`base_mesh_of`
    finds, one column per bone the file weights."""
    data = _json(path, "MakeHuman weights (.mhw)")
    bones = data.get("weights")
    if not isinstance(bones, dict):
        raise InputError("no 'weights' object", str(path))
    obj = base_mesh_of(path, allow_outside)
    names = [joint_name(b) for b in bones]
    w = read_mhw(path, names, len(obj_vertices(obj)))
    return MakeHumanWeights(str(path), str(obj), names, w)


def top_influences(weights: np.ndarray, k: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Per-row influences of a dense (V x J) weight matrix: the *k* largest weights of each row
    (default: as many as the most influenced row has, so nothing is dropped), heaviest first,
    renormalised to sum 1; unused slots are joint 0 with weight 0. Returns (V, k) joint
    indices and (V, k) float64 weights. A row without weight is an error of the caller's."""
    w = np.asarray(weights, dtype=np.float64)
    if k is None:
        k = max(1, int((w > 0).sum(axis=1).max(initial=0)))
    k = min(k, w.shape[1])
    order = np.argsort(-w, axis=1, kind="stable")[:, :k]
    jw = np.take_along_axis(w, order, axis=1)
    jw = np.where(jw > 0, jw, 0.0)
    order = np.where(jw > 0, order, 0)
    jw /= jw.sum(axis=1, keepdims=True)
    return order.astype(np.int64), jw
