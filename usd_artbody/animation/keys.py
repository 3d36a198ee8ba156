"""Keys on the stage: each joint's keyframes live in ``artbody:keys:*`` attributes (times, DOF
values, interpolation per span) and are baked into time samples of ``xformOp:translate`` and
``xformOp:orient``: sparse (the keys only) on spans USD's own interpolation reproduces, every
frame on the others (held, cubic, rotations of 180 degrees or more between keys). Reading keys
back gives the same curves; a joint animated by plain time samples (no key attributes, e.g.
from another tool) reads as linear keys at its samples.

Writing goes through Sdf in one change block, values converted in bulk (``Vt`` arrays from
numpy) and set with ``Sdf.Layer.SetTimeSample``. Reading many samples
(:func:`attribute_samples`, :func:`read_samples`) takes the resolved spec's whole
time-sample map in one ``Sdf.AttributeSpec.GetInfo("timeSamples")`` call when no layer
offset changes its times, else asks ``Usd.Attribute.Get`` per time. Measured per sample
(2,000 samples of one attribute, 2-core machine under load, 2026-12-17): ``GetInfo`` 0.19 us
(0.23 with the ``Vt`` array made from it), ``Usd.Attribute.GetTimeSamples`` alone 0.23 us,
``Sdf.Layer.QueryTimeSample`` per time 0.43 us, ``Usd.AttributeQuery.Get`` 1.1 us,
``Usd.Attribute.Get`` 1.2-6.9 us.
"""

from __future__ import annotations

import collections
import contextlib
import gc
import itertools
import math
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np
from pxr import Sdf, Tf, Usd, Vt

from usd_artbody.animation.interpolation import JointKeys, evaluate, usd_reproduces
from usd_artbody.kinematics.rig import Rig
from usd_artbody.model import joint_types as jt
from usd_artbody.model import schema as S
from usd_artbody.model.body import ORIENT_OP, TRANSLATE_OP, Body, Joint, write_local
from usd_artbody.stage.authoring import clear_time_samples, set_attr

_VT = Sdf.ValueTypeNames


def read_keys(joint: Joint) -> JointKeys:
    """The joint's keys (see the module docstring)."""
    prim = joint.prim
    n = jt.dof_count(joint.joint_type)
    times_attr = prim.GetAttribute(S.KEY_TIMES)
    times = times_attr.Get() if times_attr else None
    if times is not None and len(times):
        vals = np.asarray(prim.GetAttribute(S.KEY_VALUES).Get(), dtype=np.float64)
        interp = list(prim.GetAttribute(S.KEY_INTERPOLATION).Get() or [])
        k = len(times)
        if vals.size != k * n or len(interp) != k:
            from usd_artbody.errors import StageError

            raise StageError(
                f"{prim.GetPath()}: artbody:keys:* disagree ({k} times, {vals.size} values for "
                f"{n} DOFs, {len(interp)} interpolations)"
            )
        return JointKeys(np.asarray(times, dtype=np.float64), vals.reshape(k, n), interp)
    samples: set[float] = set()
    for op in (TRANSLATE_OP, ORIENT_OP):
        a = prim.GetAttribute(op)
        if a:
            samples.update(a.GetTimeSamples())
    if not samples:
        return JointKeys(np.zeros(0), np.zeros((0, n)), [])
    ts = np.array(sorted(samples))
    vals = np.array([joint.dof_values(t) for t in ts]).reshape(len(ts), n)
    return JointKeys(ts, vals, ["linear"] * len(ts))


_VT_ARRAYS = {
    "quatf": Vt.QuatfArray,
    "quatd": Vt.QuatdArray,
    "quath": Vt.QuathArray,
    "double3": Vt.Vec3dArray,
    "float3": Vt.Vec3fArray,
    "half3": Vt.Vec3hArray,
}


def _xyzw(values: Sequence[Any], quaternion: bool) -> np.ndarray:
    """Gf quaternions as (x, y, z, w) rows, or Gf vectors as rows, float64."""
    if quaternion:
        return np.array([[*v.GetImaginary(), v.GetReal()] for v in values], dtype=np.float64)
    return np.array([list(v) for v in values], dtype=np.float64)


