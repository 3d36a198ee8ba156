"""Built-in Open Inventor 2.1 / VRML 1.0 node types: their fields and which ones are groups.

Binary Inventor files carry no type tags on field values, so the reader must know the type of
every field of every built-in node it may meet, including the nodes it then ignores. This table
covers SGI Inventor 2.1's node classes, its node kits, and the VRML 1.0 nodes. A field type is
its Inventor name (``"SFVec3f"``, ``"MFInt32"``...).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class NodeType:
    """What the readers need to know about one node type.

    Parameters
    ----------
    name
        The type name as written in files.
    fields
        Field name to field type name, in declaration order.
    is_group
        True when the node has children written after its fields.
    builtin
        False for a type known only from a ``fields [...]`` declaration in the file.
    """

    name: str
    fields: dict[str, str]
    is_group: bool = False
    builtin: bool = True


_SEPARATOR = {
    "renderCaching": "SFEnum",
    "boundingBoxCaching": "SFEnum",
    "renderCulling": "SFEnum",
    "pickCulling": "SFEnum",
}
_LIGHT = {"on": "SFBool", "intensity": "SFFloat", "color": "SFColor"}
_CAMERA = {
    "viewportMapping": "SFEnum",
    "position": "SFVec3f",
    "orientation": "SFRotation",
    "aspectRatio": "SFFloat",
    "nearDistance": "SFFloat",
    "farDistance": "SFFloat",
    "focalDistance": "SFFloat",
}
_VERTEX_SHAPE = {"vertexProperty": "SFNode"}
_NON_INDEXED = {**_VERTEX_SHAPE, "startIndex": "SFInt32"}
_INDEXED = {
    **_VERTEX_SHAPE,
    "coordIndex": "MFInt32",
    "materialIndex": "MFInt32",
    "normalIndex": "MFInt32",
    "textureCoordIndex": "MFInt32",
}
_TRANSFORM = {
    "translation": "SFVec3f",
    "rotation": "SFRotation",
    "scaleFactor": "SFVec3f",
    "scaleOrientation": "SFRotation",
    "center": "SFVec3f",
}
_TEXT = {"string": "MFString", "spacing": "SFFloat", "justification": "SFEnum"}
_BASE_KIT = {"callbackList": "SFNode"}
_SEPARATOR_KIT = {
    **_BASE_KIT,
    "topSeparator": "SFNode",
    "pickStyle": "SFNode",
    "appearance": "SFNode",
    "units": "SFNode",
    "transform": "SFNode",
    "texture2Transform": "SFNode",
    "childList": "SFNode",
    **_SEPARATOR,
}
_SHAPE_KIT = {
    **_SEPARATOR_KIT,
    "shapeSeparator": "SFNode",
    "materialBinding": "SFNode",
    "normalBinding": "SFNode",
    "textureCoordinateBinding": "SFNode",
    "shapeHints": "SFNode",
    "coordinate3": "SFNode",
    "coordinate4": "SFNode",
    "normal": "SFNode",
    "textureCoordinate2": "SFNode",
    "textureCoordinateFunction": "SFNode",
    "profileCoordinate2": "SFNode",
    "profileCoordinate3": "SFNode",
    "profileList": "SFNode",
    "localTransform": "SFNode",
    "shape": "SFNode",
}

_GROUPS: dict[str, dict[str, str]] = {
    "Group": {},
    "Separator": _SEPARATOR,
    "Annotation": _SEPARATOR,
    "Selection": {**_SEPARATOR, "policy": "SFEnum"},
    "LocateHighlight": {**_SEPARATOR, "color": "SFColor", "style": "SFEnum", "mode": "SFEnum"},
    "WWWAnchor": {**_SEPARATOR, "name": "SFString", "description": "SFString", "map": "SFEnum"},
    "TransformSeparator": {},
    "Switch": {"whichChild": "SFInt32"},
    "Blinker": {"whichChild": "SFInt32", "speed": "SFFloat", "on": "SFBool"},
    "Array": {
        "numElements1": "SFShort",
        "numElements2": "SFShort",
        "numElements3": "SFShort",
        "separation1": "SFVec3f",
        "separation2": "SFVec3f",
        "separation3": "SFVec3f",
        "origin": "SFEnum",
    },
    "MultipleCopy": {"matrix": "MFMatrix"},
    "LevelOfDetail": {"screenArea": "MFFloat"},
    "LOD": {"range": "MFFloat", "center": "SFVec3f"},
    "PathSwitch": {"path": "SFPath"},
}

_NODES: dict[str, dict[str, str]] = {
    # includes and annotation
    "File": {"name": "SFString"},
    "WWWInline": {
        "name": "SFString",
        "bboxCenter": "SFVec3f",
        "bboxSize": "SFVec3f",
        "alternateRep": "SFNode",
    },
    "Label": {"label": "SFName"},
    "Info": {"string": "SFString"},
    # coordinates and normals
    "Coordinate3": {"point": "MFVec3f"},
    "Coordinate4": {"point": "MFVec4f"},
    "Normal": {"vector": "MFVec3f"},
    "NormalBinding": {"value": "SFEnum"},
    "VertexProperty": {
        "vertex": "MFVec3f",
        "normal": "MFVec3f",
        "texCoord": "MFVec2f",
        "orderedRGBA": "MFUInt32",
        "materialBinding": "SFEnum",
        "normalBinding": "SFEnum",
    },
    "ProfileCoordinate2": {"point": "MFVec2f"},
    "ProfileCoordinate3": {"point": "MFVec3f"},
    "LinearProfile": {"index": "MFInt32", "linkage": "SFEnum"},
    "NurbsProfile": {"index": "MFInt32", "linkage": "SFEnum", "knotVector": "MFFloat"},
    # appearance
    "Material": {
        "ambientColor": "MFColor",
        "diffuseColor": "MFColor",
        "specularColor": "MFColor",
        "emissiveColor": "MFColor",
        "shininess": "MFFloat",
        "transparency": "MFFloat",
    },
    "BaseColor": {"rgb": "MFColor"},
    "PackedColor": {"orderedRGBA": "MFUInt32", "rgba": "MFUInt32"},  # rgba: V2.0
    "ColorIndex": {"index": "MFInt32"},
    "MaterialBinding": {"value": "SFEnum"},
    "ShapeHints": {
        "vertexOrdering": "SFEnum",
        "shapeType": "SFEnum",
        "faceType": "SFEnum",
        "creaseAngle": "SFFloat",
        "hints": "SFBitMask",  # V1.0: (SOLID | ORDERED | CONVEX)
    },
    "Complexity": {"type": "SFEnum", "value": "SFFloat", "textureQuality": "SFFloat"},
    "DrawStyle": {
        "style": "SFEnum",
        "pointSize": "SFFloat",
        "lineWidth": "SFFloat",
        "linePattern": "SFUShort",
    },
    "LightModel": {"model": "SFEnum"},
    "Environment": {
        "ambientIntensity": "SFFloat",
        "ambientColor": "SFColor",
        "attenuation": "SFVec3f",
        "fogType": "SFEnum",
        "fogColor": "SFColor",
        "fogVisibility": "SFFloat",
    },
    "Font": {"name": "SFName", "size": "SFFloat"},
    "FontStyle": {
        "name": "SFName",
        "size": "SFFloat",
        "family": "SFEnum",
        "style": "SFBitMask",
    },
    "PickStyle": {"style": "SFEnum"},
    "Texture2": {
        "filename": "SFString",
        "image": "SFImage",
        "wrapS": "SFEnum",
        "wrapT": "SFEnum",
        "model": "SFEnum",
        "blendColor": "SFColor",
    },
    "Texture2Transform": {
        "translation": "SFVec2f",
        "rotation": "SFFloat",
        "scaleFactor": "SFVec2f",
        "center": "SFVec2f",
    },
    "TextureCoordinate2": {"point": "MFVec2f"},
    "TextureCoordinateBinding": {"value": "SFEnum"},
    "TextureCoordinateDefault": {},
    "TextureCoordinateEnvironment": {},
    "TextureCoordinatePlane": {
        "directionS": "SFVec3f",
        "directionT": "SFVec3f",
        # V1.0
        "coord": "SFEnum",
        "normal": "SFVec3f",
        "repeatInterval": "SFFloat",
    },
    "Units": {"units": "SFEnum"},
    # transforms
    "Transform": _TRANSFORM,
    "MatrixTransform": {"matrix": "SFMatrix"},
    "Translation": {"translation": "SFVec3f"},
    "Rotation": {"rotation": "SFRotation"},
    "RotationXYZ": {"axis": "SFEnum", "angle": "SFFloat"},
    "Scale": {"scaleFactor": "SFVec3f"},
    "ResetTransform": {"whatToReset": "SFBitMask"},
    "Rotor": {"rotation": "SFRotation", "speed": "SFFloat", "on": "SFBool"},
    "Pendulum": {
        "rotation": "SFRotation",
        "rotation0": "SFRotation",
        "rotation1": "SFRotation",
        "speed": "SFFloat",
        "on": "SFBool",
    },
    "Shuttle": {
        "translation": "SFVec3f",
        "translation0": "SFVec3f",
        "translation1": "SFVec3f",
        "speed": "SFFloat",
        "on": "SFBool",
    },
    "AntiSquish": {"sizing": "SFEnum", "recalcAlways": "SFBool"},
    "SurroundScale": {"numNodesUpToContainer": "SFInt32", "numNodesUpToReset": "SFInt32"},
    # cameras, lights, callbacks: no geometry
    "PerspectiveCamera": {**_CAMERA, "heightAngle": "SFFloat"},
    "OrthographicCamera": {**_CAMERA, "height": "SFFloat"},
    "DirectionalLight": {**_LIGHT, "direction": "SFVec3f"},
    "PointLight": {**_LIGHT, "location": "SFVec3f"},
    "SpotLight": {
        **_LIGHT,
        "location": "SFVec3f",
        "direction": "SFVec3f",
        "dropOffRate": "SFFloat",
        "cutOffAngle": "SFFloat",
    },
    "ClipPlane": {"plane": "SFPlane", "on": "SFBool"},
    "Callback": {},
    "EventCallback": {},
    # shapes
    "Cube": {"width": "SFFloat", "height": "SFFloat", "depth": "SFFloat"},
    "Sphere": {"radius": "SFFloat"},
    "Cylinder": {"parts": "SFBitMask", "radius": "SFFloat", "height": "SFFloat"},
    "Cone": {"parts": "SFBitMask", "bottomRadius": "SFFloat", "height": "SFFloat"},
    "FaceSet": {**_NON_INDEXED, "numVertices": "MFInt32"},
    "TriangleStripSet": {**_NON_INDEXED, "numVertices": "MFInt32"},
    "QuadMesh": {**_NON_INDEXED, "verticesPerColumn": "SFInt32", "verticesPerRow": "SFInt32"},
    "LineSet": {**_NON_INDEXED, "numVertices": "MFInt32"},
    "PointSet": {**_NON_INDEXED, "numPoints": "SFInt32"},
    "IndexedFaceSet": _INDEXED,
    "IndexedTriangleStripSet": _INDEXED,
    "IndexedTriangleMesh": _INDEXED,  # V1.0 name of IndexedTriangleStripSet
    "IndexedLineSet": _INDEXED,
    "Text2": _TEXT,
    "Text3": {**_TEXT, "parts": "SFBitMask"},
    "AsciiText": {**_TEXT, "width": "MFFloat"},
    "NurbsCurve": {"numControlPoints": "SFInt32", "knotVector": "MFFloat"},
    "IndexedNurbsCurve": {
        "numControlPoints": "SFInt32",
        "coordIndex": "MFInt32",
        "knotVector": "MFFloat",
    },
    "NurbsSurface": {
        "numUControlPoints": "SFInt32",
        "numVControlPoints": "SFInt32",
        "numSControlPoints": "SFInt32",
        "numTControlPoints": "SFInt32",
        "uKnotVector": "MFFloat",
        "vKnotVector": "MFFloat",
        "sKnotVector": "MFFloat",
        "tKnotVector": "MFFloat",
    },
    "IndexedNurbsSurface": {
        "numUControlPoints": "SFInt32",
        "numVControlPoints": "SFInt32",
        "numSControlPoints": "SFInt32",
        "numTControlPoints": "SFInt32",
        "coordIndex": "MFInt32",
        "textureCoordIndex": "MFInt32",
        "uKnotVector": "MFFloat",
        "vKnotVector": "MFFloat",
        "sKnotVector": "MFFloat",
        "tKnotVector": "MFFloat",
    },
    # node kits: their parts are SFNode fields
    "NodeKitListPart": {
        "containerTypeName": "SFName",
        "childTypeNames": "MFName",
        "containerNode": "SFNode",
    },
    "BaseKit": _BASE_KIT,
    "SeparatorKit": _SEPARATOR_KIT,
    "ShapeKit": _SHAPE_KIT,
    "WrapperKit": {**_SEPARATOR_KIT, "localTransform": "SFNode", "contents": "SFNode"},
    "AppearanceKit": {
        **_BASE_KIT,
        "lightModel": "SFNode",
        "environment": "SFNode",
        "drawStyle": "SFNode",
        "material": "SFNode",
        "complexity": "SFNode",
        "texture2": "SFNode",
        "font": "SFNode",
    },
    "CameraKit": {
        **_BASE_KIT,
        "transformGroup": "SFNode",
        "transform": "SFNode",
        "camera": "SFNode",
    },
    "LightKit": {
        **_BASE_KIT,
        "transformGroup": "SFNode",
        "transform": "SFNode",
        "light": "SFNode",
        "iconSeparator": "SFNode",
        "icon": "SFNode",
    },
    "SceneKit": {
        **_BASE_KIT,
        "topSeparator": "SFNode",
        "cameraList": "SFNode",
        "lightList": "SFNode",
        "childList": "SFNode",
    },
}

# Manipulators are written with their base node's fields.
for _manip in (
    "TransformManip",
    "CenterballManip",
    "HandleBoxManip",
    "JackManip",
    "TabBoxManip",
    "TrackballManip",
    "TransformBoxManip",
    "TransformerManip",
):
    _NODES[_manip] = _TRANSFORM

BUILTIN: dict[str, NodeType] = {
    **{name: NodeType(name, dict(fields), is_group=True) for name, fields in _GROUPS.items()},
    **{name: NodeType(name, dict(fields)) for name, fields in _NODES.items()},
}
"""Every built-in node type, by name."""

FIELD_TYPES = frozenset(
    {
        *(
            f"{multi}{base}"
            for multi in ("SF", "MF")
            for base in (
                "Bool",
                "Color",
                "Enum",
                "BitMask",
                "Float",
                "Int32",
                "Long",
                "UInt32",
                "ULong",
                "Short",
                "UShort",
                "Matrix",
                "Name",
                "Node",
                "Plane",
                "Rotation",
                "String",
                "Time",
                "Vec2f",
                "Vec3f",
                "Vec4f",
            )
        ),
        "SFImage",
        "SFTrigger",
        "SFPath",
        "MFPath",
    }
)
"""Field type names a ``fields [...]`` declaration may use."""

SHAPE_TYPES = frozenset(
    {
        "Cube",
        "Sphere",
        "Cylinder",
        "Cone",
        "FaceSet",
        "IndexedFaceSet",
        "TriangleStripSet",
        "IndexedTriangleStripSet",
        "IndexedTriangleMesh",
        "QuadMesh",
    }
)
"""Shapes that become FaceSets."""

UNSUPPORTED_SHAPES = frozenset(
    {
        "LineSet",
        "IndexedLineSet",
        "PointSet",
        "Text2",
        "Text3",
        "AsciiText",
        "NurbsCurve",
        "IndexedNurbsCurve",
        "NurbsSurface",
        "IndexedNurbsSurface",
    }
)
"""Shapes that make no FaceSet; skipping one is reported with a warning."""


def declared_type(name: str, declared: dict[str, str], is_group: bool) -> NodeType:
    """The node type a file describes with ``fields [...]``.

    A built-in type stays built in when the declaration only repeats its own fields; otherwise
    (an unknown type, or a type from a newer Inventor written by an older writer, such as a
    V2.0 file's VertexProperty with an ``alternateRep``) the node is treated as unknown.
    """
    spec = BUILTIN.get(name)
    if spec is not None and all(spec.fields.get(f) == t for f, t in declared.items()):
        return spec
    return NodeType(name, dict(declared), is_group=is_group, builtin=False)
