"""A body as a rigged glTF 2.0 (``.glb`` or ``.gltf`` with embedded buffers): one node per
joint, a skin (inverse bind matrices), the skinned meshes with ``JOINTS_n``/``WEIGHTS_n`` and
the keyed motion as one animation, in glTF's convention whatever the stage's: metres and Y up.

The writer reads the body's UsdSkel form (:func:`usd_artbody.stage.usdskel.build_usdskel`:
rigid pieces with one influence per point, imported smooth skins with theirs), so the two
exports agree. Conversion: with ``C = metersPerUnit * R`` (``R`` turns the stage's up axis to
+Y) and ``W0`` the skeleton's placement, a joint's glTF world matrix is
``C @ W0 @ J @ C^-1`` (rigid), vertices are ``C @ W0 @ G @ p`` and inverse bind matrices
``inv(C @ W0 @ B @ C^-1)``, so glTF's skinning equals ours carried by ``C``. Weights are
written normalised (sum one), four per ``JOINTS_n`` set. Animation: a LINEAR translation and
rotation channel per joint, key times ``(timeCode - startTimeCode) / timeCodesPerSecond``
seconds. Each distinct display colour becomes a material (``baseColorFactor``).
"""

from __future__ import annotations

import base64
import json
import os
import struct
from pathlib import Path
from typing import Any

import numpy as np
from pxr import Usd, UsdGeom, UsdSkel

from usd_artbody.errors import StageError
from usd_artbody.kinematics.rotations import matrix_to_quat, up_axis_turn
from usd_artbody.model.faceset import fan_triangles
from usd_artbody.stage.authoring import atomic_output

_FLOAT, _USHORT, _UINT = 5126, 5123, 5125
_ARRAY_BUFFER, _ELEMENT_ARRAY_BUFFER = 34962, 34963


def _mat(m: Any) -> np.ndarray:
    return np.array(m, dtype=np.float64).T


class _Builder:
    """Accumulates the binary buffer, bufferViews and accessors."""

    def __init__(self) -> None:
        self.blob = bytearray()
        self.views: list[dict[str, Any]] = []
        self.accessors: list[dict[str, Any]] = []

    def add(
        self,
        data: np.ndarray,
        ctype: int,
        kind: str,
        target: int | None = None,
        bounds: bool = False,
    ) -> int:
        dtype = {_FLOAT: "<f4", _USHORT: "<u2", _UINT: "<u4"}[ctype]
        arr = np.ascontiguousarray(data, dtype=dtype)
        if kind == "MAT4":  # column-major
            raw = np.ascontiguousarray(np.transpose(arr, (0, 2, 1))).tobytes()
        else:
            raw = arr.tobytes()
        while len(self.blob) % 4:
            self.blob.append(0)
        view: dict[str, Any] = {"buffer": 0, "byteOffset": len(self.blob), "byteLength": len(raw)}
        if target is not None:
            view["target"] = target
        self.blob.extend(raw)
        self.views.append(view)
        acc: dict[str, Any] = {
            "bufferView": len(self.views) - 1,
            "componentType": ctype,
            "count": int(arr.shape[0]),
            "type": kind,
        }
        if bounds:
            flat = arr.reshape(arr.shape[0], -1).astype(np.float64)
            acc["min"] = [float(v) for v in flat.min(axis=0)]
            acc["max"] = [float(v) for v in flat.max(axis=0)]
        self.accessors.append(acc)
        return len(self.accessors) - 1


