"""A skeleton spec from a glTF/GLB skin: joints at their bind positions in the skinned mesh's
space (so skeleton and geometry line up without calibration), links estimated by
:mod:`usd_artbody.model.link_estimation` from the joints and the mesh."""

from __future__ import annotations

import os

import numpy as np

from usd_artbody.formats.gltf.reader import GltfSkin, load_gltf_skin
from usd_artbody.formats.names import body_name, identifier
from usd_artbody.model.link_estimation import estimate_tails
from usd_artbody.model.skeleton_spec import JointSpec, SkeletonSpec


def skin_points(skin: GltfSkin) -> np.ndarray:
    """All skinned mesh points of the skin (bind space)."""
    pts = [m.faceset.points for m in skin.meshes]
    return np.concatenate(pts) if pts else np.zeros((0, 3))


def gltf_skeleton_spec(
    path: str | os.PathLike[str], skin: int = 0, allow_outside: bool = False
) -> SkeletonSpec:
    """Joints of a glTF skin as ball joints (the root free) at their bind positions, the body
    named after the file (its spelling kept)."""
    sk = load_gltf_skin(path, skin, allow_outside)
    return skeleton_spec_from_skin(sk, body_name(path))


def skeleton_spec_from_skin(sk: GltfSkin, name: str = "Body") -> SkeletonSpec:
    """The skin's joints as a SkeletonSpec named *name* (made an identifier, case kept)."""
    pos = sk.bind_world[:, :3, 3]
    pts = skin_points(sk)
    tails = estimate_tails(pos, sk.parents, pts)
    ext = (pts if len(pts) else pos).max(axis=0) - (pts if len(pts) else pos).min(axis=0)
    up = "Z" if ext[2] > ext[1] and ext[2] >= ext[0] else "Y"
    forward = (0.0, -1.0, 0.0) if up == "Z" else (0.0, 0.0, 1.0)
    spec = SkeletonSpec(identifier(name, "Body"), [], up, 1.0, forward)
    for i, jname in enumerate(sk.joint_names):
        p = int(sk.parents[i])
        spec.joints.append(
            JointSpec(
                jname,
                None if p < 0 else sk.joint_names[p],
                tuple(pos[i].tolist()),
                "free" if p < 0 else "ball",
                tail=tuple(tails[i].tolist()),
            )
        )
    return spec
