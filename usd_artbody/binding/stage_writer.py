"""Writing a binding to the stage (paper 3.3.5): each piece becomes a Mesh (or an implicit
prim kept whole) under its joint, points in the joint's rest frame so it moves with it; every
prim carries ArtSkinAPI provenance (source faceset, the source indices of its faces, the
connection case, the bind_flag). When calibration moved the skeleton, the joints' rest frames
are rewritten first: new positions, each frame re-aimed along its calibrated link with its roll
kept as near the old one as possible.
"""

from __future__ import annotations

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom

from usd_artbody.binding.bind import BindResult
from usd_artbody.formats.names import prim_names
from usd_artbody.kinematics.rig import Rig
from usd_artbody.kinematics.rotations import (
    matrix_to_quat,
    quat_conj,
    quat_mul,
    quat_rotate,
    quat_to_matrix,
)
from usd_artbody.model import schema as S
from usd_artbody.model.body import Body, quatf, write_local
from usd_artbody.model.faceset import FaceSet
from usd_artbody.progress import report
from usd_artbody.stage.authoring import set_attr
from usd_artbody.stage.mesh_authoring import (
    LOOKS,
    _primitive_prim,
    author_mesh,
    record_source,
)


def _aim_keep_roll(direction: np.ndarray, old_rot: np.ndarray) -> np.ndarray:
    """Rotation matrix with +X along *direction* and +Z nearest the old frame's Z."""
    x = direction / np.linalg.norm(direction)
    for ref in (old_rot[:, 2], old_rot[:, 1], old_rot[:, 0]):
        z = ref - np.dot(ref, x) * x
        if np.linalg.norm(z) > 1e-6:
            break
    z = z / np.linalg.norm(z)
    return np.stack([x, np.cross(z, x), z], axis=1)


def place_calibrated_skeleton(body: Body, rig: Rig, result: BindResult) -> None:
    """Rewrite the joints' rest frames to the calibrated skeleton (no-op for identity)."""
    if result.calibration.is_identity:
        return
    root_inv = np.linalg.inv(rig.root_matrix)
    origins = (root_inv[:3, :3] @ result.skeleton.origins.T).T + root_inv[:3, 3]
    ends = (root_inv[:3, :3] @ result.skeleton.ends.T).T + root_inv[:3, 3]
    old_q, _ = rig.rest_body_space()
    n = rig.count
    new_q = np.empty((n, 4))
    for i in range(n):
        d = ends[i] - origins[i]
        old = quat_to_matrix(old_q[i])
        new_q[i] = matrix_to_quat(_aim_keep_roll(d, old)) if np.linalg.norm(d) > 1e-12 else old_q[i]
    layer = body.layer
    with Sdf.ChangeBlock():
        for i in range(n):
            p = rig.parents[i]
            pq = np.array([1.0, 0, 0, 0]) if p < 0 else new_q[p]
            pt = np.zeros(3) if p < 0 else origins[p]
            inv = quat_conj(pq)
            rt = quat_rotate(inv, origins[i] - pt)
            ro = quat_mul(inv, new_q[i])
            path = Sdf.Path(rig.paths[i])
            set_attr(
                layer, path, S.REST_TRANSLATE, Sdf.ValueTypeNames.Double3, Gf.Vec3d(*map(float, rt))
            )
            set_attr(layer, path, S.REST_ORIENT, Sdf.ValueTypeNames.Quatf, quatf(ro))
            set_attr(
                layer,
                path,
                S.LINK_LENGTH,
                Sdf.ValueTypeNames.Float,
                float(np.linalg.norm(ends[i] - origins[i])),
            )
            write_local(layer, path, ro, rt)


def _submesh(fs: FaceSet, faces: np.ndarray):
    """Points, counts and indices of a subset of a faceset's faces (vertices compacted, in
    first-use order), plus the matching normals."""
    counts = fs.face_vertex_counts
    starts = np.concatenate(([0], np.cumsum(counts, dtype=np.int64)[:-1]))
    sel_counts = counts[faces]
    corner = np.repeat(starts[faces], sel_counts) + (
        np.arange(int(sel_counts.sum())) - np.repeat(np.cumsum(sel_counts) - sel_counts, sel_counts)
    )
    idx = fs.face_vertex_indices[corner]
    used, first = np.unique(idx, return_index=True)
    order = used[np.argsort(first)]
    remap = np.empty(len(fs.points), dtype=np.int64)
    remap[order] = np.arange(len(order))
    normals = None
    if fs.normals is not None:
        n = fs.normals
        normals = {
            "vertex": lambda: n[order],
            "faceVarying": lambda: n[corner],
            "uniform": lambda: n[faces],
            "constant": lambda: n,
        }[fs.normals_interpolation or "vertex"]()
    return fs.points[order], sel_counts, remap[idx], normals


