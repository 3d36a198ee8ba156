"""Motion commands: ``motion`` puts a BVH clip on the body, retargeted by joint names.

The rules (frame numbering, world orientations relative to rest, the hip-height scale of the
root translation) are in :mod:`usd_artbody.animation.bvh_motion`.
"""

from __future__ import annotations

from usd_artbody.animation.bvh_motion import apply_motion
from usd_artbody.commands.registry import Param, Result, command


@command(
    "motion",
    "put a BVH clip on the body: joints matched by name or a JSON name map, world "
    "orientations relative to rest transferred, the root translation scaled by hip heights",
    [
        Param(
            "bvh", "path", "the BVH motion file", positional=True, required=True, metavar="FILE.bvh"
        ),
        Param(
            "map",
            "path",
            'JSON object {"bvh joint": "body joint", ...}; unlisted BVH joints match body '
            "joints of the same name",
            metavar="NAMES.json",
        ),
        Param("start", "float", "time code of the clip's first frame (frame 0)", default=0.0),
        Param(
            "scale",
            "float",
            "root translation scale (default: body hip height / clip hip height)",
        ),
    ],
    group="Animation",
)
def motion(ctx, bvh: str, map: str | None, start: float, scale: float | None) -> Result:
    res = apply_motion(ctx, bvh, map, start=float(start or 0.0), scale=scale)
    t = res.times
    msg = (
        f"put {res.frames} frame(s) of {bvh} on {len(res.pairs)} joint(s) at time codes "
        f"{t[0]:g}..{t[-1]:g}"
    )
    if res.scale is not None:
        msg += f", root translation x{res.scale:.6g}"
    if res.clamped:
        msg += f"; {res.clamped} value(s) clamped into joint limits"
    return Result(msg, res.to_json())
