"""An independent glTF evaluator for tests: JSON and buffers read with json/struct/base64,
node TRS by scipy's Rotation, animation keys taken at their key times (linear between), world
matrices by walking the node tree. Shares no code with usd_artbody.formats.gltf."""

from __future__ import annotations

import base64
import json
import struct
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

_DT = {5121: "<u1", 5123: "<u2", 5125: "<u4", 5126: "<f4"}
_N = {"SCALAR": 1, "VEC3": 3, "VEC4": 4, "MAT4": 16}


class Gltf:
    def __init__(self, path: Path) -> None:
        data = Path(path).read_bytes()
        if data[:4] == b"glTF":
            (n,) = struct.unpack_from("<I", data, 12)
            self.json: dict[str, Any] = json.loads(data[20 : 20 + n])
            off = 20 + n
            self.buffers = [data[off + 8 : off + 8 + struct.unpack_from("<I", data, off)[0]]]
        else:
            self.json = json.loads(data)
            self.buffers = [
                base64.b64decode(b["uri"].split(",", 1)[1]) for b in self.json["buffers"]
            ]

    def accessor(self, i: int) -> np.ndarray:
        a = self.json["accessors"][i]
        v = self.json["bufferViews"][a["bufferView"]]
        n = _N[a["type"]]
        dt = np.dtype(_DT[a["componentType"]])
        stride = v.get("byteStride", n * dt.itemsize)
        start = v.get("byteOffset", 0) + a.get("byteOffset", 0)
        out = np.empty((a["count"], n))
        for k in range(a["count"]):
            out[k] = np.frombuffer(self.buffers[v["buffer"]], dt, n, start + k * stride)
        if a.get("normalized"):
            out /= np.iinfo(dt).max
        if a["type"] == "MAT4":
            return out.reshape(-1, 4, 4).transpose(0, 2, 1)
        return out

    def local(self, node: dict[str, Any], trs: dict[str, np.ndarray] | None = None) -> np.ndarray:
        if "matrix" in node:
            return np.array(node["matrix"], float).reshape(4, 4).T
        trs = trs or {}
        t = trs.get("translation", np.array(node.get("translation", [0, 0, 0]), float))
        q = trs.get("rotation", np.array(node.get("rotation", [0, 0, 0, 1]), float))
        s = trs.get("scale", np.array(node.get("scale", [1, 1, 1]), float))
        m = np.eye(4)
        m[:3, :3] = Rotation.from_quat(q).as_matrix() * s
        m[:3, 3] = t
        return m

    def key_times(self, anim: int) -> np.ndarray:
        a = self.json["animations"][anim]
        return np.unique(np.concatenate([self.accessor(s["input"])[:, 0] for s in a["samplers"]]))

    def worlds(self, anim: int | None = None, t: float = 0.0) -> np.ndarray:
        nodes = self.json["nodes"]
        trs: dict[int, dict[str, np.ndarray]] = {}
        if anim is not None:
            a = self.json["animations"][anim]
            for ch in a["channels"]:
                s = a["samplers"][ch["sampler"]]
                times = self.accessor(s["input"])[:, 0]
                vals = self.accessor(s["output"])
                path = ch["target"]["path"]
                tt = float(np.clip(t, times[0], times[-1]))
                if path == "rotation" and len(times) > 1:
                    v = Slerp(times, Rotation.from_quat(vals))([tt]).as_quat()[0]
                else:
                    v = np.array([np.interp(tt, times, vals[:, c]) for c in range(vals.shape[1])])
                trs.setdefault(ch["target"]["node"], {})[path] = v
        parent = {c: p for p, n in enumerate(nodes) for c in n.get("children", [])}
        world = np.empty((len(nodes), 4, 4))
        done: dict[int, np.ndarray] = {}

        def w(i: int) -> np.ndarray:
            if i not in done:
                loc = self.local(nodes[i], trs.get(i))
                done[i] = (w(parent[i]) @ loc) if i in parent else loc
            return done[i]

        for i in range(len(nodes)):
            world[i] = w(i)
        return world

    def skinned_points(self, anim: int | None = None, t: float = 0.0) -> np.ndarray:
        """Every skinned primitive's vertices by glTF's skinning, concatenated."""
        world = self.worlds(anim, t)
        out = []
        for node in self.json["nodes"]:
            if "skin" not in node:
                continue
            skin = self.json["skins"][node["skin"]]
            joints = skin["joints"]
            ibm = self.accessor(skin["inverseBindMatrices"])
            mats = world[joints] @ ibm
            for prim in self.json["meshes"][node["mesh"]]["primitives"]:
                at = prim["attributes"]
                p = self.accessor(at["POSITION"])
                j = self.accessor(at["JOINTS_0"]).astype(int)
                wt = self.accessor(at["WEIGHTS_0"])
                wt = wt / wt.sum(axis=1, keepdims=True)
                hom = np.c_[p, np.ones(len(p))]
                moved = np.einsum("nkij,nj->nki", mats[j], hom)[..., :3]
                out.append(np.einsum("nk,nki->ni", wt, moved))
        return np.concatenate(out)