def write_binding(
    stage: Usd.Stage,
    body: Body,
    result: BindResult,
    keep_primitives: bool = False,
    smooth_skin: bool = False,
) -> list[Sdf.Path]:
    """Author the pieces under their joints (after placing the calibrated skeleton).

    ``smooth_skin``: the facesets bound by bone heat (``result.smooth``) are written whole
    under ``/<Body>/SmoothSkin`` with their weights (the form a UsdSkel import makes, which
    ``render`` poses and ``export-skel`` exports) instead of as rigid pieces.
    """
    rig = Rig.from_body(body)
    if rig.names != result.skeleton.names:
        raise RuntimeError("binding result and body disagree on joints")
    place_calibrated_skeleton(body, rig, result)
    rig = Rig.from_body(body)
    world = rig.fk(rig.rest_dofs())
    looks = body.path.AppendChild(LOOKS)
    taken: dict[int, list[str]] = {}
    paths = []
    for piece in result.pieces:
        if smooth_skin and piece.faceset in result.smooth:
            continue
        fs = result.facesets[piece.faceset]
        j = piece.element
        joint_path = Sdf.Path(rig.paths[j])
        if j not in taken:
            taken[j] = [c.GetName() for c in stage.GetPrimAtPath(joint_path).GetChildren()]
        whole = len(piece.faces) == fs.face_count
        base = fs.name if whole else f"{fs.name}_{rig.names[j]}"
        (name,) = prim_names([base], taken[j])
        taken[j].append(name)
        path = joint_path.AppendChild(name)
        inv = np.linalg.inv(world[j])
        prim = None
        if keep_primitives and whole and fs.primitive is not None:
            # Implicit prims carry a column-vector world matrix: make it joint-relative.
            local = dict(fs.primitive)
            local["matrix"] = inv @ np.asarray(fs.primitive["matrix"])
            prim = _primitive_prim(
                stage,
                path,
                FaceSet(
                    fs.name,
                    fs.points,
                    fs.face_vertex_counts,
                    fs.face_vertex_indices,
                    fs.color,
                    primitive=local,
                ),
                looks,
            )
        if prim is None:
            pts, counts, idx, normals = _submesh(fs, piece.faces)
            local_pts = pts @ inv[:3, :3].T + inv[:3, 3]
            if normals is not None:
                normals = normals @ np.linalg.inv(inv[:3, :3]).T.T  # rotation: inverse-transpose
            prim = author_mesh(
                stage,
                path,
                local_pts,
                counts,
                idx,
                color=fs.color,
                normals=normals,
                normals_interpolation=fs.normals_interpolation if normals is not None else None,
                orientation=fs.orientation,
                looks=looks,
            ).GetPrim()
        record_source(prim, fs, piece.faces, piece.case_name, piece.bind_flag)
        paths.append(path)
    UsdGeom.Imageable(body.prim)  # the body is a component model; its pieces are gprims
    report(f"wrote {len(paths)} pieces under the joints")
    if smooth_skin and result.smooth:
        paths += _write_smooth_skins(stage, body, rig, result)
    return paths


def _write_smooth_skins(
    stage: Usd.Stage, body: Body, rig: Rig, result: BindResult
) -> list[Sdf.Path]:
    """The bone-heat facesets as smooth skins: points in body space at rest, bind matrices
    the joints' rest frames."""
    from usd_artbody.errors import StageError
    from usd_artbody.stage.usdskel import ImportedSkel, SkinnedMesh, write_smooth_skin

    rest = rig.fk(rig.rest_dofs(), space="body")
    scope = body.prim.GetChild(S.SMOOTH_SKIN)
    stored = scope.GetAttribute(S.SKIN_BIND_TRANSFORMS).Get() if scope else None
    if stored is not None and (
        len(stored) != rig.count or not np.allclose([np.array(m).T for m in stored], rest)
    ):
        raise StageError(
            f"{body.path}/{S.SMOOTH_SKIN} holds smooth skins bound in another pose; bind "
            "without smooth skins, or remove them first"
        )
    inv = np.linalg.inv(body.root_transform())
    meshes = []
    for i, sb in sorted(result.smooth.items()):
        fs = result.facesets[i]
        meshes.append(
            SkinnedMesh(
                fs.name,
                fs.points @ inv[:3, :3].T + inv[:3, 3],
                fs.face_vertex_counts,
                fs.face_vertex_indices,
                sb.heat.indices,
                sb.heat.weights,
            )
        )
    paths = write_smooth_skin(stage, ImportedSkel(body, rest, meshes, []))
    report(f"wrote {len(paths)} smooth skin(s) with their bone-heat weights")
    return paths
