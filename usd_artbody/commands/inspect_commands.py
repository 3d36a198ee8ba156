"""Read-only commands: ``info`` (the joint tree), ``fk`` (world-space joint points) and
``check`` (UsdValidation). Registered with ``edits=False``: no journal entry, no undo, no save.

Their :class:`~usd_artbody.commands.registry.Result` data is what ``--json`` prints in every
front end; the message is the text the CLI and the shell print without it.
"""

from __future__ import annotations

from typing import Any

from pxr import UsdGeom

from usd_artbody.commands.registry import Param, Result, command
from usd_artbody.model.body import Body

_TIME = Param("time", "float", "time code (default: the default time)", metavar="T")
_AXIS_TYPES = ("revolute", "prismatic", "cylindrical", "universal")


def _dof_records(joint, time: float | None) -> list[dict[str, Any]]:
    values = joint.dof_values(time)
    lo, hi = joint.limits
    return [
        {
            "name": d.name,
            "value": float(values[k]),
            "min": float(lo[k]) if lo.size else None,
            "max": float(hi[k]) if hi.size else None,
        }
        for k, d in enumerate(joint.dofs)
    ]


def joint_records(body: Body, time: float | None = None) -> list[dict[str, Any]]:
    """One JSON record per joint of *body*: id, name, path, parent id, type, axis, link
    length and its DOFs (value at *time*, limits)."""
    records = []
    for j in body.joints():
        p = j.parent
        records.append(
            {
                "id": j.id,
                "name": j.name,
                "path": str(j.path),
                "parent": p.id if p is not None else None,
                "type": j.joint_type,
                "axis": j.axis,
                "linkLength": j.link_length,
                "dofs": _dof_records(j, time),
            }
        )
    return records


def info_text(data: dict[str, Any]) -> str:
    """The joint tree as ``artbody info`` prints it, from ``info``'s data."""
    joints = data["joints"]
    lines = [
        f"{data['body']}  body, {len(joints)} joints, upAxis {data['upAxis']}, "
        f"{data['metersPerUnit']:g} m/unit"
    ]
    depth = {data["body"]: -1}
    for r in joints:
        parent = r["path"].rsplit("/", 1)[0]
        d = depth.get(parent, -1) + 1
        depth[r["path"]] = d
        dofs = " ".join(
            f"{x['name']}={x['value']:.6g}"
            + (f"[{x['min']:g},{x['max']:g}]" if x["min"] is not None else "")
            for x in r["dofs"]
        )
        axis = f" {r['axis']}" if r["type"] in _AXIS_TYPES else ""
        label = f"{'  ' * d}#{r['id']} {r['name']}"
        lines.append(f"{label:<28} {r['type']}{axis:<3} link {r['linkLength']:<7.4g} {dofs}")
    return "\n".join(lines)


@command(
    "info",
    "print the joint tree (with --json: a machine-readable object)",
    [_TIME],
    group="Inspect",
    edits=False,
)
def info(ctx, time: float | None) -> Result:
    stage = ctx.stage
    body = ctx.body
    data = {
        "body": str(body.path),
        "upAxis": str(UsdGeom.GetStageUpAxis(stage)),
        "metersPerUnit": float(UsdGeom.GetStageMetersPerUnit(stage)),
        "time": time,
        "joints": joint_records(body, time),
    }
    return Result(info_text(data), data)


@command(
    "fk",
    "print world-space joint origins and link end points",
    [_TIME],
    group="Inspect",
    edits=False,
)
def fk(ctx, time: float | None) -> Result:
    from usd_artbody.kinematics.rig import Rig, read_local

    body = ctx.body
    rig = Rig.from_body(body, time)
    q, t = read_local(body, rig, time)
    origin, end = rig.link_points(rig.world_matrices(q, t))
    rows: list[dict[str, Any]] = [
        {
            "id": int(rig.ids[i]),
            "name": rig.names[i],
            "path": rig.paths[i],
            "origin": [float(v) for v in origin[i]],
            "end": [float(v) for v in end[i]],
        }
        for i in range(rig.count)
    ]
    lines = []
    for r in rows:
        o = " ".join(f"{v:10.5f}" for v in r["origin"])
        e = " ".join(f"{v:10.5f}" for v in r["end"])
        lines.append(f"#{r['id']:<4} {r['name']:<20} origin {o}   end {e}")
    return Result("\n".join(lines), rows)


@command(
    "check",
    "validate a stage with UsdValidation (core, UsdGeom, UsdSkel...)",
    [Param("warnings", "bool", "report warnings too")],
    group="Inspect",
    edits=False,
)
def check(ctx, warnings: bool) -> Result:
    from usd_artbody.stage.validation import validate

    issues = validate(ctx.stage, include_warnings=bool(warnings))
    errors = sum(1 for i in issues if i.severity == "error")
    summary = f"{errors} error(s)" + (f", {len(issues) - errors} warning(s)" if warnings else "")
    data = {
        "errors": errors,
        "warnings": len(issues) - errors,
        "issues": [
            {
                "severity": i.severity,
                "validator": i.validator,
                "message": i.message,
                "sites": list(i.sites),
            }
            for i in issues
        ],
    }
    return Result("\n".join([*(str(i) for i in issues), summary]), data, ok=errors == 0)
