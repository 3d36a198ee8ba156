"""Commands that build and edit the joint tree and pose it (the paper's modelling module).

Every command names joints by reference (unique name, prim path or ``#id``), resolves them
when it runs, touches the specs it changes (for the journal) and writes through Sdf.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
from pxr import Gf, Sdf, UsdGeom, Vt

from usd_artbody.animation.keys import read_keys, write_keys
from usd_artbody.commands.registry import Param, Result, command
from usd_artbody.errors import CommandError, JointNotFound, ModelError, StageError
from usd_artbody.formats.table import describe, formats
from usd_artbody.kinematics.rotations import euler_to_quat
from usd_artbody.model import joint_types as jt
from usd_artbody.model import schema as S
from usd_artbody.model.body import ORIENT_OP, SCALE_OP, TRANSLATE_OP, Body, Joint, quatf
from usd_artbody.model.body_build import build_body
from usd_artbody.model.skeleton_spec import TEMPLATES, load_template
from usd_artbody.stage.authoring import clear_time_samples, set_attr

_VT = Sdf.ValueTypeNames
_SKELETON_FORMATS = describe("skeleton")
_UNSTATED = ", ".join(f.label for f in formats("skeleton") if not f.states_units)
UNSTATED_UP = "Y"
"""The up axis assumed for a skeleton file that states none (BVH's and Inventor's own habit)."""
UNSTATED_MPU = 1.0
"""The metersPerUnit assumed for a skeleton file that states none."""
SIZE_LIMITS = (0.01, 50.0)
"""A skeleton smaller or larger than this (metres) gets a warning naming the file."""


class UnitsWarning(UserWarning):
    """A skeleton file's figure is absurdly small or large in metres (wrong units)."""


_JOINT = Param(
    "joint",
    "joint",
    "the joint: a unique name, a prim path or #ID",
    positional=True,
    required=True,
    metavar="JOINT",
)


def _world(prim) -> np.ndarray:
    """Local-to-world matrix (column convention) of a prim at the default time."""
    return np.array(UsdGeom.XformCache().GetLocalToWorldTransform(prim), dtype=np.float64).T


def _body(ctx) -> Body:
    return ctx.body


def _limits_arrays(limits: Any) -> tuple[list[float], list[float]]:
    pairs = [tuple(p) for p in limits]
    return [float(a) for a, _ in pairs], [float(b) for _, b in pairs]


# -- new body ---------------------------------------------------------------------------------
@command(
    "new-body",
    "create the articulated body on the stage, from a template or a skeleton file",
    [
        Param("template", "choice", "built-in skeleton", choices=TEMPLATES),
        Param(
            "from_file",
            "path",
            f"a skeleton file ({_SKELETON_FORMATS}; a BVH brings its motion, a USD stage its "
            "body or UsdSkel Skeleton)",
            metavar="SKELETON_FILE",
            option="--from",
            aliases=("--from-file",),
        ),
        Param("name", "name", "body prim name (default: the skeleton's)"),
        Param(
            "up_axis",
            "choice",
            f"the up axis of a skeleton file that states none ({_UNSTATED}; default {UNSTATED_UP})",
            choices=("Y", "Z"),
        ),
        Param(
            "meters_per_unit",
            "float",
            f"the unit of a skeleton file that states none ({_UNSTATED}; default "
            f"{UNSTATED_MPU:g}, metres)",
        ),
        Param(
            "allow_outside",
            "bool",
            "let the skeleton file's USD arcs and Inventor File nodes reach outside its folder",
        ),
    ],
    group="Joints",
    description="create the articulated body on the stage, from a template or a skeleton file "
    "(default: the template human20). On a stage whose body has no joints yet (the one "
    "'import' made) the skeleton goes into that body, scaled and turned into the stage's "
    "units and up axis",
)
def new_body(
    ctx,
    template: str | None,
    from_file: str | None,
    name: str | None,
    allow_outside: bool = False,
    up_axis: str | None = None,
    meters_per_unit: float | None = None,
) -> Result:
    if template and from_file:
        raise CommandError("new-body: give --template or --from, not both")
    from usd_artbody.formats.skeleton_sources import USD_EXT, body_on_stage, skeleton_spec_of

    units = _unit_choice(from_file, up_axis, meters_per_unit)
    waiting = _jointless_body(ctx)
    if waiting is not None:
        return _joints_into(ctx, waiting, template, from_file, name, bool(allow_outside), units)

    usd = from_file is not None and Path(from_file).suffix.lower() in USD_EXT
    spec = (
        None
        if usd
        else (
            _labelled(skeleton_spec_of(from_file, bool(allow_outside)), units)
            if from_file
            else load_template(template or "human20")
        )
    )
    ctx.touch(Sdf.Path.absoluteRootPath)
    if spec is None:  # a body stage (its body is copied) or a UsdSkel stage (imported)
        assert from_file is not None  # a template always gives a spec
        src_name = body_name_of(from_file, bool(allow_outside))
        ctx.touch(Sdf.Path.absoluteRootPath.AppendChild(src_name), deep=True)
        body = body_on_stage(ctx.stage, from_file, allow_outside=bool(allow_outside))
        n = len(body.joints())
        notes = _defaulted_metadata(from_file, bool(allow_outside))
    else:
        ctx.touch(Sdf.Path.absoluteRootPath.AppendChild(name or spec.name), deep=True)
        if from_file and from_file.lower().endswith(".bvh"):  # the body with its motion
            body = body_on_stage(ctx.stage, from_file, name, bool(allow_outside))
            if units is not None:  # the file's numbers as they are, labelled as the user says
                from usd_artbody.stage.authoring import set_stage_metadata

                set_stage_metadata(ctx.stage, up_axis=units[0], meters_per_unit=units[1])
        else:
            body = build_body(ctx.stage, spec, name)
        n = len(spec.joints)
        notes = _units_note(from_file, spec, units)
    return Result(
        f"created body {body.path} with {n} joints{notes}",
        {"body": str(body.path), "joints": n},
    )


