"""The ``artbody-skeleton`` JSON file (:mod:`usd_artbody.model.skeleton_spec` defines it): a
skeleton, nothing else."""

from __future__ import annotations

import os
from pathlib import Path

from usd_artbody.model.skeleton_spec import SkeletonSpec, load_skeleton_file


def read_skeleton(path: str | os.PathLike[str], *, allow_outside: bool = False) -> SkeletonSpec:
    """The skeleton the JSON file describes (it names no other file)."""
    return load_skeleton_file(Path(path))
