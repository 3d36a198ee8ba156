"""Writing files beside a target without losing data: temporary files, backups, permissions.

Every file the tool writes goes first to a temporary file in the target's own folder, created
``O_CREAT | O_EXCL | O_NOFOLLOW`` (it cannot open, truncate or write through anything already
there, a symbolic link included), with the target's permission bits (a new file: the umask's
default, ``0o666 & ~umask``); it is flushed (``fsync``) and only then renamed over the target,
and the folder is flushed so the rename survives a crash. A failure on the way (a full disk, a
read-only folder, any ``OSError``) removes the temporary file, leaves the target as it was and
raises :class:`WriteError`: one line ``cannot write PATH: REASON`` naming the target.

A backup (``FILE.bak``) is written the same way, and refused when ``FILE.bak`` is a symbolic
link: the tool never writes through a link it did not make.
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from pathlib import Path

from usd_artbody.errors import ArtBodyError

BACKUP_SUFFIX = ".bak"
_CHUNK = 1 << 20


class WriteError(ArtBodyError):
    """A file could not be written (or would have been written through a link)."""


def write_error(path: str | os.PathLike[str], exc: OSError) -> WriteError:
    """The one-line error for an ``OSError`` met while writing *path*."""
    reason = exc.strerror or str(exc) or type(exc).__name__
    return WriteError(f"cannot write {os.fspath(path)}: {reason}")


def refuse_link(path: str | os.PathLike[str], what: str) -> None:
    """Raise :class:`WriteError` when *path* is a symbolic link (*what* names its role)."""
    if os.path.islink(path):
        raise WriteError(
            f"{os.fspath(path)}: the {what} is a symbolic link; refused (artbody never writes "
            "through a link: remove it)"
        )


def default_mode() -> int:
    """The permission bits of a new file under the current umask."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def mode_for(target: str | os.PathLike[str]) -> int:
    """The permission bits a file replacing *target* gets: *target*'s own, else the default."""
    try:
        st = os.stat(target)
    except OSError:
        return default_mode()
    return stat.S_IMODE(st.st_mode) if stat.S_ISREG(st.st_mode) else default_mode()


def folder_mode(file_mode: int) -> int:
    """The mode of a folder that holds files of *file_mode* (search where read is given)."""
    return file_mode | ((file_mode & 0o444) >> 2) | 0o700


def fsync_folder(folder: str | os.PathLike[str] | int) -> None:
    """Flush a folder (a path or an open folder descriptor), so renames in it are durable."""
    if isinstance(folder, int):
        os.fsync(folder)
        return
    fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_all(fd: int, data: bytes) -> None:
    """Write every byte of *data* to *fd* (``os.write`` may write less than asked)."""
    view = memoryview(data)
    while view:
        n = os.write(fd, view[:_CHUNK])
        view = view[n:]


class PendingFile:
    """A temporary file beside *target* that :meth:`commit` renames over it.

    Parameters
    ----------
    target
        The file to (re)place. Its folder must exist.
    name
        The temporary file's name (in *target*'s folder); default a fresh random one keeping
        *target*'s extension (USD picks the file format by it). A fixed name is for writers
        that hold the stage lock (:mod:`usd_artbody.stage.stage_lock`): a leftover of a killed
        run is removed first.
    mode
        Its permission bits; default :func:`mode_for` *target*.
    """

    def __init__(
        self,
        target: str | os.PathLike[str],
        *,
        name: str | None = None,
        mode: int | None = None,
    ) -> None:
        self.target = Path(target)
        folder = self.target.parent if str(self.target.parent) else Path(".")
        self.mode = mode_for(self.target) if mode is None else mode
        try:
            if name is None:
                fd, tmp = tempfile.mkstemp(
                    prefix=f".{self.target.stem}.",
                    suffix=f".tmp{self.target.suffix}",
                    dir=str(folder),
                )
                self.path = Path(tmp)
            else:
                self.path = folder / name
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(self.path)  # a killed run's leftover (unlinks a link, not its target)
                flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | os.O_CLOEXEC
                fd = os.open(self.path, flags, 0o600)
            try:
                os.fchmod(fd, self.mode)
            finally:
                os.close(fd)
        except OSError as exc:
            raise write_error(self.target, exc) from None
        self._done = False
        self._flushed = False

    def write_bytes(self, data: bytes) -> None:
        """Replace the temporary file's content with *data*."""
        try:
            fd = os.open(self.path, os.O_WRONLY | os.O_TRUNC | os.O_NOFOLLOW | os.O_CLOEXEC)
            try:
                write_all(fd, data)
            finally:
                os.close(fd)
        except OSError as exc:
            self.discard()
            raise write_error(self.target, exc) from None

    def flush(self) -> None:
        """Make the temporary file's content durable (and give it its mode back: a writer such
        as USD's may have replaced the file)."""
        try:
            fd = os.open(self.path, os.O_RDONLY | os.O_NOFOLLOW | os.O_CLOEXEC)
            try:
                os.fchmod(fd, self.mode)
                os.fsync(fd)
            finally:
                os.close(fd)
        except OSError as exc:
            self.discard()
            raise write_error(self.target, exc) from None
        self._flushed = True

    def commit(self) -> None:
        """Flush (unless :meth:`flush` was called), rename over the target, flush the folder
        (best effort: the rename is done, whatever the folder's flush says)."""
        if not self._flushed:
            self.flush()
        try:
            os.replace(self.path, self.target)
        except OSError as exc:
            self.discard()
            raise write_error(self.target, exc) from None
        self._done = True
        with contextlib.suppress(OSError):
            fsync_folder(self.target.parent if str(self.target.parent) else ".")

    def discard(self) -> None:
        """Remove the temporary file (nothing when it was committed or is gone)."""
        if not self._done:
            self._done = True
            with contextlib.suppress(OSError):
                os.unlink(self.path)


def write_file_atomic(target: str | os.PathLike[str], data: bytes, mode: int | None = None) -> None:
    """Write *data* to *target* through a :class:`PendingFile`."""
    pending = PendingFile(target, mode=mode)
    pending.write_bytes(data)
    pending.commit()


def backup_path(target: str | os.PathLike[str]) -> Path:
    """``FILE.bak`` beside *target*."""
    p = Path(target)
    return p.with_name(p.name + BACKUP_SUFFIX)


def check_backup(target: str | os.PathLike[str]) -> Path:
    """The backup path of *target*, refused (:class:`WriteError`) when it is a link."""
    bak = backup_path(target)
    refuse_link(bak, "backup")
    return bak


def prepare_backup(
    target: str | os.PathLike[str], temp_name: str | None = None
) -> PendingFile | None:
    """A flushed copy of *target* (None when it is not a file) that, committed, becomes
    ``TARGET.bak`` with *target*'s mode; a ``.bak`` that is a symbolic link is refused.
    *temp_name*: as for :class:`PendingFile`."""
    bak = check_backup(target)
    if not os.path.isfile(target):
        return None
    try:
        data = Path(target).read_bytes()
    except OSError as exc:
        raise WriteError(f"cannot read {os.fspath(target)} to back it up: {exc.strerror}") from None
    pending = PendingFile(bak, name=temp_name, mode=mode_for(target))
    pending.write_bytes(data)
    pending.flush()
    return pending