def _unit_choice(
    from_file: str | None, up_axis: str | None, meters_per_unit: float | None
) -> tuple[str, float] | None:
    """The up axis and unit to read *from_file* in: None for a format that states its own
    (``--up-axis`` / ``--meters-per-unit`` are refused for it) or no file; else the options,
    defaulted to :data:`UNSTATED_UP` and :data:`UNSTATED_MPU`."""
    from usd_artbody.formats.table import by_extension

    fmt = by_extension(Path(from_file).suffix) if from_file else None
    if fmt is None or fmt.states_units:
        if up_axis or meters_per_unit:
            what = f"{from_file}: {fmt.label}" if fmt and from_file else "new-body: a template"
            raise CommandError(
                f"{what} states its own up axis and unit; --up-axis and "
                f"--meters-per-unit are for files that state none ({_UNSTATED})"
            )
        return None
    if meters_per_unit is not None and not meters_per_unit > 0:
        raise CommandError("new-body: --meters-per-unit must be positive")
    return (up_axis or UNSTATED_UP, float(meters_per_unit or UNSTATED_MPU))


def _labelled(spec, units: tuple[str, float] | None):
    """*spec* (read from a file that states no units) taken in *units*: its numbers as they
    are, its up axis and metersPerUnit as the user (or the default) says."""
    if spec is None or units is None:
        return spec
    import dataclasses

    return dataclasses.replace(spec, up_axis=units[0], meters_per_unit=units[1])


def _units_note(from_file: str | None, spec, units: tuple[str, float] | None) -> str:
    """What the message says about a skeleton file's units: what was assumed for a file that
    states none, and a warning (also :class:`UnitsWarning`) when the figure is absurdly small
    or large in metres."""
    if not from_file or spec is None:
        return ""
    note = ""
    if units is not None:
        label = Path(from_file).suffix.lower()
        note = f" ({label} states no units: read as {units[0]} up, {units[1]:g} m/unit)"
    size = _figure_size(spec)
    lo, hi = SIZE_LIMITS
    if size > 0 and not lo <= size <= hi:
        hint = (
            "set --meters-per-unit"
            if units is not None
            else "the format states metres: was it written in other units?"
        )
        msg = f"{from_file}: the skeleton is {size:.3g} m across ({hint})"
        warnings.warn(msg, UnitsWarning, stacklevel=3)
        note += f"; warning: {msg}"
    return note


def _figure_size(spec) -> float:
    """The largest extent of a skeleton's joint positions and tails, in metres."""
    pts = [j.position for j in spec.joints] + [j.tail for j in spec.joints if j.tail]
    if not pts:
        return 0.0
    arr = np.asarray(pts, dtype=np.float64)
    return float(np.ptp(arr, axis=0).max() * spec.meters_per_unit)


