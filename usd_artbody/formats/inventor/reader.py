"""Open Inventor reader: ``.iv`` files (and VRML 1.0) to
:class:`~usd_artbody.model.faceset.FaceSet`.

Pure Python and numpy. Reads ASCII Inventor V1.0, V2.0 and V2.1, ``#VRML V1.0 ascii`` (the same
syntax), and binary V2.0 and V2.1 (not V1.0 binary: ``ivcat`` converts it).
:func:`read_inventor_scene` parses a file into a tree of :class:`InventorNode`;
:func:`load_inventor` also traverses the tree the way Inventor renders it and returns one
FaceSet per shape instance, in world space.
Old-version spellings are read as SGI's upgraders read them (V1.0 ``IndexedTriangleMesh`` and
``ShapeHints.hints``, V2.0 ``PackedColor.rgba``; a V2.0 file's VertexProperty written as an
unknown node with an ``alternateRep``).

Conventions
-----------
- **Matrices** are 4x4 in the package's column-vector convention: ``M @ [x, y, z, 1]``,
  translation in the last column; a child's local matrix ``L`` composes as
  ``M_parent @ L``. ``Transform`` is ``T C R SR S SR^-1 C^-1``. Inventor's own ``SbMatrix``
  (the ``matrix`` fields of ``MatrixTransform`` and ``MultipleCopy``) takes row vectors, so
  those values are transposed where they are read; USD's ``GfMatrix4d`` is reached only
  through :mod:`usd_artbody.stage.matrices`.
- **Traversal state** (coordinates, normals, bindings, material, shape hints, transform,
  label) flows from a node to its later siblings and their subtrees. ``Separator`` (also
  ``Annotation``, ``Selection``, ``LocateHighlight``, ``WWWAnchor``, each element of ``Array``
  and ``MultipleCopy``, node kits) saves and restores it; ``Group``, ``Switch`` and ``File``
  do not; ``TransformSeparator`` restores the transform only. ``Switch``: ``whichChild`` -1
  none, -3 all, -2 the inherited value, else that child. ``LOD``/``LevelOfDetail``: the first
  (most detailed) child.
- **Node kits** (``ShapeKit``, ``SeparatorKit``, ``AppearanceKit``, ``WrapperKit``,
  ``SceneKit``, ...) traverse their part fields in catalog order inside a separator; a
  ``ShapeKit``'s shape parts (bindings, coordinates, ``localTransform``, ``shape``) sit in an
  inner separator after ``childList``, so ``localTransform`` does not reach child kits.
- **Node paths**: ``Type[i]`` segments, ``i`` counting same-type siblings, from the file's top
  level; a node held in a field is ``field:Type`` (``childList:NodeKitListPart``); a copy made
  by ``Array``/``MultipleCopy`` adds an ``element[i]`` segment; an included file's nodes sit
  under their ``File[i]`` node.
- **Names**: the shape's own DEF name, else the nearest enclosing name (a ``Label`` in effect
  or a DEF'd group or kit), else the shape type and a running number (``Cube_3``); made unique
  with ``_1``, ``_2``... suffixes. SGI's ``+N`` DEF suffixes are dropped. ``group_path`` lists
  the DEF names and labels of the enclosing groups from the top down.
- **Colour**: the diffuse colour (``Material``, ``BaseColor``, ``PackedColor`` or a
  ``VertexProperty``'s ``orderedRGBA``) as bound by ``MaterialBinding``: OVERALL gives
  ``color``; other bindings give ``colors`` per face or per vertex (``color`` is then the
  first), unless they are all equal.
- **Normals** given in the file (``Normal``, ``VertexProperty``) are bound as
  ``NormalBinding`` says and carried to world space; normals Inventor would generate are not
  (``normals`` is None).
- **Orientation**: ``ShapeHints.vertexOrdering`` CLOCKWISE gives ``"leftHanded"``,
  COUNTERCLOCKWISE and UNKNOWN_ORDERING ``"rightHanded"``; a mirroring transform (negative
  determinant), baked into the world-space points, flips it. Primitives are always
  counter-clockwise before their transform.
- **Primitives** (Cube, Sphere, Cylinder, Cone) are tessellated as documented in
  :mod:`usd_artbody.formats.tessellate` (12 / 200 / 64 / 48 triangles) and carry
  ``primitive = {"type", size fields, "matrix"}`` so a caller may keep them implicit.
  They take the first diffuse colour (Inventor's per-part colouring is not reproduced).
- **File** (and VRML's ``WWWInline`` with a local name) reads the named file relative to the
  including file; names outside the input file's folder are refused unless
  ``allow_outside=True``. A file object whose ``name`` is an existing path resolves against
  that path's folder, other streams against the current directory.
- Faces with fewer than 3 vertices are dropped, and counted bindings (PER_FACE...) that run
  past the last colour or normal repeat it; one warning per file says so.
- Animated nodes (``Rotor``, ``Pendulum``, ``Shuttle``, ``Blinker``) apply the value written.

Not supported, each reported with an :class:`InventorWarning` naming the node type and the
first node path: NURBS curves and surfaces, text, lines and points (no faces); view-dependent
``AntiSquish``/``SurroundScale``; ``PathSwitch``; unknown node types declared with
``fields [...]`` (their ``alternateRep``, if any, is used instead). Field connections are
ignored with a warning (the written value is used); an engine as a connection source is an
error in binary files. ``Complexity`` does not change tessellation.

Bad input raises :class:`InventorError` naming the file, ``line L:C`` (ASCII) or ``byte N``
(binary) and the node path: nesting is capped at :data:`MAX_DEPTH`, counts are checked against
the bytes left before anything is allocated, and a scene may expand (through ``USE``,
``Array``, ``File``...) to at most :data:`MAX_NODE_VISITS` node visits,
:data:`MAX_SHAPE_INSTANCES` shapes and ``max_points`` points.
"""

from __future__ import annotations

import os
import re
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import numpy as np

from usd_artbody.formats import tessellate
from usd_artbody.formats.inventor import _shapes as shapes
from usd_artbody.formats.inventor._ascii import AsciiParser
from usd_artbody.formats.inventor._binary import BinaryParser
from usd_artbody.formats.inventor._nodes import BUILTIN, SHAPE_TYPES
from usd_artbody.formats.inventor._tree import (
    MAX_DEPTH,
    InventorError,
    InventorNode,
    InventorScene,
    InventorWarning,
    child_segment,
    deep_recursion,
    field_segment,
)
from usd_artbody.formats.names import unique_names
from usd_artbody.formats.opener import read_input
from usd_artbody.formats.resolver import AssetFolder, OutsideFolder
from usd_artbody.model.faceset import FaceSet, fan_triangles

__all__ = [
    "MAX_DEPTH",
    "InventorError",
    "InventorNode",
    "InventorScene",
    "InventorWarning",
    "load_inventor",
    "read_inventor_scene",
    "traverse_inventor",
]

