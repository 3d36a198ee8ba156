"""The editor's one stage thread: registry commands applied in order, each an ``artbody run`` line.

viser runs GUI callbacks on a thread pool, concurrently and out of order; USD is not meant to be
edited from many threads at once. So the page never touches the stage: every action is a
:class:`Job` put on a queue, and one thread takes them in order and applies them to the
:class:`~usd_artbody.commands.journal_store.EditSession` (the CLI's: the same journal beside the
stage, so ``artbody undo FILE`` works on what the editor saved).

Each command goes through its **canonical line** (:func:`~usd_artbody.frontends.script.
format_command`), which is parsed back and run as ``artbody run`` would run it: what the editor
applies and what it records are the same text, so ``artbody run INPUT LINES`` writes the same
stage, byte for byte. ``undo`` and ``redo`` are recorded as lines too.

**Coalescing.** A slider sends a stream of values with no release event. A command submitted
with a ``merge`` key equal to the previous command's (the same joint's pose, nothing else in
between) replaces it: the previous step is undone and the new one applied, so a drag is one
undo step and one recorded line, however the updates were split by load.
"""

from __future__ import annotations

import os
import queue
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from usd_artbody.commands.journal_store import EditSession
from usd_artbody.commands.registry import PathConfinement
from usd_artbody.errors import ArtBodyError
from usd_artbody.frontends.script import ParsedLine, format_command, parse_line, run_parsed

#: Per command, the params that only draw for the page: run, never recorded.
VIEW_ONLY: dict[str, tuple[str, ...]] = {"bind": ("report_picture",)}


@dataclass
class Outcome:
    """What one job did: its line (None for reads and saves), message, data or error."""

    kind: str  # "command", "undo", "redo", "save", "call"
    line: str | None = None
    message: str = ""
    data: dict[str, Any] = field(default_factory=dict)
    error: str | None = None
    changed: bool = False  # the stage changed (the page must be updated)
    value: Any = None  # a call's return value
    submitted: float = 0.0  # time.perf_counter() when the job was queued
    applied: float = 0.0  # ... when the stage had changed

    @property
    def ok(self) -> bool:
        return self.error is None


@dataclass
class Job:
    """One unit of work for the stage thread."""

    kind: str
    name: str = ""
    params: dict[str, Any] = field(default_factory=dict)
    merge: Any = None
    fn: Callable[[EditSession], Any] | None = None
    path: str | None = None
    future: Future = field(default_factory=Future)
    submitted: float = field(default_factory=time.perf_counter)


_STOP = object()


