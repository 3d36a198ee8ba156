"""The one registry of commands shared by every front end (Python, CLI, scripts, usdview).

A :class:`Command` has a name (as typed on the command line: ``add-joint``), typed
:class:`Param` s with help text, a menu group for usdview, and a function
``run(ctx, **params) -> Result``. Joints are named by reference strings (a unique name, a prim
path or ``#id``) and resolved to prims when the command runs. Front ends build their argument
parsers from the params (:func:`build_parser`), so a command reads the same everywhere.

The registry is the only door: read-only commands (``info``, ``fk``, ``check``) and exports
(``export-skel``, ``render``...) are registered too, with ``edits=False`` (no journal entry, no
undo, no save). A command's :class:`Result` is what ``--json`` prints in every front end
(:meth:`Result.to_json`); a Result that is not ``ok`` (``check`` found errors, ``ik`` did not
reach) makes the front end exit non-zero, and an editing command's failed Result changes
nothing.
"""

from __future__ import annotations

import argparse
import math
import os
import re
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, NoReturn

from usd_artbody.errors import CommandError

# Param kinds and how they read from text.
KINDS = (
    "joint",
    "name",
    "str",
    "float",
    "int",
    "floats",
    "strs",
    "vec3",
    "limits",
    "choice",
    "bool",
    "path",
)


@dataclass(frozen=True)
class Param:
    """One parameter of a command.

    ``kind`` is one of: ``joint`` (a joint reference), ``name``, ``str``, ``path`` (a file),
    ``float``, ``int``, ``floats`` (one or more), ``strs`` (a repeatable option, one value
    per use: ``--exclude 'eye*' --exclude jaw``), ``vec3`` (three floats), ``limits``
    (``MIN:MAX`` per DOF), ``choice`` (one of ``choices``), ``bool`` (a flag).
    """

    name: str
    kind: str
    help: str
    positional: bool = False
    required: bool = False
    default: Any = None
    choices: tuple[str, ...] = ()
    metavar: str | None = None
    option: str | None = None
    short: str | None = None
    aliases: tuple[str, ...] = ()

    @property
    def flag(self) -> str:
        """The option as typed (``--from`` for ``from_file`` when *option* says so)."""
        return self.option or "--" + self.name.replace("_", "-")

    @property
    def label(self) -> str:
        """How messages name the param: its flag, or its metavar when positional."""
        return (self.metavar or self.name.upper()) if self.positional else self.flag


@dataclass
class Result:
    """What a command reports: a message for people and data for scripts.

    ``data`` is what ``--json`` prints, in every front end (:meth:`to_json` makes it plain
    JSON: numpy values and tuples become numbers and lists). ``ok`` False (``check`` found
    errors, ``ik`` did not reach) makes front ends exit non-zero.
    """

    message: str = ""
    data: Any = field(default_factory=dict)
    ok: bool = True

    def to_json(self) -> Any:
        """``data`` as plain JSON values (what ``--json`` prints)."""
        return jsonable(self.data)


