"""Body and Joint: thin views over the prims of an articulated body (paper section 2.2).

The stage is the document. A body is an Xform prim with ``ArtBodyRootAPI`` (the paper's
ObjRoot: position, rotation and scale of the whole body as its own xformOps); its joints are
nested Xform prims with ``ArtJointAPI`` (the paper's ObjNode). A joint has an integer id that
is unique in its body and never reused, so an **id path** (root to node, the paper's
ObjIdPath) finds a node again after it was deleted and re-created by undo.

Reads go through the composed Usd API; writes go through the Sdf API on the stage's edit
target layer (see :mod:`usd_artbody.stage.authoring`).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
from pxr import Gf, Kind, Sdf, Usd, UsdGeom, Vt

from usd_artbody.errors import JointNotFound, ModelError, StageError
from usd_artbody.kinematics.rotations import (
    quat_conj,
    quat_identity,
    quat_mul,
    quat_normalize,
    quat_rotate,
)
from usd_artbody.model import joint_types as jt
from usd_artbody.model import schema as S
from usd_artbody.stage.authoring import has_api, prepend_api_schema, prim_spec, set_attr

TRANSLATE_OP = "xformOp:translate"
ORIENT_OP = "xformOp:orient"
SCALE_OP = "xformOp:scale"
_VT = Sdf.ValueTypeNames


def quatf(q: Sequence[float] | np.ndarray) -> Gf.Quatf:
    """A Gf.Quatf from (w, x, y, z)."""
    return Gf.Quatf(float(q[0]), float(q[1]), float(q[2]), float(q[3]))


def quat_array(q: Gf.Quatf | Gf.Quatd | None) -> np.ndarray:
    """(w, x, y, z) of a Gf quaternion (identity for None)."""
    if q is None:
        return np.array([1.0, 0.0, 0.0, 0.0])
    im = q.GetImaginary()
    return np.array([q.GetReal(), im[0], im[1], im[2]], dtype=np.float64)


def _check_name(name: str) -> None:
    if not isinstance(name, str) or not Sdf.Path.IsValidIdentifier(name):
        raise ModelError(
            f"{name!r} is not a valid joint name (letters, digits and _, not starting with a digit)"
        )


class Joint:
    """A view of one joint prim. Cheap to make; holds only the prim."""

    def __init__(self, prim: Usd.Prim) -> None:
        self.prim = prim

    def __repr__(self) -> str:
        return f"Joint(#{self.id} {self.path})"

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Joint) and other.prim == self.prim

    def __hash__(self) -> int:
        return hash(self.prim.GetPath())

    def _get(self, name: str, fallback: Any = None, time: Usd.TimeCode | None = None) -> Any:
        attr = self.prim.GetAttribute(name)
        if not attr:
            return fallback
        value = attr.Get(Usd.TimeCode.Default() if time is None else time)
        return fallback if value is None else value

    @property
    def path(self) -> Sdf.Path:
        return self.prim.GetPath()

    @property
    def name(self) -> str:
        return self.prim.GetName()

    @property
    def id(self) -> int:
        return int(self._get(S.JOINT_ID, 0))

    @property
    def joint_type(self) -> str:
        return str(self._get(S.JOINT_TYPE, "ball"))

    @property
    def axis(self) -> str:
        return str(self._get(S.AXIS, "X"))

    @property
    def rotation_order(self) -> str:
        return str(self._get(S.ROTATION_ORDER, "XYZ"))

    @property
    def link_length(self) -> float:
        return float(self._get(S.LINK_LENGTH, 0.0))

    @property
    def rest_translate(self) -> np.ndarray:
        return np.array(self._get(S.REST_TRANSLATE, Gf.Vec3d(0, 0, 0)), dtype=np.float64)

    @property
    def rest_orient(self) -> np.ndarray:
        return quat_array(self._get(S.REST_ORIENT, None))

    @property
    def limits(self) -> tuple[np.ndarray, np.ndarray]:
        """Per-DOF (min, max) arrays; both empty when the joint is unlimited."""
        lo = np.array(self._get(S.LIMITS_MIN, []), dtype=np.float64)
        hi = np.array(self._get(S.LIMITS_MAX, []), dtype=np.float64)
        return lo, hi

    @property
    def dofs(self) -> tuple[jt.Dof, ...]:
        return jt.dofs_of(self.joint_type, self.axis)

    @property
    def parent(self) -> Joint | None:
        p = self.prim.GetParent()
        return Joint(p) if p and has_api(p, S.JOINT_API) else None

    @property
    def children(self) -> list[Joint]:
        return [Joint(c) for c in self.prim.GetChildren() if has_api(c, S.JOINT_API)]

    def descendants(self) -> list[Joint]:
        """Every joint below this one, breadth first."""
        out: list[Joint] = []
        level = self.children
        while level:
            out.extend(level)
            level = [c for j in level for c in j.children]
        return out

    def rest_in_body(self) -> tuple[np.ndarray, np.ndarray]:
        """The joint's rest frame in body space: ``(orient (4,), position (3,))``, the rest
        transforms composed from the top joint down."""
        chain: list[Joint] = []
        j: Joint | None = self
        while j is not None:
            chain.append(j)
            j = j.parent
        q, t = quat_identity(), np.zeros(3)
        for link in reversed(chain):
            t = t + quat_rotate(q, link.rest_translate)
            q = quat_normalize(quat_mul(q, link.rest_orient))
        return q, t

    def local_transform(
        self, time: Usd.TimeCode | float | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """The joint's local ``(orient (4,), translate (3,))`` from its xformOps at *time*."""
        t = Usd.TimeCode.Default() if time is None else Usd.TimeCode(time)
        orient = self._get(ORIENT_OP, None, t)
        translate = self._get(TRANSLATE_OP, None, t)
        q = quat_array(orient) if orient is not None else self.rest_orient
        v = np.array(translate, dtype=np.float64) if translate is not None else self.rest_translate
        return q, v

    def dof_values(self, time: Usd.TimeCode | float | None = None) -> np.ndarray:
        """Current DOF values (degrees / stage units) read back from the xformOps."""
        q, t = self.local_transform(time)
        return jt.dofs_from_local(
            self.joint_type,
            self.axis,
            self.rotation_order,
            self.rest_translate,
            self.rest_orient,
            q,
            t,
            self.limits,
        )

    def checked_values(self, values: npt.ArrayLike, limit_mode: str = "clamp") -> np.ndarray:
        """DOF values checked for count and brought within the limits (``"clamp"``) or
        refused outside them (``"raise"``)."""
        names = tuple(d.name for d in self.dofs)
        v = np.asarray(values, dtype=np.float64).reshape(-1)
        if v.size != len(names):
            raise ModelError(
                f"joint {self.name} (#{self.id}) is {self.joint_type}: it takes {len(names)} "
                f"value(s) ({' '.join(names) or 'none'}), got {v.size}"
            )
        lo, hi = self.limits
        return jt.apply_limits(v, lo, hi, limit_mode, f"joint {self.name} (#{self.id})", names)

    def set_dof_values(
        self,
        values: Sequence[float] | np.ndarray,
        time: float | None = None,
        limit_mode: str = "clamp",
        layer: Sdf.Layer | None = None,
    ) -> np.ndarray:
        """Pose the joint by DOF values; returns the values written (after clamping).

        ``limit_mode="clamp"`` clamps into the limits, ``"raise"`` raises
        :class:`~usd_artbody.errors.LimitError`; limits are never exceeded.
        """
        v = self.checked_values(values, limit_mode)
        q, t = jt.local_from_dofs(
            self.joint_type,
            self.axis,
            self.rotation_order,
            self.rest_translate,
            self.rest_orient,
            v,
        )
        write_local(layer or self.prim.GetStage().GetEditTarget().GetLayer(), self.path, q, t, time)
        return v


