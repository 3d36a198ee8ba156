"""Skeleton descriptions as data: the ``artbody-skeleton`` JSON format (parse, validate,
serialise), the built-in templates, and rest frames computed from a description. Pure data: no
stage is touched here; :mod:`usd_artbody.model.body_build` builds a body from a spec and
describes a body as one.

Format (JSON, one object)::

    {
      "format": "artbody-skeleton/1",
      "name": "Human",                 # body prim name
      "upAxis": "Y", "metersPerUnit": 1.0,
      "forward": [0, 0, 1],            # roll reference for joint frames (see below)
      "joints": [                      # parents before children
        {"name": "pelvis", "parent": null, "type": "free", "position": [0, 1.0, 0]},
        {"name": "l_knee", "parent": "l_hip", "type": "revolute", "axis": "Y",
         "position": [0.09, 0.52, 0], "limits": [[0, 150]]},
        {"name": "l_toe", "parent": "l_ankle", "type": "revolute", "axis": "Y",
         "position": [0.09, 0.02, 0.13], "tail": [0.09, 0.02, 0.2]}
      ]
    }

Positions are rest positions in body space. Each joint's frame has its +X along its link (the
paper's link vector ``(linkLength, 0, 0)``): toward ``tail`` if given, else toward its first
child; a leaf without a tail keeps its parent's orientation. The frame's roll puts its +Z as
close as possible to ``forward`` (or to the up axis when the link runs along ``forward``).
``orient`` ``[w, x, y, z]`` (body space) overrides the computed frame; ``linkLength`` overrides
the distance to the tail. ``limits`` is one ``[min, max]`` per DOF of the type (see
:mod:`usd_artbody.model.joint_types`), degrees for rotations, stage units for translations; absent
means unlimited. ``rotationOrder`` applies to ball and free joints.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Literal, overload

import numpy as np

from usd_artbody.errors import InputError, ModelError
from usd_artbody.kinematics.rotations import (
    matrix_to_quat,
    quat_mul,
    up_axis_turn,
)
from usd_artbody.model import joint_types as jt
from usd_artbody.model import schema as S

FORMAT = "artbody-skeleton/1"
TEMPLATES = ("human20", "quadruped")


@dataclass
class JointSpec:
    """One joint of a skeleton description (see the module docstring for the fields)."""

    name: str
    parent: str | None
    position: tuple[float, float, float]
    type: str = "ball"
    axis: str = "X"
    rotation_order: str = "XYZ"
    limits: list[tuple[float, float]] | None = None
    tail: tuple[float, float, float] | None = None
    orient: tuple[float, float, float, float] | None = None
    link_length: float | None = None


@dataclass
class SkeletonSpec:
    """A skeleton description: the body's name, stage units and its joints."""

    name: str
    joints: list[JointSpec] = field(default_factory=list)
    up_axis: str = "Y"
    meters_per_unit: float = 1.0
    forward: tuple[float, float, float] = (0.0, 0.0, 1.0)

    # -- rest frames ---------------------------------------------------------------------------
    def rest_frames(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Body-space rest frames: positions (n,3), orientations (n,4) and link lengths (n,)."""
        n = len(self.joints)
        pos = np.array([j.position for j in self.joints], dtype=np.float64).reshape(n, 3)
        index = {j.name: i for i, j in enumerate(self.joints)}
        first_child: dict[str, int] = {}
        for i, j in enumerate(self.joints):
            if j.parent is not None:
                first_child.setdefault(j.parent, i)
        orient = np.zeros((n, 4))
        length = np.zeros(n)
        up = np.eye(3)[1 if self.up_axis == "Y" else 2]
        fwd = np.asarray(self.forward, dtype=np.float64)
        for i, j in enumerate(self.joints):
            tail = None
            if j.tail is not None:
                tail = np.asarray(j.tail, dtype=np.float64)
            elif j.name in first_child:
                tail = pos[first_child[j.name]]
            if j.orient is not None:
                q = np.asarray(j.orient, dtype=np.float64)
                orient[i] = q / np.linalg.norm(q)
            elif tail is not None and np.linalg.norm(tail - pos[i]) > 1e-12:
                orient[i] = aim_frame(tail - pos[i], fwd, up)
            elif j.parent is not None:
                orient[i] = orient[index[j.parent]]
            else:
                orient[i] = (1.0, 0.0, 0.0, 0.0)
            if j.link_length is not None:
                length[i] = j.link_length
            elif tail is not None:
                length[i] = float(np.linalg.norm(tail - pos[i]))
        return pos, orient, length

    # -- units and up axis --------------------------------------------------------------------
    def converted(self, up_axis: str, meters_per_unit: float) -> SkeletonSpec:
        """The same skeleton in a stage of *up_axis* and *meters_per_unit*: positions, tails,
        link lengths and translation limits scaled by ``self.meters_per_unit /
        meters_per_unit``; from Y up to Z up (or back) turned by 90 degrees about X, so +Y
        goes to +Z and the front (+Z) to -Y, as a Y-up asset appears in a Z-up scene. Joint
        frames turn with it; rotation limits stay (they are in the joints' own frames)."""
        k = float(self.meters_per_unit) / float(meters_per_unit)
        turn = up_axis_turn(self.up_axis, up_axis)
        q_turn = matrix_to_quat(turn)

        def place(v: tuple[float, float, float]) -> tuple[float, float, float]:
            x, y, z = turn @ np.asarray(v, dtype=np.float64) * k
            return float(x), float(y), float(z)

        joints = []
        for j in self.joints:
            limits = j.limits
            if limits is not None:
                dofs = jt.dofs_of(j.type, j.axis)
                limits = [
                    (lo, hi) if d.rotational else (lo * k, hi * k)
                    for d, (lo, hi) in zip(dofs, limits, strict=True)
                ]
            orient = None
            if j.orient is not None:
                qw, qx, qy, qz = quat_mul(q_turn, np.asarray(j.orient, dtype=np.float64))
                orient = (float(qw), float(qx), float(qy), float(qz))
            joints.append(
                JointSpec(
                    j.name,
                    j.parent,
                    place(j.position),
                    j.type,
                    j.axis,
                    j.rotation_order,
                    limits,
                    None if j.tail is None else place(j.tail),
                    orient,
                    None if j.link_length is None else j.link_length * k,
                )
            )
        fx, fy, fz = turn @ np.asarray(self.forward, dtype=np.float64)
        forward = (float(fx), float(fy), float(fz))
        return SkeletonSpec(self.name, joints, up_axis, float(meters_per_unit), forward)

    # -- JSON ----------------------------------------------------------------------------------
    def to_json(self) -> dict[str, Any]:
        joints = []
        for j in self.joints:
            d: dict[str, Any] = {"name": j.name, "parent": j.parent, "type": j.type}
            if j.type in ("revolute", "prismatic", "cylindrical", "universal"):
                d["axis"] = j.axis
            if j.type in ("ball", "free") and j.rotation_order != "XYZ":
                d["rotationOrder"] = j.rotation_order
            d["position"] = [_num(v) for v in j.position]
            if j.tail is not None:
                d["tail"] = [_num(v) for v in j.tail]
            if j.orient is not None:
                d["orient"] = [_num(v) for v in j.orient]
            if j.link_length is not None:
                d["linkLength"] = _num(j.link_length)
            if j.limits:
                d["limits"] = [[_num(a), _num(b)] for a, b in j.limits]
            joints.append(d)
        return {
            "format": FORMAT,
            "name": self.name,
            "upAxis": self.up_axis,
            "metersPerUnit": self.meters_per_unit,
            "forward": list(self.forward),
            "joints": joints,
        }

    def dumps(self) -> str:
        return json.dumps(self.to_json(), indent=2) + "\n"


def _num(v: float) -> float:
    r = round(float(v), 9)
    return 0.0 if r == 0 else r


def aim_frame(direction: np.ndarray, forward: np.ndarray, up: np.ndarray) -> np.ndarray:
    """The rotation (w, x, y, z) whose +X runs along *direction*, +Z as near *forward* as
    possible (or *up* when the direction runs along *forward*)."""
    x = direction / np.linalg.norm(direction)
    for ref in (forward, up, np.array([1.0, 0.0, 0.0])):
        z = ref - np.dot(ref, x) * x
        if np.linalg.norm(z) > 1e-6:
            break
    z = z / np.linalg.norm(z)
    y = np.cross(z, x)
    return matrix_to_quat(np.stack([x, y, z], axis=1))


@overload
def _vec(value: Any, n: Literal[2], where: str) -> tuple[float, float]: ...
@overload
def _vec(value: Any, n: Literal[3], where: str) -> tuple[float, float, float]: ...
@overload
def _vec(value: Any, n: Literal[4], where: str) -> tuple[float, float, float, float]: ...
def _vec(value: Any, n: int, where: str) -> tuple[float, ...]:
    """*value* as a tuple of *n* finite floats, else a ModelError naming *where*."""
    if (
        not isinstance(value, (list, tuple))
        or len(value) != n
        or not all(isinstance(v, (int, float)) and math.isfinite(v) for v in value)
    ):
        raise ModelError(f"{where}: expected a list of {n} finite numbers, got {value!r}")
    return tuple(float(v) for v in value)


def from_json(data: Any, source: str = "<skeleton>") -> SkeletonSpec:
    """Parse an ``artbody-skeleton`` object, with errors naming *source* and the joint."""

    def fail(msg: str, node: str | None = None) -> InputError:
        return InputError(msg, source, None, node)

    if not isinstance(data, dict):
        raise fail("a skeleton file holds one JSON object")
    fmt = data.get("format", FORMAT)
    if fmt != FORMAT:
        raise fail(f"unknown format {fmt!r} (expected {FORMAT!r})")
    name = data.get("name", "Body")
    up = data.get("upAxis", "Y")
    if up not in ("Y", "Z"):
        raise fail(f"upAxis must be 'Y' or 'Z', got {up!r}")
    mpu = data.get("metersPerUnit", 1.0)
    if not isinstance(mpu, (int, float)) or not mpu > 0:
        raise fail(f"metersPerUnit must be a positive number, got {mpu!r}")
    try:
        fwd = _vec(data.get("forward", [0, 0, 1]), 3, "forward")
    except ModelError as e:
        raise fail(str(e)) from None
    raw = data.get("joints")
    if not isinstance(raw, list) or not raw:
        raise fail("'joints' must be a non-empty list")
    spec = SkeletonSpec(str(name), [], up, float(mpu), fwd)
    seen: set[str] = set()
    for k, item in enumerate(raw):
        node = f"joints[{k}]"
        if not isinstance(item, dict):
            raise fail("each joint is an object", node)
        jname = item.get("name")
        if not isinstance(jname, str) or not jname:
            raise fail("a joint needs a 'name'", node)
        node = f"joints[{k}] ({jname})"
        if jname in seen:
            raise fail(f"duplicate joint name {jname!r}", node)
        unknown = set(item) - {
            "name",
            "parent",
            "type",
            "axis",
            "rotationOrder",
            "position",
            "tail",
            "orient",
            "linkLength",
            "limits",
        }
        if unknown:
            raise fail(f"unknown key(s) {', '.join(sorted(unknown))}", node)
        parent = item.get("parent")
        if parent is not None and parent not in seen:
            raise fail(f"parent {parent!r} is not a joint listed before it", node)
        jtype = item.get("type", "ball")
        axis = item.get("axis", "X")
        order = item.get("rotationOrder", "XYZ")
        try:
            dofs = jt.dofs_of(jtype, axis)
            if order not in S.ROTATION_ORDERS:
                raise ModelError(f"unknown rotationOrder {order!r}")
            pos = _vec(item.get("position"), 3, "position")
            tail = _vec(item["tail"], 3, "tail") if "tail" in item else None
            orient = _vec(item["orient"], 4, "orient") if "orient" in item else None
            if orient is not None and np.linalg.norm(orient) < 1e-9:
                raise ModelError("orient must not be zero")
            link = item.get("linkLength")
            if link is not None and (not isinstance(link, (int, float)) or link < 0):
                raise ModelError(f"linkLength must be a number >= 0, got {link!r}")
            limits = None
            if item.get("limits") is not None:
                lim = item["limits"]
                if not isinstance(lim, list) or len(lim) != len(dofs):
                    raise ModelError(f"a {jtype} joint needs {len(dofs)} [min, max] limit pair(s)")
                limits = [_vec(p, 2, "limits") for p in lim]
                jt.check_limits(jtype, [a for a, _ in limits], [b for _, b in limits], jname, axis)
        except ModelError as e:
            raise fail(str(e), node) from None
        spec.joints.append(
            JointSpec(
                jname,
                parent,
                pos,
                jtype,
                axis,
                order,
                limits,
                tail,
                orient,
                None if link is None else float(link),
            )
        )
        seen.add(jname)
    return spec


def load_skeleton_file(path: str | Path) -> SkeletonSpec:
    """Read an ``artbody-skeleton`` JSON file."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as e:
        raise InputError(f"cannot read it ({e.strerror})", str(p)) from None
    except UnicodeDecodeError:
        raise InputError("not a UTF-8 text file", str(p)) from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        raise InputError(
            f"not valid JSON ({e.msg})", str(p), f"line {e.lineno}:{e.colno}"
        ) from None
    return from_json(data, str(p))


def load_template(name: str) -> SkeletonSpec:
    """A built-in skeleton: ``human20`` (the paper's 20-joint human) or ``quadruped``."""
    if name not in TEMPLATES:
        raise ModelError(f"unknown template {name!r} (expected one of {', '.join(TEMPLATES)})")
    text = resources.files("usd_artbody.templates").joinpath(f"{name}.json").read_text()
    return from_json(json.loads(text), f"template {name}")


__all__ = [
    "FORMAT",
    "TEMPLATES",
    "JointSpec",
    "SkeletonSpec",
    "aim_frame",
    "from_json",
    "load_skeleton_file",
    "load_template",
]