def jsonable(value: Any) -> Any:
    """*value* with numpy scalars and arrays, tuples and paths as plain JSON values."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if hasattr(value, "tolist"):  # numpy arrays and scalars
        return jsonable(value.tolist())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    return value


@dataclass(frozen=True)
class Command:
    """A registered command."""

    name: str
    help: str
    params: tuple[Param, ...]
    run: Callable[..., Result]
    group: str = "Joints"
    description: str = ""
    edits: bool = True

    @property
    def py_name(self) -> str:
        return self.name.replace("-", "_")


REGISTRY: dict[str, Command] = {}


def command(
    name: str,
    help: str,
    params: list[Param] | tuple[Param, ...] = (),
    group: str = "Joints",
    description: str = "",
    edits: bool = True,
) -> Callable[[Callable[..., Result]], Callable[..., Result]]:
    """Decorator registering ``fn(ctx, **params) -> Result`` as the command *name*.

    ``edits=False``: the command only reads the stage (and may write other files): it makes no
    journal entry, no undo step, and front ends do not save the stage after it.
    """

    def deco(fn: Callable[..., Result]) -> Callable[..., Result]:
        if name in REGISTRY:
            raise RuntimeError(f"command {name!r} registered twice")
        REGISTRY[name] = Command(name, help, tuple(params), fn, group, description or help, edits)
        return fn

    return deco


def get(name: str) -> Command:
    """The command called *name* (``add-joint`` or ``add_joint``)."""
    _load()
    cmd = REGISTRY.get(name) or REGISTRY.get(name.replace("_", "-"))
    if cmd is None:
        raise CommandError(f"unknown command {name!r} (see 'artbody --help')")
    return cmd


def all_commands() -> list[Command]:
    _load()
    return list(REGISTRY.values())


def _load() -> None:
    # Importing the command modules registers their commands.
    from usd_artbody.commands import (  # noqa: F401
        animation_commands,
        binding_commands,
        body_commands,
        export_commands,
        geometry_commands,
        ik_commands,
        inspect_commands,
        interchange_commands,
        motion_commands,
        physics_commands,
    )


def _limit_pair(text: str) -> tuple[float, float]:
    try:
        lo, hi = text.split(":")
        return float(lo), float(hi)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not MIN:MAX") from None


def add_arguments(parser: argparse.ArgumentParser, cmd: Command) -> None:
    """Add *cmd*'s params to an argparse parser (the same syntax for the CLI and scripts)."""
    for p in cmd.params:
        kw: dict[str, Any] = {"help": p.help}
        if p.metavar:
            kw["metavar"] = p.metavar
        if p.kind == "bool":
            # A flag that is on by default reads --x / --no-x.
            kw["action"] = argparse.BooleanOptionalAction if p.default else "store_true"
        elif p.kind in ("float",):
            kw["type"] = float
        elif p.kind == "int":
            kw["type"] = int
        elif p.kind == "floats":
            kw.update(type=float, nargs="+" if p.required or p.positional else "*")
        elif p.kind == "strs":
            kw["action"] = "append"
        elif p.kind == "vec3":
            kw.update(type=float, nargs=3, metavar=("X", "Y", "Z"))
        elif p.kind == "limits":
            kw.update(type=_limit_pair, nargs="+", metavar="MIN:MAX")
        elif p.kind == "choice":
            kw["choices"] = p.choices
        if p.positional:
            if p.kind == "floats" and not p.required:
                kw["nargs"] = "*"
            elif not p.required and p.kind not in ("floats", "vec3", "limits"):
                kw["nargs"] = "?"  # an optional positional (bind's GEOMETRY)
                kw["default"] = p.default
            parser.add_argument(p.name, **kw)
        else:
            if p.kind != "bool":
                kw["required"] = p.required
            kw["default"] = p.default if p.kind != "bool" else bool(p.default)
            names = [n for n in (p.short, p.flag) if n]
            if p.aliases:
                kw["help"] += f" ({', '.join(p.aliases)}: deprecated spelling)"
            parser.add_argument(*names, dest=p.name, **kw)
            for alias in p.aliases:  # still read, with a warning; not listed on its own
                extra = {k: v for k, v in kw.items() if k in ("type", "nargs", "choices")}
                parser.add_argument(
                    alias,
                    dest=p.name,
                    help=argparse.SUPPRESS,
                    default=argparse.SUPPRESS,
                    action=_Deprecated,
                    new_flag=p.flag,
                    is_flag=p.kind == "bool",
                    **extra,
                )


class _Deprecated(argparse.Action):
    """An old spelling of an option: stores as the new one does and warns once per use."""

    def __init__(
        self,
        option_strings: Sequence[str],
        dest: str,
        new_flag: str,
        is_flag: bool = False,
        **kw: Any,
    ) -> None:
        if is_flag:
            kw["nargs"] = 0
        self.new_flag, self.is_flag = new_flag, is_flag
        super().__init__(option_strings, dest, **kw)

    def __call__(
        self,
        parser: argparse.ArgumentParser,
        namespace: argparse.Namespace,
        values: str | Sequence[Any] | None,
        option_string: str | None = None,
    ) -> None:
        warnings.warn(
            f"{option_string} is deprecated: use {self.new_flag}", FutureWarning, stacklevel=2
        )
        setattr(namespace, self.dest, True if self.is_flag else values)


