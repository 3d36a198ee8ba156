"""A rigged glTF as it is: the skins' joint tree, the skinned meshes with the artist's weights,
and every animation clip, evaluated through the scene graph in glTF's world (Y up, metres).

:func:`read_rig` gathers it; :func:`write_usdskel` writes it as a UsdSkel SkelRoot (Skeleton,
SkelAnimation, skinned Meshes), the form :func:`usd_artbody.stage.usdskel.import_usdskel`
turns into a body with its keys and smooth skin (``artbody import-rig``).

- **Joints**: the union of every skin's joints, parents first; a joint's parent is its nearest
  ancestor node that is a joint. Non-joint nodes between (an ``Armature`` node) are folded into
  the joints' matrices, animated or not.
- **Skeleton space**: glTF's world divided by the one uniform scale the root joints carry
  (an armature node scaled by 0.01, say), so every joint matrix is rigid; that scale is the
  Skeleton's own transform. A joint whose own scale is not 1 (or not uniform) is refused.
- **Skin**: where a skin's bind pose is its rest pose placed rigidly (``GltfSkin.bind_to_world``,
  the usual case) its meshes are taken at rest in world space and bound there; otherwise the
  stored points and ``inv(inverseBindMatrix)`` as bind transforms (exact either way: LBS of
  the result equals glTF's ``sum w * world[j] @ inverseBind[j] @ v``).
- **Clips**: one UsdSkel time sample per key time of the clip (seconds times
  *time_codes_per_second*, from *start*); several clips follow one another on the timeline,
  one second apart, each recorded as a named range (:attr:`GltfRig.ranges`).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np
from pxr import Gf, Sdf, Tf, Usd, UsdGeom, UsdSkel, Vt

from usd_artbody.formats.gltf.animation import GltfClip, clip_local_matrices, read_animations
from usd_artbody.formats.gltf.reader import Document, GltfError, GltfSkin, node_worlds, read_skin
from usd_artbody.formats.names import unique_names
from usd_artbody.kinematics.rotations import matrix_to_quat

SCALE_TOLERANCE = 1e-4
"""How far a joint's scale may be from one (relative) before the rig is refused."""

SIZE_LIMITS = (0.01, 50.0)
"""A model smaller or larger than this (metres) gets a warning: glTF is in metres."""


@dataclass(eq=False)
class RigMesh:
    """One skinned primitive: points in skeleton space at bind, influences into the rig."""

    name: str
    points: np.ndarray
    counts: np.ndarray
    indices: np.ndarray
    joints: np.ndarray  # (N, k) rig joint indices
    weights: np.ndarray  # (N, k)
    color: tuple[float, float, float] | None


@dataclass(eq=False)
class RigClip:
    """One animation: key times in seconds and the joints' skeleton-space matrices then."""

    name: str
    times: np.ndarray  # (T,)
    skel: np.ndarray  # (T, n, 4, 4)


@dataclass(eq=False)
class GltfRig:
    """What :func:`read_rig` found (matrices column-vector, skeleton space)."""

    source: str
    names: list[str]
    nodes: np.ndarray
    parents: np.ndarray
    scale: float  # skeleton space -> glTF world
    rest: np.ndarray  # (n, 4, 4) joints at rest
    bind: np.ndarray  # (n, 4, 4) joints at bind
    meshes: list[RigMesh]
    clips: list[RigClip] = field(default_factory=list)
    ranges: dict[str, tuple[float, float]] = field(default_factory=dict)

    @property
    def size(self) -> float:
        """Diagonal of the skin's bounding box at rest, in metres (joints without a skin)."""
        pts = [m.points for m in self.meshes] or [self.rest[:, :3, 3]]
        allp = np.concatenate(pts) * self.scale
        return float(np.linalg.norm(allp.max(axis=0) - allp.min(axis=0))) if len(allp) else 0.0