InventorError.__module__ = __name__
InventorNode.__module__ = __name__
InventorScene.__module__ = __name__
InventorWarning.__module__ = __name__

DEFAULT_MAX_POINTS = 20_000_000
"""Default cap on the points a scene may expand to (instancing, ``Array``, ``File``...)."""

MAX_NODE_VISITS = 2_000_000
"""Cap on node visits while traversing one scene (``USE`` chains can multiply them)."""

MAX_SHAPE_INSTANCES = 100_000
"""Cap on the shape instances (FaceSets) one scene may expand to."""


_HEADER = re.compile(rb"#(Inventor|VRML) V(\d+\.\d+) (ascii|binary|utf8)\b")
_SUPPORTED = {
    ("Inventor", "1.0", "ascii"),
    ("Inventor", "2.0", "ascii"),
    ("Inventor", "2.1", "ascii"),
    ("VRML", "1.0", "ascii"),
    ("Inventor", "2.0", "binary"),
    ("Inventor", "2.1", "binary"),
}


def _is_file(path: str | os.PathLike[str]) -> bool:
    try:
        return Path(path).is_file()
    except (OSError, ValueError):
        return False


def _read_input(path_or_file: str | os.PathLike[str] | IO[bytes]) -> tuple[bytes, str]:
    if isinstance(path_or_file, (str, os.PathLike)):
        source = os.fspath(path_or_file)
        return read_input(source, InventorError), source
    data = path_or_file.read()
    source = str(getattr(path_or_file, "name", "<stream>"))
    if isinstance(data, str):
        data = data.encode("utf-8")
    return data, source


def _parse_bytes(data: bytes, source: str) -> InventorScene:
    newline = data.find(b"\n", 0, 256)
    header_bytes = data[: newline if newline >= 0 else min(len(data), 80)].rstrip(b"\r")
    m = _HEADER.match(header_bytes)
    header = header_bytes.decode("latin-1")
    if m is None:
        raise InventorError(
            f"not an Open Inventor file (header {header[:40]!r})", source, "line 1:1"
        )
    kind, version, encoding = (g.decode("ascii") for g in m.groups())
    if (kind, version, encoding) not in _SUPPORTED:
        raise InventorError(
            f"{kind} V{version} {encoding} files are not supported", source, "line 1:1"
        )
    if encoding == "binary":
        body = len(data) if newline < 0 else newline + 1
        parser = BinaryParser(data, source, (body + 3) & ~3, version)
        roots = parser.parse_file()
        return InventorScene(roots, header, version, True, False, source, parser.skipped)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        text = data.decode("latin-1")
    newline = text.find("\n")
    ascii_parser = AsciiParser(text, source, len(text) if newline < 0 else newline + 1)
    roots = ascii_parser.parse_file()
    return InventorScene(
        roots, header, version, False, kind == "VRML", source, ascii_parser.skipped
    )


def read_inventor_scene(path_or_file: str | os.PathLike[str] | IO[bytes]) -> InventorScene:
    """Parse an Inventor file into its node tree, without traversing it.

    ``File`` nodes are not followed here (see :func:`load_inventor`).

    Parameters
    ----------
    path_or_file
        A path, or a binary file object (its ``name``, if any, is used in messages).

    Returns
    -------
    InventorScene

    Raises
    ------
    InventorError
        If the file cannot be opened or parsed.
    """
    data, source = _read_input(path_or_file)
    with deep_recursion(), np.errstate(all="ignore"):
        return _parse_bytes(data, source)


def load_inventor(
    path_or_file: str | os.PathLike[str] | IO[bytes],
    *,
    allow_outside: bool = False,
    max_points: int = DEFAULT_MAX_POINTS,
) -> list[FaceSet]:
    """Read an Open Inventor file into world-space FaceSets, one per shape instance.

    Parameters
    ----------
    path_or_file
        A path, or a binary file object. ``File`` nodes resolve against the folder of the
        file read (for a file object: of its ``name`` if that is an existing file, else the
        current directory).
    allow_outside
        Follow ``File`` nodes that name files outside the input file's folder (or absolute
        paths elsewhere). By default such a node is an error.
    max_points
        Refuse scenes that expand to more points than this.

    Returns
    -------
    list of FaceSet
        In traversal order, with unique names.

    Raises
    ------
    InventorError
        On any malformed input, naming the file, the location and the node path.

    Warns
    -----
    InventorWarning
        For nodes skipped (NURBS, text, unknown types...) and dropped degenerate faces.
    """
    facesets, messages = _load(path_or_file, allow_outside, max_points, None)
    for message in messages:
        warnings.warn(message, InventorWarning, stacklevel=2)
    return facesets


NodeVisitor = Callable[[InventorNode, str, np.ndarray], None]
"""``visit(node, node_path, matrix)``: see :func:`traverse_inventor`."""


def traverse_inventor(
    path_or_file: str | os.PathLike[str] | IO[bytes],
    visit: NodeVisitor,
    *,
    allow_outside: bool = False,
    max_points: int = DEFAULT_MAX_POINTS,
) -> list[FaceSet]:
    """:func:`load_inventor`, calling ``visit`` at every node the traversal reaches.

    Parameters
    ----------
    path_or_file, allow_outside, max_points
        As for :func:`load_inventor`.
    visit
        Called as ``visit(node, node_path, matrix)`` when the traversal reaches ``node``,
        before it is applied (parents before children, in traversal order): ``node_path``
        is the path FaceSets use (see the module docstring), ``matrix`` the 4x4 world matrix
        in effect there (column-vector convention; read-only, do not modify). A node reached
        several times (``USE``, ``Array``...) is visited once per path.

    Returns
    -------
    list of FaceSet
        What :func:`load_inventor` returns.

    Raises
    ------
    InventorError
        As :func:`load_inventor`; an exception raised by ``visit`` propagates.

    Warns
    -----
    InventorWarning
        As :func:`load_inventor`.
    """
    facesets, messages = _load(path_or_file, allow_outside, max_points, visit)
    for message in messages:
        warnings.warn(message, InventorWarning, stacklevel=2)
    return facesets


def _load(
    path_or_file: str | os.PathLike[str] | IO[bytes],
    allow_outside: bool,
    max_points: int,
    visit: NodeVisitor | None,
) -> tuple[list[FaceSet], list[str]]:
    data, source = _read_input(path_or_file)
    with deep_recursion(), np.errstate(all="ignore"):
        scene = _parse_bytes(data, source)
        anchor = source if _is_file(source) else Path.cwd() / "<stream>"
        traversal = _Traversal(AssetFolder.of(anchor, allow_outside), max_points, visit)
        facesets = traversal.run(scene)
    return facesets, traversal.messages(source)


inventor_loaders = {"iv": load_inventor}
"""Loaders of this module by file extension, as in trimesh's exchange modules."""


