"""The one registry of commands shared by every front end (Python, CLI, scripts, usdview).

A :class:`Command` has a name (as typed on the command line: ``add-joint``), typed
:class:`Param` s with help text, a menu group for usdview, and a function
``run(ctx, **params) -> Result``. Joints are named by reference strings (a unique name, a prim
path or ``#id``) and resolved to prims when the command runs. Front ends build their argument
parsers from the params (:func:`build_parser`), so a command reads the same everywhere.
"""

from __future__ import annotations

import argparse
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from usd_artbody.errors import CommandError

# Param kinds and how they read from text.
KINDS = (
    "joint",
    "name",
    "str",
    "float",
    "int",
    "floats",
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
    ``float``, ``int``, ``floats`` (one or more), ``vec3`` (three floats), ``limits``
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

    @property
    def flag(self) -> str:
        return "--" + self.name.replace("_", "-")


@dataclass
class Result:
    """What a command reports: a one-line message and data for scripts (JSON-friendly)."""

    message: str = ""
    data: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Command:
    """A registered command."""

    name: str
    help: str
    params: tuple[Param, ...]
    run: Callable[..., Result]
    group: str = "Joints"
    description: str = ""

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
) -> Callable[[Callable[..., Result]], Callable[..., Result]]:
    """Decorator registering ``fn(ctx, **params) -> Result`` as the command *name*."""

    def deco(fn: Callable[..., Result]) -> Callable[..., Result]:
        if name in REGISTRY:
            raise RuntimeError(f"command {name!r} registered twice")
        REGISTRY[name] = Command(name, help, tuple(params), fn, group, description or help)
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
        geometry_commands,
        ik_commands,
        motion_commands,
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
            kw["action"] = "store_true"
        elif p.kind in ("float",):
            kw["type"] = float
        elif p.kind == "int":
            kw["type"] = int
        elif p.kind == "floats":
            kw.update(type=float, nargs="+" if p.required or p.positional else "*")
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
                kw["default"] = p.default
                kw["required"] = p.required
            parser.add_argument(p.flag, dest=p.name, **kw)


def build_parser(cmd: Command, prog: str | None = None) -> argparse.ArgumentParser:
    """A stand-alone parser for one command's params (used by scripts and the shell)."""
    parser = _Parser(prog=prog or cmd.name, description=cmd.description, add_help=False)
    add_arguments(parser, cmd)
    return parser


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

    def error(self, message: str):  # type: ignore[override]
        raise CommandError(f"{self.prog}: {message}")
