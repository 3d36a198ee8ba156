"""The ``artbody`` command line: a thin argparse adapter generated from the command registry.

Every registry command is a subcommand taking ``STAGE`` first, its params as options (or
positionals), and ``--json`` (print the command's Result data instead of its message: the
same JSON as the Python API, a script line or the shell give). Values may come before or
after options (``artbody key S J --time 10 -30``). Editing commands (``add-joint``, ``pose``,
``ik``...) write the result to ``-o OUT`` or back with ``--in-place``; read-only commands
(``info``, ``fk``, ``check``, ``bind-report``) and exports (``export-skel``, ``export-mesh``,
``export-skeleton``, ``export-bvh``, ``render``) only read STAGE. A Result that is not ok
(``check`` found errors, ``ik`` did not reach without ``--closest``) exits 1 and writes no
stage. File-level subcommands (``new``, ``import``, ``bind``, ``run``, ``undo``, ``redo``,
``shell``, ``demo``, ``usdview-plugin-path``) are small adapters here.

Outputs are written to a temporary file beside the target and renamed, so a failed run leaves
no file behind and never a half-written one. Errors print one line naming the file and the
joint (an unwritable output: the output path) and exit non-zero (``--verbose`` shows the
traceback); Python warnings print as one ``artbody: warning: ...`` line each.

Every subcommand that writes an edited stage also writes its undo journal beside it
(``OUT.artbody-journal/``, see :mod:`usd_artbody.commands.journal_store`), so ``artbody undo
STAGE`` and ``artbody redo STAGE`` work across invocations, and takes ``--record SCRIPT`` to
append the script line that reproduces the edit (``artbody run`` replays such scripts; see
:mod:`usd_artbody.frontends.script`). ``artbody shell STAGE`` is the interactive form.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
import warnings
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from usd_artbody import __version__
from usd_artbody.commands import registry
from usd_artbody.commands.registry import ValueParser
from usd_artbody.errors import ArtBodyError, CommandError
from usd_artbody.frontends.messages import user_text
from usd_artbody.progress import reporting, stderr_reporter

EXIT_ERROR = 1
EXIT_USAGE = 2
EXIT_INTERNAL = 3

# Subcommands with their own adapter below; every other registry command is generated.
_OWN = ("import", "import-rig", "bind")


def formats_help(role: str) -> str:
    """The file formats ``--help`` lists for *role* ("skeleton", "geometry"...), from the one
    format table."""
    from usd_artbody.formats import table

    return table.describe(role)


class _IntermixedSubparsers(argparse._SubParsersAction):
    """Subcommands whose words are parsed intermixed: values before or after options."""

    def __call__(
        self,
        parser: argparse.ArgumentParser,
        namespace: argparse.Namespace,
        values: str | Sequence[Any] | None,
        option_string: str | None = None,
    ) -> None:
        assert values is not None  # nargs=PARSER: the command word, then the words after it
        name, words = values[0], values[1:]
        if self.dest is not argparse.SUPPRESS:
            setattr(namespace, self.dest, name)
        try:
            sub = self._name_parser_map[name]
        except KeyError:
            choices = ", ".join(self._name_parser_map)
            raise argparse.ArgumentError(
                self, f"unknown command {name!r} (choose from {choices})"
            ) from None
        subnamespace, extra = sub.parse_known_intermixed_args(words, None)
        for key, value in vars(subnamespace).items():
            setattr(namespace, key, value)
        if extra:
            parser.error(f"unrecognized arguments: {' '.join(extra)}")


class _Parser(ValueParser):
    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.register("action", "parsers", _IntermixedSubparsers)

    def error(self, message: str) -> NoReturn:
        # One line, as for every other error; the usage is one --help away.
        self.exit(
            EXIT_USAGE, f"{self.prog}: error: {user_text(message)} (see '{self.prog} --help')\n"
        )


def _add_output(p: argparse.ArgumentParser, required: bool = True) -> None:
    g = p.add_mutually_exclusive_group(required=required)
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


def _add_json(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--json",
        action="store_true",
        help="print the command's result as JSON (the same in every front end)",
    )


def _fileformat_help() -> str:
    from usd_artbody.fileformat.cli_commands import FORMAT_ARGS_HELP

    return FORMAT_ARGS_HELP


def build_parser() -> argparse.ArgumentParser:
    """The ``artbody`` parser: global options, the adapters, one subcommand per command."""
    parser = _Parser(
        prog="artbody",
        description="Articulated bodies on OpenUSD stages: build, inspect and edit typed, "
        "limited joint trees (after Choi, 'Articulated Body Editing System', 1997).",
        epilog="JOINT is a unique joint name, a prim path or #ID. Values may come before or "
        "after options. Run 'artbody CMD --help' for one command. " + _fileformat_help(),
    )
    parser.add_argument("--version", action="version", version=f"usd-artbody {__version__}")
    parser.add_argument("--verbose", action="store_true", help="show tracebacks on errors")
    parser.add_argument(
        "--max-prims", type=int, default=None, metavar="N",
        help="prims a USD input may compose (default 100,000; refuses reference bombs)",
    )  # fmt: skip
    parser.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="one line per finished step on stderr for work that takes over a second "
        "(default: when stderr is a terminal)",
    )
    parser.add_argument(
        "--lock-timeout",
        type=_seconds,
        default=None,
        metavar="SECONDS",
        help="how long to wait for another process editing the same stage (default: "
        "$ARTBODY_LOCK_TIMEOUT, else 10)",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    from usd_artbody.fileformat.cli_commands import add_parsers as add_fileformat_parsers

    add_fileformat_parsers(sub)  # 'cat' and 'check-plugin'
    from usd_artbody.frontends.editor import server as editor_server

    p = sub.add_parser(
        "edit",
        help="edit a stage in the browser: joints over the geometry, sliders, keys, IK, bind",
        description=editor_server.DESCRIPTION,
    )
    editor_server.add_arguments(p)
    p.set_defaults(handler=editor_server.run)

    from usd_artbody.batch.cli import add_parser as add_batch_parser

    add_batch_parser(sub)  # 'batch' (Dask is imported only when it runs)

    p = sub.add_parser(
        "demo",
        help="run the paper's experiment on built-in data: skeleton, binding, walk, pictures",
        description="Run the paper's experiment (section 5) on built-in data: a human model of "
        "separate parts, the 20-joint skeleton calibrated onto it, skin-skeleton binding, a "
        "keyed walk cycle; writes demo.usda, demo.usdz, demo_physics.usda (UsdPhysics), the "
        "binding report and pictures (they need the render extra: pip install "
        "'usd-artbody[render]'). examples/ragdoll/ragdoll.py DIR then drops the body in MuJoCo "
        "as a ragdoll (ragdoll.gif).",
    )
    p.add_argument(
        "-o",
        "--output",
        default="artbody_demo",
        metavar="DIR",
        help="folder for the results (default: ./artbody_demo)",
    )
    p.add_argument("--no-pictures", action="store_true", help="skip the PNG and GIF")

    nb = registry.get("new-body")
    p = sub.add_parser(
        "new",
        help="create a stage holding a new articulated body",
        description="create a stage holding a new articulated body: 'new-body' on a new stage. "
        f"--from reads a skeleton file: {formats_help('skeleton')}",
    )
    p.add_argument("output", metavar="OUT.usda", help="the stage to write (.usda/.usdc/.usd)")
    registry.add_arguments(p, nb)
    _add_json(p)
    _add_journal_options(p)

    imp = registry.get("import")
    p = sub.add_parser(
        "import",
        help=imp.help,
        description=imp.description + ". Writes a "
        "new stage: the body prim with one Mesh per faceset under /<Body>/Geom.",
    )
    registry.add_arguments(p, imp)
    p.add_argument("-o", "--output", required=True, metavar="OUT.usda")
    _add_json(p)
    _add_journal_options(p)

    rig = registry.get("import-rig")  # makes a new stage, as 'import'
    p = sub.add_parser("import-rig", help=rig.help, description=rig.description)
    registry.add_arguments(p, rig)
    p.add_argument("-o", "--output", required=True, metavar="OUT.usda")
    _add_json(p)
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
        "pieces under its joints. --json prints the binding report.",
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
        help="make a new stage: a template (human20, quadruped) or a skeleton file: "
        + formats_help("skeleton"),
    )
    _add_output(p, required=False)
    _add_json(p)

    for cmd in registry.all_commands():
        if cmd.name in _OWN:
            continue
        p = sub.add_parser(cmd.name, help=cmd.help, description=cmd.description)
        what = "the stage to edit" if cmd.edits else "the stage to read (not changed)"
        p.add_argument("stage", metavar="STAGE", help=what)
        registry.add_arguments(p, cmd)
        if not any(q.name == "allow_outside" for q in cmd.params):  # else that one covers STAGE
            _add_allow_outside(p)
        _add_json(p)
        if cmd.edits:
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
        "'import'); -o OUT or --in-place writes it (needed when the script edits). Read-only "
        "lines (info, fk, check, the exports) print their result, as JSON with --json.",
    )
    p.add_argument("stage", metavar="STAGE", help="the stage to edit (missing: an empty one)")
    p.add_argument("script", metavar="SCRIPT", help="the script file ('-': standard input)")
    _add_allow_outside(p)
    _add_output(p, required=False)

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
        "output options (read-only ones too: 'info', 'fk', 'check', exports; '--json' on any), "
        "'help [CMD]', 'time [T|default]' (the current time, used by "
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
        "usdview's Python must also import usd_artbody and its dependencies (numpy, trimesh, "
        "scipy, robust-laplacian; never usd-core, whose pxr has no Usdviewq): when it is not "
        "this Python, append the folder printed by --pythonpath to its PYTHONPATH.",
    )
    g = p.add_mutually_exclusive_group()
    g.add_argument(
        "--pythonpath",
        action="store_true",
        help="print a folder holding usd_artbody and no pxr instead (to append to PYTHONPATH): "
        "the folder above the package, or, when that is a site-packages with usd-core's pxr, "
        "a folder in the user cache with a link to the package",
    )
    g.add_argument(
        "--env", action="store_true", help="print both as sh 'export' lines appending, for eval"
    )


def _seconds(text: str) -> float:
    """A ``--lock-timeout``: a finite number of seconds >= 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds") from None
    if not (value >= 0 and value != float("inf")):
        raise argparse.ArgumentTypeError(f"{text!r}: give a finite number of seconds >= 0")
    return value


