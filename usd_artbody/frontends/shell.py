"""``artbody shell STAGE``: an interactive shell over the one command registry.

::

    $ artbody shell human.usda
    human.usda @default> time 4
    human.usda @4> pose l_elbow -45          # at the current time: pose l_elbow -45 --time 4
    posed #7 l_elbow: rotY=-45 at time 4
    human.usda* @4> undo
    human.usda* @4> history
    human.usda* @4> save

Commands are the script syntax of :mod:`usd_artbody.frontends.script` (the CLI's
subcommands without STAGE and the output options: edits, and the read-only ``info``, ``fk``,
``check`` and exports, at the current time; ``--json`` prints a command's result as JSON),
plus:

``help [CMD]``, ``time [T|default]`` (the current
time: commands with a ``--time`` option use it when the line gives none), ``undo [N]``,
``redo [N]`` (reaching back into the stage's journal from earlier runs), ``history`` (this
session's commands as canonical script lines: paste them into a script), ``save [PATH]``
(atomic; writes the journal beside the file; a PATH becomes the session's file), ``quit``.

The prompt shows the stage file, ``*`` when there are unsaved edits, and the current time. Tab
completes command names, options, choices and joint names (and ``#ids``, prim paths) when
``readline`` is there. With standard input not a terminal the shell prints no prompts, reads
to the end, warns about unsaved edits and exits 1 if any line failed.
"""

from __future__ import annotations

import cmd
import glob
import json
import shlex
import sys
from pathlib import Path
from typing import IO, Any

from usd_artbody.commands import registry
from usd_artbody.commands.journal_store import EditSession
from usd_artbody.errors import ArtBodyError, CommandError
from usd_artbody.frontends.messages import user_text
from usd_artbody.frontends.script import (
    editing_commands,
    format_number,
    parse_words,
    run_parsed,
    split_words,
)

BUILTINS = {
    "help": "help [CMD]: list the commands, or show one command's options",
    "time": "time [T|default]: show or set the current time (used by --time options)",
    "undo": "undo [N]: undo the last N edits (default 1)",
    "redo": "redo [N]: redo the last N undone edits",
    "history": "history: this session's commands, as script lines",
    "save": "save [PATH]: write the stage (atomically) and its journal; PATH: save as",
    "quit": "quit: leave (asks again when there are unsaved edits)",
    "exit": "exit: the same as quit",
}


