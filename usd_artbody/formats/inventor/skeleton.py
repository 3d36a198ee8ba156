"""The skeleton of an articulated Open Inventor model, and which joint carries each FaceSet.

SGI's robots (``cubeMan.iv``, ``cylMan.iv``, ``sphereMan.iv`` in Debian's ``inventor-data``)
are built for animation: a ``Separator`` labelled ``"<part> motion"`` is a joint, its first
``Transform`` places the joint, and inside it a ``Separator`` labelled ``"<part> data"`` holds
that part's geometry next to the child ``"... motion"`` Separators. ``kitMan.iv`` says the same
with node kits: each ``ShapeKit``/``SeparatorKit`` is a joint placed by its ``transform`` part,
its ``shape`` is the part's geometry and its ``childList`` holds the child kits.
:func:`inventor_skeleton` turns either form into a
:class:`~usd_artbody.model.skeleton_spec.SkeletonSpec`
and a ground-truth map from FaceSet (as :func:`~usd_artbody.formats.inventor.load_inventor`
returns them) to joint, walking the reader's own traversal
(:func:`~usd_artbody.formats.inventor.traverse_inventor`), so node paths and matrices are the
reader's.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field

import numpy as np

from usd_artbody.errors import InputError
from usd_artbody.formats.inventor._tree import child_segment, field_segment
from usd_artbody.formats.inventor.reader import (
    _KITS,
    _SEPARATORS,
    InventorNode,
    _transform_matrix,
    traverse_inventor,
)
from usd_artbody.formats.names import body_name, prim_names
from usd_artbody.model.faceset import FaceSet
from usd_artbody.model.skeleton_spec import JointSpec, SkeletonSpec

__all__ = ["InventorSkeleton", "inventor_skeleton"]

_MOTION = re.compile(r"^\s*(.*?)\s*\bmotion\s*$", re.IGNORECASE)
_JOINT_KITS = frozenset(
    t for t, (outer, _) in _KITS.items() if {"transform", "childList"} <= set(outer)
)
"""Kit types that place their own geometry and hold child kits (SeparatorKit, ShapeKit...)."""
_RESERVED = frozenset({"Geom"})
"""Names a top-level joint must not take: ``artbody import`` puts geometry at ``/<Body>/Geom``."""


@dataclass
class InventorSkeleton:
    """What :func:`inventor_skeleton` reads from an articulated Inventor model.

    Parameters
    ----------
    spec
        The skeleton, joints in traversal order (parents first), positions in world space
        (the file's units; ``up_axis`` ``"Y"``, Inventor's convention).
    ground_truth
        For each FaceSet inside a joint, keyed by its ``node_path``: the name of the joint
        whose motion Separator (or kit) holds it most closely.
    unassigned
        Node paths of the FaceSets outside every joint.
    joint_paths
        Joint name -> node path of its motion Separator or kit.
    facesets
        The FaceSets, exactly as :func:`~usd_artbody.formats.inventor.load_inventor` returns
        them.
    """

    spec: SkeletonSpec
    ground_truth: dict[str, str]
    unassigned: list[str] = field(default_factory=list)
    joint_paths: dict[str, str] = field(default_factory=dict)
    facesets: list[FaceSet] = field(default_factory=list, repr=False)


@dataclass
class _Joint:
    raw_name: str
    path: str
    parent: int | None
    entry: np.ndarray
    transform_segment: str | None
    position: np.ndarray | None = None
    children: list[int] = field(default_factory=list)


class _Collector:
    """Records joints as the reader's traversal reaches them (a ``traverse_inventor`` visitor).

    Motion Separators and joint kits are collected side by side; the caller picks one form.
    """

    def __init__(self) -> None:
        self.motion: list[_Joint] = []
        self.kits: list[_Joint] = []
        self._stacks: tuple[list[int], list[int]] = ([], [])

    def __call__(self, node: InventorNode, path: str, matrix: np.ndarray) -> None:
        for joints, stack in zip((self.motion, self.kits), self._stacks, strict=True):
            while stack and not path.startswith(joints[stack[-1]].path + "/"):
                stack.pop()
            top = joints[stack[-1]] if stack else None
            if top is not None and top.position is None and top.transform_segment is not None:
                parent_path, _, segment = path.rpartition("/")
                if parent_path == top.path and segment == top.transform_segment:
                    top.position = _pivot(node, matrix)
        if node.type in _SEPARATORS and node.builtin:
            label = _motion_label(node)
            if label is not None:
                self._push(self.motion, self._stacks[0], label, node, path, matrix)
        elif node.type in _JOINT_KITS and node.builtin:
            name = node.display_name or _shape_name(node) or node.type
            self._push(self.kits, self._stacks[1], name, node, path, matrix)

    @staticmethod
    def _push(
        joints: list[_Joint],
        stack: list[int],
        name: str,
        node: InventorNode,
        path: str,
        matrix: np.ndarray,
    ) -> None:
        parent = stack[-1] if stack else None
        joint = _Joint(name, path, parent, matrix, _joint_transform_segment(node))
        if parent is not None:
            joints[parent].children.append(len(joints))
        stack.append(len(joints))
        joints.append(joint)


def _is_transform(node: InventorNode) -> bool:
    """Nodes the reader applies as a ``Transform`` (the type itself and its manipulators)."""
    return node.builtin and (node.type == "Transform" or node.type.endswith("Manip"))


def _joint_transform_segment(node: InventorNode) -> str | None:
    """Path segment of the node that places the joint: a kit's ``transform`` part, or a
    motion Separator's first Transform child."""
    if node.type in _JOINT_KITS:
        part = node.fields.get("transform")
        if isinstance(part, InventorNode) and _is_transform(part):
            return field_segment("transform", part.type)
        return None
    counts: dict[str, int] = {}
    for child in node.children:
        index = counts.get(child.type, 0)
        counts[child.type] = index + 1
        if _is_transform(child):
            return child_segment(child.type, index)
    return None