# -- traversal state --------------------------------------------------------------------------


_IDENTITY = np.eye(4)
_IDENTITY.setflags(write=False)


@dataclass
class _State:
    """Inventor's traversal state, as far as geometry needs it."""

    matrix: np.ndarray
    coords: np.ndarray
    normals: np.ndarray
    normal_binding: str
    diffuse: np.ndarray
    material_binding: str
    vertex_ordering: str
    meters_per_unit: float
    switch_value: int

    @classmethod
    def initial(cls) -> _State:
        return cls(
            matrix=_IDENTITY,
            coords=np.zeros((1, 3), dtype=np.float32),
            normals=np.zeros((0, 3), dtype=np.float32),
            normal_binding="DEFAULT",
            diffuse=np.array([[0.8, 0.8, 0.8]], dtype=np.float32),
            material_binding="OVERALL",
            vertex_ordering="UNKNOWN_ORDERING",
            meters_per_unit=1.0,
            switch_value=-1,
        )

    def copy(self) -> _State:
        return _State(**self.__dict__)


def _translation(t: Any) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = t
    return m


def _scale(s: Any) -> np.ndarray:
    return np.diag([float(s[0]), float(s[1]), float(s[2]), 1.0])


def _rotation(rotation: Any) -> np.ndarray:
    """Column-vector matrix of an SFRotation (axis x y z, angle in radians)."""
    x, y, z, angle = (float(v) for v in rotation)
    norm = np.sqrt(x * x + y * y + z * z)
    m = np.eye(4)
    if norm == 0.0 or angle == 0.0:
        return m
    x, y, z = x / norm, y / norm, z / norm
    c, s = np.cos(angle), np.sin(angle)
    t = 1.0 - c
    column = np.array(
        [
            [t * x * x + c, t * x * y - s * z, t * x * z + s * y],
            [t * x * y + s * z, t * y * y + c, t * y * z - s * x],
            [t * x * z - s * y, t * y * z + s * x, t * z * z + c],
        ]
    )
    m[:3, :3] = column
    return m


def _transform_matrix(fields: dict[str, Any], ignored: frozenset[str]) -> np.ndarray:
    """Local matrix of a Transform node: ``T C R SR S SR^-1 C^-1`` (column vectors)."""

    def get(name: str, default: Any) -> Any:
        return default if name in ignored else fields.get(name, default)

    translation = get("translation", (0.0, 0.0, 0.0))
    rotation = get("rotation", (0.0, 0.0, 1.0, 0.0))
    scale = get("scaleFactor", (1.0, 1.0, 1.0))
    scale_orientation = get("scaleOrientation", (0.0, 0.0, 1.0, 0.0))
    center = np.asarray(get("center", (0.0, 0.0, 0.0)), dtype=np.float64)
    sr = _rotation(scale_orientation)
    return (
        _translation(translation)
        @ _translation(center)
        @ _rotation(rotation)
        @ sr
        @ _scale(scale)
        @ sr.T
        @ _translation(-center)
    )


_UNITS = {
    "METERS": 1.0,
    "CENTIMETERS": 0.01,
    "MILLIMETERS": 0.001,
    "MICROMETERS": 1e-6,
    "MICRONS": 1e-6,
    "NANOMETERS": 1e-9,
    "ANGSTROMS": 1e-10,
    "KILOMETERS": 1000.0,
    "FEET": 0.3048,
    "INCHES": 0.0254,
    "POINTS": 0.0254 / 72.0,
    "YARDS": 0.9144,
    "MILES": 1609.344,
    "NAUTICAL_MILES": 1852.0,
}

_SEPARATORS = frozenset({"Separator", "Annotation", "Selection", "LocateHighlight", "WWWAnchor"})
_SEPARATOR_KIT_PARTS = (
    "callbackList",
    "pickStyle",
    "appearance",
    "units",
    "transform",
    "texture2Transform",
    "childList",
)
_SHAPE_KIT_PARTS = (
    "materialBinding",
    "normalBinding",
    "textureCoordinateBinding",
    "shapeHints",
    "coordinate3",
    "coordinate4",
    "normal",
    "textureCoordinate2",
    "textureCoordinateFunction",
    "profileCoordinate2",
    "profileCoordinate3",
    "profileList",
    "localTransform",
    "shape",
)
# kit type -> (outer parts, inner separator parts)
_KITS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "BaseKit": (("callbackList",), ()),
    "SeparatorKit": (_SEPARATOR_KIT_PARTS, ()),
    "ShapeKit": (_SEPARATOR_KIT_PARTS, _SHAPE_KIT_PARTS),
    "WrapperKit": (_SEPARATOR_KIT_PARTS, ("localTransform", "contents")),
    "SceneKit": (("callbackList", "cameraList", "lightList", "childList"), ()),
    "CameraKit": (("callbackList", "transform", "camera"), ()),
    "LightKit": (("callbackList", "transform", "light", "icon"), ()),
}
_APPEARANCE_PARTS = (
    "callbackList",
    "lightModel",
    "environment",
    "drawStyle",
    "material",
    "complexity",
    "texture2",
    "font",
)
_NO_GEOMETRY = frozenset(
    {
        "Info",
        "Complexity",
        "DrawStyle",
        "LightModel",
        "Environment",
        "Font",
        "FontStyle",
        "PickStyle",
        "Texture2",
        "Texture2Transform",
        "TextureCoordinate2",
        "TextureCoordinateBinding",
        "TextureCoordinateDefault",
        "TextureCoordinateEnvironment",
        "TextureCoordinatePlane",
        "ProfileCoordinate2",
        "ProfileCoordinate3",
        "LinearProfile",
        "NurbsProfile",
        "PerspectiveCamera",
        "OrthographicCamera",
        "DirectionalLight",
        "PointLight",
        "SpotLight",
        "Callback",
        "EventCallback",
        "ColorIndex",
        "ClipPlane",
    }
)
_SKIP_REASONS = {
    "NurbsSurface": "NURBS surfaces are not tessellated",
    "IndexedNurbsSurface": "NURBS surfaces are not tessellated",
    "NurbsCurve": "curves make no faces",
    "IndexedNurbsCurve": "curves make no faces",
    "Text2": "text is not tessellated",
    "Text3": "text is not tessellated",
    "AsciiText": "text is not tessellated",
    "LineSet": "lines make no faces",
    "IndexedLineSet": "lines make no faces",
    "PointSet": "points make no faces",
    "AntiSquish": "view-dependent transform not applied",
    "SurroundScale": "view-dependent transform not applied",
    "PathSwitch": "PathSwitch is not supported; its children are skipped",
}


_HOLDS_NODES: dict[str, bool] = {}