@contextlib.contextmanager
def _lock_timeout(seconds: float | None) -> Iterator[None]:
    """``--lock-timeout`` for this run: every stage lock taken (opening STAGE, saving OUT)
    waits *seconds*. The lock module reads ``ARTBODY_LOCK_TIMEOUT``; it is set for the run and
    restored after (None: unchanged)."""
    from usd_artbody.stage.stage_lock import TIMEOUT_ENV

    if seconds is None:
        yield
        return
    old = os.environ.get(TIMEOUT_ENV)
    os.environ[TIMEOUT_ENV] = repr(seconds)
    try:
        yield
    finally:
        if old is None:
            os.environ.pop(TIMEOUT_ENV, None)
        else:
            os.environ[TIMEOUT_ENV] = old


def _print_warnings(session, start: int = 0) -> int:
    """Print the session's warnings from *start* on, one ``artbody: warning:`` line each;
    returns how many there are now (the next *start*)."""
    for w in session.warnings[start:]:
        print(f"artbody: warning: {user_text(' '.join(str(w).split()))}", file=sys.stderr)
    return len(session.warnings)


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


def _open_session(args):
    from usd_artbody.commands.journal_store import EditSession

    session = EditSession.open(
        args.stage,
        journal=not args.no_journal,
        allow_outside=args.allow_outside,
        lock_timeout=args.lock_timeout,
    )
    args.warned = _print_warnings(session)
    return session


