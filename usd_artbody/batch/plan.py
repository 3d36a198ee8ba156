"""From a recipe to tasks: the inputs its globs match, each one's output folder, and whether
that folder is already up to date.

An input's **name** is its path below the fixed part of the glob that matched it, without the
extension, ``/`` turned into ``__`` (``models/**/*.iv`` matching ``models/chess/king.iv``:
``chess__king``); its output folder is ``OUTDIR/NAME/``. A name two inputs would share gets
``-2``, ``-3``... in input order, so names do not depend on which worker runs first.

**Up to date**: ``OUTDIR/NAME/`` holds the completion record (:data:`DONE_FILE`, written last,
before the folder is renamed into place) of a run that succeeded, every output it lists still
exists, and the record is newer than both the input and the recipe.
"""

from __future__ import annotations

import glob
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from usd_artbody.batch.recipe import Recipe

DONE_FILE = "artbody-batch.json"
PARTIAL = ".partial"


@dataclass(frozen=True)
class Task:
    """One input's work, small enough to send to a worker: paths and the step lines."""

    input: str
    name: str
    outdir: str
    steps: tuple[str, ...]
    stem: str
    stage: str
    journal: bool
    source: str

    @property
    def out(self) -> Path:
        """The input's output folder (its final place)."""
        return Path(self.outdir) / self.name

    def values(self, out: str | os.PathLike[str]) -> dict[str, str]:
        """The recipe's fields for this input, ``{out}`` being *out* (where the steps write)."""
        return {"input": self.input, "stem": self.stem, "name": self.name, "out": os.fspath(out)}


def _fixed_part(pattern: str) -> Path:
    parts = Path(pattern).parts
    fixed = []
    for p in parts[:-1]:
        if glob.has_magic(p):
            break
        fixed.append(p)
    return Path(*fixed) if fixed else Path(".")


def expand_inputs(recipe: Recipe) -> list[tuple[Path, Path]]:
    """Every ``(file, glob base)`` the recipe's inputs match less its excludes, in order."""

    def resolve(pattern: str) -> str:
        return pattern if os.path.isabs(pattern) else str(recipe.folder / pattern)

    excluded: set[Path] = set()
    for pattern in recipe.exclude:
        excluded.update(Path(p).resolve() for p in glob.glob(resolve(pattern), recursive=True))
    found: dict[Path, Path] = {}
    for pattern in recipe.inputs:
        full = resolve(pattern)
        base = _fixed_part(full).resolve()
        for match in sorted(glob.glob(full, recursive=True)):
            path = Path(match).resolve()
            if path in excluded or path in found or Path(match).is_dir():
                continue
            found[path] = base
    return list(found.items())


def input_name(path: Path, base: Path) -> str:
    """The output name of *path* matched below *base* (see the module docstring)."""
    try:
        rel = path.relative_to(base)
    except ValueError:
        rel = Path(path.name)
    return "__".join(rel.with_suffix("").parts) or path.stem


def make_tasks(recipe: Recipe, outdir: str | os.PathLike[str]) -> list[Task]:
    """One :class:`Task` per input of *recipe*, writing under *outdir* (absolute paths)."""
    out = Path(outdir).resolve()
    tasks: list[Task] = []
    used: dict[str, int] = {}
    for path, base in expand_inputs(recipe):
        name = input_name(path, base)
        n = used.get(name, 0) + 1
        used[name] = n
        if n > 1:
            name = f"{name}-{n}"
        tasks.append(
            Task(
                input=str(path),
                name=name,
                outdir=str(out),
                steps=recipe.steps,
                stem=path.stem,
                stage=recipe.stage,
                journal=recipe.journal,
                source=str(recipe.path),
            )
        )
    return tasks


def read_done(folder: Path) -> dict[str, Any] | None:
    """The completion record in *folder*, or None (missing or unreadable)."""
    try:
        data = json.loads((folder / DONE_FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def up_to_date(task: Task) -> dict[str, Any] | None:
    """The completion record of *task*'s output folder when it is up to date, else None."""
    record = read_done(task.out)
    if record is None or record.get("status") != "ok":
        return None
    try:
        done = (task.out / DONE_FILE).stat().st_mtime
        newest = max(os.stat(task.input).st_mtime, os.stat(task.source).st_mtime)
    except OSError:
        return None
    if done <= newest:
        return None
    outdir = Path(task.outdir)
    if not all((outdir / p).exists() for p in record.get("outputs", [])):
        return None
    return record