def write_local(
    layer: Sdf.Layer, path: Sdf.Path, q: np.ndarray, t: np.ndarray, time: float | None = None
) -> None:
    """Author a joint's local transform (translate then orient) as default or time sample."""
    set_attr(layer, path, TRANSLATE_OP, _VT.Double3, Gf.Vec3d(*map(float, t)), time)
    set_attr(layer, path, ORIENT_OP, _VT.Quatf, quatf(q), time)
    set_attr(
        layer,
        path,
        "xformOpOrder",
        _VT.TokenArray,
        Vt.TokenArray([TRANSLATE_OP, ORIENT_OP]),
        uniform=True,
    )


def author_joint(
    layer: Sdf.Layer,
    path: Sdf.Path,
    joint_id: int,
    joint_type: str,
    axis: str,
    rotation_order: str,
    limits_min: Sequence[float] | np.ndarray,
    limits_max: Sequence[float] | np.ndarray,
    link_length: float,
    rest_translate: Sequence[float] | np.ndarray,
    rest_orient: Sequence[float] | np.ndarray,
) -> None:
    """Author the specs of one joint prim at rest (no checks: callers validate)."""
    spec = prim_spec(layer, path, "Xform")
    prepend_api_schema(spec, S.JOINT_API)
    set_attr(layer, path, S.JOINT_ID, _VT.Int, int(joint_id))
    set_attr(layer, path, S.JOINT_TYPE, _VT.Token, joint_type, uniform=True)
    set_attr(layer, path, S.AXIS, _VT.Token, axis, uniform=True)
    set_attr(layer, path, S.ROTATION_ORDER, _VT.Token, rotation_order, uniform=True)
    set_attr(layer, path, S.LIMITS_MIN, _VT.FloatArray, Vt.FloatArray(list(limits_min)))
    set_attr(layer, path, S.LIMITS_MAX, _VT.FloatArray, Vt.FloatArray(list(limits_max)))
    set_attr(layer, path, S.LINK_LENGTH, _VT.Float, float(link_length))
    set_attr(layer, path, S.REST_TRANSLATE, _VT.Double3, Gf.Vec3d(*map(float, rest_translate)))
    set_attr(layer, path, S.REST_ORIENT, _VT.Quatf, quatf(rest_orient))
    write_local(layer, path, np.asarray(rest_orient), np.asarray(rest_translate))