def gltf_document(skel_stage: Usd.Stage) -> tuple[dict[str, Any], bytes]:
    """The glTF JSON and binary buffer of the (first) UsdSkel skeleton on *skel_stage*."""
    root = next((p for p in skel_stage.Traverse() if p.IsA(UsdSkel.Root)), None)
    if root is None:
        raise StageError(f"{skel_stage.GetRootLayer().identifier}: no SkelRoot")
    cache = UsdSkel.Cache()
    skel_root = UsdSkel.Root(root)
    cache.Populate(skel_root, Usd.PrimDefaultPredicate)
    bindings = cache.ComputeSkelBindings(skel_root, Usd.PrimDefaultPredicate)
    skel = next(p for p in Usd.PrimRange(root) if p.IsA(UsdSkel.Skeleton))
    query = cache.GetSkelQuery(UsdSkel.Skeleton(skel))
    tokens = [str(t) for t in query.GetJointOrder()]
    parents = np.array(query.GetTopology().GetParentIndices())
    n = len(tokens)

    up = "Z" if UsdGeom.GetStageUpAxis(skel_stage) == UsdGeom.Tokens.z else "Y"
    mpu = float(UsdGeom.GetStageMetersPerUnit(skel_stage))
    conv = np.eye(4)
    conv[:3, :3] = up_axis_turn(up, "Y") * mpu
    conv_inv = np.linalg.inv(conv)
    place = _mat(UsdGeom.XformCache().GetLocalToWorldTransform(skel))
    lin = place[:3, :3]
    scale = float(np.cbrt(np.linalg.det(lin)))
    if scale <= 0 or np.abs(lin.T @ lin - scale * scale * np.eye(3)).max() > 1e-5 * scale**2:
        raise StageError(
            f"{skel.GetPath()}: the skeleton's placement is mirrored, sheared or scaled unevenly"
        )

    def to_gltf(local: np.ndarray) -> np.ndarray:
        """Joint-local matrices (n, 4, 4) to glTF: roots carry the placement and C."""
        out = conv @ local @ conv_inv
        roots = parents < 0
        out[roots] = conv @ place @ local[roots] @ conv_inv
        return out

    rest_local = np.array([_mat(m) for m in query.ComputeJointLocalTransforms(0, True)])
    rest_gltf = to_gltf(rest_local)
    bind = np.array([_mat(m) for m in skel.GetAttribute("bindTransforms").Get()])
    ibm = np.linalg.inv(conv @ place @ bind @ conv_inv)

    b = _Builder()
    names = [t.split("/")[-1] for t in tokens]
    nodes: list[dict[str, Any]] = []
    for j in range(n):
        node = {"name": names[j], **_trs(rest_gltf[j])}
        kids = [int(k) for k in np.flatnonzero(parents == j)]
        if kids:
            node["children"] = kids
        nodes.append(node)
    skin = {"joints": list(range(n)), "inverseBindMatrices": b.add(ibm, _FLOAT, "MAT4")}
    roots = [int(j) for j in np.flatnonzero(parents < 0)]
    if len(roots) == 1:
        skin["skeleton"] = roots[0]
    materials: list[dict[str, Any]] = []
    colour_index: dict[tuple[float, ...], int] = {}
    meshes: list[dict[str, Any]] = []
    scene_nodes = list(roots)
    for binding in bindings:
        for target in binding.GetSkinningTargets():
            prim = target.GetPrim()
            if not prim.IsA(UsdGeom.Mesh):
                continue
            meshes.append(
                _mesh(b, target, conv @ place, tokens, materials, colour_index, prim.GetName())
            )
            nodes.append({"name": prim.GetName(), "mesh": len(meshes) - 1, "skin": 0})
            scene_nodes.append(len(nodes) - 1)
    gltf: dict[str, Any] = {
        "asset": {"version": "2.0", "generator": "usd-artbody"},
        "scene": 0,
        "scenes": [{"nodes": scene_nodes}],
        "nodes": nodes,
        "skins": [skin],
    }
    if meshes:
        gltf["meshes"] = meshes
    if materials:
        gltf["materials"] = materials
    anim = _animation(b, skel_stage, query, to_gltf, n)
    if anim is not None:
        gltf["animations"] = [anim]
    gltf["accessors"] = b.accessors
    gltf["bufferViews"] = b.views
    gltf["buffers"] = [{"byteLength": len(b.blob)}]
    return gltf, bytes(b.blob)


def _trs(m: np.ndarray) -> dict[str, list[float]]:
    """A node's TRS; a uniform scale (the body's own, on root joints) kept as ``scale``."""
    s = float(np.cbrt(np.linalg.det(m[:3, :3])))
    q = matrix_to_quat(m[:3, :3] / s)  # w, x, y, z
    out = {
        "translation": [float(v) for v in m[:3, 3]],
        "rotation": [float(q[1]), float(q[2]), float(q[3]), float(q[0])],
    }
    if abs(s - 1.0) > 1e-9:
        out["scale"] = [s, s, s]
    return out


