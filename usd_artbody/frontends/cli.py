"""The ``artbody`` command line: thin argparse front end over the command registry.

Editing subcommands are the registry's commands (``add-joint``, ``delete``, ``rename``,
``reparent``, ``set``, ``set-root``, ``pose``...), each taking ``STAGE`` first and writing the
result to ``-o OUT`` or back with ``--in-place``. Outputs are written to a temporary file beside
the target and renamed, so a failed run leaves no file behind and never a half-written one.
Errors print one line naming the file and the joint, and exit non-zero (``--verbose`` shows
the traceback).
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from usd_artbody import __version__
from usd_artbody.commands.registry import ValueParser
from usd_artbody.errors import ArtBodyError

EXIT_ERROR = 1
EXIT_USAGE = 2
EXIT_INTERNAL = 3

_QUERY_HELP = {
    "new": "create a stage holding a new articulated body",
    "info": "print the joint tree (with --json: a machine-readable object)",
    "fk": "print world-space joint origins and link end points",
    "check": "validate a stage with UsdValidation (core, UsdGeom, UsdSkel...)",
}


class _Parser(ValueParser):
    def error(self, message: str):  # type: ignore[override]
        self.print_usage(sys.stderr)
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def _add_output(p: argparse.ArgumentParser) -> None:
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("-o", "--output", metavar="OUT", help="write the edited stage here")
    g.add_argument("--in-place", action="store_true", help="overwrite STAGE (keeps STAGE.bak)")
    p.add_argument("--no-backup", action="store_true", help="with --in-place: keep no .bak copy")


def build_parser() -> argparse.ArgumentParser:
    from usd_artbody.commands import registry
    from usd_artbody.skeleton_spec import TEMPLATES

    parser = _Parser(
        prog="artbody",
        description="Articulated bodies on OpenUSD stages: build, inspect and edit typed, "
        "limited joint trees (after Choi, 'Articulated Body Editing System', 1997).",
        epilog="JOINT is a unique joint name, a prim path or #ID. Run 'artbody CMD --help' for "
        "one command.",
    )
    parser.add_argument("--version", action="version", version=f"usd-artbody {__version__}")
    parser.add_argument("--verbose", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    p = sub.add_parser(
        "demo",
        help="run the paper's experiment on built-in data: skeleton, binding, walk, pictures",
        description="Run the paper's experiment (section 5) on built-in data: a human model of "
        "separate parts, the 20-joint skeleton calibrated onto it, skin-skeleton binding, a "
        "keyed walk cycle; writes demo.usda, demo.usdz, the binding report and pictures.",
    )
    p.add_argument(
        "-o",
        "--output",
        default="artbody_demo",
        metavar="DIR",
        help="folder for the results (default: ./artbody_demo)",
    )
    p.add_argument("--no-pictures", action="store_true", help="skip the PNG and GIF")

    p = sub.add_parser("new", help=_QUERY_HELP["new"], description=_QUERY_HELP["new"])
    p.add_argument("output", metavar="OUT.usda", help="the stage to write (.usda/.usdc/.usd)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--template", choices=TEMPLATES, help="built-in skeleton (default human20)")
    g.add_argument(
        "--from",
        dest="from_file",
        metavar="SKELETON_FILE",
        help="a skeleton file: artbody-skeleton JSON, a body or UsdSkel stage, an Inventor "
        "model, a glTF/GLB skin, or a BVH file (the body with its motion)",
    )
    p.add_argument("--name", help="body prim name (default: the skeleton's)")

    for name in ("info", "fk"):
        p = sub.add_parser(name, help=_QUERY_HELP[name], description=_QUERY_HELP[name])
        p.add_argument("stage", metavar="STAGE")
        p.add_argument("--time", type=float, metavar="T", help="time code (default: default)")
        p.add_argument("--json", action="store_true", help="print JSON")
    p = sub.add_parser("check", help=_QUERY_HELP["check"], description=_QUERY_HELP["check"])
    p.add_argument("stage", metavar="STAGE")
    p.add_argument("--warnings", action="store_true", help="report warnings too")
    p = sub.add_parser(
        "export-skeleton",
        help="write the body's skeleton as an artbody-skeleton JSON file",
        description="write the body's skeleton (at rest) as an artbody-skeleton JSON file",
    )
    p.add_argument("stage", metavar="STAGE")
    p.add_argument("-o", "--output", required=True, metavar="OUT.json")

    p = sub.add_parser(
        "export-bvh",
        help="write the body's joints and motion as a BVH file",
        description="write the body's joints (rest offsets) and its keyed or sampled motion, "
        "every time code from the stage's start to end, as a BVH file",
    )
    p.add_argument("stage", metavar="STAGE")
    p.add_argument("-o", "--output", required=True, metavar="OUT.bvh")

    p = sub.add_parser(
        "export-skel",
        help="write the body as UsdSkel (SkelRoot, Skeleton, SkelAnimation, skinned meshes)",
        description="write the body as UsdSkel (SkelRoot, Skeleton, "
        "SkelAnimation, and the bound skin as meshes with per-vertex influences) to its own file",
    )
    p.add_argument("stage", metavar="STAGE")
    p.add_argument("-o", "--output", required=True, metavar="OUT.usda|.usdc|.usdz")
    p.add_argument(
        "--smooth",
        action="store_true",
        help="smooth weights (up to 4 influences "
        "per point, from the links) instead of one rigid influence",
    )

    p = sub.add_parser(
        "render",
        help="draw the stage to a PNG (or an animated GIF of a frame range)",
        description="draw the stage headless: shaded faces coloured by their joint (or "
        "faceset, or display colour), the skeleton drawn over",
    )
    p.add_argument("stage", metavar="STAGE")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--time", type=float, metavar="T", help="time code (default: default)")
    g.add_argument("--frames", metavar="A:B", help="frame range for an animated GIF")
    p.add_argument("-o", "--output", required=True, metavar="OUT.png|OUT.gif")
    p.add_argument("--color-by", choices=("joint", "faceset", "display"), default="joint")
    p.add_argument(
        "--skeleton",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="draw joints and links over the geometry (default: yes)",
    )
    p.add_argument(
        "--view", choices=("front", "side", "back", "top", "three-quarter"), default="front"
    )
    p.add_argument("--size", type=int, default=640, help="picture size in pixels")

    imp = registry.get("import")
    p = sub.add_parser(
        "import",
        help=imp.help,
        description=imp.description + ". Writes a "
        "new stage: the body prim with one Mesh per faceset under /<Body>/Geom.",
    )
    registry.add_arguments(p, imp)
    p.add_argument("-o", "--output", required=True, metavar="OUT.usda")

    b = registry.get("bind")
    p = sub.add_parser(
        "bind",
        help=b.help,
        description=b.description + ". Writes a new "
        "stage: the skeleton's body with the bound pieces under its joints.",
    )
    registry.add_arguments(p, b)
    p.add_argument(
        "--skeleton",
        required=True,
        metavar="SKELETON",
        help="a template (human20, quadruped), a skeleton JSON file, a body stage, "
        "an Inventor model whose hierarchy is a skeleton, or a glTF/GLB skin",
    )
    p.add_argument("-o", "--output", required=True, metavar="OUT.usda")

    for cmd in registry.all_commands():
        if cmd.name in ("new-body", "import", "bind"):
            continue
        p = sub.add_parser(cmd.name, help=cmd.help, description=cmd.description)
        p.add_argument("stage", metavar="STAGE", help="the stage to edit")
        registry.add_arguments(p, cmd)
        _add_output(p)
    return parser


def _write(stage, args) -> Path:
    from usd_artbody.authoring import save_layer

    src = Path(args.stage)
    if args.in_place:
        if not args.no_backup:
            shutil.copy2(src, src.with_name(src.name + ".bak"))
        return save_layer(stage.GetRootLayer(), src)
    return save_layer(stage.GetRootLayer(), args.output)


def _dof_records(joint, time) -> list[dict[str, Any]]:
    values = joint.dof_values(time)
    lo, hi = joint.limits
    out = []
    for k, d in enumerate(joint.dofs):
        out.append(
            {
                "name": d.name,
                "value": float(values[k]),
                "min": float(lo[k]) if lo.size else None,
                "max": float(hi[k]) if hi.size else None,
            }
        )
    return out


def cmd_info(args) -> int:
    from pxr import UsdGeom

    from usd_artbody.authoring import open_stage
    from usd_artbody.body import Body

    stage = open_stage(args.stage)
    body = Body.find(stage)
    joints = body.joints()
    records = []
    for j in joints:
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
                "dofs": _dof_records(j, args.time),
            }
        )
    if args.json:
        info = {
            "stage": args.stage,
            "body": str(body.path),
            "upAxis": str(UsdGeom.GetStageUpAxis(stage)),
            "metersPerUnit": UsdGeom.GetStageMetersPerUnit(stage),
            "time": args.time,
            "joints": records,
        }
        print(json.dumps(info, indent=2))
        return 0
    depth = {str(body.path): -1}
    print(
        f"{body.path}  body, {len(joints)} joints, upAxis {UsdGeom.GetStageUpAxis(stage)}, "
        f"{UsdGeom.GetStageMetersPerUnit(stage):g} m/unit"
    )
    for j, r in zip(joints, records, strict=True):
        d = depth[str(j.path.GetParentPath())] + 1
        depth[str(j.path)] = d
        dofs = " ".join(
            f"{x['name']}={x['value']:.6g}"
            + (f"[{x['min']:g},{x['max']:g}]" if x["min"] is not None else "")
            for x in r["dofs"]
        )
        axis = (
            f" {j.axis}"
            if j.joint_type in ("revolute", "prismatic", "cylindrical", "universal")
            else ""
        )
        label = f"{'  ' * d}#{j.id} {j.name}"
        print(f"{label:<28} {j.joint_type}{axis:<3} link {j.link_length:<7.4g} {dofs}")
    return 0


def cmd_fk(args) -> int:
    from usd_artbody.authoring import open_stage
    from usd_artbody.body import Body
    from usd_artbody.rig import Rig, read_local

    stage = open_stage(args.stage)
    body = Body.find(stage)
    rig = Rig.from_body(body, args.time)
    q, t = read_local(body, rig, args.time)
    origin, end = rig.link_points(rig.world_matrices(q, t))
    rows = [
        {
            "id": int(rig.ids[i]),
            "name": rig.names[i],
            "path": rig.paths[i],
            "origin": [float(v) for v in origin[i]],
            "end": [float(v) for v in end[i]],
        }
        for i in range(rig.count)
    ]
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    for r in rows:
        o = " ".join(f"{v:10.5f}" for v in r["origin"])
        e = " ".join(f"{v:10.5f}" for v in r["end"])
        print(f"#{r['id']:<4} {r['name']:<20} origin {o}   end {e}")
    return 0


def cmd_check(args) -> int:
    from usd_artbody.authoring import open_stage
    from usd_artbody.validation import validate

    stage = open_stage(args.stage)
    issues = validate(stage, include_warnings=args.warnings)
    for i in issues:
        print(f"{args.stage}: {i}")
    errors = sum(1 for i in issues if i.severity == "error")
    print(
        f"{args.stage}: {errors} error(s)"
        + (f", {len(issues) - errors} warning(s)" if args.warnings else "")
    )
    return EXIT_ERROR if errors else 0


def cmd_new(args) -> int:
    from pxr import Sdf, Usd

    from usd_artbody.authoring import save_layer
    from usd_artbody.commands import Editor

    layer = Sdf.Layer.CreateAnonymous(".usda")
    stage = Usd.Stage.Open(layer)
    result = Editor(stage).run(
        "new-body", template=args.template, from_file=args.from_file, name=args.name
    )
    out = save_layer(layer, args.output)
    print(f"{out}: {result.message}")
    return 0


def cmd_import(args) -> int:
    from pxr import Sdf, Usd

    from usd_artbody.authoring import save_layer
    from usd_artbody.commands import Editor, registry

    cmd = registry.get("import")
    layer = Sdf.Layer.CreateAnonymous(".usda")
    stage = Usd.Stage.Open(layer)
    result = Editor(stage).run("import", **{p.name: getattr(args, p.name) for p in cmd.params})
    out = save_layer(layer, args.output)
    print(f"{out}: {result.message}")
    return 0


def cmd_bind(args) -> int:
    from pxr import Sdf, Usd

    from usd_artbody.authoring import save_layer
    from usd_artbody.commands import Editor, registry
    from usd_artbody.skeleton_sources import body_on_stage

    cmd = registry.get("bind")
    layer = Sdf.Layer.CreateAnonymous(".usda")
    stage = Usd.Stage.Open(layer)
    body_on_stage(stage, args.skeleton)
    params = {p.name: getattr(args, p.name) for p in cmd.params}
    same = (
        Path(args.skeleton).is_file()
        and Path(args.skeleton).resolve() == Path(args.geometry).resolve()
    )
    if same and params["calibrate"] == "axis" and not params["no_calibrate"]:
        params["no_calibrate"] = True  # a skeleton from the geometry's own file is aligned
    result = Editor(stage).run("bind", **params)
    out = save_layer(layer, args.output)
    print(f"{out}: {result.message}")
    return 0


def cmd_export_skel(args) -> int:
    from usd_artbody.authoring import open_stage
    from usd_artbody.usdskel import export_usdskel

    out = export_usdskel(open_stage(args.stage), args.output, smooth=args.smooth)
    print(f"{out}: UsdSkel form of {args.stage}")
    return 0


def cmd_demo(args) -> int:
    from usd_artbody.demo import run_demo

    files = run_demo(args.output, pictures=not args.no_pictures)
    print("results:")
    for what, path in files.items():
        print(f"  {what:<10} {path}")
    return 0


def cmd_render(args) -> int:
    from usd_artbody.authoring import open_stage
    from usd_artbody.errors import CommandError
    from usd_artbody.render import render

    frames = None
    if args.frames:
        try:
            a, b = (int(x) for x in args.frames.split(":"))
        except ValueError:
            raise CommandError(f"--frames {args.frames!r} is not A:B") from None
        frames = (a, b)
    out = render(
        open_stage(args.stage),
        args.output,
        time=args.time,
        frames=frames,
        view=args.view,
        color_by=args.color_by,
        skeleton=args.skeleton,
        size=args.size,
    )
    print(f"{out}: rendered {args.stage}")
    return 0


def cmd_export_skeleton(args) -> int:
    from usd_artbody.authoring import atomic_output, open_stage
    from usd_artbody.body import Body
    from usd_artbody.skeleton_spec import spec_from_body

    stage = open_stage(args.stage)
    spec = spec_from_body(Body.find(stage))
    with atomic_output(args.output) as tmp:
        tmp.write_text(spec.dumps(), encoding="utf-8")
    print(f"{args.output}: {len(spec.joints)} joints")
    return 0


def cmd_export_bvh(args) -> int:
    from usd_artbody.animation.bvh_motion import bvh_from_body
    from usd_artbody.authoring import open_stage
    from usd_artbody.body import Body
    from usd_artbody.readers.bvh import write_bvh

    stage = open_stage(args.stage)
    bvh = bvh_from_body(Body.find(stage))
    out = write_bvh(bvh, args.output)
    print(f"{out}: {len(bvh.joints)} joints, {bvh.frame_count} frame(s)")
    return 0


def cmd_edit(args) -> int:
    from usd_artbody.authoring import open_stage
    from usd_artbody.commands import Editor, registry

    cmd = registry.get(args.command)
    stage = open_stage(args.stage)
    params = {p.name: getattr(args, p.name) for p in cmd.params}
    result = Editor(stage).run(cmd.name, **params)
    out = _write(stage, args)
    print(f"{out}: {result.message}")
    return 0


_HANDLERS = {
    "new": cmd_new,
    "info": cmd_info,
    "fk": cmd_fk,
    "check": cmd_check,
    "export-skeleton": cmd_export_skeleton,
    "export-bvh": cmd_export_bvh,
    "import": cmd_import,
    "export-skel": cmd_export_skel,
    "render": cmd_render,
    "demo": cmd_demo,
    "bind": cmd_bind,
}


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``artbody`` console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    handler = _HANDLERS.get(args.command, cmd_edit)
    np.set_printoptions(suppress=True)
    try:
        return handler(args)
    except ArtBodyError as exc:
        if args.verbose:
            raise
        msg = str(exc)
        stage = getattr(args, "stage", None)
        if stage and stage not in msg:
            msg = f"{stage}: {msg}"
        print(f"artbody {args.command}: error: {msg}", file=sys.stderr)
        return EXIT_ERROR
    except BrokenPipeError:  # output piped into head & co.
        return 0
    except KeyboardInterrupt:
        print("artbody: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug: say so, briefly
        if args.verbose:
            raise
        print(
            f"artbody {args.command}: internal error: {type(exc).__name__}: {exc} "
            "(run with --verbose for the traceback)",
            file=sys.stderr,
        )
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
