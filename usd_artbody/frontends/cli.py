"""The ``artbody`` command line: thin argparse front end over the command registry.

Editing subcommands are the registry's commands (``add-joint``, ``delete``, ``rename``,
``reparent``, ``set``, ``set-root``, ``pose``...), each taking ``STAGE`` first and writing the
result to ``-o OUT`` or back with ``--in-place``. Outputs are written to a temporary file beside
the target and renamed, so a failed run leaves no file behind and never a half-written one.
Errors print one line naming the file and the joint, and exit non-zero (``--verbose`` shows
the traceback). ``bind-report``, the binding's dry run, only reads STAGE, as ``info`` and
``fk`` do.

Every subcommand that writes an edited stage also writes its undo journal beside it
(``OUT.artbody-journal/``, see :mod:`usd_artbody.commands.journal_store`), so ``artbody undo
STAGE`` and ``artbody redo STAGE`` work across invocations, and takes ``--record SCRIPT`` to
append the script line that reproduces the edit (``artbody run`` replays such scripts; see
:mod:`usd_artbody.frontends.script`). ``artbody shell STAGE`` is the interactive form.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from usd_artbody import __version__
from usd_artbody.commands.registry import ValueParser
from usd_artbody.errors import ArtBodyError
from usd_artbody.progress import reporting, stderr_reporter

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
        # One line, as for every other error; the usage is one --help away.
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def _add_output(p: argparse.ArgumentParser) -> None:
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("-o", "--output", metavar="OUT", help="write the edited stage here")
    g.add_argument("--in-place", action="store_true", help="overwrite STAGE (keeps STAGE.bak)")
    p.add_argument("--no-backup", action="store_true", help="with --in-place: keep no .bak copy")
    _add_journal_options(p)


def _add_journal_options(p: argparse.ArgumentParser, journal: bool = True) -> None:
    p.add_argument(
        "--record",
        metavar="SCRIPT",
        help="append the script line that reproduces this edit to SCRIPT (see 'artbody run')",
    )
    if journal:
        p.add_argument(
            "--no-journal",
            action="store_true",
            help="write no undo journal beside the output (and remove a stale one)",
        )


def _add_allow_outside(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--allow-outside",
        action="store_true",
        help="let STAGE's sublayers, references, payloads and clips reach outside its folder "
        "(refused by default)",
    )


def build_parser() -> argparse.ArgumentParser:
    from usd_artbody.commands import registry
    from usd_artbody.model.skeleton_spec import TEMPLATES

    parser = _Parser(
        prog="artbody",
        description="Articulated bodies on OpenUSD stages: build, inspect and edit typed, "
        "limited joint trees (after Choi, 'Articulated Body Editing System', 1997).",
        epilog="JOINT is a unique joint name, a prim path or #ID. Run 'artbody CMD --help' for "
        "one command.",
    )
    parser.add_argument("--version", action="version", version=f"usd-artbody {__version__}")
    parser.add_argument("--verbose", action="store_true", help="show tracebacks on errors")
    parser.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="one line per finished step of long work on stderr (default: when stderr is a "
        "terminal)",
    )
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
    p.add_argument(
        "--allow-outside",
        action="store_true",
        help="let the --from file's USD arcs and Inventor File nodes reach outside its folder "
        "(refused by default)",
    )
    _add_journal_options(p)

    for name in ("info", "fk"):
        p = sub.add_parser(name, help=_QUERY_HELP[name], description=_QUERY_HELP[name])
        p.add_argument("stage", metavar="STAGE")
        p.add_argument("--time", type=float, metavar="T", help="time code (default: default)")
        p.add_argument("--json", action="store_true", help="print JSON")
        _add_allow_outside(p)
    p = sub.add_parser("check", help=_QUERY_HELP["check"], description=_QUERY_HELP["check"])
    p.add_argument("stage", metavar="STAGE")
    p.add_argument("--warnings", action="store_true", help="report warnings too")
    _add_allow_outside(p)
    p = sub.add_parser(
        "export-skeleton",
        help="write the body's skeleton as an artbody-skeleton JSON file",
        description="write the body's skeleton (at rest) as an artbody-skeleton JSON file",
    )
    p.add_argument("stage", metavar="STAGE")
    p.add_argument("-o", "--output", required=True, metavar="OUT.json")
    _add_allow_outside(p)

    p = sub.add_parser(
        "export-bvh",
        help="write the body's joints and motion as a BVH file",
        description="write the body's joints (rest offsets) and its keyed or sampled motion, "
        "every time code from the stage's start to end, as a BVH file",
    )
    p.add_argument("stage", metavar="STAGE")
    p.add_argument("-o", "--output", required=True, metavar="OUT.bvh")
    _add_allow_outside(p)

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
    _add_allow_outside(p)

    p = sub.add_parser(
        "export-mesh",
        help="write the posed skin as plain meshes (glTF/GLB, OBJ, PLY, STL, OFF)",
        description="write every visible mesh and implicit prim of the stage at one time code, "
        "in world space, as a mesh file for tools that do not read USD: one named mesh per "
        "piece (glTF nodes, OBJ objects; PLY, STL and OFF hold one mesh), display colours kept, "
        "polygons triangulated; no skeleton or animation (use export-skel for a rig)",
    )
    p.add_argument("stage", metavar="STAGE")
    p.add_argument("-o", "--output", required=True, metavar="OUT.glb|.gltf|.obj|.ply|.stl|.off")
    p.add_argument("--time", type=float, metavar="T", help="time code (default: default)")
    _add_allow_outside(p)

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
    _add_allow_outside(p)

    imp = registry.get("import")
    p = sub.add_parser(
        "import",
        help=imp.help,
        description=imp.description + ". Writes a "
        "new stage: the body prim with one Mesh per faceset under /<Body>/Geom.",
    )
    registry.add_arguments(p, imp)
    p.add_argument("-o", "--output", required=True, metavar="OUT.usda")
    _add_journal_options(p)

    b = registry.get("bind")
    p = sub.add_parser(
        "bind",
        help=b.help,
        usage="artbody bind STAGE [GEOMETRY] (-o OUT | --in-place) [options]\n"
        "       artbody bind GEOMETRY --skeleton SKELETON -o OUT [options]",
        description=b.description + ". Two forms. On STAGE, as the editing subcommands: its "
        "body is bound to GEOMETRY or, with none, to the meshes 'import' put under its Geom "
        "(the paper's workflow on one stage: import, define the joints over the geometry, "
        "bind); the bound pieces replace those meshes, and the meshes imported from GEOMETRY "
        "when it is given. With --skeleton: a new stage, the skeleton's body with GEOMETRY's "
        "pieces under its joints.",
    )
    p.add_argument(
        "target",
        metavar="STAGE|GEOMETRY",
        help="the stage to bind on; with --skeleton, the geometry file",
    )
    registry.add_arguments(p, b)
    p.add_argument(
        "--skeleton",
        metavar="SKELETON",
        help="make a new stage: a template (human20, quadruped), a skeleton JSON file, a body "
        "stage, an Inventor model whose hierarchy is a skeleton, or a glTF/GLB skin",
    )
    g = p.add_mutually_exclusive_group()
    g.add_argument("-o", "--output", metavar="OUT", help="write the bound stage here")
    g.add_argument("--in-place", action="store_true", help="overwrite STAGE (keeps STAGE.bak)")
    p.add_argument("--no-backup", action="store_true", help="with --in-place: keep no .bak copy")
    _add_journal_options(p)

    br = registry.get("bind-report")
    p = sub.add_parser(
        "bind-report",
        help=br.help,
        description=br.description + ": a dry run of 'bind' on STAGE's body. Prints the "
        "report and writes the --report, --report-text and --report-picture files asked for; "
        "writes no stage and no undo journal.",
    )
    p.add_argument("stage", metavar="STAGE", help="the stage whose body to bind (not changed)")
    registry.add_arguments(p, br)

    for cmd in registry.all_commands():
        if cmd.name in ("import", "bind", "bind-report"):
            continue
        p = sub.add_parser(cmd.name, help=cmd.help, description=cmd.description)
        p.add_argument("stage", metavar="STAGE", help="the stage to edit")
        registry.add_arguments(p, cmd)
        if not any(q.name == "allow_outside" for q in cmd.params):  # else that one covers STAGE
            _add_allow_outside(p)
        _add_output(p)

    _add_frontends(sub)
    return parser


def _add_frontends(sub) -> None:
    p = sub.add_parser(
        "run",
        help="run an edit script (one command per line) on a stage",
        description="Run an edit script on STAGE: one command per line in the syntax of the "
        "editing subcommands without STAGE and the output options (e.g. 'rename #2 spine2', "
        "'pose #3 15 0 0 --time 4'), shell quoting, '#' comments ('#5' is joint 5), 'undo' "
        "and 'redo' (which reach back into STAGE's journal). The script runs as one edit: "
        "the first failing line stops it, names the line, and nothing is written. A STAGE "
        "that does not exist yet starts empty (for a script that begins with 'new-body' or "
        "'import'); -o OUT or --in-place writes it.",
    )
    p.add_argument("stage", metavar="STAGE", help="the stage to edit (missing: an empty one)")
    p.add_argument("script", metavar="SCRIPT", help="the script file ('-': standard input)")
    _add_allow_outside(p)
    _add_output(p)

    for verb, what in (("undo", "the last edit"), ("redo", "the last undone edit")):
        p = sub.add_parser(
            verb,
            help=f"{verb} {what} made to a stage by an earlier artbody run",
            description=f"{verb.capitalize()} {what} of STAGE, from the undo journal its "
            "editing commands keep beside it (STAGE.artbody-journal/). Writes STAGE in place "
            "(the journal is the backup) unless -o OUT is given. Refuses when STAGE changed "
            "since the journal was written.",
        )
        p.add_argument("stage", metavar="STAGE", help="the stage")
        p.add_argument(
            "-n", "--steps", type=int, default=1, metavar="N", help=f"{verb} N edits (default 1)"
        )
        p.add_argument("-o", "--output", metavar="OUT", help="write the result here instead")
        p.add_argument(
            "--list", action="store_true", help="only list the journal (done and undone edits)"
        )
        _add_allow_outside(p)
        _add_journal_options(p, journal=False)

    p = sub.add_parser(
        "shell",
        help="an interactive shell over the editing commands (completion, undo, save)",
        description="An interactive shell on STAGE: the editing commands without STAGE and "
        "output options, 'help [CMD]', 'info', 'time [T|default]' (the current time, used by "
        "commands with a --time option), 'undo [N]', 'redo [N]', 'history', 'save [PATH]', "
        "'quit'. Tab completes command and joint names. A STAGE that does not exist yet is "
        "created by the first 'save'. Reads commands from standard input when it is not a "
        "terminal.",
    )
    p.add_argument("stage", metavar="STAGE", help="the stage to edit")
    p.add_argument(
        "--no-journal", action="store_true", help="neither read nor write the undo journal"
    )
    _add_allow_outside(p)

    p = sub.add_parser(
        "usdview-plugin-path",
        help="print the folder to put on PXR_PLUGINPATH_NAME for usdview's ArtBody menu",
        description="Print the folders to put on PXR_PLUGINPATH_NAME (the usdview plugin and "
        "the schema plugin, joined by the path separator) so that usdview shows the ArtBody "
        "menu: export PXR_PLUGINPATH_NAME=$(artbody usdview-plugin-path); usdview STAGE. "
        "usdview's Python must also import usd_artbody: when it is not this Python, put the "
        "folder printed by --pythonpath on its PYTHONPATH.",
    )
    g = p.add_mutually_exclusive_group()
    g.add_argument(
        "--pythonpath",
        action="store_true",
        help="print the folder above the usd_artbody package instead (for PYTHONPATH)",
    )
    g.add_argument("--env", action="store_true", help="print both as sh 'export' lines, for eval")


def _check_record(args) -> None:
    """Refuse a --record SCRIPT whose folder does not exist, before editing anything."""
    from usd_artbody.errors import InputError

    record = getattr(args, "record", None)
    if record and not Path(record).resolve().parent.is_dir():
        raise InputError("the folder of the --record script does not exist", record)


def _record(args, lines: list[str]) -> None:
    from usd_artbody.frontends.script import append_record

    if getattr(args, "record", None):
        append_record(args.record, lines)


def _warn(args, session) -> None:
    for w in session.warnings:
        print(f"artbody {args.command}: warning: {w}", file=sys.stderr)


def _open_session(args):
    from usd_artbody.commands.journal_store import EditSession

    session = EditSession.open(
        args.stage, journal=not args.no_journal, allow_outside=args.allow_outside
    )
    _warn(args, session)
    return session


def _save(session, args) -> Path:
    """Write the edited stage to -o OUT or back to STAGE (--in-place, with STAGE.bak)."""
    if args.in_place:
        return session.save(Path(args.stage), backup=not args.no_backup)
    return session.save(args.output)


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


def _joint_records(body, time) -> list[dict[str, Any]]:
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


def info_lines(stage, time: float | None = None) -> list[str]:
    """The joint tree of the stage's body as ``artbody info`` prints it."""
    from pxr import UsdGeom

    from usd_artbody.model.body import Body

    body = Body.find(stage)
    joints = body.joints()
    records = _joint_records(body, time)
    depth = {str(body.path): -1}
    lines = [
        f"{body.path}  body, {len(joints)} joints, upAxis {UsdGeom.GetStageUpAxis(stage)}, "
        f"{UsdGeom.GetStageMetersPerUnit(stage):g} m/unit"
    ]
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
        lines.append(f"{label:<28} {j.joint_type}{axis:<3} link {j.link_length:<7.4g} {dofs}")
    return lines