def _save(session, args) -> Path:
    """Write the edited stage to -o OUT or back to STAGE (--in-place, with STAGE.bak), then
    print the warnings the save added (a journal left to complete on the next edit)."""
    if getattr(args, "in_place", False):
        out = session.save(Path(args.stage), backup=not args.no_backup)
    else:
        out = session.save(args.output)
    args.warned = _print_warnings(session, getattr(args, "warned", 0))
    return out


def _params(args, cmd: registry.Command) -> dict[str, Any]:
    return {p.name: getattr(args, p.name) for p in cmd.params}


def _print_json(result: registry.Result) -> None:
    print(json.dumps(result.to_json(), indent=2))


def _finish_edit(args, session, lines: list[str], result: registry.Result) -> int:
    """Save an edit whose Result is ok and print it; refuse (nothing written) when not ok."""
    if args.json:
        _print_json(result)
    if not result.ok:
        raise CommandError(f"{result.message}; nothing written")
    out = _save(session, args)
    _record(args, lines)
    if not args.json:
        print(f"{out}: {result.message}")
    return 0


def cmd_read(args) -> int:
    """A read-only or export command: open STAGE, run it, print its Result (no save)."""
    from usd_artbody.commands import Editor
    from usd_artbody.formats.usd.assets import open_stage

    cmd = registry.get(args.command)
    stage = open_stage(args.stage, allow_outside=args.allow_outside)
    result = Editor(stage).run(cmd.name, **_params(args, cmd))
    if args.json:
        _print_json(result)
    elif result.message:
        print(result.message)
    return 0 if result.ok else EXIT_ERROR