class Shell(cmd.Cmd):
    """The REPL (a :class:`cmd.Cmd`): see the module docstring.

    Parameters
    ----------
    path
        The stage file (a file that does not exist yet is created by the first ``save``).
    stdin, stdout, stderr
        Streams (default: the process's); drive the shell by passing a text stream as *stdin*.
    journal
        Read and write the stage's undo journal (``STAGE.artbody-journal/``).
    interactive
        Print prompts and ask before quitting with unsaved edits (default: stdin is a tty).
    allow_outside
        Let the stage's sublayers, references, payloads and clips reach outside its folder.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        stdin: IO[str] | None = None,
        stdout: IO[str] | None = None,
        stderr: IO[str] | None = None,
        journal: bool = True,
        interactive: bool | None = None,
        allow_outside: bool = False,
    ) -> None:
        super().__init__(completekey="tab", stdin=stdin, stdout=stdout)
        self.err = stderr if stderr is not None else sys.stderr
        tty = stdin is None and sys.stdin.isatty()
        self.interactive = tty if interactive is None else interactive
        self.use_rawinput = self.interactive and stdin is None
        path = Path(path)
        if path.exists():
            self.session = EditSession.open(path, journal=journal, allow_outside=allow_outside)
        else:
            self.session = EditSession.new(path, journal=journal)
        # lines read and write files only in the stage's folder unless the command line allowed
        self.confine = registry.PathConfinement.of(path, allow_outside=allow_outside)
        self.time: float | None = None
        self.lines: list[str] = []
        self.failures = 0
        self._leave_armed = False
        self._update_prompt()

    # -- the loop -------------------------------------------------------------------------------
    def run(self) -> int:
        """Read and run commands to ``quit`` or the end of input; the exit status."""
        for w in self.session.warnings:
            self._error(f"warning: {w}")
        if self.use_rawinput:
            try:
                import readline

                readline.set_completer_delims(" \t\n")
            except ImportError:  # no readline (Windows): no completion
                pass
        if self.interactive:
            new = "" if self.session.stage.GetRootLayer().realPath else " (new: 'save' writes it)"
            self._say(
                f"artbody shell on {self.session.path}{new}: 'help' lists the commands, "
                "Tab completes, 'quit' leaves"
            )
        while True:
            try:
                self.cmdloop()
                break
            except KeyboardInterrupt:
                self._say("^C (type quit to leave)")
        return 1 if self.failures and not self.interactive else 0

    @property
    def prompt_text(self) -> str:
        """The prompt: stage file, ``*`` for unsaved edits, current time."""
        name = self.session.path.name if self.session.path else "(unsaved)"
        mark = "*" if self.session.dirty else ""
        when = "default" if self.time is None else format_number(self.time)
        return f"{name}{mark} @{when}> "

    def _update_prompt(self) -> None:
        self.prompt = self.prompt_text if self.interactive else ""

    def _say(self, text: str) -> None:
        self.stdout.write(text + "\n")

    def _error(self, text: str) -> None:
        self.err.write(text + "\n")
        self.err.flush()

    def emptyline(self) -> bool:  # cmd.Cmd repeats the last command: we do nothing
        return False

    def onecmd(self, line: str) -> bool:
        if line == "EOF":
            if self.interactive:
                self._say("")
            return self._leave()
        try:
            words = split_words(line)
        except ValueError as exc:
            self.failures += 1
            self._error(f"error: {exc}")
            return False
        if not words:
            return False
        if words[0] not in ("quit", "exit"):
            self._leave_armed = False
        try:
            return self._dispatch(words)
        except ArtBodyError as exc:
            self.failures += 1
            self._error(f"error: {user_text(str(exc))}")
        except Exception as exc:  # a bug: report it and keep the session
            self.failures += 1
            self._error(f"internal error: {type(exc).__name__}: {exc}")
        return False

    def postcmd(self, stop: bool, line: str) -> bool:
        self._update_prompt()
        return stop

    def _dispatch(self, words: list[str]) -> bool:
        head, rest = words[0], words[1:]
        if head in ("quit", "exit"):
            return self._leave()
        if head == "help":
            self._help(rest)
        elif head == "time":
            self._time(rest)
        elif head == "history":
            for k, text in enumerate(self.lines, 1):
                self._say(f"{k:4}  {text}")
        elif head == "save":
            self._save(rest)
        else:
            self._command(words)
        return False

    def _leave(self) -> bool:
        if self.session.dirty:
            if self.interactive and not self._leave_armed:
                self._leave_armed = True
                self._error("unsaved edits: 'save' keeps them, 'quit' again leaves without")
                return False
            self._error("warning: unsaved edits discarded")
        return True

    # -- built-ins ------------------------------------------------------------------------------
    def _help(self, rest: list[str]) -> None:
        if rest:
            name = rest[0]
            if name in BUILTINS:
                self._say(BUILTINS[name])
                return
            c = registry.get(name)
            self._say(registry.build_parser(c, prog=c.name).format_help().rstrip())
            return
        groups: dict[str, list[str]] = {}
        for c in editing_commands():
            groups.setdefault(c.group, []).append(c.name)
        self._say("Commands ('help CMD' shows its options; --json prints a result as JSON):")
        for group, names in groups.items():
            self._say(f"  {group:<10} {' '.join(names)}")
        self._say("Shell: " + ", ".join(text.split(":")[0] for text in BUILTINS.values()))
        self._say("JOINT is a unique name, a prim path or #ID.")

    def _time(self, rest: list[str]) -> None:
        if len(rest) > 1:
            raise CommandError("time: takes one value (a time code, or default)")
        if rest:
            if rest[0].lower() in ("default", "none"):
                self.time = None
            else:
                try:
                    value = float(rest[0])
                except ValueError:
                    raise CommandError(f"time: {rest[0]!r} is not a time code") from None
                if value != value or value in (float("inf"), float("-inf")):
                    raise CommandError("time: must be a finite number")
                self.time = value
        self._say(f"time {'default' if self.time is None else format_number(self.time)}")

    def _save(self, rest: list[str]) -> None:
        if len(rest) > 1:
            raise CommandError("save: takes one path at most")
        if rest and not self.confine.allows(rest[0]):
            where = " and ".join(self.confine.roots)
            raise CommandError(
                f"save: {rest[0]!r} leads outside {where}; shell lines write only in the "
                "stage's folder; refused without --allow-outside on the command line"
            )
        out = self.session.save(rest[0] if rest else None)
        self._say(f"saved {out}")

    def _command(self, words: list[str]) -> None:
        head = words[0]
        c = next((c for c in editing_commands() if c.name == head), None)
        if c is not None and self.time is not None:
            has_time = any(p.name == "time" and not p.positional for p in c.params)
            given = any(  # a time, or render's frame range instead of one
                w in ("--time", "--frames") or w.startswith(("--time=", "--frames="))
                for w in words[1:]
            )
            if has_time and not given:
                words = [*words, "--time", format_number(self.time)]
        result = run_parsed(self.session, parse_words(words), strict=False, confine=self.confine)
        if result.changed:
            self.lines.append(result.line)
        if result.json:
            self._say(json.dumps(result.data, indent=2))
        if not result.ok:
            self.failures += 1
            self._error(f"error: {user_text(result.message)}")
        elif not result.json:
            self._say(result.message)

    # -- completion -----------------------------------------------------------------------------
    # typeshed declares Cmd.complete -> list[str] | None; it returns one match (a str) or None
    def complete(self, text: str, state: int) -> str | None:  # type: ignore[override]
        """readline's completer: as :class:`cmd.Cmd`'s, with a space after a unique match."""
        if state == 0:
            super().complete(text, 0)
            matches = self.completion_matches
            assert matches is not None  # Cmd.complete(text, 0) just stored the completer's list
            if len(matches) == 1 and not matches[0].endswith("/"):
                self.completion_matches = [matches[0] + " "]
        matches = self.completion_matches
        assert matches is not None  # set by the state-0 call that starts every completion
        try:
            return matches[state]
        except IndexError:
            return None

    def completenames(self, text: str, *ignored: Any) -> list[str]:
        names = sorted({c.name for c in editing_commands()} | set(BUILTINS))
        return [n for n in names if n.startswith(text)]

    def complete_help(self, text: str, line: str, begidx: int, endidx: int) -> list[str]:
        return self.completenames(text)

    def complete_save(self, text: str, line: str, begidx: int, endidx: int) -> list[str]:
        return sorted(glob.glob(glob.escape(text) + "*"))

    def completedefault(self, text: str, line: str, begidx: int, endidx: int) -> list[str]:
        return self._complete_args(text, line[:begidx])

    def completions(self, line: str) -> list[str]:
        """What Tab offers at the end of *line* (the same logic readline calls)."""
        stripped = line.lstrip()
        text = "" if not stripped or stripped[-1].isspace() else stripped.split()[-1]
        begidx = len(stripped) - len(text)
        if begidx == 0:
            return self.completenames(text)
        head = stripped.split()[0]
        if head == "help":
            return self.complete_help(text, stripped, begidx, len(stripped))
        if head == "save":
            return self.complete_save(text, stripped, begidx, len(stripped))
        return self.completedefault(text, stripped, begidx, len(stripped))

    def _complete_args(self, text: str, before: str) -> list[str]:
        try:
            words = shlex.split(before)
            c = registry.get(words[0])
        except (ValueError, IndexError, CommandError):
            return []
        options = {p.flag: p for p in c.params if not p.positional}
        if text.startswith("--"):
            return sorted(f for f in options if f.startswith(text))
        prev = words[-1] if len(words) > 1 else None
        if prev in options and options[prev].kind != "bool":
            return self._values(options[prev], text)
        index, i = 0, 1
        while i < len(words):
            w = words[i]
            i += 1
            p = options.get(w)
            if p is None:
                index += 1
            elif p.kind in ("floats", "limits"):
                while i < len(words) and not words[i].startswith("--"):
                    i += 1
            elif p.kind != "bool":
                i += 3 if p.kind == "vec3" else 1
        positional = [p for p in c.params if p.positional]
        if index < len(positional):
            return self._values(positional[index], text)
        return []

    def _values(self, p: registry.Param, text: str) -> list[str]:
        if p.kind == "choice":
            return [v for v in p.choices if v.startswith(text)]
        if p.kind == "path":
            return sorted(glob.glob(glob.escape(text) + "*"))
        if p.kind != "joint":
            return []
        from usd_artbody.model.body import Body

        try:
            joints = Body.find(self.session.stage).joints()
        except ArtBodyError:
            return []
        if text.startswith("#"):
            found = [f"#{j.id}" for j in joints]
        elif text.startswith("/"):
            found = [str(j.path) for j in joints]
        else:
            found = [j.name for j in joints]
        return sorted(v for v in found if v.startswith(text))


def main(path: str, journal: bool = True) -> int:
    """Run the shell on *path* with the process's streams."""
    return Shell(path, journal=journal).run()
