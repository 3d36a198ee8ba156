"""USD stages (``.usd``, ``.usda``, ``.usdc``, ``.usdz``): geometry and skeletons.

:mod:`~usd_artbody.formats.usd.assets` opens an input stage with its arcs kept inside the
file's folder; :mod:`~usd_artbody.formats.usd.meshes` reads its Mesh prims and implicit shapes
as FaceSets. A stage's skeleton is a body's joints or a UsdSkel Skeleton.
"""

from __future__ import annotations

import os

from usd_artbody.model.faceset import FaceSet
from usd_artbody.model.skeleton_spec import SkeletonSpec


def read_geometry(path: str | os.PathLike[str], *, allow_outside: bool = False) -> list[FaceSet]:
    """World-space FaceSets of the stage's meshes and implicit shapes."""
    from usd_artbody.formats.usd.meshes import load_usd_meshes

    return load_usd_meshes(path, allow_outside=allow_outside)


def read_skeleton(
    path: str | os.PathLike[str], *, allow_outside: bool = False
) -> SkeletonSpec | None:
    """The UsdSkel Skeleton of the stage as a SkeletonSpec, or None when the stage holds a body
    (whose joints are copied as they are, not through a spec)."""
    from usd_artbody.formats.usd.assets import open_stage
    from usd_artbody.model.schema import BODY_ROOT_API
    from usd_artbody.stage.authoring import has_api
    from usd_artbody.stage.usdskel import usdskel_skeleton_spec

    stage = open_stage(path, allow_outside=allow_outside)
    if any(has_api(prim, BODY_ROOT_API) for prim in stage.Traverse()):
        return None
    return usdskel_skeleton_spec(stage)
