"""A batch recipe: the TOML file ``artbody batch`` reads, parsed and checked before any work.

::

    # recipe.toml: artbody batch recipe.toml -o out/
    inputs = ["models/**/*.iv", "extra/robot.glb"]
    steps = ["import {input}", "new-body --template human20", "bind", "check"]

Keys:

``inputs`` (required)
    Globs (``**`` reaches into sub-folders), relative to the recipe's folder (absolute ones
    are taken as they are). Matches are sorted; a file matched twice is one input.
``steps`` (required)
    Lines exactly as ``artbody run`` takes them (:mod:`usd_artbody.frontends.script`), run in
    order on a new, empty stage per input. ``{input}`` is the input's absolute path, ``{stem}``
    its file name without extension, ``{name}`` its output name, ``{out}`` its output folder
    (write exports there: ``export-skel -o {out}/{stem}.skel.usda``). ``{{``/``}}`` are braces.
``exclude``
    Globs (same rules) of files to leave out of ``inputs``.
``stage``
    The stage's file name in the output folder (default ``"{stem}.usda"``; ``.usdc`` works);
    written when the steps made a body.
``journal``
    Write the undo journal beside each stage (default false).

Every line is parsed (command name, options) when the recipe is read, so a typo stops the
batch before it starts, naming the recipe and the step.
"""

from __future__ import annotations

import os
import string
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from usd_artbody.errors import InputError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10 takes the backport (declared in the 'batch' extra)
    import tomli as tomllib  # type: ignore[import-not-found]

FIELDS = ("input", "stem", "name", "out")
_KEYS = ("inputs", "steps", "exclude", "stage", "journal")


@dataclass(frozen=True)
class Recipe:
    """A checked recipe: where it is, its globs, its step lines and options."""

    path: Path
    inputs: tuple[str, ...]
    steps: tuple[str, ...]
    exclude: tuple[str, ...] = ()
    stage: str = "{stem}.usda"
    journal: bool = False
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def folder(self) -> Path:
        """The folder relative globs start from."""
        return self.path.parent

    def substitute(self, text: str, values: dict[str, str]) -> str:
        """*text* with ``{input}``, ``{stem}``, ``{name}``, ``{out}`` replaced by *values*."""
        return text.format_map(values)

    def lines_for(self, values: dict[str, str]) -> list[str]:
        """The step lines with one input's values put in."""
        return [self.substitute(s, values) for s in self.steps]


def _strings(path: str, key: str, value: Any, required: bool) -> tuple[str, ...]:
    if value is None:
        if required:
            raise InputError(f"the recipe needs '{key}' (a list of strings)", path)
        return ()
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise InputError(f"'{key}' must be a list of strings", path)
    if required and not value:
        raise InputError(f"'{key}' is empty", path)
    return tuple(value)


def _check_fields(path: str, where: str, text: str) -> None:
    try:
        names = [f for _, f, _, _ in string.Formatter().parse(text) if f is not None]
    except ValueError as exc:
        raise InputError(f"{where}: {exc} (write {{{{ and }}}} for braces)", path) from None
    for name in names:
        if name not in FIELDS:
            known = ", ".join("{" + f + "}" for f in FIELDS)
            raise InputError(f"{where}: unknown field {{{name}}} (known: {known})", path)


def _check_line(path: str, where: str, text: str) -> None:
    """Parse a step line with placeholder values: unknown commands and options fail here."""
    from usd_artbody.errors import ArtBodyError
    from usd_artbody.frontends.script import parse_words, read_lines

    sample = {f: f"/{f.upper()}" for f in FIELDS}
    lines = read_lines(text.format_map(sample), where)
    if len(lines) != 1:
        raise InputError(f"{where}: one command per step (got {len(lines)})", path)
    try:
        parse_words(lines[0].words)
    except ArtBodyError as exc:
        raise InputError(f"{where}: {exc}", path) from None
    except SystemExit:  # argparse's usage errors
        raise InputError(f"{where}: cannot parse {text!r}", path) from None


def parse_recipe(text: str, path: str | os.PathLike[str]) -> Recipe:
    """The :class:`Recipe` in TOML *text* read from *path* (an :class:`InputError` naming the
    recipe and the key or step when it is wrong)."""
    where = os.fspath(path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"not valid TOML ({exc})", where) from None
    unknown = sorted(set(data) - set(_KEYS))
    if unknown:
        raise InputError(f"unknown key(s) {', '.join(unknown)} (known: {', '.join(_KEYS)})", where)
    inputs = _strings(where, "inputs", data.get("inputs"), True)
    steps = _strings(where, "steps", data.get("steps"), True)
    exclude = _strings(where, "exclude", data.get("exclude"), False)
    stage = data.get("stage", "{stem}.usda")
    if not isinstance(stage, str) or Path(stage).suffix not in (".usda", ".usdc", ".usd"):
        raise InputError("'stage' must be a file name ending in .usda, .usdc or .usd", where)
    if "/" in stage or os.sep in stage:
        raise InputError("'stage' is a file name inside the output folder (no '/')", where)
    journal = data.get("journal", False)
    if not isinstance(journal, bool):
        raise InputError("'journal' must be true or false", where)
    _check_fields(where, "stage", stage)
    for k, step in enumerate(steps, 1):
        _check_fields(where, f"step {k}", step)
        _check_line(where, f"step {k}", step)
    return Recipe(Path(where).resolve(), inputs, steps, exclude, stage, journal)


def load_recipe(path: str | os.PathLike[str]) -> Recipe:
    """Read and check the recipe file at *path*."""
    from usd_artbody.formats.opener import read_input

    data = read_input(path, what="recipe")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(f"not UTF-8 text (byte {exc.start})", os.fspath(path)) from None
    return parse_recipe(text, path)
