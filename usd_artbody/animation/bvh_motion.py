"""BVH motion and bodies: a body from a BVH file (with its motion), a BVH clip retargeted onto
an existing body, and a body's motion as a BVH file object (``formats.bvh.write_bvh`` writes it).

Frames and time codes
---------------------
BVH frame ``k`` counts the motion lines from 0 (as fairmotion's ``get_pose_by_frame(k)`` and
bvhio's keyframe ``k`` do) and lands on time code ``start + k`` (``start`` defaults to 0), so
frame 100 is time code 100, the 101st motion line. ``timeCodesPerSecond`` and
``framesPerSecond`` become ``1 / Frame Time``; ``startTimeCode``/``endTimeCode`` span the clip.
Every frame becomes one linear key on every joint the clip drives (``artbody:keys:*``, baked
to one time sample per frame).

Joint frames
------------
A BVH joint's frame is parallel to the file's axes at rest; a body joint's frame has its +X
along its link (:mod:`usd_artbody.model.skeleton_spec`). With ``O_j`` the body-space rest
orientation
of joint j's frame, ``R_j`` the BVH local rotation and ``t_j`` the BVH local translation of a
frame, the body joint's local transform is::

    orient_j    = O_parent^-1 * R_j * O_j          (O_parent = identity for a root)
    translate_j = O_parent^-1 * t_j

which makes every joint's world position and ``world rotation * O_j^-1`` exactly the BVH
world transform: forward kinematics on the stage reproduces the file (to float32, as USD
stores quaternions and key values). DOF values are the Euler angles of ``restOrient^-1 *
orient`` in the joint's rotation order (the channel order reversed,
:attr:`usd_artbody.formats.bvh.BvhJoint.rotation_order`); they are not the file's numbers,
since they turn about the link frame's axes, and are unwrapped from frame to frame (no jumps
of 360 degrees). :func:`bvh_from_body` inverts the mapping: ``R_j = O_parent * orient_j *
O_j^-1``, Euler angles in each joint's rotation order, principal values (middle angle in
[-90, 90], the others in (-180, 180]), which gives back the file's numbers whenever they were
principal values themselves.

The body a BVH file makes
-------------------------
Ball joints, the roots ``free`` (and any other joint that has position channels, so its
translation is kept); joint names made valid prim names (``Tf.MakeValidIdentifier``, made
unique); rest positions the summed OFFSETs; links toward the ``End Site`` for joints with one,
else by :mod:`usd_artbody.model.link_estimation` (one child: to it; several: the chain's
continuation; a leaf: half its parent's link along the incoming direction). The stage is Y-up
(BVH's convention) with ``metersPerUnit`` 1 unless told (BVH names no unit).

Retargeting (:func:`apply_motion`)
----------------------------------
The clip's joints are matched to the body's by a name map ``{bvh name: body joint name}``;
BVH joints not in the map match a body joint of the same name (or the same valid-identifier
form). For each frame, depth first:

- a matched joint's **world orientation relative to rest** is the source's:
  ``world_j = D_s * O_j`` with ``D_s`` the BVH joint's world rotation (its rest is the
  identity), conjugated from Y-up to Z-up when the stage is Z-up. Its local rotation is found
  against the parent's *achieved* world orientation and projected onto the joint's DOFs
  (revolute and universal joints drop what they cannot turn), clamped into its limits; so a
  child's world orientation still matches the source even when its parent could not follow;
- an unmatched joint stays at rest relative to its parent (its own keys are not changed);
  matched joints other than the root keep their rest translation (position channels of
  non-root BVH joints are not transferred);
- the **root translation**: the body joint matched to a BVH root gets the root's position in
  the file's space times ``scale``, as its world (body-space) position, when its type has
  translation DOFs. ``scale`` defaults to the ratio of **hip heights**: the matched root's rest
  height above the lowest joint origin of its skeleton, along the up axis, body over file
  (``0.98 / 35.71`` for human20 from the bvhio example). When either height is (nearly) zero
  the ratio of the skeletons' overall heights (extent of the joint origins along up) is used,
  and 1 when that is zero too. Both floors are taken to be at height 0 (the BVH convention), so
  the whole position scales, horizontal components too.

The rest poses should agree (a T-posed clip on a T-posed body): what is transferred is the
rotation away from rest, so an A-posed clip on a T-posed body keeps the difference.
The clip replaces the keys of the joints it drives and sets the stage's frame rate to the
clip's; frames go to time codes ``start + k``; the time range grows to cover them.

Export (:func:`bvh_from_body`)
------------------------------
Joints in the body's depth-first order with their prim names; OFFSETs the rest offsets in
body space (the body prim's own transform is not included); channels: ``X/Y/Zposition``
first for joints with translation DOFs (free, prismatic, cylindrical), then the three
rotations in the joint's rotation order reversed; an End Site at the end of each leaf's link.
Frames: every time code from the stage's start to end time code (or the keyed range when the
stage has none), ``Frame Time = 1 / timeCodesPerSecond``; each joint's pose from its keys
(:func:`usd_artbody.animation.keys.read_keys`, which reads plain time samples as linear keys),
its default pose when it has none. A body without animation gives one frame.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pxr import Sdf, Tf, Usd, UsdGeom

from usd_artbody.animation.interpolation import JointKeys, evaluate
from usd_artbody.animation.keys import extend_time_range, read_keys, write_keys
from usd_artbody.errors import InputError, ModelError
from usd_artbody.formats.bvh import (
    POSITION_CHANNELS,
    BvhFile,
    BvhJoint,
    load_bvh,
)
from usd_artbody.formats.names import body_name
from usd_artbody.kinematics.rig import Rig
from usd_artbody.kinematics.rotations import (
    quat_about,
    quat_conj,
    quat_identity,
    quat_mul,
    quat_rotate,
    quat_to_euler,
)
from usd_artbody.model import joint_types as jt
from usd_artbody.model.body import Body, Joint
from usd_artbody.model.body_build import build_body
from usd_artbody.model.link_estimation import estimate_tails
from usd_artbody.model.skeleton_spec import JointSpec, SkeletonSpec

# -- the skeleton ------------------------------------------------------------------------------


def prim_names(bvh: BvhFile) -> list[str]:
    """Valid, unique prim names for the BVH joints (``Tf.MakeValidIdentifier``, ``_2``...)."""
    out: list[str] = []
    seen: set[str] = set()
    for j in bvh.joints:
        base = Tf.MakeValidIdentifier(j.name) or "joint"
        name, k = base, 2
        while name in seen:
            name, k = f"{base}_{k}", k + 1
        seen.add(name)
        out.append(name)
    return out


def body_name_for(path: str | os.PathLike[str]) -> str:
    """The body prim name a BVH file gets: its file stem as an identifier, case kept."""
    return body_name(path)


def bvh_skeleton_spec(
    bvh: BvhFile, name: str = "Body", meters_per_unit: float = 1.0
) -> SkeletonSpec:
    """The skeleton of a BVH file as a :class:`SkeletonSpec` (rules in the module docstring)."""
    pos = bvh.rest_positions()
    parents = bvh.parents
    tails = estimate_tails(pos, parents) if len(pos) else pos
    names = prim_names(bvh)
    size = float(np.linalg.norm(pos.max(axis=0) - pos.min(axis=0))) if len(pos) > 1 else 1.0
    spec = SkeletonSpec(name, [], "Y", float(meters_per_unit), (0.0, 0.0, 1.0))
    for i, j in enumerate(bvh.joints):
        tail = tails[i]
        if (
            j.end_site is not None
            and not bvh.children(i)
            and np.linalg.norm(j.end_site) > 1e-9 * max(size, 1e-12)
        ):
            tail = pos[i] + j.end_site
        free = j.parent < 0 or j.has_position
        spec.joints.append(
            JointSpec(
                names[i],
                None if j.parent < 0 else names[j.parent],
                tuple(pos[i].tolist()),
                "free" if free else "ball",
                rotation_order=j.rotation_order,
                tail=tuple(np.asarray(tail, dtype=np.float64).tolist()),
            )
        )
    return spec


def _rest_frames(body: Body) -> tuple[Rig, np.ndarray, np.ndarray]:
    """The body's rig and body-space rest orientations ``O`` (n, 4) and positions (n, 3), from
    the authored rest values (so conversions agree with the stage's own FK)."""
    rig = Rig.from_body(body)
    q, t = rig.rest_body_space()
    return rig, q, t


def _unwrap(values: np.ndarray, dofs: tuple[jt.Dof, ...]) -> np.ndarray:
    """Rotational DOF columns unwrapped along the frames (no 360-degree jumps)."""
    out = np.array(values, dtype=np.float64, copy=True)
    if len(out) > 1:
        for k, d in enumerate(dofs):
            if d.rotational:
                out[:, k] = np.unwrap(out[:, k], period=360.0)
    return out


def bvh_dof_values(
    bvh: BvhFile, rig: Rig, rest_orient_body: np.ndarray, order: list[int]
) -> dict[int, np.ndarray]:
    """DOF values of a body made from *bvh*, for every frame (the exact conversion of the
    module docstring).

    Parameters
    ----------
    bvh
        The file.
    rig
        The body's rig.
    rest_orient_body
        ``(n, 4)`` body-space rest orientations of the rig's joints (``O``).
    order
        ``order[i]`` is the rig index of BVH joint i.

    Returns
    -------
    dict
        ``{rig index: (F, ndof) values}``, rotational DOFs unwrapped along the frames.
    """
    lq, lt = bvh.local_transforms()
    out: dict[int, np.ndarray] = {}
    for i, j in enumerate(bvh.joints):
        r = order[i]
        o_j = rest_orient_body[r]
        o_p = rest_orient_body[order[j.parent]] if j.parent >= 0 else quat_identity()
        inv_p = np.broadcast_to(quat_conj(o_p), lq[:, i].shape)
        q_loc = quat_mul(quat_mul(inv_p, lq[:, i]), np.broadcast_to(o_j, lq[:, i].shape))
        t_loc = quat_rotate(inv_p, lt[:, i])
        vals = jt.dofs_from_local(
            rig.types[r],
            rig.axes[r],
            rig.rotation_orders[r],
            rig.rest_translate[r],
            rig.rest_orient[r],
            q_loc,
            t_loc,
        )
        out[r] = _unwrap(vals, jt.dofs_of(rig.types[r], rig.axes[r]))
    return out


def _write_clip(
    layer: Sdf.Layer, joints: list[Joint], values: list[np.ndarray], times: np.ndarray
) -> None:
    """One linear key per frame on each joint."""
    interp = ["linear"] * len(times)
    with Sdf.ChangeBlock():
        for j, v in zip(joints, values, strict=True):
            write_keys(layer, j, JointKeys(np.asarray(times, dtype=np.float64), v, interp))


def body_from_bvh(
    stage: Usd.Stage,
    path: str | os.PathLike[str],
    name: str | None = None,
    *,
    start: float = 0.0,
    meters_per_unit: float = 1.0,
) -> Body:
    """Build the body of a BVH file on *stage* (its edit layer) with the file's whole motion.

    Parameters
    ----------
    stage
        The stage to author on; its metadata (upAxis Y, metersPerUnit, time codes per second,
        start and end time codes) are set.
    path
        The BVH file.
    name
        Body prim name (default: the file stem, capitalised).
    start
        Time code of frame 0 (frame k lands on ``start + k``).
    meters_per_unit
        The stage's metersPerUnit (BVH files name no unit).

    Returns
    -------
    Body
        The new body; its joints carry one linear key per frame.
    """
    bvh = load_bvh(path)
    spec = bvh_skeleton_spec(bvh, name or body_name_for(path), meters_per_unit)
    body = build_body(stage, spec, name or spec.name)
    rig, rest_q, _ = _rest_frames(body)
    names = prim_names(bvh)
    order = [rig.names.index(n) for n in names]
    from usd_artbody.stage.authoring import set_stage_metadata

    set_stage_metadata(stage, time_codes_per_second=bvh.frame_rate)
    if bvh.frame_count == 0:
        return body
    values = bvh_dof_values(bvh, rig, rest_q, order)
    times = float(start) + np.arange(bvh.frame_count, dtype=np.float64)
    joints = [Joint(stage.GetPrimAtPath(rig.paths[r])) for r in order]
    _write_clip(body.layer, joints, [values[r] for r in order], times)
    set_stage_metadata(stage, start=float(times[0]), end=float(times[-1]))
    return body


# -- export ------------------------------------------------------------------------------------


def _export_times(body: Body, keys: list[JointKeys]) -> np.ndarray | None:
    """The time codes to export (None: no animation, one frame of the default pose)."""
    keyed = [k.times for k in keys if len(k)]
    if not keyed:
        return None
    stage = body.stage
    layer = stage.GetRootLayer()
    if layer.HasStartTimeCode() and layer.HasEndTimeCode():
        lo, hi = stage.GetStartTimeCode(), stage.GetEndTimeCode()
    else:
        all_t = np.concatenate(keyed)
        lo, hi = float(all_t.min()), float(all_t.max())
    count = int(np.floor(hi - lo + 1e-9)) + 1
    return lo + np.arange(max(count, 1), dtype=np.float64)


def bvh_from_body(body: Body, times: np.ndarray | None = None) -> BvhFile:
    """The body's joints and motion as a :class:`BvhFile` (conventions in the module
    docstring). *times*: the time codes to write (default: the stage's frame range)."""
    rig, rest_q, rest_p = _rest_frames(body)
    stage = body.stage
    joints = [Joint(stage.GetPrimAtPath(p)) for p in rig.paths]
    keys = [read_keys(j) for j in joints]
    if times is None:
        times = _export_times(body, keys)
    frames = 1 if times is None else len(times)
    bvh_joints: list[BvhJoint] = []
    columns: list[np.ndarray] = []
    has_kids = np.zeros(rig.count, dtype=bool)
    has_kids[rig.parents[rig.parents >= 0]] = True
    for i, j in enumerate(joints):
        jtype, axis, order = rig.types[i], rig.axes[i], rig.rotation_orders[i]
        if times is not None and len(keys[i]):
            vals = evaluate(keys[i], times, jtype, axis, order)
            q_loc, t_loc = jt.local_from_dofs(
                jtype, axis, order, rig.rest_translate[i], rig.rest_orient[i], vals
            )
        else:
            q0, t0 = j.local_transform()
            q_loc = np.broadcast_to(q0, (frames, 4))
            t_loc = np.broadcast_to(t0, (frames, 3))
        p = int(rig.parents[i])
        o_p = rest_q[p] if p >= 0 else quat_identity()
        off = rest_p[i] - (rest_p[p] if p >= 0 else 0.0)
        q_b = quat_mul(quat_mul(np.broadcast_to(o_p, q_loc.shape), q_loc), quat_conj(rest_q[i]))
        t_b = quat_rotate(np.broadcast_to(o_p, (frames, 4)), t_loc)
        euler = quat_to_euler(q_b, order)
        moves = any(not d.rotational for d in jt.dofs_of(jtype, axis))
        chans = (POSITION_CHANNELS if moves else ()) + tuple(f"{a}rotation" for a in order[::-1])
        cols = [t_b[:, k] for k in range(3)] if moves else []
        cols += [euler[:, "XYZ".index(a)] for a in order[::-1]]
        columns.extend(cols)
        end = None
        if not has_kids[i]:
            end = quat_rotate(rest_q[i], np.array([rig.link_lengths[i], 0.0, 0.0]))
        bvh_joints.append(BvhJoint(rig.names[i], p, off, chans, end))
    motion = np.stack(columns, axis=1) if columns else np.zeros((frames, 0))
    rate = stage.GetTimeCodesPerSecond() or 24.0
    return BvhFile(bvh_joints, 1.0 / rate, motion, str(stage.GetRootLayer().identifier))


# -- retargeting -------------------------------------------------------------------------------


def load_name_map(path: str | os.PathLike[str]) -> dict[str, str]:
    """Read a JSON name map: one object ``{"bvh joint name": "body joint name", ...}``."""
    p = Path(path)
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except OSError as e:
        raise InputError(f"cannot read it ({e.strerror})", str(p)) from None
    except UnicodeDecodeError:
        raise InputError("not a UTF-8 text file", str(p)) from None
    except json.JSONDecodeError as e:
        raise InputError(
            f"not valid JSON ({e.msg})", str(p), f"line {e.lineno}:{e.colno}"
        ) from None
    if not isinstance(data, dict) or not all(
        isinstance(k, str) and isinstance(v, str) for k, v in data.items()
    ):
        raise InputError(
            'a name map is one JSON object of strings: {"bvh joint": "body joint", ...}', str(p)
        )
    return dict(data)


@dataclass
class MotionResult:
    """What :func:`apply_motion` did.

    Attributes
    ----------
    pairs
        ``(bvh joint name, body joint name)`` of every joint the clip drives.
    frames
        Number of frames; they sit at ``times``.
    times
        Time codes of the frames.
    scale
        Root translation scale used (None when no BVH root is matched).
    clamped
        Number of DOF values clamped into the joints' limits (over all frames).
    unmatched
        BVH joints that drive no body joint.
    clamped_dofs
        Which values were clamped: ``{body joint: {DOF name: frames clamped}}``.
    """

    pairs: list[tuple[str, str]]
    frames: int
    times: np.ndarray
    scale: float | None
    clamped: int = 0
    unmatched: list[str] = field(default_factory=list)
    clamped_dofs: dict[str, dict[str, int]] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        return {
            "pairs": [list(p) for p in self.pairs],
            "frames": self.frames,
            "start": float(self.times[0]) if len(self.times) else None,
            "end": float(self.times[-1]) if len(self.times) else None,
            "scale": self.scale,
            "clamped": self.clamped,
            "unmatched": self.unmatched,
            "clampedDofs": self.clamped_dofs,
        }


def _match(
    bvh: BvhFile, body_names: list[str], name_map: dict[str, str] | None, source: str
) -> tuple[dict[int, int], list[str]]:
    """``{bvh index: rig index}`` of the matched joints, and the unmatched BVH names."""
    index = {n: i for i, n in enumerate(body_names)}
    bvh_index = {n: i for i, n in enumerate(bvh.names)}
    pairs: dict[int, int] = {}
    name_map = dict(name_map or {})
    unknown = [k for k in name_map if k not in bvh_index]
    if unknown:
        raise ModelError(
            f"motion: the name map names joint(s) {', '.join(map(repr, unknown))} that "
            f"{source} does not have"
        )
    missing = [v for v in name_map.values() if v not in index]
    if missing:
        raise ModelError(
            f"motion: the name map names body joint(s) {', '.join(map(repr, missing))} "
            "that the body does not have"
        )
    for k, v in name_map.items():
        pairs[bvh_index[k]] = index[v]
    for i, n in enumerate(bvh.names):
        if i in pairs or n in name_map:
            continue
        for cand in (n, Tf.MakeValidIdentifier(n)):
            if cand in index:
                pairs[i] = index[cand]
                break
    targets = list(pairs.values())
    dup = {body_names[t] for t in targets if targets.count(t) > 1}
    if dup:
        raise ModelError(
            f"motion: body joint(s) {', '.join(sorted(dup))} are matched by several BVH joints"
        )
    unmatched = [n for i, n in enumerate(bvh.names) if i not in pairs]
    return pairs, unmatched


def _heights(pos: np.ndarray, root: int, up: int) -> tuple[float, float]:
    """(root height above the lowest joint origin, overall height) along axis *up*."""
    h = pos[:, up]
    return float(h[root] - h.min()), float(h.max() - h.min())


def hip_height_scale(
    bvh: BvhFile, bvh_root: int, rest_p: np.ndarray, body_root: int, up: int
) -> float:
    """The default root-translation scale (rule in the module docstring)."""
    src_hip, src_all = _heights(bvh.rest_positions(), bvh_root, 1)
    dst_hip, dst_all = _heights(rest_p, body_root, up)
    if src_hip > 1e-6 * max(src_all, 1e-300) and dst_hip > 1e-6 * max(dst_all, 1e-300):
        return dst_hip / src_hip
    if src_all > 0 and dst_all > 0:
        return dst_all / src_all
    return 1.0


def apply_motion(
    target: Any,
    bvh_path: str | os.PathLike[str],
    name_map: dict[str, str] | str | os.PathLike[str] | None = None,
    *,
    start: float = 0.0,
    scale: float | None = None,
) -> MotionResult:
    """Put a BVH clip on an existing body, retargeted (rules in the module docstring).

    Parameters
    ----------
    target
        An :class:`~usd_artbody.commands.Editor` (inside a command: the specs changed are
        touched for undo), a :class:`~usd_artbody.model.body.Body`, or a stage (its body).
    bvh_path
        The BVH clip.
    name_map
        ``{bvh joint name: body joint name}``, or the path of a JSON file holding one.
    start
        Time code of the clip's frame 0.
    scale
        Root translation scale (default: the hip-height ratio).

    Returns
    -------
    MotionResult
        The joints driven, frames, scale and clamping count.
    """
    ctx = target if hasattr(target, "touch") else None
    if ctx is not None:
        body = ctx.body
    elif isinstance(target, Body):
        body = target
    else:
        body = Body.find(target)
    stage = body.stage
    layer = ctx.layer if ctx is not None else body.layer
    if scale is not None and not (np.isfinite(scale) and scale > 0):
        raise ModelError(f"motion: scale must be a number > 0, got {scale}")
    if not np.isfinite(start):
        raise ModelError("motion: start must be a finite number")
    if isinstance(name_map, (str, os.PathLike)):
        name_map = load_name_map(name_map)
    bvh = load_bvh(bvh_path)
    rig, rest_q, rest_p = _rest_frames(body)
    pairs, unmatched = _match(bvh, rig.names, name_map, str(bvh_path))
    if not pairs:
        raise ModelError(
            f"motion: no joint of {bvh_path} matches a body joint by name (give a name map)"
        )
    if bvh.frame_count == 0:
        raise ModelError(f"motion: {bvh_path} has no frames")
    z_up = UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z
    up = 2 if z_up else 1
    conv = quat_about(0, 90.0) if z_up else quat_identity()  # file's Y-up to the stage's Z-up
    src_of = {r: b for b, r in pairs.items()}
    root_pair = next(((b, r) for b, r in pairs.items() if bvh.joints[b].parent < 0), None)
    root_scale = 1.0 if scale is None else float(scale)
    if root_pair is not None and scale is None:
        root_scale = hip_height_scale(bvh, root_pair[0], rest_p, root_pair[1], up)
    wq_s, wp_s = bvh.world_transforms()
    f = bvh.frame_count
    conv_f = np.broadcast_to(conv, (f, 4))
    conv_inv = quat_conj(conv_f)
    ach_q = np.empty((f, rig.count, 4))
    ach_p = np.empty((f, rig.count, 3))
    driven: list[int] = []
    values: list[np.ndarray] = []
    clamped = 0
    clamped_dofs: dict[str, dict[str, int]] = {}
    for i in range(rig.count):
        p = int(rig.parents[i])
        pq = ach_q[:, p] if p >= 0 else quat_identity((f,))
        pp = ach_p[:, p] if p >= 0 else np.zeros((f, 3))
        jtype, axis, order = rig.types[i], rig.axes[i], rig.rotation_orders[i]
        t_rest = np.broadcast_to(rig.rest_translate[i], (f, 3))
        if i not in src_of or jt.dof_count(jtype) == 0:
            lq, lt = np.broadcast_to(rig.rest_orient[i], (f, 4)), t_rest
        else:
            b = src_of[i]
            delta = quat_mul(quat_mul(conv_f, wq_s[:, b]), conv_inv)
            want = quat_mul(delta, np.broadcast_to(rest_q[i], (f, 4)))
            q_loc = quat_mul(quat_conj(pq), want)
            t_loc = t_rest
            if root_pair is not None and b == root_pair[0]:
                world_p = root_scale * quat_rotate(conv_f, wp_s[:, b])
                t_loc = quat_rotate(quat_conj(pq), world_p - pp)
            vals = jt.dofs_from_local(
                jtype, axis, order, rig.rest_translate[i], rig.rest_orient[i], q_loc, t_loc
            )
            lo, hi = rig.limits_min[i], rig.limits_max[i]
            if lo.size:
                kept = np.clip(vals, lo, hi)
                over = (np.abs(kept - vals) > 1e-9).sum(axis=0)
                clamped += int(over.sum())
                names = [d.name for d in jt.dofs_of(jtype, axis)]
                per = {names[k]: int(n) for k, n in enumerate(over) if n}
                if per:
                    clamped_dofs[rig.names[i]] = per
                vals = kept
            else:
                vals = _unwrap(vals, jt.dofs_of(jtype, axis))
            lq, lt = jt.local_from_dofs(
                jtype, axis, order, rig.rest_translate[i], rig.rest_orient[i], vals
            )
            driven.append(i)
            values.append(vals)
        ach_q[:, i] = quat_mul(pq, lq)
        ach_p[:, i] = pp + quat_rotate(pq, lt)
    times = float(start) + np.arange(f, dtype=np.float64)
    joints = [Joint(stage.GetPrimAtPath(rig.paths[i])) for i in driven]
    if ctx is not None:
        for j in joints:
            ctx.touch(j.path)
        ctx.touch(Sdf.Path.absoluteRootPath)
    _write_clip(layer, joints, values, times)
    stage.SetTimeCodesPerSecond(bvh.frame_rate)
    stage.SetFramesPerSecond(bvh.frame_rate)
    extend_time_range(stage, times)
    return MotionResult(
        [(bvh.names[src_of[i]], rig.names[i]) for i in driven],
        f,
        times,
        None if root_pair is None else root_scale,
        clamped,
        unmatched,
        clamped_dofs,
    )


__all__ = [
    "MotionResult",
    "apply_motion",
    "body_from_bvh",
    "body_name_for",
    "bvh_dof_values",
    "bvh_from_body",
    "bvh_skeleton_spec",
    "hip_height_scale",
    "load_name_map",
    "prim_names",
]