def attribute_samples(attr: Usd.Attribute) -> tuple[np.ndarray, np.ndarray] | None:
    """The time samples of a quaternion or 3-vector attribute as the stage resolves them:
    ``(times (F,), values (F, k))``, quaternions in ``Vt``'s order (x, y, z, w), float64; None
    when it has no time samples (or is of another type).

    When the value resolves to time samples (``Usd.Attribute.GetResolveInfo``) of a layer
    whose offset to the stage is the identity, its whole time-sample map comes in one
    ``Sdf.AttributeSpec.GetInfo("timeSamples")`` call; otherwise (a layer offset, value clips)
    ``Usd.Attribute.Get`` is asked at each of the stage's sample times.
    """
    make = _VT_ARRAYS.get(str(attr.GetTypeName()))
    if make is None:
        return None
    info = attr.GetResolveInfo()
    source = info.GetSource()
    if source == Usd.ResolveInfoSourceTimeSamples:
        node = info.GetNode()
        if node.mapToRoot.timeOffset.IsIdentity():
            path = node.path.AppendProperty(attr.GetName())
            stack = node.layerStack
            for layer, offset in zip(stack.layers, stack.layerOffsets, strict=True):
                spec = layer.GetAttributeAtPath(path)
                if spec and spec.HasInfo("timeSamples"):
                    if offset.IsIdentity():
                        samples = spec.GetInfo("timeSamples")
                        try:
                            values = np.asarray(make(list(samples.values())), dtype=np.float64)
                        except (TypeError, Tf.ErrorException):  # e.g. a blocked sample
                            break
                        times = np.fromiter(samples, dtype=np.float64, count=len(samples))
                        return times, values.reshape(len(times), -1)
                    break
    elif source != Usd.ResolveInfoSourceValueClips:
        return None  # a default, a block or nothing: no time samples
    stage_times = attr.GetTimeSamples()
    if not stage_times:
        return None
    values = _xyzw([attr.Get(t) for t in stage_times], make in _QUATS)
    return np.asarray(stage_times, dtype=np.float64), values.reshape(len(stage_times), -1)


_QUATS = (Vt.QuatfArray, Vt.QuatdArray, Vt.QuathArray)


