"""Progress of long work, one line per step on standard error.

Library code calls :func:`report` at the end of each step that can take a while on a big input
(reading geometry, each pass of the binding, writing the pieces, saving); nothing is printed
unless a front end installs a reporter. The ``artbody`` CLI does when standard error is a
terminal, or with ``--progress`` (for logs); ``--no-progress`` silences it.
"""

from __future__ import annotations

import contextlib
import sys
import time
from collections.abc import Callable, Iterator

_reporter: Callable[[str], None] | None = None


def report(message: str) -> None:
    """Tell the installed reporter, if any, that a step finished."""
    if _reporter is not None:
        _reporter(message)


def stderr_reporter(stream=None) -> Callable[[str], None]:
    """A reporter printing ``[  1.2s] message`` lines, the time since it was made."""
    start = time.perf_counter()

    def emit(message: str) -> None:
        out = stream or sys.stderr
        print(f"[{time.perf_counter() - start:6.1f}s] {message}", file=out, flush=True)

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