def cmd_info(args) -> int:
    from pxr import UsdGeom

    from usd_artbody.model.body import Body
    from usd_artbody.stage.authoring import open_stage

    stage = open_stage(args.stage, allow_outside=args.allow_outside)
    if args.json:
        body = Body.find(stage)
        info = {
            "stage": args.stage,
            "body": str(body.path),
            "upAxis": str(UsdGeom.GetStageUpAxis(stage)),
            "metersPerUnit": UsdGeom.GetStageMetersPerUnit(stage),
            "time": args.time,
            "joints": _joint_records(body, args.time),
        }
        print(json.dumps(info, indent=2))
        return 0
    for line in info_lines(stage, args.time):
        print(line)
    return 0


def cmd_fk(args) -> int:
    from usd_artbody.kinematics.rig import Rig, read_local
    from usd_artbody.model.body import Body
    from usd_artbody.stage.authoring import open_stage

    stage = open_stage(args.stage, allow_outside=args.allow_outside)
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
    from usd_artbody.stage.authoring import open_stage
    from usd_artbody.stage.validation import validate

    stage = open_stage(args.stage, allow_outside=args.allow_outside)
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
    from usd_artbody.commands.journal_store import EditSession
    from usd_artbody.frontends.script import format_command

    _check_record(args)
    session = EditSession.new(journal=not args.no_journal)
    params = {
        "template": args.template,
        "from_file": args.from_file,
        "name": args.name,
        "allow_outside": args.allow_outside,
    }
    line = format_command("new-body", params)
    result = session.run("new-body", params, line)
    out = session.save(args.output)
    _record(args, [line])
    print(f"{out}: {result.message}")
    return 0