def _defaulted_metadata(from_file: str, allow_outside: bool) -> str:
    """What the message says when a copied body stage stated no upAxis or metersPerUnit
    (the copy states USD's defaults: every stage written carries both)."""
    from usd_artbody.formats.skeleton_sources import unstated_metadata
    from usd_artbody.formats.usd.assets import open_stage

    missing = unstated_metadata(open_stage(from_file, allow_outside=allow_outside))
    if not missing:
        return ""
    said = ", ".join(
        f"{k} {v:g}" if isinstance(v, float) else f"{k} {v}" for k, v in missing.items()
    )
    return f" ({Path(from_file).name} states no {' or '.join(missing)}: {said} assumed)"


def _jointless_body(ctx) -> Body | None:
    """The stage's body when it has no joints yet (``import`` made it), else None."""
    try:
        body = ctx.body
    except StageError:
        return None
    return None if body.top_joints() else body


def _joints_into(ctx, body: Body, template, from_file, name, allow_outside, units=None) -> Result:
    """new-body on a stage whose body has no joints yet (the geometry came first): the
    skeleton goes into that body, in the stage's units and up axis."""
    from usd_artbody.formats.skeleton_sources import skeleton_spec_of
    from usd_artbody.formats.usd.assets import open_stage
    from usd_artbody.model.body_build import author_skeleton, spec_from_body

    if name and name != body.name:
        raise CommandError(
            f"new-body: the stage's body {body.path} has no joints yet, so the skeleton goes "
            f"into it; --name {name} cannot rename it"
        )
    spec = _labelled(skeleton_spec_of(from_file, allow_outside), units) if from_file else None
    assumed = _units_note(from_file, spec, units) if spec is not None else ""
    if from_file and spec is None:  # a body stage: its joints
        spec = spec_from_body(Body.find(open_stage(from_file, allow_outside=allow_outside)))
    if spec is None:
        spec = load_template(template or "human20")
    up = "Z" if UsdGeom.GetStageUpAxis(ctx.stage) == UsdGeom.Tokens.z else "Y"
    mpu = float(UsdGeom.GetStageMetersPerUnit(ctx.stage))
    scale = spec.meters_per_unit / mpu
    turned = spec.up_axis != up
    spec = spec.converted(up, mpu)
    ctx.touch(body.path)
    for j in spec.joints:
        if j.parent is None:
            path = body.path.AppendChild(j.name)
            if ctx.stage.GetPrimAtPath(path):
                raise CommandError(f"new-body: {path} already exists (joint {j.name!r})")
            ctx.touch(path, deep=True)
    author_skeleton(body, spec)
    notes = []
    if scale != 1:
        notes.append(f"scaled by {scale:g} into the stage's {mpu:g} m/unit")
    if turned:
        notes.append(f"turned {spec.up_axis} up")
    if from_file and from_file.lower().endswith(".bvh"):
        notes.append("the skeleton only: 'motion FILE.bvh' puts its motion on")
    n = len(spec.joints)
    return Result(
        f"created {n} joints in body {body.path}"
        + (f" ({'; '.join(notes)})" if notes else "")
        + assumed,
        {"body": str(body.path), "joints": n},
    )


def body_name_of(path: str, allow_outside: bool = False) -> str:
    """Name of the body prim in a body stage."""
    from usd_artbody.formats.usd.assets import open_stage
    from usd_artbody.stage.usdskel import find_skeleton

    stage = open_stage(path, allow_outside=allow_outside)
    try:
        return Body.find(stage).name
    except StageError:
        return find_skeleton(stage).GetPrim().GetParent().GetName() or "Body"