def _may_hold_nodes(node: InventorNode) -> bool:
    """False when the node's type is built in and has no SFNode/MFNode field (most nodes), so
    its field values need no scan for nodes."""
    if not node.builtin:
        return True
    known = _HOLDS_NODES.get(node.type)
    if known is None:
        spec = BUILTIN.get(node.type)
        known = spec is None or any(t in ("SFNode", "MFNode") for t in spec.fields.values())
        _HOLDS_NODES[node.type] = known
    return known


def _det3(m: np.ndarray) -> float:
    """Determinant of the upper-left 3x3 block (plain floats: cheaper than numpy for one)."""
    (a, b, c), (d, e, f), (g, h, i) = m[:3, :3].tolist()
    return a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)


def _packed_colors(rgba: np.ndarray) -> np.ndarray:
    """(N, 3) float colours from 0xRRGGBBAA words."""
    rgba = rgba.astype(np.uint32)
    channels = [(rgba >> shift) & 0xFF for shift in (24, 16, 8)]
    return np.stack(channels, axis=1).astype(np.float32) / np.float32(255.0)


_COLOR_TEXT: dict[tuple[float, ...], tuple[float, float, float]] = {}


def _color(rgb: Any) -> tuple[float, float, float]:
    """A colour as the shortest decimals that give its float32 components back (0.8, not
    0.800000011920929); memoised, since a file reuses a few materials for many shapes."""
    key = tuple(np.asarray(rgb, dtype=np.float32)[:3].tolist())
    known = _COLOR_TEXT.get(key)
    if known is None:
        r, g, b = (float(str(np.float32(c))) for c in key)
        known = (r, g, b)
        if len(_COLOR_TEXT) < 4096:
            _COLOR_TEXT[key] = known
    return known


def _index_field(node: InventorNode, name: str) -> np.ndarray | None:
    """An index field, or None when it is empty or Inventor's default ``[-1]``."""
    value = node.fields.get(name)
    if value is None or name in node.ignored or len(value) == 0:
        return None
    if len(value) == 1 and value[0] == -1:
        return None
    return value


def _array(node: InventorNode, name: str, default: np.ndarray) -> np.ndarray:
    value = node.fields.get(name)
    if value is None:
        return default
    return np.asarray(value)


_Names = list[list[str | None]]
"""Per enclosing group, from the top: [its DEF name, the Label in effect in it]."""


