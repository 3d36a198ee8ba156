"""glTF animations: each clip's channels read and checked, sampled as the specification says.

A channel animates one node's ``translation``, ``rotation`` (unit quaternion ``x, y, z, w``)
or ``scale``; its sampler gives key times (seconds, strictly increasing) and values with
``LINEAR`` (rotations by spherical linear interpolation, shortest arc), ``STEP`` or
``CUBICSPLINE`` (Hermite with in/out tangents scaled by the key interval) interpolation.
Before the first key a channel holds its first value, after the last its last. Morph-target
``weights`` channels are skipped with a :class:`~usd_artbody.formats.gltf.reader.GltfWarning`.

:func:`clip_local_matrices` gives every node's local matrix at given times (the node's own
TRS where no channel animates it), so world matrices follow with
:func:`~usd_artbody.formats.gltf.reader.node_worlds`.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from usd_artbody.formats.gltf.reader import Document, GltfWarning, node_local_matrix

_PATHS = {"translation": 3, "rotation": 4, "scale": 3}
_INTERPOLATIONS = ("LINEAR", "STEP", "CUBICSPLINE")


@dataclass(eq=False)
class GltfChannel:
    """One animated property of one node.

    ``values`` is (k, c) for LINEAR and STEP, (k, 3, c) (in-tangent, value, out-tangent) for
    CUBICSPLINE; c = 3 or 4 (rotations).
    """

    node: int
    path: str
    times: np.ndarray
    values: np.ndarray
    interpolation: str

    def sample(self, t: np.ndarray) -> np.ndarray:
        """The channel's value at each time of *t*: (len(t), c)."""
        t = np.asarray(t, dtype=np.float64)
        times = self.times
        keys = self.values[:, 1] if self.interpolation == "CUBICSPLINE" else self.values
        if len(times) == 1:
            return np.repeat(keys[:1], len(t), axis=0)
        i = np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2)
        dt = times[i + 1] - times[i]
        u = np.clip((t - times[i]) / dt, 0.0, 1.0)[:, None]
        if self.interpolation == "STEP":
            out = np.where(u >= 1.0, keys[i + 1], keys[i])
        elif self.interpolation == "CUBICSPLINE":
            p0, p1 = keys[i], keys[i + 1]
            m0 = self.values[i, 2] * dt[:, None]
            m1 = self.values[i + 1, 0] * dt[:, None]
            u2, u3 = u * u, u * u * u
            out = (
                (2 * u3 - 3 * u2 + 1) * p0
                + (u3 - 2 * u2 + u) * m0
                + (-2 * u3 + 3 * u2) * p1
                + (u3 - u2) * m1
            )
        elif self.path == "rotation":
            out = _slerp(keys[i], keys[i + 1], u[:, 0])
        else:
            out = (1 - u) * keys[i] + u * keys[i + 1]
        if self.path == "rotation":
            out = out / np.linalg.norm(out, axis=1, keepdims=True)
        return out


@dataclass(eq=False)
class GltfClip:
    """One glTF animation: its name (``animation_<i>`` when unnamed) and channels."""

    name: str
    index: int
    channels: list[GltfChannel] = field(default_factory=list)

    @property
    def key_times(self) -> np.ndarray:
        """Every key time of every channel, sorted, seconds."""
        if not self.channels:
            return np.zeros(0)
        return np.unique(np.concatenate([c.times for c in self.channels]))

    @property
    def nodes(self) -> set[int]:
        """The nodes some channel animates."""
        return {c.node for c in self.channels}


def _slerp(q0: np.ndarray, q1: np.ndarray, u: np.ndarray) -> np.ndarray:
    dot = np.sum(q0 * q1, axis=1)
    q1 = np.where(dot[:, None] < 0, -q1, q1)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    small = theta < 1e-8
    sin = np.where(small, 1.0, np.sin(theta))
    a = np.where(small, 1 - u, np.sin((1 - u) * theta) / sin)
    b = np.where(small, u, np.sin(u * theta) / sin)
    return a[:, None] * q0 + b[:, None] * q1


