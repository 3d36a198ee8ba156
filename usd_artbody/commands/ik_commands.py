"""The ``ik`` command: place an end effector at a world target (the paper calls inverse
kinematics essential: nobody keys every joint by hand)."""

from __future__ import annotations

import numpy as np

from usd_artbody.commands.animation_commands import key_joint
from usd_artbody.commands.registry import Param, Result, command
from usd_artbody.errors import CommandError
from usd_artbody.kinematics.ik import Effector, solve_ik
from usd_artbody.kinematics.rig import Rig, read_local


@command(
    "ik",
    "move a chain so an end effector reaches a world position (closest pose if it cannot)",
    [
        Param("effector", "joint", "the end effector joint", required=True, metavar="JOINT"),
        Param("target", "vec3", "the world position to reach", required=True),
        Param(
            "root",
            "joint",
            "the first joint that may move (default: the whole chain)",
            metavar="JOINT",
        ),
        Param(
            "point",
            "choice",
            "which point of the effector reaches: its link end or its joint origin",
            default="end",
            choices=("end", "origin"),
        ),
        Param(
            "method",
            "choice",
            "solver: damped least squares or cyclic coordinate descent",
            default="dls",
            choices=("dls", "ccd"),
        ),
        Param("time", "float", "time code to pose at (default: the default pose)", metavar="T"),
        Param("key", "bool", "set keys on the moved joints at --time instead of posing"),
        Param(
            "closest",
            "bool",
            "keep the closest pose when the target cannot be reached (else nothing changes "
            "and the command fails)",
        ),
    ],
    group="Pose",
    description="move a chain so an end effector reaches a world position. A target it "
    "cannot reach changes nothing and fails (exit 1) unless --closest keeps the closest pose",
)
def ik(ctx, effector, target, root, point, method, time, key, closest=False) -> Result:
    if key and time is None:
        raise CommandError("ik: --key needs --time")
    body = ctx.body
    eff = body.joint(effector)
    root_joint = body.joint(root) if root is not None else None
    rig = Rig.from_body(body, time)
    q, t = read_local(body, rig, time)
    values0 = rig.dofs_from_local(q, t)
    i = rig.paths.index(str(eff.path))
    result = solve_ik(
        rig,
        values0,
        Effector(
            i,
            np.asarray(target, dtype=np.float64),
            point="end" if point == "end" else np.zeros(3),
        ),
        root=None if root_joint is None else rig.paths.index(str(root_joint.path)),
        method=method,
    )
    off = rig.dof_offsets
    moved = []
    for k, jpath in enumerate(rig.paths):
        new = result.values[off[k] : off[k + 1]]
        if new.size == 0 or np.allclose(new, values0[off[k] : off[k + 1]], atol=1e-9):
            continue
        j = body.by_path(jpath)
        if key:
            key_joint(ctx, j, float(time), new, "linear", False)
        else:
            ctx.touch(j.path)
            j.set_dof_values(new, time, layer=ctx.layer)
        moved.append(j.name)
    err = float(result.position_error.max()) if len(result.position_error) else 0.0
    reached = bool(result.reached)
    status = "reached" if reached else f"not reached ({result.message})"
    done = (
        f"moved {len(moved)} joint(s)"
        if reached or closest
        else "nothing changed (--closest keeps the closest pose)"
    )
    return Result(
        f"ik {eff.name} -> {list(map(float, target))}: {status}; {done}, "
        f"error {err:.3g} in {result.iterations} iteration(s)",
        {
            "reached": reached,
            "error": err,
            "iterations": int(result.iterations),
            "moved": moved if reached or closest else [],
            "message": result.message,
        },
        ok=reached or bool(closest),
    )
