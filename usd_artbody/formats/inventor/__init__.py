"""Open Inventor (ASCII and binary ``.iv``) and VRML 1.0 (``.wrl``): geometry and skeleton.

:mod:`~usd_artbody.formats.inventor.reader` turns a scene into FaceSets (parsed by ``_ascii`` /
``_binary`` into the node tree of ``_tree``, node types in ``_nodes``, shapes in ``_shapes``);
:mod:`~usd_artbody.formats.inventor.skeleton` reads an articulated model's joint hierarchy.
"""

from __future__ import annotations

import os

from usd_artbody.model.faceset import FaceSet
from usd_artbody.model.skeleton_spec import SkeletonSpec


def read_geometry(path: str | os.PathLike[str], *, allow_outside: bool = False) -> list[FaceSet]:
    """The FaceSets of an Inventor or VRML 1.0 file (``File`` nodes stay in its folder)."""
    from usd_artbody.formats.inventor.reader import load_inventor

    return load_inventor(path, allow_outside=allow_outside)


def read_skeleton(path: str | os.PathLike[str], *, allow_outside: bool = False) -> SkeletonSpec:
    """The skeleton of an articulated Inventor model (every ``X motion`` Separator a joint)."""
    from usd_artbody.formats.inventor.skeleton import inventor_skeleton

    return inventor_skeleton(path, allow_outside=allow_outside).spec
