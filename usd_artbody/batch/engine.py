"""The Dask side of ``artbody batch``: the cluster, the tasks, retries and the live progress.

- **Cluster.** Without a scheduler address: a :class:`distributed.LocalCluster` of worker
  *processes* (USD and the GIL: threads would not run two bindings at once), one thread
  each, as many as the machine's usable cores (``workers`` to choose). With
  ``scheduler="tcp://host:8786"``: that cluster's workers, which must import the same
  ``usd_artbody`` and see the same paths (see ``docs/batch.md``).
- **Tasks.** One task per input that is not up to date (:func:`~usd_artbody.batch.plan.
  up_to_date`), carrying only paths and step lines; it returns its manifest row. Inputs are
  read and outputs written by the workers themselves, on storage all of them see.
- **Retries.** A bad input is a ``failed`` row, never an exception. A task that raises at the
  Dask level means its worker died (killed, out of memory): it is submitted again once, then
  its input is marked failed. The embedded cluster's scheduler is told
  ``distributed.scheduler.allowed-failures = 0`` so this one retry is the only one, and
  ``worker-saturation = 1.0`` so a worker holds only the task it runs (a death takes no
  queued input with it); on an existing cluster its own settings (Dask's defaults: 3 and
  1.1) apply first.
- **Progress.** On a terminal, one live line (done / failed / running / ETA); the manifest
  is rewritten as inputs finish (at most every :data:`MANIFEST_EVERY` s); an interrupted
  batch resumes from the completion records in the folders.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import shutil
import sys
import time
import uuid
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from usd_artbody.batch.manifest import counts, write_manifest
from usd_artbody.batch.plan import PARTIAL, Task, make_tasks, up_to_date
from usd_artbody.batch.recipe import Recipe
from usd_artbody.batch.worker import run_input
from usd_artbody.errors import CommandError

DASK_NEEDED = 'artbody batch needs Dask: pip install "usd-artbody[batch]" (dask[distributed])'
LOCK_FILE = ".artbody-batch.lock"
#: The manifest is rewritten after a finished input at most this often (and at the end): the
#: completion records in the folders, not the manifest, are what a resumed batch trusts.
MANIFEST_EVERY = 1.0


def usable_cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


@dataclass
class BatchResult:
    """What a batch did: the rows in input order, the manifest's path, the wall time."""

    rows: list[dict[str, Any]]
    manifest: Path
    seconds: float
    dashboard: str | None = None
    counts: dict[str, int] = field(default_factory=dict)


def _import_dask() -> Any:
    try:
        import distributed
    except ModuleNotFoundError:
        raise CommandError(DASK_NEEDED) from None
    return distributed


def _warm() -> int:
    """Run on each worker before the tasks: import USD, the readers and the binding once."""
    import scipy.sparse.linalg  # noqa: F401
    import trimesh  # noqa: F401

    import usd_artbody.binding.bind
    import usd_artbody.binding.bone_heat
    import usd_artbody.commands
    import usd_artbody.formats.bvh
    import usd_artbody.formats.gltf
    import usd_artbody.formats.inventor
    import usd_artbody.formats.table
    import usd_artbody.frontends.script
    import usd_artbody.stage.validation  # noqa: F401

    return os.getpid()


# allowed-failures 0: a task whose worker dies fails at once (run_batch retries it once itself);
# worker-saturation 1.0: a worker is sent a task only when its thread is free, so a worker that
# dies takes only the input it was running with it, never one merely queued there.
_SCHEDULER_CONFIG = {
    "distributed.scheduler.allowed-failures": 0,
    "distributed.scheduler.worker-saturation": 1.0,
}


@contextlib.contextmanager
def open_client(
    scheduler: str | None = None,
    workers: int | None = None,
    dashboard_address: str | None = ":8787",
    on_dashboard: Callable[[str], None] | None = None,
) -> Iterator[Any]:
    """A :class:`distributed.Client` on *scheduler*, or on a new LocalCluster of *workers*
    processes (closed on exit); *on_dashboard* is told the dashboard address Dask reports."""
    distributed = _import_dask()
    import dask

    if scheduler is not None:
        with distributed.Client(scheduler) as client:
            yield client
        return
    n = workers or usable_cores()
    with dask.config.set(_SCHEDULER_CONFIG):
        cluster = distributed.LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            dashboard_address=dashboard_address,
        )
    try:
        if on_dashboard is not None:
            on_dashboard(str(cluster.dashboard_link))
        with distributed.Client(cluster) as client:
            yield client
    finally:
        cluster.close()


class Progress:
    """The live line: ``done/total, failed, running, ETA`` rewritten in place."""

    def __init__(self, total: int, stream: TextIO | None) -> None:
        self.total, self.stream = total, stream
        self.start = time.perf_counter()
        self.done = self.failed = 0

    def show(self, running: int) -> None:
        if self.stream is None:
            return
        elapsed = time.perf_counter() - self.start
        finished = self.done + self.failed
        left = self.total - finished
        eta = f"{elapsed / finished * left:.0f} s" if finished else "?"
        self.stream.write(
            f"\r{finished}/{self.total} done ({self.failed} failed), {running} running, "
            f"ETA {eta}   "
        )
        self.stream.flush()

    def close(self) -> None:
        if self.stream is not None and self.total:
            self.stream.write("\n")
            self.stream.flush()


