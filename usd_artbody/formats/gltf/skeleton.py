"""A skeleton spec from a glTF/GLB skin, in glTF's own convention (Y up, metres, +Z forward,
as the specification states; nothing is guessed from the model's shape): joints at their rest
world positions (the nodes' transforms, every ancestor applied) and links estimated by
:mod:`usd_artbody.model.link_estimation` from the joints and the skin at rest in world space,
the same points :func:`usd_artbody.formats.gltf.reader.load_gltf_meshes` returns. So
``import``, ``new --from``, ``new-body --from`` and ``bind --skeleton`` on one file put mesh
and joints in the same place."""

from __future__ import annotations

import os

import numpy as np

from usd_artbody.formats.gltf.reader import GltfSkin, load_gltf_skin
from usd_artbody.formats.names import body_name, identifier
from usd_artbody.model.link_estimation import estimate_tails
from usd_artbody.model.skeleton_spec import JointSpec, SkeletonSpec

GLTF_UP = "Y"
GLTF_METERS_PER_UNIT = 1.0
GLTF_FORWARD = (0.0, 0.0, 1.0)
"""glTF 2.0 section 3.4: +Y up, +Z forward, metres."""


def skin_points(skin: GltfSkin) -> np.ndarray:
    """All skinned mesh points of the skin at rest, in world space."""
    pts = [m.faceset.points for m in skin.meshes]
    return np.concatenate(pts) if pts else np.zeros((0, 3))


def gltf_skeleton_spec(
    path: str | os.PathLike[str], skin: int = 0, allow_outside: bool = False
) -> SkeletonSpec:
    """Joints of a glTF skin as ball joints (the root free) at their rest world positions, the
    body named after the file (its spelling kept)."""
    sk = load_gltf_skin(path, skin, allow_outside)
    return skeleton_spec_from_skin(sk, body_name(path))


def skeleton_spec_from_skin(sk: GltfSkin, name: str = "Body") -> SkeletonSpec:
    """The skin's joints as a SkeletonSpec named *name* (made an identifier, case kept)."""
    pos = sk.rest_world[:, :3, 3]
    pts = skin_points(sk)
    tails = estimate_tails(pos, sk.parents, pts if len(pts) else None)
    spec = SkeletonSpec(identifier(name, "Body"), [], GLTF_UP, GLTF_METERS_PER_UNIT, GLTF_FORWARD)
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
