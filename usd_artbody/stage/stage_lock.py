"""One writer per stage file: an advisory lock (``fcntl.flock``) on ``STAGE.artbody-lock``.

Every front end that edits a stage file holds its lock from reading the stage to writing it
(and its journal) back, so two editors never lose each other's update: the second waits for
the first, up to a timeout (``ARTBODY_LOCK_TIMEOUT`` seconds, default 10), then fails with one
line naming the holder's process id, which the holder writes into the lock file.

The lock file is created beside the stage with ``O_NOFOLLOW`` (a symbolic link there is
refused) and the stage's permission bits, and removed when the lock is released. Because a
waiter may have opened the file just before the holder removed it, a lock is only taken when
the file locked is still the one at the path (same inode); otherwise the waiter tries again.

Locks are between processes: within one process the same stage's lock is re-entrant (counted),
so a session may save while it holds the lock it took on opening.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import time
from collections.abc import Iterator
from pathlib import Path

from usd_artbody.stage.safe_output import WriteError, mode_for, refuse_link, write_all

LOCK_SUFFIX = ".artbody-lock"
TIMEOUT_ENV = "ARTBODY_LOCK_TIMEOUT"
DEFAULT_TIMEOUT = 10.0
_POLL = 0.05


class StageLocked(WriteError):
    """Another process holds the stage's lock and did not release it in time."""


class LockUnavailable(WriteError):
    """The lock file cannot be made (a read-only folder): no writer can be there either."""


def lock_path(stage_path: str | os.PathLike[str]) -> Path:
    """``STAGE.artbody-lock`` beside the stage file."""
    p = Path(stage_path)
    return p.with_name(p.name + LOCK_SUFFIX)


def default_timeout() -> float:
    """Seconds to wait for a held lock: ``ARTBODY_LOCK_TIMEOUT``, else 10."""
    try:
        return max(0.0, float(os.environ.get(TIMEOUT_ENV, DEFAULT_TIMEOUT)))
    except ValueError:
        return DEFAULT_TIMEOUT


# real path of the lock file -> [descriptor, count] for the locks this process holds
_held: dict[str, list[int]] = {}


def _key(stage_path: str | os.PathLike[str]) -> str:
    p = lock_path(stage_path)
    return os.path.join(os.path.realpath(p.parent if str(p.parent) else "."), p.name)


def _holder(path: Path) -> str:
    try:
        pid = path.read_text(encoding="ascii", errors="replace").strip()
    except OSError:
        return "another process"
    return f"pid {pid}" if pid.isdigit() else "another process"


def acquire(stage_path: str | os.PathLike[str], timeout: float | None = None) -> None:
    """Take the stage's lock, waiting up to *timeout* seconds (default
    :func:`default_timeout`); raises :class:`StageLocked` naming the holder."""
    key = _key(stage_path)
    if key in _held:
        _held[key][1] += 1
        return
    path = Path(key)
    refuse_link(path, "stage lock")
    wait = default_timeout() if timeout is None else timeout
    deadline = time.monotonic() + wait
    flags = os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC
    while True:
        try:
            fd = os.open(path, flags, mode_for(stage_path))
        except OSError as exc:
            if exc.errno == errno.ELOOP:
                refuse_link(path, "stage lock")
            raise LockUnavailable(
                f"cannot write {stage_path}: {exc.strerror} (taking its lock {path.name})"
            ) from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            if time.monotonic() >= deadline:
                raise StageLocked(
                    f"{stage_path} is being edited by {_holder(path)} (lock {path.name}); "
                    f"waited {wait:g} s: try again when it is done"
                ) from None
            time.sleep(_POLL)
            continue
        try:
            same = os.fstat(fd).st_ino == os.stat(path, follow_symlinks=False).st_ino
        except FileNotFoundError:
            same = False
        if not same:  # the holder removed the file we opened: lock the new one
            os.close(fd)
            continue
        try:
            os.ftruncate(fd, 0)
            write_all(fd, f"{os.getpid()}\n".encode("ascii"))
        except OSError:
            pass  # the pid is only for the message of a waiter
        _held[key] = [fd, 1]
        return


def release(stage_path: str | os.PathLike[str]) -> None:
    """Release one hold of the stage's lock (the last one removes the lock file)."""
    key = _key(stage_path)
    held = _held.get(key)
    if held is None:
        return
    held[1] -= 1
    if held[1] > 0:
        return
    del _held[key]
    with contextlib.suppress(OSError):
        os.unlink(key)  # while still locked: a waiter then sees another inode and retries
    os.close(held[0])


def holds(stage_path: str | os.PathLike[str]) -> bool:
    """Whether this process holds the stage's lock."""
    return _key(stage_path) in _held


@contextlib.contextmanager
def locked(stage_path: str | os.PathLike[str], timeout: float | None = None) -> Iterator[None]:
    """Hold the stage's lock for the ``with`` block (see :func:`acquire`)."""
    acquire(stage_path, timeout)
    try:
        yield
    finally:
        release(stage_path)
