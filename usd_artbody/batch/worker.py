"""One input's steps, on a worker: run through the same script runner as ``artbody run``
(:func:`usd_artbody.frontends.script.run_parsed` per line, so each step is timed), outputs
written atomically.

The steps write into a fresh folder ``OUTDIR/.partial/NAME.<token>/`` (``{out}``); the stage
is saved there, then the completion record (:data:`~usd_artbody.batch.plan.DONE_FILE`), then
the folder is renamed to ``OUTDIR/NAME/`` (an older one is moved aside first and removed
after). A worker killed at any point leaves only its ``.partial`` folder, which the engine
removes; ``OUTDIR/NAME/`` is either the old complete result or the new one, never half.
A failed input leaves no folder at all. Only the small row (a dict) goes back to the client.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import socket
import time
import uuid
import warnings
from pathlib import Path
from typing import Any

from usd_artbody.batch.plan import DONE_FILE, PARTIAL, Task


class StepFailed(Exception):
    """Step *step* of an input raised *error*."""

    def __init__(self, step: int, error: Exception) -> None:
        super().__init__(f"step {step}: {_error_text(error)}")
        self.step, self.error = step, error


def _error_text(exc: BaseException) -> str:
    from usd_artbody.errors import ArtBodyError
    from usd_artbody.frontends.messages import user_text

    if isinstance(exc, ArtBodyError):
        text = user_text(str(exc))
    elif isinstance(exc, OSError):
        name = os.fsdecode(exc.filename) if exc.filename else ""
        text = f"{name + ': ' if name else ''}{exc.strerror or exc}"
    else:
        text = f"internal error: {type(exc).__name__}: {exc}"
    return " ".join(text.split())


def _files(folder: Path) -> list[Path]:
    return sorted(p for p in folder.rglob("*") if p.is_file())


def _place(tmp: Path, final: Path) -> None:
    """Rename the finished folder *tmp* to *final*, replacing an older one."""
    old = None
    if final.exists():
        old = tmp.with_name(tmp.name + ".old")
        os.replace(final, old)
    os.replace(tmp, final)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def _rename_paths(steps: list[dict[str, Any]], tmp: Path, final: Path) -> None:
    """Say the output folder's final path in the steps' lines and messages (not ``.partial``)."""
    for row in steps:
        for key in ("line", "message"):
            if isinstance(row.get(key), str):
                row[key] = row[key].replace(str(tmp), str(final))


def run_steps(task: Task, out: Path, steps: list[dict[str, Any]]) -> dict[str, Any]:
    """Run *task*'s steps on a new stage writing into *out*, appending one timing row per step
    to *steps* (kept when a step fails); the row's binding and check fields. Raises what the
    failing step raised as a :class:`StepFailed`."""
    from usd_artbody.commands.journal_store import EditSession
    from usd_artbody.commands.registry import PathConfinement
    from usd_artbody.frontends.script import parse_words, read_lines, run_parsed

    values = task.values(out)
    stage_path = out / task.stage.format_map(values)
    found: dict[str, Any] = {}
    session = EditSession.new(stage_path, journal=task.journal)
    # The folders the user named: the recipe's (its inputs are relative to it), the input's
    # own, and the output folder; a step reads and writes nowhere else.
    confine = PathConfinement.of(task.source, task.input, stage_path, Path(task.outdir) / "_")
    try:
        for k, step in enumerate(task.steps, 1):
            text = step.format_map(values)
            start = time.perf_counter()
            row: dict[str, Any] = {"step": k, "line": text}
            steps.append(row)
            for sl in read_lines(text, f"step {k}"):
                try:
                    result = run_parsed(session, parse_words(sl.words), confine=confine)
                except Exception as exc:
                    row["seconds"] = round(time.perf_counter() - start, 4)
                    raise StepFailed(k, exc) from exc
                row["message"] = result.message
                name = sl.words[0]
                if name == "bind" and isinstance(result.data, dict):
                    found["binding"] = {
                        key: result.data[key]
                        for key in ("pieces", "cases", "fit", "skipped")
                        if key in result.data
                    }
                elif name == "check" and isinstance(result.data, dict):
                    found.setdefault("check", []).append(result.data)
            row["seconds"] = round(time.perf_counter() - start, 4)
        if session.dirty:
            start = time.perf_counter()
            session.save(stage_path)
            took = round(time.perf_counter() - start, 4)
            steps.append({"step": "save", "line": stage_path.name, "seconds": took})
    finally:
        session.close()
    return found


def run_input(task: Task, attempt: int = 1) -> dict[str, Any]:
    """Run one input end to end; never raises for a bad input: the row says ``failed``."""
    start = time.perf_counter()
    final = task.out
    partial = Path(task.outdir) / PARTIAL
    tmp = partial / f"{task.name}.{uuid.uuid4().hex[:12]}"
    row: dict[str, Any] = {
        "input": task.input,
        "name": task.name,
        "status": "failed",
        "error": None,
        "seconds": 0.0,
        "outputs": [],
        "steps": [],
        "attempts": attempt,
        "worker": f"{socket.gethostname()}:{os.getpid()}",
        "started": time.time(),
    }
    caught: list[warnings.WarningMessage] = []
    try:
        tmp.mkdir(parents=True)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            found = run_steps(task, tmp, row["steps"])
        row.update(found)
        _rename_paths(row["steps"], tmp, final)
        row["outputs"] = [str(Path(task.name) / p.relative_to(tmp)) for p in _files(tmp)]
        row["outputs"].append(str(Path(task.name) / DONE_FILE))
        row["status"] = "ok"
        row["seconds"] = round(time.perf_counter() - start, 4)
        (tmp / DONE_FILE).write_text(json.dumps(row, indent=1), encoding="utf-8")
        _place(tmp, final)
    except Exception as exc:
        row["error"] = str(exc) if isinstance(exc, StepFailed) else _error_text(exc)
        row["status"] = "failed"
        row["outputs"] = []
        _rename_paths(row["steps"], tmp, final)
        with contextlib.suppress(OSError):
            shutil.rmtree(tmp)
    row["warnings"] = sorted({" ".join(str(w.message).split()) for w in caught})
    row["seconds"] = round(time.perf_counter() - start, 4)
    return row
