"""Keyframe commands (the paper's animation module): ``key``, ``unkey``, ``time-range``."""

from __future__ import annotations

import numpy as np
from pxr import Sdf

from usd_artbody.animation.interpolation import INTERPOLATIONS, evaluate
from usd_artbody.animation.keys import extend_time_range, read_keys, write_keys
from usd_artbody.commands.registry import Param, Result, command
from usd_artbody.errors import CommandError

MAX_TIME_CODE = 1e9
"""The largest time code ``time-range`` accepts (about a year of frames at 30 fps)."""
MAX_FPS = 1e6
"""The largest frame rate ``time-range --fps`` accepts."""

_JOINT = Param(
    "joint",
    "joint",
    "the joint: a unique name, a prim path or #ID",
    positional=True,
    required=True,
    metavar="JOINT",
)


def key_joint(ctx, j, time: float, values, interpolation: str, strict: bool) -> np.ndarray:
    """Set a key on joint *j* (values clamped or checked against its limits); returns them."""
    if not np.isfinite(time):
        raise CommandError("key: --time must be a finite number")
    keys = read_keys(j)
    if values is None or len(values) == 0:
        values = (
            evaluate(keys, np.array([time]), j.joint_type, j.axis, j.rotation_order)[0]
            if len(keys)
            else j.dof_values(time)
        )
    v = j.checked_values(values, "raise" if strict else "clamp")
    ctx.touch(j.path)
    ctx.touch(Sdf.Path.absoluteRootPath)
    keys = keys.with_key(float(time), v, interpolation or "linear")
    write_keys(ctx.layer, j, keys)
    extend_time_range(ctx.stage, keys.times)
    return v


@command(
    "key",
    "set a keyframe on a joint (no values: key its current pose at that time)",
    [
        _JOINT,
        Param(
            "values",
            "floats",
            "one value per DOF (default: the pose at that time)",
            positional=True,
            metavar="VALUE",
        ),
        Param("time", "float", "time code of the key", required=True, metavar="T"),
        Param(
            "interpolation",
            "choice",
            "interpolation of the span from this key",
            default="linear",
            choices=INTERPOLATIONS,
        ),
        Param("strict", "bool", "fail instead of clamping values outside the limits"),
    ],
    group="Animation",
)
def key(ctx, joint, values, time, interpolation, strict) -> Result:
    j = ctx.body.joint(joint)
    v = key_joint(ctx, j, time, values, interpolation, strict)
    text = " ".join(f"{d.name}={x:g}" for d, x in zip(j.dofs, v, strict=True))
    return Result(
        f"keyed #{j.id} {j.name} at {time:g}: {text} ({interpolation})",
        {"id": j.id, "time": time, "values": v.tolist()},
    )


@command(
    "unkey",
    "remove a joint's keyframe at a time",
    [_JOINT, Param("time", "float", "time code of the key", required=True, metavar="T")],
    group="Animation",
)
def unkey(ctx, joint, time) -> Result:
    j = ctx.body.joint(joint)
    keys = read_keys(j).without_key(float(time))
    ctx.touch(j.path)
    write_keys(ctx.layer, j, keys)
    return Result(
        f"removed the key of #{j.id} {j.name} at {time:g} ({len(keys)} left)",
        {"id": j.id, "keys": len(keys)},
    )


@command(
    "time-range",
    "set the stage's start and end time codes and its frame rate",
    [
        Param("start", "float", "start time code", positional=True, required=True, metavar="START"),
        Param("end", "float", "end time code", positional=True, required=True, metavar="END"),
        Param("fps", "float", "time codes (and frames) per second"),
    ],
    group="Animation",
)
def time_range(ctx, start, end, fps) -> Result:
    if not (abs(start) <= MAX_TIME_CODE and abs(end) <= MAX_TIME_CODE) or end < start:
        raise CommandError(
            f"time-range: need START <= END, both within ±{MAX_TIME_CODE:g}, got {start:g} {end:g}"
        )
    if fps is not None and not (0 < fps <= MAX_FPS):
        raise CommandError(f"time-range: --fps must be > 0 and at most {MAX_FPS:g}, got {fps:g}")
    ctx.touch(Sdf.Path.absoluteRootPath)
    ctx.stage.SetStartTimeCode(float(start))
    ctx.stage.SetEndTimeCode(float(end))
    if fps is not None:
        ctx.stage.SetTimeCodesPerSecond(float(fps))
        ctx.stage.SetFramesPerSecond(float(fps))
    rate = ctx.stage.GetTimeCodesPerSecond()
    return Result(f"time range {start:g}..{end:g} at {rate:g} per second")
