"""usd-artbody: articulated bodies on OpenUSD stages.

After H. Choi, *Articulated Body Editing System* (1997): a tree of typed, limited joints
(revolute, prismatic, cylindrical, universal, ball, free, fixed) lives on a USD stage as nested
Xform prims; forward kinematics runs on numpy snapshots (:class:`Rig`); one command set with
multi-level undo edits the stage from Python, the ``artbody`` CLI and usdview.

Importing the package registers the schema plugin (``ArtBodyRootAPI``, ``ArtJointAPI``,
``ArtSkinAPI``) with ``Plug.Registry``.
"""

from __future__ import annotations

from usd_artbody.model import schema as _schema

_schema.register()

from usd_artbody.errors import (  # noqa: E402
    ArtBodyError,
    CommandError,
    InputError,
    JointNotFound,
    LimitError,
    ModelError,
    StageError,
)
from usd_artbody.kinematics.rig import Rig  # noqa: E402
from usd_artbody.model.body import Body, Joint  # noqa: E402
from usd_artbody.model.skeleton_spec import JointSpec, SkeletonSpec, load_template  # noqa: E402

__version__ = "0.1.0"

__all__ = [
    "ArtBodyError",
    "Body",
    "CommandError",
    "InputError",
    "Joint",
    "JointNotFound",
    "JointSpec",
    "LimitError",
    "ModelError",
    "Rig",
    "SkeletonSpec",
    "StageError",
    "__version__",
    "load_template",
]