def cmd_import(args) -> int:
    from usd_artbody.commands import registry
    from usd_artbody.commands.journal_store import EditSession
    from usd_artbody.frontends.script import format_command

    _check_record(args)
    cmd = registry.get("import")
    session = EditSession.new(journal=not args.no_journal)
    params = {p.name: getattr(args, p.name) for p in cmd.params}
    line = format_command("import", params)
    result = session.run("import", params, line)
    out = session.save(args.output)
    _record(args, [line])
    print(f"{out}: {result.message}")
    return 0


def cmd_bind(args) -> int:
    from usd_artbody.errors import CommandError

    if args.skeleton is None:  # on STAGE, as an editing subcommand
        if not (args.output or args.in_place):
            raise CommandError("bind STAGE: give -o OUT or --in-place (or --skeleton SKELETON)")
        args.stage = args.target
        return cmd_edit(args)
    if args.geometry is not None:
        raise CommandError(
            "bind GEOMETRY --skeleton SKELETON makes a new stage: give one GEOMETRY, no STAGE"
        )
    if args.in_place or not args.output:
        raise CommandError("bind --skeleton makes a new stage: give -o OUT (not --in-place)")
    return _bind_new_stage(args)


def _bind_new_stage(args) -> int:
    """``bind GEOMETRY --skeleton SKELETON -o OUT``: on a new stage, 'new-body' from SKELETON
    then 'bind GEOMETRY' (two edits in OUT's journal, two lines for --record)."""
    from usd_artbody.commands import registry
    from usd_artbody.commands.journal_store import EditSession
    from usd_artbody.frontends.script import format_command
    from usd_artbody.model.skeleton_spec import TEMPLATES

    _check_record(args)
    session = EditSession.new(journal=not args.no_journal)
    source = "template" if args.skeleton in TEMPLATES else "from_file"
    made = {source: args.skeleton, "allow_outside": args.allow_outside}
    lines = [format_command("new-body", made)]
    session.run("new-body", made, lines[0])
    params = {p.name: getattr(args, p.name) for p in registry.get("bind").params}
    params["geometry"] = args.target
    same = (
        Path(args.skeleton).is_file()
        and Path(args.skeleton).resolve() == Path(args.target).resolve()
    )
    if same and params["calibrate"] == "axis" and not params["no_calibrate"]:
        params["no_calibrate"] = True  # a skeleton from the geometry's own file is aligned
    lines.append(format_command("bind", params))
    result = session.run("bind", params, lines[1])
    out = session.save(args.output)
    _record(args, lines)
    print(f"{out}: {result.message}")
    return 0