# -- add / delete / rename / reparent ---------------------------------------------------------
@command(
    "add-joint",
    "add a joint under a parent joint",
    [
        Param("parent", "joint", "parent joint (omit: directly under the body)", metavar="JOINT"),
        Param("name", "name", "name of the new joint", required=True),
        Param("type", "choice", "joint type", default="ball", choices=jt.JOINT_TYPES),
        Param("axis", "choice", "axis of 1- and 2-axis joints", default="X", choices=S.AXES),
        Param(
            "rotation_order",
            "choice",
            "rotation order of ball/free joints",
            default="XYZ",
            choices=S.ROTATION_ORDERS,
        ),
        Param("at", "vec3", "place the joint at this world position"),
        Param(
            "offset",
            "vec3",
            "place it at this offset in the parent's frame (default: the end of the parent's link)",
        ),
        Param("limits", "limits", "limits per DOF, MIN:MAX each (degrees / stage units)"),
        Param("link_length", "float", "link length along the joint's +X", default=0.0),
    ],
)
def add_joint(ctx, parent, name, type, axis, rotation_order, at, offset, limits, link_length):
    body = _body(ctx)
    if at is not None and offset is not None:
        raise CommandError("add-joint: give --at or --offset, not both")
    pj = body.joint(parent) if parent is not None else None
    parent_prim = pj.prim if pj is not None else body.prim
    if at is not None:
        inv = np.linalg.inv(_world(parent_prim))
        rest_t = (inv @ np.array([*at, 1.0]))[:3]
    elif offset is not None:
        rest_t = np.asarray(offset, dtype=np.float64)
    else:
        rest_t = np.array([pj.link_length if pj is not None else 0.0, 0.0, 0.0])
    lim = _limits_arrays(limits) if limits else None
    path = parent_prim.GetPath().AppendChild(str(name))
    ctx.touch(parent_prim.GetPath())
    ctx.touch(path, deep=True)
    if parent_prim != body.prim:
        ctx.touch(body.path)
    j = body.add_joint(
        pj,
        name,
        joint_type=type,
        axis=axis,
        rotation_order=rotation_order,
        rest_translate=rest_t,
        link_length=float(link_length),
        limits=lim,
    )
    return Result(f"added joint #{j.id} {j.path}", {"id": j.id, "path": str(j.path)})


@command("delete", "delete a joint and everything below it", [_JOINT])
def delete(ctx, joint) -> Result:
    body = _body(ctx)
    j = body.joint(joint)
    path = j.path
    ctx.touch(path.GetParentPath())
    ctx.touch(path, deep=True)
    with _refusal("delete"):
        ids = body.delete_joint(j)
    return Result(f"deleted {path} (ids {', '.join(f'#{i}' for i in ids)})", {"ids": ids})


@command(
    "rename",
    "rename a joint (its id stays)",
    [
        _JOINT,
        Param(
            "new_name", "name", "the new name", positional=True, required=True, metavar="NEWNAME"
        ),
    ],
)
def rename(ctx, joint, new_name) -> Result:
    body = _body(ctx)
    j = body.joint(joint)
    if new_name == j.name:
        return Result(f"{j.path} is already called {new_name}")
    src, jid = j.path, j.id
    ctx.touch(src.GetParentPath())
    ctx.touch(src, deep=True)
    if Sdf.Path.IsValidIdentifier(str(new_name)):
        ctx.touch(src.GetParentPath().AppendChild(str(new_name)), deep=True)
    with _refusal("rename"):
        dst = body.rename_joint(j, str(new_name)).path
    return Result(f"renamed #{jid} {src} -> {dst}", {"id": jid, "path": str(dst)})


@command(
    "reparent",
    "move a joint (and its subtree) under another parent, keeping its rest place in the world",
    [
        _JOINT,
        Param(
            "parent",
            "joint",
            "the new parent joint, or / for the body itself",
            positional=True,
            required=True,
            metavar="PARENT",
        ),
    ],
)
def reparent(ctx, joint, parent) -> Result:
    body = _body(ctx)
    j = body.joint(joint)
    new_parent = None if str(parent) in ("/", str(body.path)) else body.joint(parent)
    new_parent_prim = body.prim if new_parent is None else new_parent.prim
    if j.prim.GetParent() == new_parent_prim:
        return Result(f"{j.path} is already under {new_parent_prim.GetPath()}")
    src, jid = j.path, j.id
    ctx.touch(src.GetParentPath())
    ctx.touch(new_parent_prim.GetPath())
    ctx.touch(src, deep=True)
    ctx.touch(new_parent_prim.GetPath().AppendChild(j.name), deep=True)
    with _refusal("reparent"):
        dst = body.reparent_joint(j, new_parent).path
    return Result(f"moved #{jid} {src} -> {dst}", {"id": jid, "path": str(dst)})


@command(
    "move",
    "move a joint (and its subtree) to another place, keeping its type, limits, pose and id",
    [
        _JOINT,
        Param("at", "vec3", "put the joint at this world position (its parent as posed now)"),
        Param("offset", "vec3", "put it at this offset in its parent's frame"),
    ],
)
def move(ctx, joint, at, offset) -> Result:
    body = _body(ctx)
    j = body.joint(joint)
    if (at is None) == (offset is None):
        raise CommandError("move: give --at X Y Z or --offset X Y Z")
    parent_prim = j.prim.GetParent()
    if at is not None:
        inv = np.linalg.inv(_world(parent_prim))
        rest_t = (inv @ np.array([*at, 1.0]))[:3]
    else:
        rest_t = np.asarray(offset, dtype=np.float64)
    ctx.touch(j.path)
    with _refusal("move"):
        body.move_joint(j, rest_t)
    return Result(
        f"moved #{j.id} {j.path} to {' '.join(f'{v:g}' for v in rest_t)} in its parent's frame",
        {"id": j.id, "path": str(j.path), "restTranslate": [float(v) for v in rest_t]},
    )