def _died_row(task: Task, exc: BaseException, attempts: int) -> dict[str, Any]:
    what = type(exc).__name__
    return {
        "input": task.input,
        "name": task.name,
        "status": "failed",
        "error": f"its worker died {attempts} time(s) running it ({what}: "
        + " ".join(str(exc).split())[:200]
        + ")",
        "seconds": 0.0,
        "outputs": [],
        "steps": [],
        "attempts": attempts,
        "warnings": [],
    }


@contextlib.contextmanager
def _batch_lock(outdir: Path) -> Iterator[None]:
    fd = os.open(outdir / LOCK_FILE, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise CommandError(f"{outdir}: another artbody batch is writing there") from None
        yield
    finally:
        os.close(fd)


def _clean_partial(outdir: Path) -> None:
    shutil.rmtree(outdir / PARTIAL, ignore_errors=True)


def run_batch(
    recipe: Recipe,
    outdir: str | os.PathLike[str],
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    force: bool = False,
    client: Any = None,
    progress: TextIO | None = None,
    dashboard_address: str | None = ":8787",
    on_dashboard: Callable[[str], None] | None = None,
) -> BatchResult:
    """Run *recipe* over its inputs into *outdir* on Dask; every input ends in a row.

    *client*: an existing :class:`distributed.Client` to use (else one is opened on
    *scheduler* or a new LocalCluster of *workers*). *force*: redo inputs that are up to date.
    *progress*: the stream for the live line (None: quiet).
    """
    if client is None:
        _import_dask()  # before anything is written: the one line saying what to install
    out = Path(outdir).resolve()
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CommandError(f"cannot make {out}: {exc.strerror}") from None
    start = time.perf_counter()
    tasks = make_tasks(recipe, out)
    if not tasks:
        raise CommandError(f"{recipe.path}: the inputs match no file")
    rows: list[dict[str, Any]] = [{} for _ in tasks]
    todo: list[int] = []
    for i, task in enumerate(tasks):
        record = None if force else up_to_date(task)
        if record is None:
            todo.append(i)
            rows[i] = _pending_row(task)
        else:
            rows[i] = {**record, "status": "skipped", "reason": "up to date", "seconds": 0.0}
    with _batch_lock(out):
        _clean_partial(out)
        manifest = write_manifest(out, str(recipe.path), rows)
        dashboard = None
        if todo:

            def told(address: str) -> None:
                nonlocal dashboard
                dashboard = address
                if on_dashboard is not None:
                    on_dashboard(address)

            if client is not None:
                _run_tasks(client, tasks, todo, rows, out, recipe, progress)
            else:
                with open_client(scheduler, workers, dashboard_address, told) as c:
                    _run_tasks(c, tasks, todo, rows, out, recipe, progress)
        _clean_partial(out)
        manifest = write_manifest(out, str(recipe.path), rows)
    took = time.perf_counter() - start
    return BatchResult(rows, manifest, took, dashboard, counts(rows))


def _pending_row(task: Task) -> dict[str, Any]:
    return {
        "input": task.input,
        "name": task.name,
        "status": "interrupted",
        "error": "the batch stopped before this input finished",
        "seconds": 0.0,
        "outputs": [],
        "steps": [],
    }


def _run_tasks(
    client: Any,
    tasks: list[Task],
    todo: list[int],
    rows: list[dict[str, Any]],
    out: Path,
    recipe: Recipe,
    stream: TextIO | None,
) -> None:
    distributed = _import_dask()
    with contextlib.suppress(Exception):  # best effort: a worker may be starting
        client.run(_warm)
    token = uuid.uuid4().hex[:8]
    slots = max(1, sum(client.nthreads().values()))

    def submit(i: int, attempt: int) -> Any:
        key = f"artbody-batch-{tasks[i].name}-{attempt}-{token}"
        return client.submit(run_input, tasks[i], attempt, key=key, pure=False, retries=0)

    where: dict[str, tuple[int, int]] = {}
    futures = []
    for i in todo:
        f = submit(i, 1)
        where[f.key] = (i, 1)
        futures.append(f)
    progress = Progress(len(todo), stream)
    pending = len(futures)
    progress.show(min(slots, pending))
    queue = distributed.as_completed(futures)
    written = time.monotonic()
    try:
        for fut in queue:
            i, attempt = where.pop(fut.key)
            try:
                row = fut.result()
            except Exception as exc:  # the worker died under it (KilledWorker...)
                if attempt == 1:
                    again = submit(i, 2)
                    where[again.key] = (i, 2)
                    queue.add(again)
                    continue
                row = _died_row(tasks[i], exc, attempt)
            finally:
                fut.release()
            rows[i] = row
            pending -= 1
            if row["status"] == "ok":
                progress.done += 1
            else:
                progress.failed += 1
            if time.monotonic() - written >= MANIFEST_EVERY or not pending:
                write_manifest(out, str(recipe.path), rows)
                written = time.monotonic()
            progress.show(min(slots, pending))
    finally:
        progress.close()


def print_dashboard(address: str, stream: TextIO | None = None) -> None:
    """Print the dashboard address Dask reports for the LocalCluster."""
    print(f"artbody batch: Dask dashboard at {address}", file=stream or sys.stderr)