def _pivot(node: InventorNode, before: np.ndarray) -> np.ndarray:
    """World position of a Transform's pivot: ``center`` once the Transform is applied."""
    matrix = before @ _transform_matrix(node.fields, node.ignored)
    center = node.fields.get("center", (0.0, 0.0, 0.0))
    if "center" in node.ignored:
        center = (0.0, 0.0, 0.0)
    return _apply(matrix, np.asarray(center, dtype=np.float64))


def _apply(matrix: np.ndarray, point: np.ndarray) -> np.ndarray:
    p = matrix @ np.append(point, 1.0)
    return p[:3] / p[3] if p[3] not in (0.0, 1.0) else p[:3]


def _motion_label(node: InventorNode) -> str | None:
    """The part name of a Separator whose first Label reads ``"<part> motion"``, else None."""
    for child in node.children:
        if child.type == "Label" and child.builtin:
            label = child.fields.get("label")
            if "label" in child.ignored or not isinstance(label, str):
                continue
            m = _MOTION.match(label)
            return None if m is None else (m.group(1) or "motion")
    return None


def _shape_name(kit: InventorNode) -> str | None:
    shape = kit.fields.get("shape")
    return shape.display_name if isinstance(shape, InventorNode) else None


def _owner(node_path: str, by_path: dict[str, int]) -> int | None:
    """The joint whose path is the longest proper prefix of ``node_path``."""
    parts = node_path.split("/")
    for n in range(len(parts) - 1, 0, -1):
        owner = by_path.get("/".join(parts[:n]))
        if owner is not None:
            return owner
    return None


def _subtree_sizes(joints: list[_Joint]) -> list[int]:
    sizes = [1] * len(joints)
    for i in range(len(joints) - 1, -1, -1):  # children come after their parent
        parent = joints[i].parent
        if parent is not None:
            sizes[parent] += sizes[i]
    return sizes


def _used_points(facesets: list[FaceSet]) -> np.ndarray:
    chunks = [fs.points[np.unique(fs.face_vertex_indices)] for fs in facesets if fs.face_count]
    return np.concatenate(chunks) if chunks else np.zeros((0, 3))


def _tails(
    joints: list[_Joint], positions: np.ndarray, points: list[np.ndarray], tol: float
) -> list[np.ndarray | None]:
    """The tail of each joint (see :func:`inventor_skeleton`)."""
    sizes = _subtree_sizes(joints)
    tails: list[np.ndarray | None] = []
    for i, joint in enumerate(joints):
        here = positions[i]
        apart = [c for c in joint.children if np.linalg.norm(positions[c] - here) > tol]
        if apart:
            best = max(apart, key=lambda c: sizes[c])  # max keeps the first of equals
            tails.append(positions[best].copy())
            continue
        tail = None
        own = points[i]
        if len(own):
            direction = 0.5 * (own.min(axis=0) + own.max(axis=0)) - here
            if np.linalg.norm(direction) <= tol and joint.parent is not None:
                direction = here - positions[joint.parent]
            norm = np.linalg.norm(direction)
            if norm > tol:
                direction = direction / norm
                reach = float(((own - here) @ direction).max())
                if reach > tol:
                    tail = here + reach * direction
        tails.append(tail)
    return tails