@contextmanager
def _refusal(command_name: str) -> Iterator[None]:
    """Translate the model's refusal of an edit into this command's error, its message
    prefixed by the command's name (``rename: a joint named 'x' already exists``)."""
    try:
        yield
    except JointNotFound:
        raise
    except ModelError as exc:
        raise CommandError(f"{command_name}: {exc}") from exc


# -- set properties ---------------------------------------------------------------------------
@command(
    "set",
    "change a joint's type, axis, rotation order, limits or link length",
    [
        _JOINT,
        Param("type", "choice", "joint type (resets the joint's pose)", choices=jt.JOINT_TYPES),
        Param("axis", "choice", "axis of 1- and 2-axis joints (resets the pose)", choices=S.AXES),
        Param(
            "rotation_order",
            "choice",
            "rotation order of ball/free joints (resets the pose)",
            choices=S.ROTATION_ORDERS,
        ),
        Param("limits", "limits", "limits per DOF, MIN:MAX each (degrees / stage units)"),
        Param("no_limits", "bool", "remove the joint's limits"),
        Param("link_length", "float", "link length along the joint's +X"),
    ],
)
def set_joint(ctx, joint, type, axis, rotation_order, limits, no_limits, link_length) -> Result:
    body = _body(ctx)
    j = body.joint(joint)
    if limits and no_limits:
        raise CommandError("set: give --limits or --no-limits, not both")
    new_type = type or j.joint_type
    new_axis = axis or j.axis
    new_order = rotation_order or j.rotation_order
    jt.dofs_of(new_type, new_axis)
    reset = (new_type, new_axis, new_order) != (j.joint_type, j.axis, j.rotation_order)
    lo, hi = j.limits
    if no_limits or (reset and jt.dof_count(new_type) != jt.dof_count(j.joint_type)):
        lo, hi = np.zeros(0), np.zeros(0)
    if limits:
        lo, hi = (np.array(a) for a in _limits_arrays(limits))
    lo, hi = jt.check_limits(new_type, lo, hi, f"set {j.name}", new_axis)
    if link_length is not None and (not np.isfinite(link_length) or link_length < 0):
        raise CommandError(f"set: link length must be a number >= 0, got {link_length}")
    ctx.touch(j.path)
    layer = ctx.layer
    path = j.path
    changed = []
    clamped = 0
    with Sdf.ChangeBlock():
        if type:
            set_attr(layer, path, S.JOINT_TYPE, _VT.Token, new_type, uniform=True)
        if axis:
            set_attr(layer, path, S.AXIS, _VT.Token, new_axis, uniform=True)
        if rotation_order:
            set_attr(layer, path, S.ROTATION_ORDER, _VT.Token, new_order, uniform=True)
        set_attr(layer, path, S.LIMITS_MIN, _VT.FloatArray, Vt.FloatArray(list(lo)))
        set_attr(layer, path, S.LIMITS_MAX, _VT.FloatArray, Vt.FloatArray(list(hi)))
        if link_length is not None:
            set_attr(layer, path, S.LINK_LENGTH, _VT.Float, float(link_length))
            changed.append("link length")
    if reset:
        _reset_pose(ctx, j)
        changed.append("type/axis (pose reset to rest)")
    elif limits:
        clamped = _clamp_authored_pose(ctx, body.joint(path.pathString))
    if limits or no_limits:
        changed.append("limits")
    msg = f"set {', '.join(changed) or 'nothing'} on #{j.id} {j.name}"
    if clamped:
        msg += f"; {clamped} pose value(s) clamped into the new limits"
    return Result(msg, {"id": j.id, "clamped": clamped})


def _reset_pose(ctx, j: Joint) -> None:
    layer = ctx.layer
    with Sdf.ChangeBlock():
        for op in (TRANSLATE_OP, ORIENT_OP):
            clear_time_samples(layer, j.path.AppendProperty(op))
    from usd_artbody.model.body import write_local

    write_local(layer, j.path, j.rest_orient, j.rest_translate)