class StageThread:
    """Owns an :class:`EditSession`; applies submitted jobs one at a time, in order.

    ``on_change(outcome)`` runs on the stage thread after every job that changed the stage (a
    command, undo or redo), so the page is updated from the stage as it is after the change;
    ``on_outcome(outcome)`` after every job (also failures, for the status line).
    """

    def __init__(
        self,
        session: EditSession,
        on_change: Callable[[Outcome], None] | None = None,
        on_outcome: Callable[[Outcome], None] | None = None,
    ) -> None:
        self.session = session
        self.on_change = on_change
        self.on_outcome = on_outcome
        self.lines: list[str] = []  # every applied line, as `artbody run` takes them
        # Folders the editor made for itself (the page's pictures): its lines may write there.
        self.own_folders: list[str] = []
        self._queue: queue.Queue[Job | object] = queue.Queue()
        self._merge_key: Any = None  # the merge key of the last applied command
        self._merge_entry: Any = None  # and the journal entry it made
        self._thread = threading.Thread(target=self._loop, name="artbody-stage", daemon=True)
        self._thread.start()

    # -- submitting (any thread) ----------------------------------------------------------------
    def submit(self, name: str, params: dict[str, Any], merge: Any = None) -> Future:
        """Queue the registry command *name*; the future gives its :class:`Outcome`."""
        return self._put(Job("command", name, dict(params), merge=merge))

    def undo(self) -> Future:
        """Queue an undo (recorded as the line ``undo``)."""
        return self._put(Job("undo", "undo"))

    def redo(self) -> Future:
        """Queue a redo (recorded as the line ``redo``)."""
        return self._put(Job("redo", "redo"))

    def save(self, path: str | None = None) -> Future:
        """Queue a save of the root layer and its journal (to *path*, default: the file)."""
        return self._put(Job("save", path=path))

    def call(self, fn: Callable[[EditSession], Any]) -> Future:
        """Queue ``fn(session)`` (a read of the stage, in order with the edits)."""
        return self._put(Job("call", fn=fn))

    def run(self, name: str, params: dict[str, Any], timeout: float = 60.0) -> Outcome:
        """Submit a command and wait for its outcome (for scripts and tests)."""
        return self.submit(name, params).result(timeout)

    def _put(self, job: Job) -> Future:
        if not self._thread.is_alive():
            raise RuntimeError("the stage thread has stopped")
        self._queue.put(job)
        return job.future

    def stop(self, timeout: float = 30.0) -> None:
        """Finish the queued jobs, then end the thread (the session stays open)."""
        if self._thread.is_alive():
            self._queue.put(_STOP)
            self._thread.join(timeout)

    @property
    def dirty(self) -> bool:
        """Edits not saved yet."""
        return self.session.dirty

    # -- the thread -------------------------------------------------------------------------------
    def _loop(self) -> None:
        while True:
            job = self._queue.get()
            if job is _STOP:
                return
            assert isinstance(job, Job)
            try:
                outcome = self._apply(job)
            except ArtBodyError as exc:
                outcome = Outcome(job.kind, error=str(exc))
            except Exception as exc:  # a bug must not kill the thread: report it on the page
                outcome = Outcome(job.kind, error=f"{type(exc).__name__}: {exc}")
            outcome.submitted, outcome.applied = job.submitted, time.perf_counter()
            if outcome.changed and self.on_change is not None:
                self._notify(self.on_change, outcome)
            if self.on_outcome is not None:
                self._notify(self.on_outcome, outcome)
            job.future.set_result(outcome)

    def _notify(self, fn: Callable[[Outcome], None], outcome: Outcome) -> None:
        try:
            fn(outcome)
        except Exception as exc:  # the page failed to update: keep the stage thread alive
            outcome.error = outcome.error or f"page update failed: {type(exc).__name__}: {exc}"

    def _apply(self, job: Job) -> Outcome:
        if job.kind == "call":
            assert job.fn is not None
            return Outcome("call", value=job.fn(self.session))
        if job.kind == "save":
            written = self.session.save(job.path)
            self._merge_key = None
            return Outcome("save", message=f"saved {written}", value=Path(written))
        if job.kind in ("undo", "redo"):
            self._merge_key = None
            res = run_parsed(self.session, ParsedLine(job.kind), strict=False)
            if res.changed:
                self.lines.append(res.line)
            return Outcome(
                job.kind, res.line if res.changed else None, res.message, {}, None, res.changed
            )
        return self._command(job)

    def _command(self, job: Job) -> Outcome:
        # The canonical line, read back: the editor runs exactly what it records.
        line = format_command(job.name, job.params)
        parsed = parse_line(line)
        assert parsed is not None
        # What the line may read and write: the stage's folder and the editor's own.
        confine = PathConfinement.of(
            self.session.path, *(os.path.join(f, "_") for f in self.own_folders)
        )
        # Params that only draw for the page (the candidate-table picture) are not recorded:
        # the line replays by `artbody run` anywhere.
        view_only = VIEW_ONLY.get(job.name, ())
        recorded = format_command(
            job.name, {k: v for k, v in job.params.items() if k not in view_only}
        )
        stack = self.session.journal.undo_stack
        merging = (
            job.merge is not None
            and job.merge == self._merge_key
            and stack
            and stack[-1] is self._merge_entry
            and self.lines
        )
        top = stack[-1] if stack else None
        if merging:
            self.session.undo()
            top = stack[-1] if stack else None
            try:
                res = run_parsed(self.session, parsed, confine=confine)
            except BaseException:
                self.session.redo()  # put the merged step back as it was
                raise
            self.lines[-1] = recorded
        else:
            res = run_parsed(self.session, parsed, confine=confine)
            self.lines.append(recorded)
        new = stack[-1] if stack and stack[-1] is not top else None
        # Only a step this command made can be merged into (a no-op makes none).
        self._merge_key = job.merge if new is not None else None
        self._merge_entry = new
        return Outcome("command", recorded, res.message, res.data, None, True)