def read_rig(
    path: str | os.PathLike[str], clip: str | None = None, allow_outside: bool = False
) -> GltfRig:
    """Read a rigged glTF/GLB: every skin's joints and meshes and the animation clips (all, or
    the one named *clip*). Raises :class:`~usd_artbody.formats.gltf.reader.GltfError` on bad
    input (a file without skins, a missing clip, scaled joints...)."""
    doc = Document.open(path, allow_outside)
    n_skins = len(doc.array("skins"))
    if n_skins == 0:
        raise doc.error("has no skin: import-rig needs a rigged file (use 'import')", "skins")
    skins = [read_skin(doc, s) for s in range(n_skins)]
    graph = doc.graph()
    nodes_list: list[int] = []
    for sk in skins:
        nodes_list.extend(int(n) for n in sk.joint_nodes if int(n) not in nodes_list)
    nodes_list = _parents_first(nodes_list, graph.parents)
    index = {n: i for i, n in enumerate(nodes_list)}
    parents = np.array([_joint_parent(n, graph.parents, index) for n in nodes_list])
    nodes = np.array(nodes_list, dtype=np.int64)
    names = unique_names(
        [Tf.MakeValidIdentifier(str(doc.node(n).get("name") or f"joint_{n}")) for n in nodes_list]
    )
    scale = _root_scale(doc, graph.world[nodes], parents)
    rest = _skeleton_space(doc, graph.world[nodes][None], nodes, scale)[0]
    all_placed = all(sk.bind_to_world is not None for sk in skins)
    bind = rest.copy() if all_placed else np.full_like(rest, np.nan)
    meshes: list[RigMesh] = []
    for sk in skins:
        to_rig = index_of(sk, index)
        if not all_placed:
            b = np.diag([1 / scale] * 3 + [1.0]) @ sk.bind_world
            seen = ~np.isnan(bind[to_rig, 3, 3])
            if not np.allclose(bind[to_rig][seen], b[seen], atol=1e-6 * max(1.0, np.abs(b).max())):
                raise doc.error("two skins bind a joint differently", f"skin[{sk.skin_index}]")
            bind[to_rig] = b
        for m in sk.meshes:
            fs = m.faceset
            pts = (fs.points if all_placed else m.bind_points) / scale
            meshes.append(
                RigMesh(
                    fs.name,
                    pts,
                    np.asarray(fs.face_vertex_counts),
                    np.asarray(fs.face_vertex_indices),
                    to_rig[m.joints],
                    m.weights,
                    fs.color,
                )
            )
    rig = GltfRig(doc.source, names, nodes, parents, scale, rest, bind, meshes)
    clips = read_animations(doc)
    if clip is not None:
        chosen = [c for c in clips if c.name == clip]
        if not chosen:
            have = ", ".join(c.name for c in clips) or "none"
            raise doc.error(f"no animation named {clip!r} (the file has: {have})", "animations")
        clips = chosen
    for c in clips:
        rig.clips.append(_rig_clip(doc, c, nodes, scale))
    return rig


def index_of(sk: GltfSkin, index: dict[int, int]) -> np.ndarray:
    """Map a skin's joint indices (its :attr:`GltfSkin.joint_names` order) to the rig's."""
    return np.array([index[int(n)] for n in sk.joint_nodes], dtype=np.int64)


def _parents_first(nodes: list[int], node_parents: np.ndarray) -> list[int]:
    depth = {}
    for n in nodes:
        d, p = 0, n
        while node_parents[p] >= 0:
            p, d = int(node_parents[p]), d + 1
        depth[n] = d
    return sorted(nodes, key=lambda n: (depth[n], nodes.index(n)))


def _joint_parent(node: int, node_parents: np.ndarray, index: dict[int, int]) -> int:
    p = int(node_parents[node])
    while p >= 0 and p not in index:
        p = int(node_parents[p])
    return index[p] if p >= 0 else -1


def _root_scale(doc: Document, world: np.ndarray, parents: np.ndarray) -> float:
    """The uniform scale of the root joints' world matrices (one for all roots)."""
    scales = []
    for j in np.flatnonzero(parents < 0):
        col = np.linalg.norm(world[j, :3, :3], axis=0)
        scales.append(float(col.mean()))
    s = scales[0]
    if s <= 0 or any(abs(x - s) > SCALE_TOLERANCE * s for x in scales):
        raise doc.error("the root joints carry different scales", "skins")
    return s


def _skeleton_space(doc: Document, world: np.ndarray, nodes: np.ndarray, scale: float):
    """(T, n, 4, 4) joints in skeleton space (world / scale), checked rigid."""
    out = world.copy()
    out[..., :3, :] /= scale
    lin = out[..., :3, :3]
    gram = np.einsum("...ji,...jk->...ik", lin, lin)
    err = np.abs(gram - np.eye(3)).max(axis=(-1, -2))
    if np.any(err > 2 * SCALE_TOLERANCE):
        _, j = np.unravel_index(int(np.argmax(err)), err.shape)
        raise doc.error(
            "a joint is scaled (or sheared) relative to the skeleton; artbody joints are rigid",
            f"node[{int(nodes[j])}]",
        )
    # remove the float noise of near-unit scales so the frames are exact rotations
    u, _, vt = np.linalg.svd(lin)
    out[..., :3, :3] = u @ vt
    return out


def _rig_clip(doc: Document, clip: GltfClip, nodes: np.ndarray, scale: float) -> RigClip:
    times = clip.key_times
    local = clip_local_matrices(doc, clip, times)
    world = node_worlds(doc.graph().parents, local)
    assert world is not None  # the graph was checked acyclic
    where = f"animation[{clip.index}]"
    try:
        skel = _skeleton_space(doc, world[:, nodes], nodes, scale)
    except GltfError as exc:
        raise doc.error(f"{exc.node}: {exc.message}", where) from None
    return RigClip(clip.name, times, skel)