def build_parser(cmd: Command, prog: str | None = None) -> argparse.ArgumentParser:
    """A stand-alone parser for one command's params (used by scripts and the shell)."""
    parser = _Parser(prog=prog or cmd.name, description=cmd.description, add_help=False)
    add_arguments(parser, cmd)
    return parser


_PARSERS: dict[tuple[int, str | None], tuple[Command, argparse.ArgumentParser]] = {}


def parse_words(cmd: Command, words: list[str], prog: str | None = None) -> dict[str, Any]:
    """*cmd*'s params from command-line *words*: values before or after options
    (``key J --time 10 -30``), raising CommandError on bad words. The parser is built once
    per command (building it took half of a script line's time)."""
    key = (id(cmd), prog)
    cached = _PARSERS.get(key)
    if cached is None or cached[0] is not cmd:
        cached = _PARSERS[key] = (cmd, build_parser(cmd, prog=prog))
    ns = cached[1].parse_intermixed_args(words)
    return {p.name: getattr(ns, p.name) for p in cmd.params}


# Negative numbers, with exponents, and MIN:MAX pairs are values, not options.
_NUMBER = r"(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?"
NEGATIVE_VALUE = re.compile(rf"^-{_NUMBER}(:[-+]?{_NUMBER})?$")


class ValueParser(argparse.ArgumentParser):
    """An argparse parser that reads ``-45`` and ``-10:90`` as values."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = NEGATIVE_VALUE
        self._has_negative_number_optionals = []


class _Parser(ValueParser):
    """An argparse parser that raises CommandError instead of exiting."""

    def error(self, message: str) -> NoReturn:
        raise CommandError(f"{self.prog}: {message}")


@dataclass(frozen=True)
class PathConfinement:
    """Where a script, shell or usdview line may read and write files (issue 12).

    A line comes from a file the user may not have written (a downloaded script), so its
    ``path`` params (inputs such as ``import GEOMETRY`` and outputs such as ``--report``,
    ``-o``) must lie, as real paths, in one of *roots*: the stage's folder, the script's folder
    and the folder of the command line's ``-o``. Only the front end's own command line lifts
    it (``allow_outside``, ``artbody run --allow-outside``); a line's own ``--allow-outside``
    does not.
    """

    roots: tuple[str, ...]
    allow_outside: bool = False

    @classmethod
    def of(cls, *files: str | os.PathLike[str] | None, allow_outside: bool = False):
        """The folders holding *files* (None entries skipped), as real paths."""
        roots = {
            os.path.dirname(os.path.realpath(os.fspath(f)))
            for f in files
            if f is not None and os.fspath(f) not in ("", "-", "<stdin>", "<script>")
        }
        return cls(tuple(sorted(roots)), allow_outside)

    def allows(self, path: str | os.PathLike[str]) -> bool:
        """Whether *path* (as a real path) lies in one of the roots."""
        if self.allow_outside:
            return True
        real = os.path.realpath(os.fspath(path))
        return any(real == r or real.startswith(r.rstrip(os.sep) + os.sep) for r in self.roots)

    def check(self, cmd: Command, params: dict[str, Any]) -> None:
        """Raise CommandError for the first ``path`` param of *cmd* in *params* outside."""
        for p in cmd.params:
            value = params.get(p.name)
            if p.kind != "path" or not isinstance(value, (str, os.PathLike)) or not value:
                continue
            if "\0" in os.fspath(value) or self.allows(value):
                continue  # a NUL is refused by Editor.run in its own words
            where = " and ".join(self.roots) or "no folder"
            raise CommandError(
                f"{cmd.name}: {p.label} {os.fspath(value)!r} leads outside {where} (to "
                f"{os.path.realpath(os.fspath(value))}): script and shell lines read and write "
                "only in the stage's and the script's folders; refused without --allow-outside "
                "on the command line"
            )