def cmd_bind_report(args) -> int:
    """The binding's dry run: read STAGE, print the report, write only the report files."""
    from usd_artbody.commands import Editor, registry
    from usd_artbody.stage.authoring import open_stage

    cmd = registry.get("bind-report")
    stage = open_stage(args.stage, allow_outside=args.allow_outside)
    result = Editor(stage).run(cmd.name, **{p.name: getattr(args, p.name) for p in cmd.params})
    print(result.message)
    return 0


def cmd_export_skel(args) -> int:
    from usd_artbody.stage.authoring import open_stage
    from usd_artbody.stage.usdskel import export_usdskel

    stage = open_stage(args.stage, allow_outside=args.allow_outside)
    out = export_usdskel(stage, args.output, smooth=args.smooth)
    print(f"{out}: UsdSkel form of {args.stage}")
    return 0


def cmd_demo(args) -> int:
    from usd_artbody.frontends.demo import run_demo

    with reporting(None):  # the demo prints its own progress, one line per step
        files = run_demo(args.output, pictures=not args.no_pictures)
    print("results:")
    for what, path in files.items():
        print(f"  {what:<10} {path}")
    return 0


def cmd_render(args) -> int:
    from usd_artbody.errors import CommandError
    from usd_artbody.stage.authoring import open_stage
    from usd_artbody.stage.render import render

    frames = None
    if args.frames:
        try:
            a, b = (int(x) for x in args.frames.split(":"))
        except ValueError:
            raise CommandError(f"--frames {args.frames!r} is not A:B") from None
        frames = (a, b)
    out = render(
        open_stage(args.stage, allow_outside=args.allow_outside),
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
    from usd_artbody.model.body import Body
    from usd_artbody.model.body_build import spec_from_body
    from usd_artbody.stage.authoring import atomic_output, open_stage

    stage = open_stage(args.stage, allow_outside=args.allow_outside)
    spec = spec_from_body(Body.find(stage))
    with atomic_output(args.output) as tmp:
        tmp.write_text(spec.dumps(), encoding="utf-8")
    print(f"{args.output}: {len(spec.joints)} joints")
    return 0


def cmd_export_bvh(args) -> int:
    from usd_artbody.animation.bvh_motion import bvh_from_body
    from usd_artbody.formats.bvh import write_bvh
    from usd_artbody.model.body import Body
    from usd_artbody.stage.authoring import open_stage

    stage = open_stage(args.stage, allow_outside=args.allow_outside)
    bvh = bvh_from_body(Body.find(stage))
    out = write_bvh(bvh, args.output)
    print(f"{out}: {len(bvh.joints)} joints, {bvh.frame_count} frame(s)")
    return 0


def cmd_export_mesh(args) -> int:
    from usd_artbody.formats.mesh_export import export_meshes
    from usd_artbody.stage.authoring import open_stage

    stage = open_stage(args.stage, allow_outside=args.allow_outside)
    n = export_meshes(stage, args.output, time=args.time)
    when = "default time" if args.time is None else f"time {args.time:g}"
    print(f"{args.output}: {n['meshes']} meshes, {n['triangles']} triangles at {when}")
    return 0


def cmd_edit(args) -> int:
    from usd_artbody.commands import registry
    from usd_artbody.frontends.script import format_command

    _check_record(args)
    cmd = registry.get(args.command)
    session = _open_session(args)
    params = {p.name: getattr(args, p.name) for p in cmd.params}
    line = format_command(cmd.name, params)
    result = session.run(cmd.name, params, line)
    out = _save(session, args)
    _record(args, [line])
    print(f"{out}: {result.message}")
    return 0


def cmd_run(args) -> int:
    from usd_artbody.frontends.script import read_script, run_script

    _check_record(args)
    if args.script == "-":
        text, source = sys.stdin.read(), "<stdin>"
    else:
        text, source = read_script(args.script), args.script
    if Path(args.stage).exists():
        session = _open_session(args)
        start = ""
    else:  # as the shell: a stage that does not exist yet starts empty ('new-body', 'import')
        from usd_artbody.commands.journal_store import EditSession

        session = EditSession.new(args.stage, journal=not args.no_journal)
        start = f" on a new stage ({args.stage} did not exist)"
    results = run_script(session, text, source)
    out = _save(session, args)
    _record(args, [r.line for r in results])
    for r in results:
        print(f"{source}:line {r.number}: {r.message}")
    print(f"{out}: ran {len(results)} line(s) of {source}{start}")
    return 0


def cmd_journal(args) -> int:
    from usd_artbody.commands.journal_store import EditSession
    from usd_artbody.errors import CommandError
    from usd_artbody.frontends.script import ParsedLine, run_parsed

    _check_record(args)
    session = EditSession.open(args.stage, strict=True, allow_outside=args.allow_outside)
    if session.store is None or not session.store.exists():
        raise CommandError(
            f"{args.stage}: no undo journal beside it ({Path(args.stage).name}.artbody-journal/"
            f" is made by artbody's editing commands): nothing to {args.command}"
        )
    journal = session.journal
    if args.list:
        for k, e in enumerate(journal.undo_stack, 1):
            print(f"{k:4}  done    {session.line_of(e)}")
        for k, e in enumerate(reversed(journal.redo_stack), len(journal.undo_stack) + 1):
            print(f"{k:4}  undone  {session.line_of(e)}")
        return 0
    if args.steps < 1:
        raise CommandError(f"{args.command}: --steps must be >= 1, got {args.steps}")
    parsed = ParsedLine(args.command, count=args.steps)
    res = run_parsed(session, parsed)
    out = session.save(args.output)
    _record(args, [res.line])
    left = f"{len(journal.undo_stack)} to undo, {len(journal.redo_stack)} to redo"
    print(f"{out}: {res.message} ({left})")
    return 0


def cmd_shell(args) -> int:
    from usd_artbody.frontends.shell import Shell

    shell = Shell(args.stage, journal=not args.no_journal, allow_outside=args.allow_outside)
    return shell.run()


def plugin_paths() -> tuple[list[Path], Path]:
    """The folders for ``PXR_PLUGINPATH_NAME`` (usdview plugin, schema plugin) and the one for
    ``PYTHONPATH`` (the folder above the ``usd_artbody`` package)."""
    import usd_artbody
    from usd_artbody.model import schema

    package = Path(usd_artbody.__file__).resolve().parent
    usdview = package / "frontends" / "usdview"
    return [usdview, Path(schema.PLUGIN_DIR).resolve()], package.parent


def cmd_usdview_plugin_path(args) -> int:
    import os
    import shlex

    plugins, python = plugin_paths()
    plug = os.pathsep.join(str(p) for p in plugins)
    if args.pythonpath:
        print(python)
    elif args.env:
        for var, value in (("PXR_PLUGINPATH_NAME", plug), ("PYTHONPATH", str(python))):
            print(f"export {var}={shlex.quote(value)}${{{var}:+:${var}}}")
    else:
        print(plug)
    return 0


_HANDLERS = {
    "new": cmd_new,
    "info": cmd_info,
    "fk": cmd_fk,
    "check": cmd_check,
    "export-skeleton": cmd_export_skeleton,
    "export-bvh": cmd_export_bvh,
    "export-mesh": cmd_export_mesh,
    "import": cmd_import,
    "export-skel": cmd_export_skel,
    "render": cmd_render,
    "demo": cmd_demo,
    "bind": cmd_bind,
    "bind-report": cmd_bind_report,
    "run": cmd_run,
    "undo": cmd_journal,
    "redo": cmd_journal,
    "shell": cmd_shell,
    "usdview-plugin-path": cmd_usdview_plugin_path,
}


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``artbody`` console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    handler = _HANDLERS.get(args.command, cmd_edit)
    np.set_printoptions(suppress=True)
    show = args.progress if args.progress is not None else sys.stderr.isatty()
    try:
        with reporting(stderr_reporter() if show else None):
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