def read_samples(
    stage: Usd.Stage,
    joint_paths: Sequence[Sdf.Path | str],
    rest_orient: np.ndarray | None = None,
    rest_translate: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every joint's local transform at every time any of them is sampled: the inverse of
    :func:`write_samples`.

    Returns ``(times (F,), orient (F, n, 4) (w, x, y, z), translate (F, n, 3))``, float64. An
    attribute sampled at other times than the union is evaluated there by ``Usd.Attribute.Get``
    (USD's own interpolation); one without samples holds its default value, else the rest
    value given (``(n, 4)`` / ``(n, 3)``), else identity. With no samples at all, F is 0.
    """
    n = len(joint_paths)
    found = []
    with _gc_paused():  # a Python object per sample is made and dropped (see _gc_paused)
        for j, path in enumerate(joint_paths):
            prim = stage.GetPrimAtPath(path)
            for op in (ORIENT_OP, TRANSLATE_OP):
                attr = prim.GetAttribute(op)
                found.append((j, op == ORIENT_OP, attr, attribute_samples(attr) if attr else None))
    sampled = [got[0] for *_, got in found if got is not None]
    times = np.unique(np.concatenate(sampled)) if sampled else np.zeros(0)
    q = np.empty((len(times), n, 4))
    q[:] = [1.0, 0.0, 0.0, 0.0] if rest_orient is None else np.asarray(rest_orient)
    t = np.zeros((len(times), n, 3))
    if rest_translate is not None:
        t[:] = np.asarray(rest_translate)
    for j, is_orient, attr, got in found:
        if got is not None and np.array_equal(got[0], times):
            values = got[1]
        elif got is not None:  # sampled elsewhere: USD interpolates
            values = _xyzw([attr.Get(x) for x in times.tolist()], is_orient)
        else:
            default = attr.Get() if attr else None
            if default is None:
                continue
            values = _xyzw([default], is_orient)
        if is_orient:
            q[:, j, 0] = values[:, 3]
            q[:, j, 1:] = values[:, :3]
        else:
            t[:, j] = values
    return times, q, t


def sample_times(
    keys: JointKeys,
    joint_type: str,
    axis: str,
    order: str,
    limits: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """The times to author: every key, plus every integer frame inside spans USD cannot draw
    from the two keys alone (or not within the limits)."""
    out = [keys.times]
    kt = keys.times
    # Only spans with frames strictly inside them, or held steps, can need more samples.
    held = np.array([m == "held" for m in keys.interpolation[:-1]], dtype=bool)
    roomy = np.nonzero((np.ceil(kt[1:]) - np.floor(kt[:-1]) > 1) | (held & (np.diff(kt) > 2e-3)))[0]
    for i in roomy:
        t0, t1 = kt[i], kt[i + 1]
        mode = keys.interpolation[i]
        if mode == "linear" and usd_reproduces(
            keys.values[i], keys.values[i + 1], joint_type, axis, order, limits
        ):
            continue
        frames = np.arange(math.floor(t0) + 1, math.ceil(t1), dtype=np.float64)
        if mode == "held" and (len(frames) == 0 or frames[-1] < t1 - 1e-3):
            # A step needs a sample just before the next key.
            frames = np.concatenate([frames, [max(t0, t1 - 1e-3)]])
        out.append(frames[(frames > t0) & (frames < t1)])
    return np.unique(np.concatenate(out))


@contextlib.contextmanager
def _gc_paused() -> Iterator[None]:
    """Pause Python's cyclic garbage collector while many short-lived value objects are made:
    they hold no cycles, and the collector's passes over a growing heap would otherwise cost
    more than making them (measured: 0.36 vs 0.16 us per Gf.Quatf)."""
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was_enabled:
            gc.enable()


def write_samples(
    layer: Sdf.Layer,
    joint_paths: list[Sdf.Path],
    times: np.ndarray,
    orient: np.ndarray,
    translate: np.ndarray | None = None,
) -> int:
    """Bulk-author local transforms as time samples: ``orient (F, n, 4)`` (w, x, y, z) and
    optionally ``translate (F, n, 3)`` for n joints at F times. The op specs must exist (see
    :func:`usd_artbody.model.body.write_local`). Returns the number of samples written.

    Values go to USD as whole arrays (``Vt.QuatfArray.FromNumpy``) and are set with one
    ``SetTimeSample`` call per sample driven from C (``map``), no Python loop body. Many
    samples are first written to a scratch layer that no stage watches (so no change
    processing per sample), and each finished attribute is copied over in one
    ``Sdf.CopySpec``.
    """
    times = np.asarray(times, dtype=np.float64)
    orient = np.asarray(orient)
    plan = [(ORIENT_OP, j) for j in range(len(joint_paths))]
    if translate is not None:
        plan += [(TRANSLATE_OP, j) for j in range(len(joint_paths))]
    scratch = None
    if len(times) * len(plan) >= 20_000:
        scratch = Sdf.Layer.CreateAnonymous(".usda")
    target = scratch or layer
    tlist = times.tolist()
    with _gc_paused(), Sdf.ChangeBlock():
        for op, j in plan:
            attr = joint_paths[j].AppendProperty(op)
            if scratch is not None:
                Sdf.CreatePrimInLayer(scratch, joint_paths[j])
                Sdf.CopySpec(layer, attr, scratch, attr)
            if op == ORIENT_OP:
                vals = Vt.QuatfArray.FromNumpy(
                    np.ascontiguousarray(orient[:, j][:, [1, 2, 3, 0]], dtype=np.float32)
                )
            else:
                assert translate is not None  # the plan has translate ops only with it
                vals = Vt.Vec3dArray.FromNumpy(np.ascontiguousarray(translate[:, j], np.float64))
            collections.deque(
                map(target.SetTimeSample, itertools.repeat(attr, len(tlist)), tlist, list(vals)),
                maxlen=0,
            )
            if scratch is not None:
                Sdf.CopySpec(scratch, attr, layer, attr)
    return len(times) * len(plan)


def write_keys(layer: Sdf.Layer, joint: Joint, keys: JointKeys) -> int:
    """Author the keys and their baked time samples; returns the number of samples."""
    path = joint.path
    jtype, axis, order = joint.joint_type, joint.axis, joint.rotation_order
    rest_t, rest_q = joint.rest_translate, joint.rest_orient
    with Sdf.ChangeBlock():
        for op in (TRANSLATE_OP, ORIENT_OP):
            clear_time_samples(layer, path.AppendProperty(op))
        set_attr(
            layer,
            path,
            S.KEY_TIMES,
            _VT.DoubleArray,
            Vt.DoubleArray.FromNumpy(np.ascontiguousarray(keys.times, dtype=np.float64)),
        )
        set_attr(
            layer,
            path,
            S.KEY_VALUES,
            _VT.FloatArray,
            Vt.FloatArray.FromNumpy(
                np.ascontiguousarray(keys.values.reshape(-1), dtype=np.float32)
            ),
        )
        set_attr(
            layer,
            path,
            S.KEY_INTERPOLATION,
            _VT.TokenArray,
            Vt.TokenArray(list(keys.interpolation)),
        )
        if len(keys) == 0:
            write_local(layer, path, rest_q, rest_t)
            return 0
        limits = joint.limits
        ts = sample_times(keys, jtype, axis, order, limits)
        vals = evaluate(keys, ts, jtype, axis, order, limits)
        q, t = jt.local_from_dofs(jtype, axis, order, rest_t, rest_q, vals)
        # Make sure the op specs exist (and the op order), with the first key as default.
        write_local(layer, path, q[0], t[0])
        write_samples(layer, [path], ts, q[:, None], t[:, None])
    return len(ts)


def extend_time_range(stage: Usd.Stage, times: np.ndarray) -> None:
    """Grow the stage's start/end time codes to cover *times*."""
    if len(times) == 0:
        return
    lo, hi = float(np.min(times)), float(np.max(times))
    layer = stage.GetRootLayer()
    if layer.HasStartTimeCode():
        lo = min(lo, stage.GetStartTimeCode())
    if layer.HasEndTimeCode():
        hi = max(hi, stage.GetEndTimeCode())
    stage.SetStartTimeCode(lo)
    stage.SetEndTimeCode(hi)


def read_local_frames(body: Body, rig: Rig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The authored local transforms of *rig*'s joints at every time any of them is sampled:
    ``(times (F,), orient (F, n, 4), translate (F, n, 3))``, rest values where a joint has no
    opinion. Reads each attribute's samples in bulk (:func:`read_samples`), many times faster
    than :func:`~usd_artbody.kinematics.rig.read_local` per time; feed the result to
    :func:`~usd_artbody.kinematics.fk.propagate_rigid_frames` with ``rig.parents``."""
    return read_samples(body.stage, rig.paths, rig.rest_orient, rig.rest_translate)