def inventor_skeleton(
    path: str | os.PathLike[str], *, allow_outside: bool = False
) -> InventorSkeleton:
    """Read the joint hierarchy of an articulated Inventor model and its FaceSets' joints.

    Parameters
    ----------
    path
        The ``.iv`` (or VRML 1.0) file.
    allow_outside
        As for :func:`~usd_artbody.formats.inventor.load_inventor`.

    Returns
    -------
    InventorSkeleton
        ``spec`` (body name from the file stem, ``up_axis="Y"``, the file's units),
        ``ground_truth`` (for every FaceSet inside a joint, keyed by ``node_path``: the joint
        of the nearest enclosing motion Separator or kit, which is the one whose data
        Separator holds it when there is one), ``unassigned`` (FaceSets outside every joint),
        ``joint_paths`` and the ``facesets``.

    Raises
    ------
    InputError
        If the file has no motion Separators (nor nested joint kits), naming the file;
        :class:`~usd_artbody.formats.inventor.InventorError` if it cannot be read.

    Warns
    -----
    InventorWarning
        As :func:`~usd_artbody.formats.inventor.load_inventor`.

    Notes
    -----
    **Joints.** One per Separator whose first ``Label`` reads ``"<part> motion"``, named
    after the part (``"lt thigh motion"`` -> ``lt_thigh``), in traversal order (parents
    first). A file without any is read in its node-kit form instead: one joint per
    ``SeparatorKit``/``ShapeKit`` (the kits with ``transform`` and ``childList`` parts),
    named by the kit's DEF name, else its shape's DEF name, else its type (``ROBOT``,
    ``LEFT_THIGH``... in ``kitMan.iv``); only a file where some kit holds another counts.
    Names are made valid USD identifiers and unique (``_1``, ``_2``... suffixes; ``Geom`` is
    kept free for ``artbody import``). The parent is the joint of the nearest enclosing
    motion Separator (kit); a joint without one is a ``free`` joint, the others ``ball``
    joints, all without limits.

    **Positions.** The world position of the joint's pivot: the ``center`` of the
    Separator's first ``Transform`` child (a kit's ``transform`` part) with that Transform
    and everything above it applied, i.e. ``center + translation`` in the parent's frame;
    without such a Transform, the origin of the frame in effect at the Separator.

    **Tails** (each joint's +X and link length, see :mod:`usd_artbody.model.skeleton_spec`). A
    joint with child joints aims at the child heading the most joints (the first in file
    order among equals), ignoring children at its own position: the chain goes on through the
    trunk (cubeMan's hips aim up the spine at the abdomen rather than sideways into a thigh;
    its chest at the neck and shoulders, which share one position). A leaf, or a joint whose
    children all sit on it, aims through its own geometry: along the direction from its
    position to the centre of the bounding box of the FaceSets it carries (the direction from
    its parent if that centre is on it), to the farthest point of that geometry along that
    direction, so the link runs through the part and ends where the part does (cubeMan's feet
    point forward to the toes, its hands down to their tips, its head up to its top). A joint
    with neither gets no tail: the spec then aims it at its first child, or keeps its
    parent's orientation (cubeMan's ``all``, whose only child ``hips`` sits on it).
    """
    source = os.fspath(path)
    collector = _Collector()
    facesets = traverse_inventor(source, collector, allow_outside=allow_outside)
    joints = collector.motion
    if not joints and any(j.parent is not None for j in collector.kits):
        joints = collector.kits
    if not joints:
        raise InputError("no '... motion' Separators: not an articulated Inventor model", source)
    names = prim_names([j.raw_name for j in joints], _RESERVED, default="joint")
    positions = np.array(
        [j.position if j.position is not None else _apply(j.entry, np.zeros(3)) for j in joints]
    )
    by_path = {j.path: i for i, j in enumerate(joints)}
    ground_truth: dict[str, str] = {}
    unassigned: list[str] = []
    carried: list[list[FaceSet]] = [[] for _ in joints]
    for fs in facesets:
        owner = _owner(fs.node_path, by_path)
        if owner is None:
            unassigned.append(fs.node_path)
        else:
            ground_truth[fs.node_path] = names[owner]
            carried[owner].append(fs)
    points = [_used_points(c) for c in carried]
    extent = float(np.abs(np.concatenate([positions, *points])).max(initial=0.0))
    tails = _tails(joints, positions, points, 1e-9 * max(extent, 1e-3))
    spec = SkeletonSpec(body_name(source), up_axis="Y")
    for i, joint in enumerate(joints):
        tail = tails[i]
        spec.joints.append(
            JointSpec(
                name=names[i],
                parent=None if joint.parent is None else names[joint.parent],
                position=_triple(positions[i]),
                type="free" if joint.parent is None else "ball",
                tail=None if tail is None else _triple(tail),
            )
        )
    return InventorSkeleton(
        spec=spec,
        ground_truth=ground_truth,
        unassigned=unassigned,
        joint_paths={names[i]: j.path for i, j in enumerate(joints)},
        facesets=facesets,
    )


def _triple(v: np.ndarray) -> tuple[float, float, float]:
    x, y, z = (float(c) + 0.0 for c in v)
    return (x, y, z)