def _clamp_authored_pose(ctx, j: Joint) -> int:
    """Clamp the joint's authored pose (default and every time sample) into its limits."""
    lo, hi = j.limits
    if lo.size == 0:
        return 0
    layer = ctx.layer
    count = 0
    keys = read_keys(j)
    if len(keys) and keys.values.shape[1] == lo.size:
        clipped = np.clip(keys.values, lo, hi)
        n = int(np.sum(np.abs(clipped - keys.values) > 1e-6))
        if n:
            # The keys first: the curve is re-baked from them, so a later key cannot bring
            # the old values back.
            count += n
            keys.values = clipped
            write_keys(layer, j, keys)
    spec = layer.GetPrimAtPath(j.path)
    times: set[float] = set()
    for op in (TRANSLATE_OP, ORIENT_OP):
        a = spec.attributes.get(op) if spec else None
        if a is not None:
            times.update(layer.ListTimeSamplesForPath(a.path))
    for t in [None, *sorted(times)]:
        v = j.dof_values(t)
        c = np.clip(v, lo, hi)
        n = int(np.sum(np.abs(c - v) > 1e-6))
        if n:
            count += n
            j.set_dof_values(c, t, layer=layer)
    return count


@command(
    "set-root",
    "set the whole body's position, rotation and scale (the paper's ObjRoot)",
    [
        Param("translate", "vec3", "position of the body"),
        Param("rotate", "vec3", "rotation, degrees about X, Y, Z (applied in that order)"),
        Param("scale", "floats", "uniform scale, or X Y Z scale", metavar="S"),
    ],
)
def set_root(ctx, translate, rotate, scale) -> Result:
    body = _body(ctx)
    if scale is not None and len(scale) not in (0, 1, 3):
        raise CommandError("set-root: --scale takes one value or three")
    if scale and any(not np.isfinite(s) or s == 0 for s in scale):
        raise CommandError("set-root: scale must be finite and non-zero")
    for v in (translate, rotate):
        if v is not None and not np.all(np.isfinite(v)):
            raise CommandError("set-root: values must be finite")
    ctx.touch(body.path)
    layer = ctx.layer
    with Sdf.ChangeBlock():
        if translate is not None:
            set_attr(layer, body.path, TRANSLATE_OP, _VT.Double3, Gf.Vec3d(*map(float, translate)))
        if rotate is not None:
            set_attr(layer, body.path, ORIENT_OP, _VT.Quatf, quatf(euler_to_quat(rotate, "XYZ")))
        if scale:
            s = [scale[0]] * 3 if len(scale) == 1 else scale
            set_attr(layer, body.path, SCALE_OP, _VT.Float3, Gf.Vec3f(*map(float, s)))
        set_attr(
            layer,
            body.path,
            "xformOpOrder",
            _VT.TokenArray,
            Vt.TokenArray([TRANSLATE_OP, ORIENT_OP, SCALE_OP]),
            uniform=True,
        )
    return Result(f"set the root transform of {body.path}")


# -- pose -------------------------------------------------------------------------------------
@command(
    "pose",
    "pose a joint: one value per DOF (degrees / stage units), clamped to its limits",
    [
        _JOINT,
        Param(
            "values",
            "floats",
            "one value per DOF, in DOF order",
            positional=True,
            required=True,
            metavar="VALUE",
        ),
        Param("time", "float", "time code to key (default: the default value)", metavar="T"),
        Param("strict", "bool", "fail instead of clamping values outside the limits"),
    ],
    group="Pose",
)
def pose(ctx, joint, values, time, strict) -> Result:
    body = _body(ctx)
    j = body.joint(joint)
    want = np.asarray(values, dtype=np.float64)
    if time is not None:  # a pose at a time is a (linear) key
        from usd_artbody.commands.animation_commands import key_joint

        got = key_joint(ctx, j, float(time), want, "linear", bool(strict))
    else:
        ctx.touch(j.path)
        got = j.set_dof_values(want, None, "raise" if strict else "clamp", layer=ctx.layer)
    names = [d.name for d in j.dofs]
    text = " ".join(f"{n}={v:g}" for n, v in zip(names, got, strict=True))
    msg = f"posed #{j.id} {j.name}: {text}" + ("" if time is None else f" at time {time:g}")
    if want.size == got.size and np.any(np.abs(want - got) > 1e-9):
        msg += " (clamped to limits)"
    return Result(msg, {"id": j.id, "values": got.tolist()})