class _Traversal:
    """Walks a scene as Inventor's render traversal would, collecting FaceSets."""

    def __init__(
        self,
        assets: AssetFolder,
        max_points: int,
        visit: NodeVisitor | None = None,
    ) -> None:
        self.assets = assets
        self.visit = visit
        self.max_points = max_points
        self.facesets: list[FaceSet] = []
        self.type_counts: dict[str, int] = {}
        self.skipped: dict[str, tuple[int, str, str]] = {}
        self.degenerate = 0
        self.short_bindings: dict[str, int] = {}
        self.total_points = 0
        self.visits = 0
        self.open_files: list[Path] = []
        self.file_scenes: dict[Path, InventorScene] = {}

    # -- results -------------------------------------------------------------------------------

    def run(self, scene: InventorScene) -> list[FaceSet]:
        self._check_expansion(scene)
        if _is_file(scene.source):
            self.open_files.append(Path(scene.source).resolve())
        state = _State.initial()
        self._children(scene.roots, state, [], [[None, None]])
        self._make_names_unique()
        return self.facesets

    def messages(self, source: str) -> list[str]:
        out = []
        for node_type, (count, first, reason) in self.skipped.items():
            out.append(f"skipped {count} {node_type} node(s) ({reason}); first at {first}")
        if self.degenerate:
            out.append(f"dropped {self.degenerate} face(s) with fewer than 3 vertices")
        for what, count in self.short_bindings.items():
            out.append(
                f"{count} shape(s) bind more {what} than the state holds; the last is repeated"
            )
        return [f"{source}: {message}" for message in out]

    def _check_expansion(self, scene: InventorScene) -> None:
        """Refuse, before traversing, a scene whose instancing multiplies beyond the caps.

        Counts node visits and shape instances of the DAG with memoisation (an upper bound:
        every Switch child and LOD level counts; included files are checked when read).
        """
        memo: dict[int, tuple[int, int]] = {}

        def expand(node: InventorNode) -> tuple[int, int]:
            holds = node.fields and _may_hold_nodes(node)
            if not node.children and not holds:  # a leaf: nothing to memoise
                return (1, 1 if node.type in SHAPE_TYPES else 0)
            known = memo.get(id(node))
            if known is not None:
                return known
            memo[id(node)] = (1, 0)  # provisional, in case of a cycle
            visits, shapes_ = 1, 1 if node.type in SHAPE_TYPES else 0
            parts = []
            if holds:
                for value in node.fields.values():
                    if isinstance(value, InventorNode):
                        parts.append(value)
                    elif isinstance(value, list):  # MFNode
                        parts.extend(v for v in value if isinstance(v, InventorNode))
            for child in (*node.children, *parts):
                v, n = expand(child)
                visits, shapes_ = visits + v, shapes_ + n
            copies = 1
            if node.type == "Array":
                copies = 1
                for k in (1, 2, 3):
                    copies *= max(int(node.fields.get(f"numElements{k}", 1)), 0)
            elif node.type == "MultipleCopy":
                copies = len(node.fields.get("matrix", [None]))
            result = (1 + (visits - 1) * copies, shapes_ * copies)
            memo[id(node)] = result
            return result

        visits, shapes_ = 0, 0
        counts: dict[str, int] = {}
        for root in scene.roots:
            index = counts.get(root.type, 0)
            counts[root.type] = index + 1
            v, n = expand(root)
            visits, shapes_ = visits + v, shapes_ + n
            if visits > MAX_NODE_VISITS or shapes_ > MAX_SHAPE_INSTANCES:
                raise InventorError(
                    f"scene expands to {visits} node visits and {shapes_} shape instances "
                    f"(limits {MAX_NODE_VISITS} and {MAX_SHAPE_INSTANCES})",
                    root.source,
                    root.location or None,
                    child_segment(root.type, index),
                )

    def _skip(self, node_type: str, where: str, reason: str) -> None:
        count, first, _ = self.skipped.get(node_type, (0, where, reason))
        self.skipped[node_type] = (count + 1, first, reason)

    def _make_names_unique(self) -> None:
        for fs, name in zip(
            self.facesets, unique_names([f.name for f in self.facesets]), strict=True
        ):
            fs.name = name

    def _error(self, node: InventorNode, path: list[str], message: str) -> InventorError:
        return InventorError(message, node.source, node.location or None, "/".join(path))

    # -- traversal -----------------------------------------------------------------------------

    def _children(
        self,
        children: list[InventorNode],
        state: _State,
        path: list[str],
        names: _Names,
        only: int | None = None,
    ) -> None:
        counts: dict[str, int] = {}
        for i, child in enumerate(children):
            index = counts.get(child.type, 0)
            counts[child.type] = index + 1
            if only is None or i == only:
                self._visit(child, state, [*path, child_segment(child.type, index)], names)

    def _part(
        self,
        kit: InventorNode,
        part: str,
        state: _State,
        path: list[str],
        names: _Names,
    ) -> None:
        value = kit.fields.get(part)
        if isinstance(value, InventorNode):
            self._visit(value, state, [*path, field_segment(part, value.type)], names)

    def _visit(
        self,
        node: InventorNode,
        state: _State,
        path: list[str],
        names: _Names,
    ) -> None:
        self.visits += 1
        if self.visits > MAX_NODE_VISITS:
            raise self._error(node, path, f"scene expands to more than {MAX_NODE_VISITS} nodes")
        if len(self.facesets) > MAX_SHAPE_INSTANCES:
            raise self._error(
                node, path, f"scene expands to more than {MAX_SHAPE_INSTANCES} shape instances"
            )
        if len(path) > MAX_DEPTH:
            raise self._error(node, path, f"nodes nested deeper than {MAX_DEPTH} levels")
        if self.visit is not None:
            self.visit(node, "/".join(path), state.matrix)
        t = node.type
        if not node.builtin:
            alternate = node.fields.get("alternateRep")
            if isinstance(alternate, InventorNode):
                segment = field_segment("alternateRep", alternate.type)
                self._visit(alternate, state, [*path, segment], names)
            else:
                self._skip(t, "/".join(path), "unknown node type declared with fields [...]")
            return
        handler = _HANDLERS.get(t)
        if handler is not None:
            handler(self, node, state, path, names)
        elif t in _KITS:
            self._kit(node, state, path, names)
        elif t in _NO_GEOMETRY:
            return
        elif t in _SKIP_REASONS:
            self._skip(t, "/".join(path), _SKIP_REASONS[t])
        elif t.endswith("Manip"):
            self._transform(node, state, path, names)
        else:  # a built-in type with nothing to do for geometry
            return

    # groups

    def _group_names(self, node: InventorNode, names: _Names) -> list[list[str | None]]:
        return [*names, [node.display_name, None]]

    def _separator(self, node: InventorNode, state: _State, path: list[str], names: _Names) -> None:
        self._children(node.children, state.copy(), path, self._group_names(node, names))

    def _group(self, node: InventorNode, state: _State, path: list[str], names: _Names) -> None:
        self._children(node.children, state, path, self._group_names(node, names))

    def _transform_separator(
        self, node: InventorNode, state: _State, path: list[str], names: _Names
    ) -> None:
        saved = state.matrix
        self._children(node.children, state, path, self._group_names(node, names))
        state.matrix = saved

    def _switch(self, node: InventorNode, state: _State, path: list[str], names: _Names) -> None:
        which = int(node.fields.get("whichChild", -1))
        if which == -2:  # SO_SWITCH_INHERIT
            which = state.switch_value
        state.switch_value = which
        inner = self._group_names(node, names)
        if which == -3:  # SO_SWITCH_ALL
            self._children(node.children, state, path, inner)
        elif 0 <= which < len(node.children):
            self._children(node.children, state, path, inner, only=which)

    def _first_child(
        self, node: InventorNode, state: _State, path: list[str], names: _Names
    ) -> None:
        if node.children:
            self._children(node.children, state, path, self._group_names(node, names), only=0)

    def _array(self, node: InventorNode, state: _State, path: list[str], names: _Names) -> None:
        f = node.fields
        n = [max(int(f.get(f"numElements{k}", 1)), 0) for k in (1, 2, 3)]
        if n[0] * n[1] * n[2] > MAX_NODE_VISITS:
            raise self._error(
                node, path, f"Array of {n[0]} x {n[1]} x {n[2]} elements is too large"
            )
        seps = [
            np.asarray(f.get(f"separation{k}", d), dtype=np.float64)
            for k, d in ((1, (1, 0, 0)), (2, (0, 1, 0)), (3, (0, 0, 1)))
        ]
        origin = f.get("origin", "FIRST")
        span = sum((n[k] - 1) * seps[k] for k in range(3))
        offset = {"CENTER": -0.5 * span, "LAST": -span}.get(origin, np.zeros(3))
        inner = self._group_names(node, names)
        element = 0
        for k3 in range(n[2]):
            for k2 in range(n[1]):
                for k1 in range(n[0]):
                    copy = state.copy()
                    t = offset + k1 * seps[0] + k2 * seps[1] + k3 * seps[2]
                    copy.matrix = state.matrix @ _translation(t)
                    self._children(node.children, copy, [*path, f"element[{element}]"], inner)
                    element += 1

    def _multiple_copy(
        self, node: InventorNode, state: _State, path: list[str], names: _Names
    ) -> None:
        matrices = node.fields.get("matrix", np.eye(4)[None])
        inner = self._group_names(node, names)
        for i, m in enumerate(np.asarray(matrices, dtype=np.float64).reshape(-1, 4, 4)):
            copy = state.copy()
            copy.matrix = state.matrix @ m.T  # SbMatrix takes row vectors
            self._children(node.children, copy, [*path, f"element[{i}]"], inner)

    def _kit(self, node: InventorNode, state: _State, path: list[str], names: _Names) -> None:
        outer, inner_parts = _KITS[node.type]
        kit_state = state.copy()
        kit_names = self._group_names(node, names)
        for part in outer:
            self._part(node, part, kit_state, path, kit_names)
        if inner_parts:
            shape_state = kit_state.copy()
            for part in inner_parts:
                self._part(node, part, shape_state, path, kit_names)

    def _appearance_kit(
        self, node: InventorNode, state: _State, path: list[str], names: _Names
    ) -> None:
        for part in _APPEARANCE_PARTS:
            self._part(node, part, state, path, names)

    def _list_part(self, node: InventorNode, state: _State, path: list[str], names: _Names) -> None:
        self._part(node, "containerNode", state, path, names)

    def _file(self, node: InventorNode, state: _State, path: list[str], names: _Names) -> None:
        name = node.fields.get("name", "")
        if node.type == "WWWInline" and re.match(r"[A-Za-z][A-Za-z0-9+.-]*:", name):
            self._skip("WWWInline", "/".join(path), "only local relative names are followed")
            return
        if not name:
            return
        if "\0" in name:
            raise self._error(node, path, f"{node.type} name {name!r} holds a NUL character")
        base = Path(node.source).parent if _is_file(node.source) else Path.cwd()
        try:
            target = self.assets.resolve(name, base, f"{node.type} names {name!r}")
        except OutsideFolder as exc:
            raise self._error(node, path, str(exc)) from None
        except (OSError, RuntimeError) as exc:
            raise self._error(node, path, f"{node.type} names {name!r}: {exc}") from None
        if target in self.open_files:
            raise self._error(node, path, f"{node.type} {name!r} includes itself")
        scene = self.file_scenes.get(target)
        if scene is None:
            if not target.exists():
                raise self._error(node, path, f"{node.type} names {name!r}: no such file")
            scene = read_inventor_scene(target)
            self._check_expansion(scene)
            self.file_scenes[target] = scene
        self.open_files.append(target)
        try:
            self._children(scene.roots, state, path, self._group_names(node, names))
        finally:
            self.open_files.pop()

    # properties

    def _label(self, node: InventorNode, state: _State, path: list[str], names: _Names) -> None:
        label = node.fields.get("label")
        if label and "label" not in node.ignored:
            names[-1][1] = label

    def _coordinate3(
        self, node: InventorNode, state: _State, path: list[str], names: _Names
    ) -> None:
        if "point" not in node.ignored:
            state.coords = _array(node, "point", np.zeros((1, 3), dtype=np.float32))

    def _coordinate4(
        self, node: InventorNode, state: _State, path: list[str], names: _Names
    ) -> None:
        if "point" not in node.ignored:
            p = _array(node, "point", np.array([[0, 0, 0, 1]], dtype=np.float32))
            with np.errstate(divide="ignore", invalid="ignore"):
                state.coords = (p[:, :3] / p[:, 3:4]).astype(np.float32)

    def _normal(self, node: InventorNode, state: _State, path: list[str], names: _Names) -> None:
        if "vector" not in node.ignored:
            state.normals = _array(node, "vector", np.zeros((0, 3), dtype=np.float32))

    def _normal_binding(
        self, node: InventorNode, state: _State, path: list[str], names: _Names
    ) -> None:
        if "value" not in node.ignored:
            state.normal_binding = node.fields.get("value", "DEFAULT")

    def _material_binding(
        self, node: InventorNode, state: _State, path: list[str], names: _Names
    ) -> None:
        if "value" not in node.ignored:
            state.material_binding = node.fields.get("value", "OVERALL")

    def _material(self, node: InventorNode, state: _State, path: list[str], names: _Names) -> None:
        field_name = {"Material": "diffuseColor", "BaseColor": "rgb"}[node.type]
        if field_name not in node.ignored:
            state.diffuse = _array(node, field_name, np.array([[0.8, 0.8, 0.8]], np.float32))

    def _packed_color(
        self, node: InventorNode, state: _State, path: list[str], names: _Names
    ) -> None:
        field_name = "rgba" if "rgba" in node.fields else "orderedRGBA"  # rgba: V2.0
        if field_name not in node.ignored:
            rgba = node.fields.get(field_name)
            rgba = np.array([0xCCCCCCFF], np.uint32) if rgba is None else rgba
            state.diffuse = _packed_colors(rgba)

    def _vertex_property(
        self, node: InventorNode, state: _State, path: list[str], names: _Names
    ) -> None:
        f = node.fields
        if len(f.get("vertex", ())):
            state.coords = f["vertex"]
        if len(f.get("normal", ())):
            state.normals = f["normal"]
            state.normal_binding = f.get("normalBinding", "PER_VERTEX_INDEXED")
        if len(f.get("orderedRGBA", ())):
            state.diffuse = _packed_colors(f["orderedRGBA"])
            state.material_binding = f.get("materialBinding", "OVERALL")

    def _shape_hints(
        self, node: InventorNode, state: _State, path: list[str], names: _Names
    ) -> None:
        if "vertexOrdering" in node.ignored:
            return
        if "hints" in node.fields and "vertexOrdering" not in node.fields:  # V1.0
            ordered = "ORDERED" in node.fields["hints"]
            state.vertex_ordering = "COUNTERCLOCKWISE" if ordered else "UNKNOWN_ORDERING"
        else:
            state.vertex_ordering = node.fields.get("vertexOrdering", "UNKNOWN_ORDERING")

    # transforms

    def _apply(self, state: _State, local: np.ndarray) -> None:
        state.matrix = state.matrix @ local

    def _transform(self, node: InventorNode, state: _State, path: list[str], names: _Names) -> None:
        self._apply(state, _transform_matrix(node.fields, node.ignored))

    def _matrix_transform(
        self, node: InventorNode, state: _State, path: list[str], names: _Names
    ) -> None:
        if "matrix" not in node.ignored:
            # SbMatrix takes row vectors: its transpose is the column-vector matrix
            self._apply(state, np.asarray(node.fields.get("matrix", np.eye(4)), np.float64).T)

    def _translation_node(
        self, node: InventorNode, state: _State, path: list[str], names: _Names
    ) -> None:
        if "translation" not in node.ignored:
            self._apply(state, _translation(node.fields.get("translation", (0, 0, 0))))

    def _rotation_node(
        self, node: InventorNode, state: _State, path: list[str], names: _Names
    ) -> None:
        if "rotation" not in node.ignored:
            self._apply(state, _rotation(node.fields.get("rotation", (0, 0, 1, 0))))

    def _rotation_xyz(
        self, node: InventorNode, state: _State, path: list[str], names: _Names
    ) -> None:
        if "angle" in node.ignored:
            return
        axis = {"X": (1, 0, 0), "Y": (0, 1, 0), "Z": (0, 0, 1)}.get(
            node.fields.get("axis", "X"), (1, 0, 0)
        )
        self._apply(state, _rotation((*axis, node.fields.get("angle", 0.0))))

    def _scale_node(
        self, node: InventorNode, state: _State, path: list[str], names: _Names
    ) -> None:
        if "scaleFactor" not in node.ignored:
            self._apply(state, _scale(node.fields.get("scaleFactor", (1, 1, 1))))

    def _reset_transform(
        self, node: InventorNode, state: _State, path: list[str], names: _Names
    ) -> None:
        if "TRANSFORM" in node.fields.get("whatToReset", ("TRANSFORM",)):
            state.matrix = _IDENTITY

    def _units(self, node: InventorNode, state: _State, path: list[str], names: _Names) -> None:
        meters = _UNITS.get(node.fields.get("units", "METERS"), 1.0)
        factor = meters / state.meters_per_unit
        state.meters_per_unit = meters
        if factor != 1.0:
            self._apply(state, _scale((factor, factor, factor)))

    # shapes

    def _orientation(self, state: _State, ordering: str | None) -> str:
        left = ordering == "CLOCKWISE"
        if state.matrix is not _IDENTITY and _det3(state.matrix) < 0:
            left = not left
        return "leftHanded" if left else "rightHanded"

    def _name(self, node: InventorNode, names: _Names) -> tuple[str, tuple[str, ...]]:
        group_path: list[str] = []
        for entry in names:
            for name in entry:
                if name and (not group_path or group_path[-1] != name):
                    group_path.append(name)
        own = node.display_name
        if own:
            return own, tuple(group_path)
        if group_path:
            return group_path[-1], tuple(group_path)
        index = self.type_counts.get(node.type, 0)
        self.type_counts[node.type] = index + 1
        return f"{node.type}_{index}", tuple(group_path)

    def _world(
        self, node: InventorNode, path: list[str], state: _State, points: np.ndarray
    ) -> np.ndarray:
        self.total_points += len(points)
        if self.total_points > self.max_points:
            raise self._error(
                node, path, f"scene expands to more than {self.max_points} points (max_points)"
            )
        m = state.matrix
        p = np.asarray(points, dtype=np.float64)
        if m is _IDENTITY:
            return p.copy() if p is points else p
        world = np.einsum("ij,kj->ik", p, m[:3, :3]) + m[:3, 3]  # (M @ p^T)^T
        if not np.array_equal(m[3], [0.0, 0.0, 0.0, 1.0]):
            w = np.einsum("ij,j->i", p, m[3, :3]) + m[3, 3]
            with np.errstate(divide="ignore", invalid="ignore"):
                world = world / w[:, None]
        return world

    def _world_normals(self, state: _State, normals: np.ndarray) -> np.ndarray | None:
        linear = state.matrix[:3, :3]
        n = np.asarray(normals, dtype=np.float64)
        if state.matrix is _IDENTITY:
            return n
        try:
            if not abs(_det3(linear)) > 1e-300:
                return None
            inverse = np.linalg.inv(linear)
        except np.linalg.LinAlgError:
            return None
        n = np.einsum("ij,jk->ik", n, inverse)  # inverse transpose: (L^-T n^T)^T = n L^-1
        length = np.linalg.norm(n, axis=1, keepdims=True)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(length > 0, n / length, n)

    def _primitive(self, node: InventorNode, state: _State, path: list[str], names: _Names) -> None:
        f = node.fields
        t = node.type
        if t == "Cube":
            size = tuple(float(f.get(k, 2.0)) for k in ("width", "height", "depth"))
            points, counts, indices = tessellate.box(*size)
            indices = fan_triangles(counts, indices).ravel()  # 12 triangles, as Inventor draws
            counts = np.full(len(indices) // 3, 3, dtype=np.int32)
            info: dict[str, Any] = {"type": "Cube", "size": size}
        elif t == "Sphere":
            radius = float(f.get("radius", 1.0))
            points, counts, indices = tessellate.sphere(radius)
            info = {"type": "Sphere", "radius": radius}
        elif t == "Cylinder":
            parts = self._parts(f, tessellate.CYLINDER_PARTS)
            radius, height = float(f.get("radius", 1.0)), float(f.get("height", 2.0))
            points, counts, indices = tessellate.cylinder(radius, height, parts=parts)
            info = {"type": "Cylinder", "radius": radius, "height": height, "parts": parts}
        else:
            parts = self._parts(f, tessellate.CONE_PARTS)
            radius, height = float(f.get("bottomRadius", 1.0)), float(f.get("height", 2.0))
            points, counts, indices = tessellate.cone(radius, height, parts=parts)
            info = {"type": "Cone", "bottomRadius": radius, "height": height, "parts": parts}
        if len(counts) == 0:
            return
        info["matrix"] = state.matrix.copy()
        name, group_path = self._name(node, names)
        color = _color(state.diffuse[0]) if len(state.diffuse) else None
        self.facesets.append(
            FaceSet(
                name=name,
                points=self._world(node, path, state, points),
                face_vertex_counts=counts.copy(),
                face_vertex_indices=indices.copy(),
                color=color,
                orientation=self._orientation(state, "COUNTERCLOCKWISE"),
                source_file=node.source,
                node_path="/".join(path),
                group_path=group_path,
                primitive=info,
            )
        )

    @staticmethod
    def _parts(fields: dict[str, Any], allowed: tuple[str, ...]) -> tuple[str, ...]:
        flags = fields.get("parts", ("ALL",))
        if "ALL" in flags:
            return allowed
        return tuple(p for p in allowed if p in flags)

    def _vertex_shape(
        self, node: InventorNode, state: _State, path: list[str], names: _Names
    ) -> None:
        f = node.fields
        coords, normals, normal_binding = state.coords, state.normals, state.normal_binding
        diffuse, material_binding = state.diffuse, state.material_binding
        vp = f.get("vertexProperty")
        if isinstance(vp, InventorNode):
            vf = vp.fields
            if len(vf.get("vertex", ())):
                coords = vf["vertex"]
            if len(vf.get("normal", ())):
                normals = vf["normal"]
                normal_binding = vf.get("normalBinding", "PER_VERTEX_INDEXED")
            if len(vf.get("orderedRGBA", ())):
                diffuse = _packed_colors(vf["orderedRGBA"])
                material_binding = vf.get("materialBinding", "OVERALL")
        ncoords = len(coords)
        t = node.type
        if t == "IndexedFaceSet" and self._plain_face_set(
            node, state, path, names, coords, normals, normal_binding, diffuse, material_binding
        ):
            return
        try:
            if t == "IndexedFaceSet":
                topo = shapes.indexed_face_set(_array(node, "coordIndex", np.zeros(0)), ncoords)
            elif t in ("IndexedTriangleStripSet", "IndexedTriangleMesh"):
                topo = shapes.indexed_triangle_strip_set(
                    _array(node, "coordIndex", np.zeros(0)), ncoords
                )
            elif t == "FaceSet":
                topo = shapes.face_set(
                    _array(node, "numVertices", np.array([-1])),
                    int(f.get("startIndex", 0)),
                    ncoords,
                )
            elif t == "TriangleStripSet":
                topo = shapes.triangle_strip_set(
                    _array(node, "numVertices", np.array([-1])),
                    int(f.get("startIndex", 0)),
                    ncoords,
                )
            else:
                topo = shapes.quad_mesh(
                    int(f.get("verticesPerColumn", 1)),
                    int(f.get("verticesPerRow", 1)),
                    int(f.get("startIndex", 0)),
                    ncoords,
                )
            normal_values = None
            if len(normals):
                nb = shapes.canonical_binding(normal_binding, "PER_VERTEX_INDEXED")
                normal_values = shapes.bind(
                    np.asarray(normals), nb, _index_field(node, "normalIndex"), topo, "normal"
                )
            color_values = None
            mb = shapes.canonical_binding(material_binding, "OVERALL")
            if mb != "OVERALL" and len(diffuse):
                color_values = shapes.bind(
                    np.asarray(diffuse), mb, _index_field(node, "materialIndex"), topo, "material"
                )
        except shapes.ShapeError as exc:
            raise self._error(node, path, str(exc)) from None
        for bound, what in ((normal_values, "normals"), (color_values, "materials")):
            if bound is not None and bound.short:
                self.short_bindings[what] = self.short_bindings.get(what, 0) + 1
        keep = topo.counts >= 3
        if not keep.all():
            self.degenerate += int((~keep).sum())
            corner_keep = np.repeat(keep, topo.counts)
            topo = topo.keep_faces(keep)
            normal_values = _keep(normal_values, keep, corner_keep)
            color_values = _keep(color_values, keep, corner_keep)
        if len(topo.counts) == 0:
            return
        self._emit(
            node,
            state,
            path,
            names,
            coords,
            topo.counts,
            topo.corner_coord,
            normal_values,
            color_values,
            diffuse,
        )

    def _plain_face_set(
        self,
        node: InventorNode,
        state: _State,
        path: list[str],
        names: _Names,
        coords: np.ndarray,
        normals: np.ndarray,
        normal_binding: str,
        diffuse: np.ndarray,
        material_binding: str,
    ) -> bool:
        """The common IndexedFaceSet in a few numpy calls: k-gons each ended by -1, indices in
        range, one material (OVERALL), normals absent or PER_VERTEX_INDEXED through a
        ``normalIndex`` laid out as ``coordIndex``. Emits its FaceSet and returns True, or
        returns False (nothing done) for anything else, which the general code reads."""
        if node.ignored or shapes.canonical_binding(material_binding, "OVERALL") != "OVERALL":
            return False
        f = node.fields
        coord_index = f.get("coordIndex")
        if coord_index is None:  # uniform_corners would say None: the general code reads it
            return False
        found = shapes.uniform_corners(coord_index, len(coords))
        if found is None:
            return False
        k, corner = found
        normal_values = None
        if len(normals):
            if shapes.canonical_binding(normal_binding, "PER_VERTEX_INDEXED") != (
                "PER_VERTEX_INDEXED"
            ):
                return False
            normal_index = _index_field(node, "normalIndex")
            if normal_index is None or len(normal_index) != len(coord_index):
                return False
            found = shapes.uniform_corners(normal_index, len(normals), k)
            if found is None:
                return False
            normal_values = shapes.Bound(np.asarray(normals)[found[1]], "faceVarying")
        counts = np.full(len(corner) // k, k, dtype=np.int32)
        self._emit(node, state, path, names, coords, counts, corner, normal_values, None, diffuse)
        return True

    def _emit(
        self,
        node: InventorNode,
        state: _State,
        path: list[str],
        names: _Names,
        coords: np.ndarray,
        counts: np.ndarray,
        corner_coord: np.ndarray,
        normal_values: shapes.Bound | None,
        color_values: shapes.Bound | None,
        diffuse: np.ndarray,
    ) -> None:
        """Make the FaceSet of a shape's kept faces: only the points its faces use."""
        ncoords = len(coords)
        used = np.zeros(ncoords, dtype=bool)
        used[corner_coord] = True
        if used.all():
            points = coords
            indices = corner_coord
        else:
            remap = np.cumsum(used) - 1
            points = np.asarray(coords)[used]
            indices = remap[corner_coord]
        world = self._world(node, path, state, points)
        normals_out, normals_interp = self._spread(normal_values, indices, len(points))
        if normals_out is not None:
            normals_out = self._world_normals(state, normals_out)
            if normals_out is None:
                normals_interp = None
        colors_out, colors_interp = self._spread(color_values, indices, len(points))
        color: tuple[float, float, float] | None
        if colors_out is not None:
            color = _color(colors_out[0])
            if np.all(colors_out == colors_out[0]):
                colors_out, colors_interp = None, None
        else:
            color = _color(diffuse[0]) if len(diffuse) else None
        name, group_path = self._name(node, names)
        self.facesets.append(
            FaceSet(
                name=name,
                points=world,
                face_vertex_counts=counts,
                face_vertex_indices=indices,
                color=color,
                normals=normals_out,
                normals_interpolation=normals_interp,
                orientation=self._orientation(state, state.vertex_ordering),
                source_file=node.source,
                node_path="/".join(path),
                group_path=group_path,
                colors=colors_out,
                colors_interpolation=colors_interp,
            )
        )

    @staticmethod
    def _spread(
        bound: shapes.Bound | None, indices: np.ndarray, npoints: int
    ) -> tuple[np.ndarray | None, str | None]:
        """Turn bound values into FaceSet form; 'vertex' values become one per point."""
        if bound is None:
            return None, None
        if bound.interpolation == "vertex":
            per_point = np.zeros((npoints, bound.values.shape[1]), dtype=np.float64)
            per_point[indices] = bound.values
            return per_point, "vertex"
        return np.asarray(bound.values, dtype=np.float64), bound.interpolation


def _keep(
    bound: shapes.Bound | None, keep: np.ndarray, corner_keep: np.ndarray
) -> shapes.Bound | None:
    if bound is None:
        return None
    mask = keep if bound.interpolation == "uniform" else corner_keep
    return shapes.Bound(bound.values[mask], bound.interpolation, bound.short)


_HANDLERS = {
    **dict.fromkeys(_SEPARATORS, _Traversal._separator),
    "Group": _Traversal._group,
    "TransformSeparator": _Traversal._transform_separator,
    "Switch": _Traversal._switch,
    "Blinker": _Traversal._switch,
    "LOD": _Traversal._first_child,
    "LevelOfDetail": _Traversal._first_child,
    "Array": _Traversal._array,
    "MultipleCopy": _Traversal._multiple_copy,
    "File": _Traversal._file,
    "WWWInline": _Traversal._file,
    "AppearanceKit": _Traversal._appearance_kit,
    "NodeKitListPart": _Traversal._list_part,
    "Label": _Traversal._label,
    "Coordinate3": _Traversal._coordinate3,
    "Coordinate4": _Traversal._coordinate4,
    "Normal": _Traversal._normal,
    "NormalBinding": _Traversal._normal_binding,
    "MaterialBinding": _Traversal._material_binding,
    "Material": _Traversal._material,
    "BaseColor": _Traversal._material,
    "PackedColor": _Traversal._packed_color,
    "VertexProperty": _Traversal._vertex_property,
    "ShapeHints": _Traversal._shape_hints,
    "Transform": _Traversal._transform,
    "MatrixTransform": _Traversal._matrix_transform,
    "Translation": _Traversal._translation_node,
    "Shuttle": _Traversal._translation_node,
    "Rotation": _Traversal._rotation_node,
    "Rotor": _Traversal._rotation_node,
    "Pendulum": _Traversal._rotation_node,
    "RotationXYZ": _Traversal._rotation_xyz,
    "Scale": _Traversal._scale_node,
    "ResetTransform": _Traversal._reset_transform,
    "Units": _Traversal._units,
    "Cube": _Traversal._primitive,
    "Sphere": _Traversal._primitive,
    "Cylinder": _Traversal._primitive,
    "Cone": _Traversal._primitive,
    "IndexedFaceSet": _Traversal._vertex_shape,
    "IndexedTriangleStripSet": _Traversal._vertex_shape,
    "IndexedTriangleMesh": _Traversal._vertex_shape,
    "FaceSet": _Traversal._vertex_shape,
    "TriangleStripSet": _Traversal._vertex_shape,
    "QuadMesh": _Traversal._vertex_shape,
}
