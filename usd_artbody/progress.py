"""Progress of long work, one line per step on standard error.

Library code calls :func:`report` at the end of each step that can take a while on a big input
(reading geometry, each pass of the binding, writing the pieces, saving); nothing is printed
unless a front end installs a reporter. The ``artbody`` CLI does when standard error is a
terminal, or with ``--progress`` (for logs); ``--no-progress`` silences it. Its reporter holds
the lines back until the work has taken over a second (:data:`QUIET_SECONDS`): quick commands
print no progress at all, long ones every step, the early ones included.
"""

from __future__ import annotations

import contextlib
import sys
import time
from collections.abc import Callable, Iterator

_reporter: Callable[[str], None] | None = None
QUIET_SECONDS = 1.0


def report(message: str) -> None:
    """Tell the installed reporter, if any, that a step finished."""
    if _reporter is not None:
        _reporter(message)


def stderr_reporter(stream=None, after: float | None = None) -> Callable[[str], None]:
    """A reporter printing ``[  1.2s] message`` lines, the time since it was made.

    Lines reported in the first *after* seconds (default :data:`QUIET_SECONDS`) are held back;
    the first report after that prints them (with their own times) and every later report
    prints at once. Work done sooner prints nothing.
    """
    after = QUIET_SECONDS if after is None else after
    start = time.perf_counter()
    held: list[str] = []

    def emit(message: str) -> None:
        out = stream or sys.stderr
        now = time.perf_counter() - start
        held.append(f"[{now:6.1f}s] {message}")
        if now < after:
            return
        for line in held:
            print(line, file=out, flush=True)
        held.clear()

    return emit


@contextlib.contextmanager
def reporting(reporter: Callable[[str], None] | None) -> Iterator[None]:
    """Install *reporter* for the duration of the block (None: report nothing)."""
    global _reporter
    previous, _reporter = _reporter, reporter
    try:
        yield
    finally:
        _reporter = previous
