"""glTF 2.0 (``.gltf`` JSON, ``.glb`` binary): geometry, the skin's skeleton and its weights.

:mod:`~usd_artbody.formats.gltf.reader` reads meshes and skins (buffers stay in the file's
folder); :mod:`~usd_artbody.formats.gltf.skeleton` makes a skin a SkeletonSpec.
"""

from __future__ import annotations

import os

from usd_artbody.formats.gltf.reader import GltfSkin, load_gltf_meshes, load_gltf_skin
from usd_artbody.model.faceset import FaceSet
from usd_artbody.model.skeleton_spec import SkeletonSpec


def read_geometry(path: str | os.PathLike[str], *, allow_outside: bool = False) -> list[FaceSet]:
    """Every mesh primitive of the default scene, as FaceSets."""
    return load_gltf_meshes(path, allow_outside)


def read_skeleton(path: str | os.PathLike[str], *, allow_outside: bool = False) -> SkeletonSpec:
    """The joints of the first skin as a SkeletonSpec named after the file."""
    from usd_artbody.formats.gltf.skeleton import gltf_skeleton_spec

    return gltf_skeleton_spec(path, 0, allow_outside)


def read_weights(path: str | os.PathLike[str], *, allow_outside: bool = False) -> GltfSkin:
    """The first skin: joints, bind matrices and its meshes' joint weights."""
    return load_gltf_skin(path, 0, allow_outside)