def read_animations(doc: Document) -> list[GltfClip]:
    """Every animation of an open glTF document, checked (errors name ``animation[i]...``)."""
    clips = []
    names: set[str] = set()
    for a, raw in enumerate(doc.array("animations")):
        where = f"animation[{a}]"
        spec = doc.obj(raw, where)
        name = str(spec.get("name") or f"animation_{a}")
        base, k = name, 1
        while name in names:
            name, k = f"{base}_{k}", k + 1
        names.add(name)
        samplers = spec.get("samplers")
        channels = spec.get("channels")
        if not isinstance(samplers, list) or not isinstance(channels, list):
            raise doc.error("needs arrays of samplers and channels", where)
        clip = GltfClip(name, a)
        skipped = 0
        for c, raw_channel in enumerate(channels):
            cwhere = f"{where}.channels[{c}]"
            channel = doc.obj(raw_channel, cwhere)
            target = doc.obj(channel.get("target"), f"{cwhere}.target")
            path = target.get("path")
            if path == "weights":
                skipped += 1
                continue
            if path not in _PATHS:
                raise doc.error(f"target.path {path!r} is not translation/rotation/scale", cwhere)
            if "node" not in target:
                skipped += 1  # allowed by the spec (an extension may define the target)
                continue
            node = doc.index(target["node"], "nodes", f"{cwhere}.target.node")
            if "matrix" in doc.node(node):
                raise doc.error("animates a node that has a matrix (glTF forbids it)", cwhere)
            s = channel.get("sampler")
            if isinstance(s, bool) or not isinstance(s, int) or not 0 <= s < len(samplers):
                raise doc.error(f"sampler {s!r} is not an index into its samplers", cwhere)
            clip.channels.append(_channel(doc, samplers[s], node, path, f"{where}.samplers[{s}]"))
        if skipped:
            warnings.warn(
                f"{doc.source}: {where}: skipped {skipped} channel(s) (morph weights or no node)",
                GltfWarning,
                stacklevel=2,
            )
        clips.append(clip)
    return clips


def _channel(doc: Document, raw: object, node: int, path: str, where: str) -> GltfChannel:
    sampler = doc.obj(raw, where)
    interpolation = sampler.get("interpolation", "LINEAR")
    if interpolation not in _INTERPOLATIONS:
        raise doc.error(f"interpolation {interpolation!r} is not one of {_INTERPOLATIONS}", where)
    t_index = doc.index(sampler.get("input"), "accessors", f"{where}.input")
    v_index = doc.index(sampler.get("output"), "accessors", f"{where}.output")
    times = doc.accessor(t_index, types=("SCALAR",), components=(5126,))
    width = _PATHS[path]
    values = doc.accessor(v_index, types=("VEC4",) if width == 4 else ("VEC3",), floats=True)
    if len(times) == 0:
        raise doc.error("has no key times", f"accessor[{t_index}]")
    if not np.all(np.isfinite(times)) or np.any(np.diff(times) <= 0):
        raise doc.error("key times must be finite and strictly increasing", f"accessor[{t_index}]")
    per_key = 3 if interpolation == "CUBICSPLINE" else 1
    if len(values) != per_key * len(times):
        raise doc.error(
            f"{len(values)} values for {len(times)} key times ({interpolation})",
            f"accessor[{v_index}]",
        )
    if not np.all(np.isfinite(values)):
        raise doc.error("values must be finite", f"accessor[{v_index}]")
    if per_key == 3:
        values = values.reshape(len(times), 3, width)
    if path == "rotation":
        keys = values[:, 1] if per_key == 3 else values
        if np.any(np.linalg.norm(keys, axis=1) < 1e-6):
            raise doc.error("a rotation key is not a unit quaternion", f"accessor[{v_index}]")
    return GltfChannel(node, path, times, values, interpolation)


def node_trs(doc: Document) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every node's rest translation (n, 3), rotation (n, 4, x y z w) and scale (n, 3); nodes
    given by a matrix get identity TRS (they cannot be animated)."""
    nodes = doc.array("nodes")
    t = np.zeros((len(nodes), 3))
    q = np.tile([0.0, 0.0, 0.0, 1.0], (len(nodes), 1))
    s = np.ones((len(nodes), 3))
    for n in range(len(nodes)):
        spec = doc.node(n)
        if "matrix" in spec:
            continue
        t[n] = spec.get("translation", t[n])
        q[n] = spec.get("rotation", q[n])
        s[n] = spec.get("scale", s[n])
    return t, q, s


def clip_local_matrices(doc: Document, clip: GltfClip, times: np.ndarray) -> np.ndarray:
    """(len(times), nodes, 4, 4) every node's local matrix at each time (seconds) of *clip*."""
    rest = doc.graph().local
    local = np.repeat(rest[None], len(times), axis=0)
    if not clip.channels:
        return local
    t0, q0, s0 = node_trs(doc)
    for node in sorted(clip.nodes):
        parts = {"translation": np.tile(t0[node], (len(times), 1)),
                 "rotation": np.tile(q0[node], (len(times), 1)),
                 "scale": np.tile(s0[node], (len(times), 1))}  # fmt: skip
        for c in clip.channels:
            if c.node == node:
                parts[c.path] = c.sample(times)
        for k in range(len(times)):
            local[k, node] = node_local_matrix(
                {
                    "translation": parts["translation"][k],
                    "rotation": parts["rotation"][k],
                    "scale": parts["scale"][k],
                }
            )
    return local