def _mesh(
    b: _Builder,
    target: UsdSkel.SkinningQuery,
    to_world: np.ndarray,
    tokens: list[str],
    materials: list[dict[str, Any]],
    colour_index: dict[tuple[float, ...], int],
    name: str,
) -> dict[str, Any]:
    prim = target.GetPrim()
    mesh = UsdGeom.Mesh(prim)
    pts = np.asarray(mesh.GetPointsAttr().Get(), dtype=np.float64)
    geom_bind = _mat(target.GetGeomBindTransform())
    m = to_world @ geom_bind
    world = pts @ m[:3, :3].T + m[:3, 3]
    faces = fan_triangles(
        np.asarray(mesh.GetFaceVertexCountsAttr().Get()),
        np.asarray(mesh.GetFaceVertexIndicesAttr().Get()),
    )
    ji, jw = target.ComputeVaryingJointInfluences(len(pts))
    k = target.GetNumInfluencesPerComponent()
    ji = np.asarray(ji, dtype=np.int64).reshape(len(pts), k)
    jw = np.asarray(jw, dtype=np.float64).reshape(len(pts), k)
    order = target.GetJointOrder()
    if order:
        ji = np.array([tokens.index(str(t)) for t in order])[ji]
    sets = -(-k // 4)
    joints = np.zeros((len(pts), 4 * sets), dtype=np.int64)
    weights = np.zeros((len(pts), 4 * sets))
    joints[:, :k], weights[:, :k] = ji, jw
    joints[weights == 0] = 0
    sums = weights.sum(axis=1, keepdims=True)
    if np.any(sums <= 0):
        raise StageError(f"{prim.GetPath()}: a point has no joint weight")
    weights = (weights / sums).astype(np.float32)
    weights[:, 0] += 1.0 - weights.sum(axis=1)  # float32 sums of exactly one
    attributes = {"POSITION": b.add(world, _FLOAT, "VEC3", _ARRAY_BUFFER, bounds=True)}
    for s in range(sets):
        cols = slice(4 * s, 4 * s + 4)
        attributes[f"JOINTS_{s}"] = b.add(joints[:, cols], _USHORT, "VEC4", _ARRAY_BUFFER)
        attributes[f"WEIGHTS_{s}"] = b.add(weights[:, cols], _FLOAT, "VEC4", _ARRAY_BUFFER)
    primitive: dict[str, Any] = {
        "attributes": attributes,
        "indices": b.add(faces.reshape(-1), _UINT, "SCALAR", _ELEMENT_ARRAY_BUFFER),
        "mode": 4,
    }
    colour = UsdGeom.Gprim(prim).GetDisplayColorAttr().Get()
    if colour is not None and len(colour):
        rgb = tuple(round(float(c), 6) for c in colour[0])
        if rgb not in colour_index:
            colour_index[rgb] = len(materials)
            materials.append(
                {
                    "name": f"colour_{len(materials)}",
                    "pbrMetallicRoughness": {
                        "baseColorFactor": [*rgb, 1.0],
                        "metallicFactor": 0.0,
                        "roughnessFactor": 1.0,
                    },
                }
            )
        primitive["material"] = colour_index[rgb]
    return {"name": name, "primitives": [primitive]}


def _animation(b: _Builder, stage: Usd.Stage, query, to_gltf, n: int) -> dict[str, Any] | None:
    anim = query.GetAnimQuery()
    times = sorted(set(anim.GetJointTransformTimeSamples())) if anim else []
    if not times:
        return None
    tcps = float(stage.GetTimeCodesPerSecond())
    start = float(stage.GetStartTimeCode()) if stage.HasAuthoredTimeCodeRange() else 0.0
    start = min(start, float(times[0]))
    seconds = (np.array(times) - start) / tcps
    local = np.array([[_mat(m) for m in query.ComputeJointLocalTransforms(t)] for t in times])
    gl = np.array([to_gltf(loc) for loc in local])
    scales = np.cbrt(np.linalg.det(gl[..., :3, :3]))[..., None, None]
    q = matrix_to_quat(gl[..., :3, :3] / scales)  # (T, n, 4) w x y z
    q = q[..., [1, 2, 3, 0]]
    for t in range(1, len(times)):  # keep each joint on one hemisphere (shortest slerp)
        flip = np.sum(q[t] * q[t - 1], axis=1) < 0
        q[t, flip] *= -1
    t_acc = b.add(seconds[:, None], _FLOAT, "SCALAR", bounds=True)
    b.accessors[t_acc]["min"] = [float(np.float32(seconds[0]))]
    b.accessors[t_acc]["max"] = [float(np.float32(seconds[-1]))]
    samplers, channels = [], []
    for j in range(n):
        for path, values in (("translation", gl[:, j, :3, 3]), ("rotation", q[:, j])):
            kind = "VEC3" if path == "translation" else "VEC4"
            samplers.append({"input": t_acc, "output": b.add(values, _FLOAT, kind)})
            channels.append({"sampler": len(samplers) - 1, "target": {"node": j, "path": path}})
    return {"name": "motion", "samplers": samplers, "channels": channels}


def write_gltf(skel_stage: Usd.Stage, out: str | os.PathLike[str]) -> dict[str, Any]:
    """Write the UsdSkel skeleton of *skel_stage* to *out* (``.glb``, or ``.gltf`` with its
    buffer embedded as a data URI), atomically. Returns counts for the command's message."""
    gltf, blob = gltf_document(skel_stage)
    out = Path(out)
    if out.suffix.lower() == ".gltf":
        uri = "data:application/octet-stream;base64," + base64.b64encode(blob).decode("ascii")
        gltf["buffers"][0]["uri"] = uri
        data = json.dumps(gltf, indent=1).encode("utf-8")
    else:
        text = json.dumps(gltf, separators=(",", ":")).encode("utf-8")
        text += b" " * (-len(text) % 4)
        blob += b"\0" * (-len(blob) % 4)
        length = 12 + 8 + len(text) + 8 + len(blob)
        data = (
            struct.pack("<4sII", b"glTF", 2, length)
            + struct.pack("<II", len(text), 0x4E4F534A)
            + text
            + struct.pack("<II", len(blob), 0x004E4942)
            + blob
        )
    with atomic_output(out) as tmp:
        Path(tmp).write_bytes(data)
    anims = gltf.get("animations", [])
    return {
        "joints": len(gltf["skins"][0]["joints"]),
        "meshes": len(gltf.get("meshes", [])),
        "keys": int(gltf["accessors"][anims[0]["samplers"][0]["input"]]["count"]) if anims else 0,
    }
