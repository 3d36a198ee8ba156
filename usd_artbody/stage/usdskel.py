"""The UsdSkel form of a body: a SkelRoot with a Skeleton, a SkelAnimation and the bound skin
as Meshes with ``SkelBindingAPI``, for DCCs and deformation.

The Xform form (joint prims with Mesh children) is the document; the UsdSkel form is derived
from it and written to its own file (``artbody export-skel``), so the body is never drawn
twice. Mapping:

- joints, in depth-first order: ``Skeleton.joints`` tokens are the joint paths below the body
  (``pelvis/spine/chest``); ``restTransforms`` are the joints' rest local matrices;
  ``bindTransforms`` their rest matrices in skeleton space (the body's space);
- the SkelRoot carries the body's own xformOps (the paper's ObjRoot);
- animation: every time code at which any joint's translate/orient is sampled becomes a time
  sample of ``translations``/``rotations``/``scales`` (one array per time, written through Sdf
  in one change block);
- skin: every Mesh (implicit prims are tessellated) under a joint becomes a Mesh under
  ``<SkelRoot>/Geom`` with its points in skeleton space at rest and **per-vertex** influences:
  ``primvars:skel:jointIndices`` (its joint) and ``jointWeights`` (1), one influence per point
  for rigid parts; vertex interpolation, because Blender ignores constant (rigid) bindings.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pxr import Gf, Kind, Sdf, Usd, UsdGeom, UsdSkel, UsdUtils, Vt

from usd_artbody.binding.skinning import smooth_weights
from usd_artbody.errors import ArtBodyError
from usd_artbody.formats.names import prim_names as unique_names
from usd_artbody.kinematics.rig import Rig, read_local
from usd_artbody.kinematics.rotations import rigid_matrix
from usd_artbody.model import schema as S
from usd_artbody.model.body import Body
from usd_artbody.model.faceset import fan_triangles
from usd_artbody.stage.authoring import atomic_output


def _gf_matrices(m: np.ndarray) -> Vt.Matrix4dArray:
    """Column-vector matrices (n, 4, 4) as Gf (row-vector) matrices."""
    return Vt.Matrix4dArray.FromNumpy(np.ascontiguousarray(np.transpose(m, (0, 2, 1))))


def joint_tokens(rig: Rig) -> list[str]:
    """UsdSkel joint paths: names from the top joint down, ``/``-separated."""
    tokens: list[str] = []
    for i, name in enumerate(rig.names):
        p = rig.parents[i]
        tokens.append(name if p < 0 else f"{tokens[p]}/{name}")
    return tokens


def _animated_times(stage: Usd.Stage, rig: Rig) -> list[float]:
    times: set[float] = set()
    for p in rig.paths:
        prim = stage.GetPrimAtPath(p)
        for op in ("xformOp:translate", "xformOp:orient"):
            attr = prim.GetAttribute(op)
            if attr:
                times.update(attr.GetTimeSamples())
    return sorted(times)


def _skin_meshes(stage: Usd.Stage, body: Body, rig: Rig):
    """(name, points in body space at rest, counts, indices, joint index, colour) per mesh."""
    from usd_artbody.stage.bound_pieces import bound_pieces

    world = rig.fk(rig.rest_dofs(), space="body")
    out = []
    for piece in bound_pieces(body, rig):
        m = world[piece.joint]
        body_pts = piece.points @ m[:3, :3].T + m[:3, 3]
        out.append((piece.name, body_pts, piece.counts, piece.indices, piece.joint, piece.color))
    return out


def build_usdskel(
    src: Usd.Stage, dst: Usd.Stage, body_path: str | None = None, smooth: bool = False
) -> Sdf.Path:
    """Write the UsdSkel form of *src*'s body into *dst*; returns the SkelRoot path.

    ``smooth``: the bound pieces get smooth weights (:func:`usd_artbody.binding.skinning.
    smooth_weights`, up to 4 influences among the piece's joint, its parent and its children)
    instead of one rigid influence per point. When the skin is one mesh, its weights are bone
    heat over its triangles with every joint a bone.
    """
    body = Body.find(src, body_path)
    rig = Rig.from_body(body)
    if rig.count == 0:
        raise ArtBodyError(f"{src.GetRootLayer().identifier}: the body has no joints")
    for key in (
        "upAxis",
        "metersPerUnit",
        "timeCodesPerSecond",
        "framesPerSecond",
        "startTimeCode",
        "endTimeCode",
    ):
        if src.GetRootLayer().pseudoRoot.HasInfo(key):
            dst.GetRootLayer().pseudoRoot.SetInfo(key, src.GetRootLayer().pseudoRoot.GetInfo(key))
    root_path = Sdf.Path.absoluteRootPath.AppendChild(body.name)
    root = UsdSkel.Root.Define(dst, root_path)
    Usd.ModelAPI(root.GetPrim()).SetKind(Kind.Tokens.component)
    dst.SetDefaultPrim(root.GetPrim())
    # The body's own transform goes on the SkelRoot.
    xf = UsdGeom.Xformable(root.GetPrim())
    xf.AddTransformOp().Set(Gf.Matrix4d(*np.asarray(body.root_transform()).T.reshape(-1)))
    tokens = joint_tokens(rig)
    skel = UsdSkel.Skeleton.Define(dst, root_path.AppendChild("Skel"))
    skel.CreateJointsAttr(Vt.TokenArray(tokens))
    skel.CreateJointNamesAttr(Vt.TokenArray(rig.names))
    rest_local = rigid_matrix(rig.rest_orient, rig.rest_translate)
    skel.CreateRestTransformsAttr(_gf_matrices(rest_local))
    rest_body = rig.fk(rig.rest_dofs(), space="body")
    scope = body.prim.GetChild(S.SMOOTH_SKIN)
    stored = scope.GetAttribute(S.SKIN_BIND_TRANSFORMS).Get() if scope else None
    bind = (
        np.array([np.array(m).T for m in stored])
        if stored is not None and len(stored) == rig.count
        else rest_body
    )
    skel.CreateBindTransformsAttr(_gf_matrices(bind))
    # Rigid pieces are at rest; with a different bind pose, move them to bind space.
    to_bind = bind @ np.linalg.inv(rest_body)
    UsdSkel.BindingAPI.Apply(skel.GetPrim())
    # Animation: the authored pose at each sampled time (or the default pose).
    anim = UsdSkel.Animation.Define(dst, skel.GetPath().AppendChild("Anim"))
    anim.CreateJointsAttr(Vt.TokenArray(tokens))
    rot, tr, sc = anim.CreateRotationsAttr(), anim.CreateTranslationsAttr(), anim.CreateScalesAttr()
    sc.Set(Vt.Vec3hArray.FromNumpy(np.ones((rig.count, 3), dtype=np.float16)))
    times = _animated_times(src, rig)
    layer = dst.GetRootLayer()
    samples = [(None, *read_local(body, rig, None))] + [
        (t, *read_local(body, rig, t)) for t in times
    ]
    with Sdf.ChangeBlock():
        for t, q, v in samples:
            qa = Vt.QuatfArray.FromNumpy(np.ascontiguousarray(q[:, [1, 2, 3, 0]], np.float32))
            va = Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(v, np.float32))
            if t is None:
                layer.GetAttributeAtPath(rot.GetPath()).default = qa
                layer.GetAttributeAtPath(tr.GetPath()).default = va
            else:
                layer.SetTimeSample(rot.GetPath(), t, qa)
                layer.SetTimeSample(tr.GetPath(), t, va)
    UsdSkel.BindingAPI(skel.GetPrim()).CreateAnimationSourceRel().SetTargets([anim.GetPath()])
    # Skin: rigid per-vertex influences.
    geom = UsdGeom.Scope.Define(dst, root_path.AppendChild("Geom")).GetPath()
    meshes = _skin_meshes(src, body, rig)
    link_o, link_e = rig.link_points(bind)
    smooth_meshes = []
    if scope:
        for prim in scope.GetChildren():
            if not prim.IsA(UsdGeom.Mesh):
                continue
            k = int(prim.GetAttribute(S.SKIN_INFLUENCES).Get() or 0)
            m = UsdGeom.Mesh(prim)
            smooth_meshes.append(
                (
                    prim.GetName(),
                    np.asarray(m.GetPointsAttr().Get(), float),
                    np.asarray(m.GetFaceVertexCountsAttr().Get()),
                    np.asarray(m.GetFaceVertexIndicesAttr().Get()),
                    np.asarray(prim.GetAttribute(S.SKIN_JOINT_INDICES).Get()),
                    np.asarray(prim.GetAttribute(S.SKIN_JOINT_WEIGHTS).Get()),
                    k,
                    m.GetDisplayColorAttr().Get(),
                )
            )
    names = unique_names([m[0] for m in meshes] + [m[0] for m in smooth_meshes])
    for (_, pts, counts, idx, j, dc), name in zip(meshes, names, strict=False):
        pts = pts @ to_bind[j][:3, :3].T + to_bind[j][:3, 3]
        mesh = UsdGeom.Mesh.Define(dst, geom.AppendChild(name))
        mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(pts, np.float32)))
        mesh.CreateFaceVertexCountsAttr(
            Vt.IntArray.FromNumpy(np.ascontiguousarray(counts, np.int32))
        )
        mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(np.ascontiguousarray(idx, np.int32)))
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        mesh.CreateExtentAttr(Vt.Vec3fArray([Gf.Vec3f(*map(float, lo)), Gf.Vec3f(*map(float, hi))]))
        mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
        if dc:
            mesh.CreateDisplayColorAttr(dc)
        binding = UsdSkel.BindingAPI.Apply(mesh.GetPrim())
        binding.CreateSkeletonRel().SetTargets([skel.GetPath()])
        n = len(pts)
        if smooth and len(meshes) == 1:
            # The skin is one mesh: bone heat over its triangles, every joint a bone (the
            # joint planes bound each bone's heat), as the binding's smooth weights are.
            ji, jw = smooth_weights(
                pts,
                link_o,
                link_e,
                influences=4,
                triangles=fan_triangles(counts, idx),
                parents=np.asarray(rig.parents),
            )
            ji, k = ji.astype(np.int32), ji.shape[1]
        elif smooth:
            near = np.array(
                [
                    j,
                    *([rig.parents[j]] if rig.parents[j] >= 0 else []),
                    *np.nonzero(rig.parents == j)[0],
                ]
            )
            sub_i, sub_w = smooth_weights(pts, link_o[near], link_e[near], influences=4)
            ji, jw, k = near[sub_i].astype(np.int32), sub_w, sub_i.shape[1]
        else:
            ji, jw, k = np.full((n, 1), j, np.int32), np.ones((n, 1), np.float32), 1
        binding.CreateJointIndicesPrimvar(False, k).Set(
            Vt.IntArray.FromNumpy(np.ascontiguousarray(ji.reshape(-1), np.int32))
        )
        binding.CreateJointWeightsPrimvar(False, k).Set(
            Vt.FloatArray.FromNumpy(np.ascontiguousarray(jw.reshape(-1), np.float32))
        )

        binding.CreateGeomBindTransformAttr(Gf.Matrix4d(1))
    for (_, pts, counts, idx, ji, jw, k, dc), name in zip(
        smooth_meshes, names[len(meshes) :], strict=True
    ):
        mesh = UsdGeom.Mesh.Define(dst, geom.AppendChild(name))
        mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(pts, np.float32)))
        mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(counts.astype(np.int32)))
        mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(idx.astype(np.int32)))
        mesh.CreateExtentAttr(
            Vt.Vec3fArray(
                [Gf.Vec3f(*map(float, pts.min(axis=0))), Gf.Vec3f(*map(float, pts.max(axis=0)))]
            )
        )
        if dc:
            mesh.CreateDisplayColorAttr(dc)
        binding = UsdSkel.BindingAPI.Apply(mesh.GetPrim())
        binding.CreateSkeletonRel().SetTargets([skel.GetPath()])
        binding.CreateJointIndicesPrimvar(False, k).Set(Vt.IntArray.FromNumpy(ji.astype(np.int32)))
        binding.CreateJointWeightsPrimvar(False, k).Set(
            Vt.FloatArray.FromNumpy(jw.astype(np.float32))
        )
        binding.CreateGeomBindTransformAttr(Gf.Matrix4d(1))
    return root_path


def export_usdskel(src: Usd.Stage, out: str | os.PathLike[str], smooth: bool = False) -> Path:
    """Write the UsdSkel form of *src*'s body to .usda/.usdc/.usd/.usdz, atomically."""
    out = Path(out)
    ext = out.suffix.lower()
    if ext not in (".usda", ".usdc", ".usd", ".usdz"):
        raise ArtBodyError(f"{out}: export-skel writes .usda, .usdc, .usd or .usdz")
    layer = Sdf.Layer.CreateAnonymous(".usdc" if ext == ".usdz" else ext)
    dst = Usd.Stage.Open(layer)
    build_usdskel(src, dst, smooth=smooth)
    with atomic_output(out) as tmp:
        if ext == ".usdz":
            inner = tmp.with_suffix(".usdc")
            layer.Export(str(inner))
            try:
                if not UsdUtils.CreateNewUsdzPackage(Sdf.AssetPath(str(inner)), str(tmp)):
                    raise ArtBodyError(f"{out}: could not package the usdz")
            finally:
                inner.unlink(missing_ok=True)
        elif not layer.Export(str(tmp)):
            raise ArtBodyError(f"{out}: USD could not write the layer")
    return out


__all__ = ["build_usdskel", "export_usdskel", "joint_tokens"]


def find_skeleton(stage: Usd.Stage) -> UsdSkel.Skeleton:
    """The first Skeleton prim of a stage (clear error naming the file when there is none)."""
    for prim in stage.Traverse():
        if prim.IsA(UsdSkel.Skeleton):
            return UsdSkel.Skeleton(prim)
    raise ArtBodyError(f"{stage.GetRootLayer().identifier}: no UsdSkel Skeleton prim")


def usdskel_skeleton_spec(stage: Usd.Stage):
    """A SkeletonSpec from a UsdSkel Skeleton: joints at their bind (else rest) positions in
    world space, links estimated from the joints and the stage's meshes
    (:mod:`usd_artbody.model.link_estimation`)."""
    from usd_artbody.model.link_estimation import estimate_tails
    from usd_artbody.model.skeleton_spec import JointSpec, SkeletonSpec

    skel = find_skeleton(stage)
    where = f"{stage.GetRootLayer().identifier}: {skel.GetPath()}"
    tokens = list(skel.GetJointsAttr().Get() or [])
    if not tokens:
        raise ArtBodyError(f"{where}: the Skeleton has no joints")
    topo = UsdSkel.Topology(Vt.TokenArray(tokens))
    ok, why = topo.Validate()
    if not ok:
        raise ArtBodyError(f"{where}: bad joint topology ({why})")
    parents = np.array(topo.GetParentIndices())
    if np.any(parents >= np.arange(len(parents))):
        raise ArtBodyError(f"{where}: joints must list parents before children")
    world = np.array(UsdGeom.XformCache().GetLocalToWorldTransform(skel.GetPrim())).T
    bind = skel.GetBindTransformsAttr().Get()
    if bind is not None and len(bind) == len(tokens):
        skel_space = np.array([np.array(m).T for m in bind])
    else:
        rest = skel.GetRestTransformsAttr().Get()
        if rest is None or len(rest) != len(tokens):
            raise ArtBodyError(f"{where}: neither bindTransforms nor restTransforms per joint")
        skel_space = np.array([np.array(m).T for m in UsdSkel.ConcatJointTransforms(topo, rest)])
    pos = (world @ skel_space)[:, :3, 3]
    cache = UsdGeom.XformCache()
    pts = [
        np.asarray(UsdGeom.Mesh(p).GetPointsAttr().Get(), dtype=np.float64)
        @ np.array(cache.GetLocalToWorldTransform(p))[:3, :3]
        + np.array(cache.GetLocalToWorldTransform(p))[3, :3]
        for p in stage.Traverse()
        if p.IsA(UsdGeom.Mesh) and UsdGeom.Mesh(p).GetPointsAttr().Get() is not None
    ]
    tails = estimate_tails(pos, parents, np.concatenate(pts) if pts else None)
    names = unique_names([t.split("/")[-1] for t in tokens])
    up = "Z" if UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z else "Y"
    spec = SkeletonSpec(
        skel.GetPrim().GetParent().GetName() or "Body",
        [],
        up,
        float(UsdGeom.GetStageMetersPerUnit(stage)),
        (0.0, -1.0, 0.0) if up == "Z" else (0.0, 0.0, 1.0),
    )
    for i, name in enumerate(names):
        p = int(parents[i])
        spec.joints.append(
            JointSpec(
                name,
                None if p < 0 else names[p],
                tuple(pos[i].tolist()),
                "free" if p < 0 else "ball",
                tail=tuple(tails[i].tolist()),
            )
        )
    return spec


@dataclass
class SkinnedMesh:
    """A smoothly skinned mesh imported from UsdSkel, in our joints' terms."""

    name: str
    points: np.ndarray  # (N, 3) in skeleton space at bind (geomBindTransform applied)
    counts: np.ndarray
    indices: np.ndarray
    joint_indices: np.ndarray  # (N, k) into the body's joints (Rig order)
    weights: np.ndarray  # (N, k)


@dataclass
class ImportedSkel:
    """What :func:`import_usdskel` made: the body, its bind matrices in our joint frames (for
    skinning: ``M_j(t) = W_j(t) @ inv(bind[j])``), and the skinned meshes."""

    body: Body
    bind: np.ndarray  # (n, 4, 4) skeleton-space bind matrices in our joint frames, Rig order
    meshes: list[SkinnedMesh]
    times: list[float]


def _mat(m) -> np.ndarray:
    return np.array(m, dtype=np.float64).T


def import_usdskel(src: Usd.Stage, dst: Usd.Stage, name: str | None = None) -> ImportedSkel:
    """Make a body on *dst* from *src*'s Skeleton and SkelAnimation (one key per time sample),
    and return its smoothly skinned meshes.

    Our joint frames keep +X along the link (the paper's convention), so each joint's frame is
    UsdSkel's rest frame times a constant rotation ``C_j`` (re-aiming X along the link). Every
    animated pose is converted exactly: ``W_ours(t) = W_skel(t) @ C_j`` and the local transforms
    follow. Joints whose animated translation changes become free joints.
    """
    from usd_artbody.animation.interpolation import JointKeys
    from usd_artbody.animation.keys import extend_time_range, write_keys

    spec = usdskel_skeleton_spec(src)
    skel = find_skeleton(src)
    cache = UsdSkel.Cache()
    root_prim = skel.GetPrim()
    while root_prim and not root_prim.IsA(UsdSkel.Root):
        root_prim = root_prim.GetParent()
    if not root_prim:
        raise ArtBodyError(f"{src.GetRootLayer().identifier}: the Skeleton is not in a SkelRoot")
    cache.Populate(UsdSkel.Root(root_prim), Usd.PrimDefaultPredicate)
    query = cache.GetSkelQuery(skel)
    topo = query.GetTopology()
    tokens = list(skel.GetJointsAttr().Get())
    n = len(tokens)
    parents = np.array(topo.GetParentIndices())
    rest_skel = np.array(
        [_mat(m) for m in query.ComputeJointSkelTransforms(Usd.TimeCode.Default(), True)]
    )
    anim = query.GetAnimQuery()
    times = sorted(set(anim.GetJointTransformTimeSamples())) if anim else []
    skel_world = _mat(UsdGeom.XformCache().GetLocalToWorldTransform(skel.GetPrim()))
    # Free joints where the animated translation moves.
    if times:
        locals_t = np.array(
            [[_mat(m) for m in query.ComputeJointLocalTransforms(t)] for t in times]
        )
        rest_local = np.array(
            [_mat(m) for m in query.ComputeJointLocalTransforms(Usd.TimeCode.Default(), True)]
        )
        # moving: the animated translation changes, or differs from the rest one
        both = np.concatenate([rest_local[None, :, :3, 3], locals_t[:, :, :3, 3]])
        moving = np.ptp(both, axis=0).max(axis=1) > 1e-6 * max(1.0, float(np.abs(both).max()))
    else:
        locals_t = np.zeros((0, n, 4, 4))
        moving = np.zeros(n, dtype=bool)
    for k, j in enumerate(spec.joints):
        if moving[k]:
            j.type = "free"
        # Rest positions in skeleton space (the body carries the skeleton's world transform).
        j.position = tuple(rest_skel[k][:3, 3].tolist())
    spec.name = name or spec.name
    # usdskel_skeleton_spec placed joints in world space; re-derive tails in skeleton space.
    inv_world = np.linalg.inv(skel_world)
    for j in spec.joints:
        if j.tail is not None:
            j.tail = tuple((inv_world[:3, :3] @ np.asarray(j.tail) + inv_world[:3, 3]).tolist())
    from usd_artbody.model.body_build import build_body

    body = build_body(dst, spec)
    layer = body.layer
    UsdGeom.Xformable(body.prim).ClearXformOpOrder()
    UsdGeom.Xformable(body.prim).AddTransformOp().Set(Gf.Matrix4d(*skel_world.T.reshape(-1)))
    rig = Rig.from_body(body)
    order = [rig.names.index(j.name) for j in spec.joints]  # skeleton index -> rig index
    ours_rest = rig.fk(rig.rest_dofs(), space="body")
    # C_j = inv(S_rest_j) @ O_rest_j (a rotation: positions agree).
    corr = np.array([np.linalg.inv(rest_skel[k]) @ ours_rest[order[k]] for k in range(n)])
    bind_attr = skel.GetBindTransformsAttr().Get()
    bind_skel = (
        np.array([_mat(m) for m in bind_attr])
        if bind_attr is not None and len(bind_attr) == n
        else rest_skel
    )
    bind = np.empty((rig.count, 4, 4))
    for k in range(n):
        bind[order[k]] = bind_skel[k] @ corr[k]
    # Animation: one linear key per time sample.
    if times:
        skel_t = np.array([[_mat(m) for m in query.ComputeJointSkelTransforms(t)] for t in times])
        ours_world = skel_t @ corr[None]
        local = np.empty_like(ours_world)
        for k in range(n):
            p = parents[k]
            local[:, k] = (
                ours_world[:, k] if p < 0 else np.linalg.inv(ours_world[:, p]) @ ours_world[:, k]
            )
        from usd_artbody.kinematics.rotations import matrix_to_quat

        q = matrix_to_quat(local[..., :3, :3])
        tr = local[..., :3, 3]
        q_rig = np.empty((len(times), rig.count, 4))
        t_rig = np.empty((len(times), rig.count, 3))
        q_rig[:, order] = q
        t_rig[:, order] = tr
        values = rig.dofs_from_local(q_rig, t_rig)
        off = rig.dof_offsets
        with Sdf.ChangeBlock():
            for i, j in enumerate(body.joints()):
                keys = JointKeys(
                    np.array(times, dtype=np.float64),
                    values[:, off[i] : off[i + 1]],
                    ["linear"] * len(times),
                )
                write_keys(layer, j, keys)
        extend_time_range(dst, np.array(times))
    meshes = []
    for sq in cache.ComputeSkelBindings(UsdSkel.Root(root_prim), Usd.PrimDefaultPredicate):
        for skin_query in sq.GetSkinningTargets():
            prim = skin_query.GetPrim()
            if not prim.IsA(UsdGeom.Mesh):
                continue
            mesh = UsdGeom.Mesh(prim)
            pts = np.asarray(mesh.GetPointsAttr().Get(), dtype=np.float64)
            geom_bind = _mat(skin_query.GetGeomBindTransform())
            pts_skel = pts @ geom_bind[:3, :3].T + geom_bind[:3, 3]
            ji, jw = skin_query.ComputeVaryingJointInfluences(len(pts))
            kk = skin_query.GetNumInfluencesPerComponent()
            ji = np.asarray(ji).reshape(len(pts), kk)
            jw = np.asarray(jw, dtype=np.float64).reshape(len(pts), kk)
            jorder = skin_query.GetJointOrder()
            if jorder:
                to_skel = np.array([tokens.index(t) for t in jorder])
                ji = to_skel[ji]
            meshes.append(
                SkinnedMesh(
                    prim.GetName(),
                    pts_skel,
                    np.asarray(mesh.GetFaceVertexCountsAttr().Get()),
                    np.asarray(mesh.GetFaceVertexIndicesAttr().Get()),
                    np.array(order)[ji],
                    jw,
                )
            )
    return ImportedSkel(body, bind, meshes, times)


def write_smooth_skin(stage: Usd.Stage, imported: ImportedSkel) -> list[Sdf.Path]:
    """Store imported smooth skins under ``/<Body>/SmoothSkin``: Meshes at bind in body space
    with ``artbody:skin:*`` influences (joint indices in depth-first order), and the bind
    matrices (our joint frames) as ``artbody:skin:bindTransforms`` on the scope."""
    body = imported.body
    scope_path = body.path.AppendChild(S.SMOOTH_SKIN)
    scope = UsdGeom.Scope.Define(stage, scope_path)
    scope.GetPrim().CreateAttribute(
        S.SKIN_BIND_TRANSFORMS, Sdf.ValueTypeNames.Matrix4dArray, True
    ).Set(_gf_matrices(imported.bind))
    names = unique_names([m.name for m in imported.meshes])
    paths = []
    for m, name in zip(imported.meshes, names, strict=True):
        mesh = UsdGeom.Mesh.Define(stage, scope_path.AppendChild(name))
        pts = np.ascontiguousarray(m.points, np.float32)
        mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(pts))
        mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(m.counts.astype(np.int32)))
        mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(m.indices.astype(np.int32)))
        mesh.CreateExtentAttr(
            Vt.Vec3fArray(
                [Gf.Vec3f(*map(float, pts.min(axis=0))), Gf.Vec3f(*map(float, pts.max(axis=0)))]
            )
        )
        prim = mesh.GetPrim()
        prim.ApplyAPI(S.SKIN_API)
        vt = Sdf.ValueTypeNames
        prim.CreateAttribute(S.SKIN_INFLUENCES, vt.Int, False).Set(int(m.weights.shape[1]))
        prim.CreateAttribute(S.SKIN_JOINT_INDICES, vt.IntArray, False).Set(
            Vt.IntArray.FromNumpy(np.ascontiguousarray(m.joint_indices.reshape(-1), np.int32))
        )
        prim.CreateAttribute(S.SKIN_JOINT_WEIGHTS, vt.FloatArray, False).Set(
            Vt.FloatArray.FromNumpy(np.ascontiguousarray(m.weights.reshape(-1), np.float32))
        )
        prim.CreateAttribute(S.SOURCE_FACESET, vt.String, False).Set(m.name)
        paths.append(mesh.GetPath())
    return paths