def cmd_edit(args) -> int:
    from usd_artbody.frontends.script import format_command

    _check_record(args)
    cmd = registry.get(args.command)
    session = _open_session(args)
    params = _params(args, cmd)
    line = format_command(cmd.name, params)
    return _finish_edit(args, session, [line], session.run(cmd.name, params, line))


def cmd_new(args) -> int:
    """``new OUT``: 'new-body' on a new stage, saved to OUT."""
    from usd_artbody.commands.journal_store import EditSession
    from usd_artbody.frontends.script import format_command

    _check_record(args)
    cmd = registry.get("new-body")
    session = EditSession.new(journal=not args.no_journal)
    params = _params(args, cmd)
    line = format_command(cmd.name, params)
    return _finish_edit(args, session, [line], session.run(cmd.name, params, line))


def cmd_import(args) -> int:
    """``import GEOMETRY -o OUT`` and ``import-rig RIG -o OUT``: the command on a new stage."""
    from usd_artbody.commands.journal_store import EditSession
    from usd_artbody.frontends.script import format_command

    _check_record(args)
    cmd = registry.get(args.command)
    session = EditSession.new(journal=not args.no_journal)
    params = _params(args, cmd)
    line = format_command(cmd.name, params)
    return _finish_edit(args, session, [line], session.run(cmd.name, params, line))


def cmd_bind(args) -> int:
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
    from usd_artbody.commands.journal_store import EditSession
    from usd_artbody.frontends.script import format_command
    from usd_artbody.model.skeleton_spec import TEMPLATES

    _check_record(args)
    session = EditSession.new(journal=not args.no_journal)
    source = "template" if args.skeleton in TEMPLATES else "from_file"
    made = {source: args.skeleton, "allow_outside": args.allow_outside}
    lines = [format_command("new-body", made)]
    session.run("new-body", made, lines[0])
    params = _params(args, registry.get("bind"))
    params["geometry"] = args.target
    same = (
        Path(args.skeleton).is_file()
        and Path(args.skeleton).resolve() == Path(args.target).resolve()
    )
    if same and params["calibrate"] == "axis" and not params["no_calibrate"]:
        params["no_calibrate"] = True  # a skeleton from the geometry's own file is aligned
    lines.append(format_command("bind", params))
    result = session.run("bind", params, lines[1])
    args.in_place = False
    return _finish_edit(args, session, lines, result)


