"""The one file opener of the readers: regular files only, one error shape.

A FIFO, a device or a directory given as an input (or named by one: a glTF buffer, an Inventor
``File`` node, a USD sublayer) is refused with one line before anything reads it, so a reader
can never block on a pipe or read ``/dev/zero`` for ever. The file is opened non-blocking and
checked with ``fstat`` on the open descriptor, so a path swapped for a FIFO between the check
and the open is refused too.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from usd_artbody.errors import InputError

_KINDS = (
    (stat.S_ISDIR, "a directory"),
    (stat.S_ISFIFO, "a FIFO"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def not_regular(mode: int) -> str | None:
    """What a file of *mode* is when it is not a regular file (``"a FIFO"``), else None."""
    if stat.S_ISREG(mode):
        return None
    for test, kind in _KINDS:
        if test(mode):
            return kind
    return "not a regular file"


def check_regular(
    path: str | os.PathLike[str], error: type[InputError] = InputError, what: str = ""
) -> Path:
    """Refuse *path* unless it is an existing regular file (symlinks followed); return it.

    *what* names the file in the message (``"buffer 'a.bin'"``); *error* is the reader's
    error type, raised as ``error(message, path)``.
    """
    source = os.fspath(path)
    prefix = f"{what}: " if what else ""
    try:
        mode = os.stat(source).st_mode
    except (OSError, ValueError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) else str(exc)
        raise error(f"{prefix}cannot open: {reason}", source) from None
    kind = not_regular(mode)
    if kind is not None:
        raise error(f"{prefix}cannot open: {kind}, not a regular file", source)
    return Path(source)


def read_input(
    path: str | os.PathLike[str], error: type[InputError] = InputError, what: str = ""
) -> bytes:
    """The bytes of the regular file *path*; anything else raises *error* in one line
    (``"<path>: cannot open: a FIFO, not a regular file"``)."""
    source = os.fspath(path)
    prefix = f"{what}: " if what else ""
    check_regular(source, error, what)
    try:
        fd = os.open(source, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_BINARY", 0))
    except (OSError, ValueError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) else str(exc)
        raise error(f"{prefix}cannot open: {reason}", source) from None
    with os.fdopen(fd, "rb") as f:
        kind = not_regular(os.fstat(f.fileno()).st_mode)
        if kind is not None:
            raise error(f"{prefix}cannot open: {kind}, not a regular file", source)
        try:
            return f.read()
        except OSError as exc:
            raise error(f"{prefix}cannot read: {exc.strerror}", source) from None