def _rebase_local(
    layer: Sdf.Layer,
    path: Sdf.Path,
    old_q: np.ndarray,
    old_t: np.ndarray,
    new_q: np.ndarray,
    new_t: np.ndarray,
) -> None:
    """Re-express a joint's authored translate/orient (default and time samples) on a new
    rest ``(new_q, new_t)``, so its pose relative to rest is what it was on ``(old_q, old_t)``."""
    spec = layer.GetPrimAtPath(path)
    rot = quat_mul(new_q, quat_conj(old_q))

    def fix_t(v: Gf.Vec3d) -> Gf.Vec3d:
        d = quat_rotate(quat_conj(old_q), np.array(v, dtype=np.float64) - old_t)
        return Gf.Vec3d(*map(float, new_t + quat_rotate(new_q, d)))

    def fix_q(v: Gf.Quatf) -> Gf.Quatf:
        return quatf(quat_mul(rot, quat_array(v)))

    for name, fix in ((TRANSLATE_OP, fix_t), (ORIENT_OP, fix_q)):
        attr = spec.attributes.get(name)
        if attr is None:
            continue
        if attr.default is not None:
            attr.default = fix(attr.default)
        for t in layer.ListTimeSamplesForPath(attr.path):
            layer.SetTimeSample(attr.path, t, fix(layer.QueryTimeSample(attr.path, t)))