def cmd_demo(args) -> int:
    from usd_artbody.frontends.demo import run_demo

    with reporting(None):  # the demo prints its own progress, one line per step
        files = run_demo(args.output, pictures=not args.no_pictures)
    print("results:")
    for what, path in files.items():
        print(f"  {what:<10} {path}")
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
    results = run_script(
        session, text, source, also=(args.output,), allow_outside=args.allow_outside
    )
    edits = [r.line for r in results if r.changed]
    if session.dirty and not (args.output or args.in_place):
        raise CommandError(
            f"{source} edits {args.stage}: give -o OUT or --in-place to write it; nothing written"
        )
    out = _save(session, args) if session.dirty or args.output or args.in_place else None
    _record(args, edits)
    for r in results:
        if r.json:
            print(json.dumps(r.data, indent=2))
        else:
            print(f"{source}:line {r.number}: {r.message}")
    where = f"{out}: " if out is not None else f"{args.stage}: not changed, "
    print(f"{where}ran {len(results)} line(s) of {source}{start}")
    return 0


def cmd_journal(args) -> int:
    from usd_artbody.commands.journal_store import EditSession
    from usd_artbody.frontends.script import ParsedLine, run_parsed

    _check_record(args)
    session = EditSession.open(
        args.stage, strict=True, allow_outside=args.allow_outside, lock_timeout=args.lock_timeout
    )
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
    out = _save(session, args)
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
    ``PYTHONPATH`` (:func:`usdview_python_folder`)."""
    import usd_artbody
    from usd_artbody.model import schema

    package = Path(usd_artbody.__file__).resolve().parent
    usdview = package / "frontends" / "usdview"
    return [usdview, Path(schema.PLUGIN_DIR).resolve()], usdview_python_folder(package)


def usdview_python_folder(package: Path, cache: Path | None = None) -> Path:
    """A folder that imports *package* (``usd_artbody``) and holds no ``pxr``, for usdview's
    ``PYTHONPATH``: usdview's own ``pxr`` (with ``Usdviewq``) must not be hidden by usd-core's.

    The folder above the package when it holds no ``pxr`` (a checkout, an editable install);
    else (a site-packages beside usd-core) ``CACHE/usd-artbody/usdview-python-HASH/`` with a
    symbolic link ``usd_artbody`` to the package (*cache*: ``$XDG_CACHE_HOME`` or ``~/.cache``;
    HASH names the install, so two environments do not share one folder).
    """
    import hashlib

    parent = package.parent
    if not (parent / "pxr").exists():
        return parent
    if cache is None:
        cache = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    digest = hashlib.sha256(str(package).encode()).hexdigest()[:12]
    folder = cache / "usd-artbody" / f"usdview-python-{digest}"
    link = folder / package.name
    try:
        if link.is_symlink() and link.resolve() == package:
            return folder
        folder.mkdir(parents=True, exist_ok=True)
        if link.is_symlink() or link.exists():
            link.unlink()
        link.symlink_to(package, target_is_directory=True)
    except OSError as exc:
        raise CommandError(
            f"usd_artbody is installed beside usd-core's pxr ({parent}), which must not go on "
            f"usdview's PYTHONPATH, and the folder linking to it cannot be made ({folder}: "
            f"{exc.strerror or exc}): install usd-artbody into usdview's Python instead "
            "(pip install --no-deps usd-artbody, then numpy trimesh scipy robust-laplacian)"
        ) from None
    return folder


def cmd_usdview_plugin_path(args) -> int:
    import shlex

    plugins, python = plugin_paths()
    plug = os.pathsep.join(str(p) for p in plugins)
    if args.pythonpath:
        print(python)
    elif args.env:
        # Appended: usdview's own plugins and its pxr (on PYTHONPATH in a USD build) come first.
        for var, value in (("PXR_PLUGINPATH_NAME", plug), ("PYTHONPATH", str(python))):
            print(f"export {var}=${{{var}:+${var}{os.pathsep}}}{shlex.quote(value)}")
    else:
        print(plug)
    return 0


_HANDLERS = {
    "new": cmd_new,
    "import": cmd_import,
    "import-rig": cmd_import,
    "demo": cmd_demo,
    "bind": cmd_bind,
    "run": cmd_run,
    "undo": cmd_journal,
    "redo": cmd_journal,
    "shell": cmd_shell,
    "usdview-plugin-path": cmd_usdview_plugin_path,
}


def _handler(name: str):
    if name in _HANDLERS:
        return _HANDLERS[name]
    return cmd_edit if registry.get(name).edits else cmd_read


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """``warnings.showwarning`` for the CLI: one ``artbody: warning: ...`` line."""
    text = " ".join(str(message).split())
    print(f"artbody: warning: {user_text(text)}", file=sys.stderr)


def _output_of(args) -> str | None:
    """The file the user asked the command to write (``-o OUT``, or STAGE ``--in-place``)."""
    if getattr(args, "in_place", False):
        return getattr(args, "stage", None) or getattr(args, "target", None)
    out = getattr(args, "output", None)
    return None if out is None else str(out)


def _os_error_line(args, exc: OSError) -> str:
    """One line for an OSError: the user's output path when the failure is writing it (the
    temporary file beside it included), else the file the system named."""
    out = _output_of(args)
    name = exc.filename
    reason = exc.strerror or str(exc)
    if out is not None and (
        name is None or Path(os.fsdecode(name)).resolve().parent == Path(out).resolve().parent
    ):
        return f"cannot write {out}: {reason}"
    return f"{os.fsdecode(name) if name else getattr(args, 'stage', '?')}: {reason}"


def _error_line(args, message: str) -> str:
    msg = user_text(message)
    stage = getattr(args, "stage", None)
    if stage and stage not in msg and not msg.startswith("cannot write "):
        msg = f"{stage}: {msg}"
    return f"artbody {args.command}: error: {msg}"


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``artbody`` console script; returns the exit status."""
    with warnings.catch_warnings():
        warnings.showwarning = _show_warning
        parser = build_parser()
        args = parser.parse_args(argv)
        return _main(args)


def _main(args) -> int:
    from usd_artbody.commands.export_commands import PICTURES_NEED, missing_matplotlib
    from usd_artbody.formats.usd.budget import composition_budget

    np.set_printoptions(suppress=True)
    show = args.progress if args.progress is not None else sys.stderr.isatty()
    try:
        with (
            reporting(stderr_reporter() if show else None),
            composition_budget(args.max_prims),
            _lock_timeout(args.lock_timeout),
        ):
            return (getattr(args, "handler", None) or _handler(args.command))(args)
    except ArtBodyError as exc:
        if args.verbose:
            raise
        print(_error_line(args, str(exc)), file=sys.stderr)
        return EXIT_ERROR
    except BrokenPipeError:  # output piped into head & co.
        return 0
    except OSError as exc:  # an unwritable output, a full disk: the user's path, one line
        if args.verbose:
            raise
        print(f"artbody {args.command}: error: {_os_error_line(args, exc)}", file=sys.stderr)
        return EXIT_ERROR
    except ModuleNotFoundError as exc:
        if args.verbose or not missing_matplotlib(exc):
            raise
        print(f"artbody {args.command}: error: {PICTURES_NEED}", file=sys.stderr)
        return EXIT_ERROR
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
