"""Names of the usd-artbody schema (``schemas/schema.usda``) and its registration.

The schema is codeless: ``schema_plugin/`` holds the ``generatedSchema.usda`` and
``plugInfo.json`` that ``usdGenSchema`` wrote, registered with ``Plug.Registry`` when the package
is imported. Stages written by this package stay meaningful to tools without the plugin: the
attributes are authored explicitly and the ``apiSchemas`` metadata still names the schemas.
"""

from __future__ import annotations

from pathlib import Path

from pxr import Plug, Usd

PLUGIN_DIR = Path(__file__).resolve().parent.parent / "schema_plugin"

BODY_ROOT_API = "ArtBodyRootAPI"
JOINT_API = "ArtJointAPI"
SKIN_API = "ArtSkinAPI"

# ArtBodyRootAPI
NEXT_JOINT_ID = "artbody:nextJointId"
LINK_AXIS = "artbody:linkAxis"

# ArtJointAPI
JOINT_ID = "artbody:id"
JOINT_TYPE = "artbody:jointType"
AXIS = "artbody:axis"
ROTATION_ORDER = "artbody:rotationOrder"
LIMITS_MIN = "artbody:limits:min"
LIMITS_MAX = "artbody:limits:max"
LINK_LENGTH = "artbody:linkLength"
REST_TRANSLATE = "artbody:restTranslate"
REST_ORIENT = "artbody:restOrient"
KEY_TIMES = "artbody:keys:times"
KEY_VALUES = "artbody:keys:values"
KEY_INTERPOLATION = "artbody:keys:interpolation"
INTERPOLATIONS = ("linear", "held", "cubic")

# ArtSkinAPI
SOURCE_FILE = "artbody:sourceFile"
SOURCE_FACESET = "artbody:sourceFaceset"
SOURCE_NODE = "artbody:sourceNode"
SOURCE_FACE_INDICES = "artbody:sourceFaceIndices"
CONNECTION_CASE = "artbody:connectionCase"
BIND_FLAG = "artbody:bindFlag"
SKIN_INFLUENCES = "artbody:skin:influences"
SKIN_JOINT_INDICES = "artbody:skin:jointIndices"
SKIN_JOINT_WEIGHTS = "artbody:skin:jointWeights"
SKIN_BIND_TRANSFORMS = "artbody:skin:bindTransforms"  # matrix4d[] on the SmoothSkin scope
SMOOTH_SKIN = "SmoothSkin"

JOINT_TYPES = ("revolute", "prismatic", "cylindrical", "universal", "ball", "free", "fixed")
AXES = ("X", "Y", "Z")
ROTATION_ORDERS = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")

_registered = False


def register() -> None:
    """Register the schema plugin with ``Plug.Registry`` (idempotent).

    Called on ``import usd_artbody``; it must run before the first stage is opened for the
    schema's fallbacks to be known.
    """
    global _registered
    if _registered:
        return
    Plug.Registry().RegisterPlugins(str(PLUGIN_DIR))
    _registered = True


def joint_api_definition() -> Usd.PrimDefinition | None:
    """The registered prim definition of ``ArtJointAPI`` (None when the plugin is absent)."""
    return Usd.SchemaRegistry().FindAppliedAPIPrimDefinition(JOINT_API)