def write_usdskel(
    rig: GltfRig,
    stage: Usd.Stage,
    root: str = "/Rig",
    start: float = 0.0,
    time_codes_per_second: float = 24.0,
) -> Sdf.Path:
    """Write *rig* as a UsdSkel SkelRoot at *root* on *stage*; clips from time code *start*,
    one after another. Fills :attr:`GltfRig.ranges` (clip name -> first, last time code).
    Returns the Skeleton's path."""
    root_path = Sdf.Path(root)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)  # glTF's convention, stated
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    stage.SetTimeCodesPerSecond(time_codes_per_second)
    UsdSkel.Root.Define(stage, root_path)
    skel = UsdSkel.Skeleton.Define(stage, root_path.AppendChild("Skel"))
    xf = UsdGeom.Xformable(skel.GetPrim())
    xf.AddTransformOp().Set(Gf.Matrix4d(np.diag([rig.scale] * 3 + [1.0]).T.tolist()))
    tokens: list[str] = []
    for i, name in enumerate(rig.names):
        p = int(rig.parents[i])
        tokens.append(name if p < 0 else f"{tokens[p]}/{name}")
    skel.CreateJointsAttr(Vt.TokenArray(tokens))
    skel.CreateRestTransformsAttr(_gf(_locals(rig.rest, rig.parents)))
    skel.CreateBindTransformsAttr(_gf(rig.bind))
    binding = UsdSkel.BindingAPI.Apply(skel.GetPrim())
    if rig.clips:
        anim = UsdSkel.Animation.Define(stage, skel.GetPath().AppendChild("Anim"))
        anim.CreateJointsAttr(Vt.TokenArray(tokens))
        rot, tr, sc = (
            anim.CreateRotationsAttr(),
            anim.CreateTranslationsAttr(),
            anim.CreateScalesAttr(),
        )
        sc.Set(Vt.Vec3hArray.FromNumpy(np.ones((len(tokens), 3), dtype=np.float16)))
        at = start
        for c in rig.clips:
            codes = np.round(at + c.times * time_codes_per_second, 4)  # its time 0 at *at*
            loc = _locals(c.skel, rig.parents)
            q = matrix_to_quat(loc[..., :3, :3])  # w x y z
            for k, code in enumerate(codes):
                t_k = np.ascontiguousarray(loc[k, :, :3, 3], np.float32)
                q_k = np.ascontiguousarray(q[k][:, [1, 2, 3, 0]], np.float32)
                tr.Set(Vt.Vec3fArray.FromNumpy(t_k), float(code))
                rot.Set(Vt.QuatfArray.FromNumpy(q_k), float(code))
            rig.ranges[c.name] = (float(codes[0]), float(codes[-1]))
            at = float(codes[-1]) + time_codes_per_second
        binding.CreateAnimationSourceRel().SetTargets([anim.GetPath()])
    geom = root_path.AppendChild("Geom")
    UsdGeom.Scope.Define(stage, geom)
    for m, name in zip(rig.meshes, unique_names([m.name for m in rig.meshes]), strict=True):
        mesh = UsdGeom.Mesh.Define(stage, geom.AppendChild(Tf.MakeValidIdentifier(name)))
        mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(m.points, np.float32)))
        mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(m.counts.astype(np.int32)))
        mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(m.indices.astype(np.int32)))
        if m.color is not None:
            mesh.CreateDisplayColorAttr(Vt.Vec3fArray([Gf.Vec3f(*m.color)]))
        b = UsdSkel.BindingAPI.Apply(mesh.GetPrim())
        b.CreateSkeletonRel().SetTargets([skel.GetPath()])
        k = m.joints.shape[1]
        b.CreateJointIndicesPrimvar(False, k).Set(
            Vt.IntArray.FromNumpy(np.ascontiguousarray(m.joints.reshape(-1), np.int32))
        )
        b.CreateJointWeightsPrimvar(False, k).Set(
            Vt.FloatArray.FromNumpy(np.ascontiguousarray(m.weights.reshape(-1), np.float32))
        )
        b.CreateGeomBindTransformAttr(Gf.Matrix4d(1))
    return skel.GetPath()


def _locals(world: np.ndarray, parents: np.ndarray) -> np.ndarray:
    """Joint-to-parent-joint matrices from skeleton-space ones (any leading axes)."""
    out = world.copy()
    for j, p in enumerate(parents):
        if p >= 0:
            out[..., j, :, :] = np.linalg.inv(world[..., p, :, :]) @ world[..., j, :, :]
    return out


def _gf(m: np.ndarray) -> Vt.Matrix4dArray:
    return Vt.Matrix4dArray.FromNumpy(np.ascontiguousarray(np.transpose(m, (0, 2, 1))))