class Body:
    """A view of an articulated body: the ObjRoot prim and its tree of joints."""

    def __init__(self, prim: Usd.Prim) -> None:
        if not prim or not has_api(prim, S.BODY_ROOT_API):
            raise StageError(f"{prim.GetPath() if prim else '?'} is not an articulated body")
        self.prim = prim

    def __repr__(self) -> str:
        return f"Body({self.path})"

    # -- finding and making --------------------------------------------------------------------
    @classmethod
    def find(cls, stage: Usd.Stage, path: str | Sdf.Path | None = None) -> Body:
        """The body at *path*, else the default prim, else the first body on the stage."""
        if path is not None:
            prim = stage.GetPrimAtPath(str(path))
            if not prim:
                raise StageError(f"{stage.GetRootLayer().identifier}: no prim at {path}")
            return cls(prim)
        dp = stage.GetDefaultPrim()
        if dp and has_api(dp, S.BODY_ROOT_API):
            return cls(dp)
        for prim in stage.Traverse():
            if has_api(prim, S.BODY_ROOT_API):
                return cls(prim)
        raise StageError(
            f"{stage.GetRootLayer().identifier}: no articulated body (a prim with ArtBodyRootAPI)"
        )

    @classmethod
    def create(
        cls,
        stage: Usd.Stage,
        name: str = "Body",
        *,
        up_axis: str = "Y",
        meters_per_unit: float = 1.0,
        time_codes_per_second: float = 24.0,
    ) -> Body:
        """Author a new body prim ``/<name>`` (defaultPrim, kind component) on the edit layer."""
        from usd_artbody.stage.authoring import set_stage_metadata

        _check_name(name)
        layer = stage.GetEditTarget().GetLayer()
        path = Sdf.Path.absoluteRootPath.AppendChild(name)
        if stage.GetPrimAtPath(path):
            raise ModelError(f"a prim {path} already exists")
        with Sdf.ChangeBlock():
            spec = prim_spec(layer, path, "Xform")
            spec.SetInfo("kind", Kind.Tokens.component)
            prepend_api_schema(spec, S.BODY_ROOT_API)
            set_attr(layer, path, S.NEXT_JOINT_ID, _VT.Int, 1)
            set_attr(layer, path, S.LINK_AXIS, _VT.Token, "X", uniform=True)
            set_attr(layer, path, TRANSLATE_OP, _VT.Double3, Gf.Vec3d(0, 0, 0))
            set_attr(layer, path, ORIENT_OP, _VT.Quatf, Gf.Quatf(1, 0, 0, 0))
            set_attr(layer, path, SCALE_OP, _VT.Float3, Gf.Vec3f(1, 1, 1))
            set_attr(
                layer,
                path,
                "xformOpOrder",
                _VT.TokenArray,
                Vt.TokenArray([TRANSLATE_OP, ORIENT_OP, SCALE_OP]),
                uniform=True,
            )
        set_stage_metadata(
            stage,
            default_prim=name,
            up_axis=up_axis,
            meters_per_unit=meters_per_unit,
            time_codes_per_second=time_codes_per_second,
        )
        return cls(stage.GetPrimAtPath(path))

    # -- basics --------------------------------------------------------------------------------
    @property
    def stage(self) -> Usd.Stage:
        return self.prim.GetStage()

    @property
    def path(self) -> Sdf.Path:
        return self.prim.GetPath()

    @property
    def name(self) -> str:
        return self.prim.GetName()

    @property
    def layer(self) -> Sdf.Layer:
        """The layer edits go to (the stage's edit target)."""
        return self.stage.GetEditTarget().GetLayer()

    @property
    def next_id(self) -> int:
        attr = self.prim.GetAttribute(S.NEXT_JOINT_ID)
        value = attr.Get() if attr else None
        if value is None:
            value = max([j.id for j in self.joints()], default=0) + 1
        return int(value)

    # -- the tree ------------------------------------------------------------------------------
    def top_joints(self) -> list[Joint]:
        """Joints directly below the body prim (usually one: the central joint)."""
        return [Joint(c) for c in self.prim.GetChildren() if has_api(c, S.JOINT_API)]

    def iter_joints(self) -> Iterator[Joint]:
        """Every joint, depth first, parents before children, children in prim order."""
        stack = list(reversed(self.top_joints()))
        while stack:
            j = stack.pop()
            yield j
            stack.extend(reversed(j.children))

    def joints(self) -> list[Joint]:
        """Every joint, depth first."""
        return list(self.iter_joints())

    def by_id(self, joint_id: int) -> Joint:
        for j in self.iter_joints():
            if j.id == joint_id:
                return j
        raise JointNotFound(f"{self._where()}: no joint #{joint_id}")

    def by_name(self, name: str) -> Joint:
        found = [j for j in self.iter_joints() if j.name == name]
        if not found:
            raise JointNotFound(f"{self._where()}: no joint named {name!r}")
        if len(found) > 1:
            ids = ", ".join(f"#{j.id}" for j in found)
            raise JointNotFound(f"{self._where()}: the name {name!r} is ambiguous ({ids})")
        return found[0]

    def by_path(self, path: str | Sdf.Path) -> Joint:
        prim = self.stage.GetPrimAtPath(str(path))
        if not prim or not has_api(prim, S.JOINT_API) or not prim.GetPath().HasPrefix(self.path):
            raise JointNotFound(f"{self._where()}: no joint at {path}")
        return Joint(prim)

    def joint(self, ref: Joint | int | str) -> Joint:
        """Resolve a joint reference: a Joint, an id, ``"#id"``, a prim path or a unique name."""
        if isinstance(ref, Joint):
            return ref
        if isinstance(ref, (int, np.integer)):
            return self.by_id(int(ref))
        ref = str(ref).strip()
        if ref.startswith("#"):
            try:
                return self.by_id(int(ref[1:]))
            except ValueError:
                raise JointNotFound(f"{self._where()}: {ref!r} is not a joint id") from None
        if ref.startswith("/"):
            return self.by_path(ref)
        return self.by_name(ref)

    def id_path(self, joint: Joint | int | str) -> list[int]:
        """Ids from the top joint down to *joint*: the paper's ObjIdPath."""
        j: Joint | None = self.joint(joint)
        ids = []
        while j is not None:
            ids.append(j.id)
            j = j.parent
        return ids[::-1]

    def by_id_path(self, ids: Sequence[int]) -> Joint:
        """Follow an id path from the top joints down (each id must be a child of the last)."""
        level = self.top_joints()
        found: Joint | None = None
        for i in ids:
            found = next((j for j in level if j.id == i), None)
            if found is None:
                raise JointNotFound(f"{self._where()}: no joint at id path {list(ids)}")
            level = found.children
        if found is None:
            raise JointNotFound(f"{self._where()}: empty id path")
        return found

    def _where(self) -> str:
        return f"{self.stage.GetRootLayer().identifier} {self.path}"

    # -- editing (authoring on the edit layer) -------------------------------------------------
    def add_joint(
        self,
        parent: Joint | int | str | None,
        name: str,
        *,
        joint_type: str = "ball",
        axis: str = "X",
        rotation_order: str = "XYZ",
        rest_translate: Sequence[float] = (0.0, 0.0, 0.0),
        rest_orient: Sequence[float] = (1.0, 0.0, 0.0, 0.0),
        link_length: float = 0.0,
        limits: tuple[npt.ArrayLike, npt.ArrayLike] | None = None,
        joint_id: int | None = None,
    ) -> Joint:
        """Author a new joint under *parent* (None: directly under the body) and return it.

        The new joint gets the body's next id (never reused); it starts at rest.
        """
        _check_name(name)
        jt.dofs_of(joint_type, axis)
        if rotation_order not in S.ROTATION_ORDERS:
            raise ModelError(f"unknown rotation order {rotation_order!r}")
        if any(j.name == name for j in self.iter_joints()):
            raise ModelError(f"{self._where()}: a joint named {name!r} already exists")
        lo_in: npt.ArrayLike = [] if limits is None else limits[0]
        hi_in: npt.ArrayLike = [] if limits is None else limits[1]
        lo, hi = jt.check_limits(joint_type, lo_in, hi_in, what=name, axis=axis)
        parent_path = self.joint(parent).path if parent is not None else self.path
        path = parent_path.AppendChild(name)
        if self.stage.GetPrimAtPath(path):
            raise ModelError(f"{self._where()}: a prim {path} already exists")
        new_id = self.next_id if joint_id is None else int(joint_id)
        if not np.isfinite(link_length) or link_length < 0:
            raise ModelError(f"{name}: link length must be a number >= 0, got {link_length}")
        rt = np.asarray(rest_translate, dtype=np.float64)
        ro = np.asarray(rest_orient, dtype=np.float64)
        ro = ro / np.linalg.norm(ro)
        layer = self.layer
        with Sdf.ChangeBlock():
            author_joint(
                layer, path, new_id, joint_type, axis, rotation_order, lo, hi, link_length, rt, ro
            )
            set_attr(layer, self.path, S.NEXT_JOINT_ID, _VT.Int, max(self.next_id, new_id + 1))
        return Joint(self.stage.GetPrimAtPath(path))

    def rename_joint(self, joint: Joint | int | str, new_name: str) -> Joint:
        """Rename a joint on the edit layer; its id, subtree, pose and keys stay. Refuses an
        invalid name, a name another joint has, and a prim already at the new path."""
        j = self.joint(joint)
        if not isinstance(new_name, str) or not Sdf.Path.IsValidIdentifier(new_name):
            raise ModelError(f"{new_name!r} is not a valid joint name")
        if new_name == j.name:
            return j
        if any(o.name == new_name for o in self.iter_joints()):
            raise ModelError(f"a joint named {new_name!r} already exists")
        dst = j.path.GetParentPath().AppendChild(new_name)
        if self.stage.GetPrimAtPath(dst):
            raise ModelError(f"a prim {dst} already exists")
        self._move(j.path, dst)
        return Joint(self.stage.GetPrimAtPath(dst))

    def reparent_joint(self, joint: Joint | int | str, parent: Joint | int | str | None) -> Joint:
        """Move a joint and its subtree under *parent* (None: directly under the body),
        keeping its rest place in body space and its id: the rest transform is re-expressed
        in the new parent's frame, and its authored pose (default and time samples) with it.
        Refuses a parent that is the joint or below it (a cycle) and a prim already at the
        new path."""
        j = self.joint(joint)
        new_parent = None if parent is None else self.joint(parent)
        if new_parent is not None and (new_parent == j or new_parent.path.HasPrefix(j.path)):
            raise ModelError(
                f"{new_parent.name} (#{new_parent.id}) is {j.name} (#{j.id}) or "
                "below it: that would make a cycle"
            )
        parent_prim = self.prim if new_parent is None else new_parent.prim
        if j.prim.GetParent() == parent_prim:
            return j
        dst = parent_prim.GetPath().AppendChild(j.name)
        if self.stage.GetPrimAtPath(dst):
            raise ModelError(f"a prim {dst} already exists")
        rq, rt = j.rest_in_body()
        if new_parent is None:
            pq, pt = quat_identity(), np.zeros(3)
        else:
            pq, pt = new_parent.rest_in_body()
        new_q = quat_mul(quat_conj(pq), rq)
        new_t = quat_rotate(quat_conj(pq), rt - pt)
        old_q, old_t = j.rest_orient, j.rest_translate
        layer = self.layer
        with Sdf.ChangeBlock():
            self._move(j.path, dst)
            set_attr(layer, dst, S.REST_TRANSLATE, _VT.Double3, Gf.Vec3d(*map(float, new_t)))
            set_attr(layer, dst, S.REST_ORIENT, _VT.Quatf, quatf(new_q))
            _rebase_local(layer, dst, old_q, old_t, new_q, new_t)
        return Joint(self.stage.GetPrimAtPath(dst))

    def move_joint(self, joint: Joint | int | str, rest_translate: npt.ArrayLike) -> Joint:
        """Move a joint's rest place to *rest_translate* (in its parent's frame), its subtree
        with it; its rest orientation, id and authored pose relative to rest (default and time
        samples) are kept. The paper's editor moves a joint over the geometry this way."""
        j = self.joint(joint)
        new_t = np.asarray(rest_translate, dtype=np.float64).reshape(3)
        if not np.all(np.isfinite(new_t)):
            raise ModelError(f"{j.name} (#{j.id}): a rest place must be finite, not {new_t}")
        old_q, old_t = j.rest_orient, j.rest_translate
        layer = self.layer
        with Sdf.ChangeBlock():
            set_attr(layer, j.path, S.REST_TRANSLATE, _VT.Double3, Gf.Vec3d(*map(float, new_t)))
            _rebase_local(layer, j.path, old_q, old_t, old_q, new_t)
        return j

    def delete_joint(self, joint: Joint | int | str) -> list[int]:
        """Delete a joint and everything below it from the edit layer; returns the ids
        removed (the joint's first, then its descendants', breadth first). Ids are never
        reused: the body's next id stays. Refuses a joint not defined in the edit layer."""
        j = self.joint(joint)
        ids = [j.id] + [d.id for d in j.descendants()]
        path = j.path
        parent_spec = self.layer.GetPrimAtPath(path.GetParentPath())
        if parent_spec is None or path.name not in parent_spec.nameChildren:
            raise ModelError(f"{path} is not defined in the edit layer")
        del parent_spec.nameChildren[path.name]
        return ids

    def _move(self, src: Sdf.Path, dst: Sdf.Path) -> None:
        """Move a prim spec (and everything below it) on the edit layer."""
        layer = self.layer
        edit = Sdf.BatchNamespaceEdit()
        edit.Add(src, dst)
        if not layer.GetPrimAtPath(src) or not layer.Apply(edit):
            raise ModelError(f"cannot move {src} to {dst} in the edit layer")

    def root_transform(self, time: float | None = None) -> np.ndarray:
        """The body prim's local-to-world 4x4 matrix (column-vector convention)."""
        cache = UsdGeom.XformCache(Usd.TimeCode.Default() if time is None else time)
        return np.array(cache.GetLocalToWorldTransform(self.prim), dtype=np.float64).T
