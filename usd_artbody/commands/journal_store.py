"""Keep a stage's undo journal across separate runs, in a folder beside the stage file.

Every front end that edits a stage *file* (the ``artbody`` editing subcommands, ``artbody run``,
``artbody undo``/``redo``, ``artbody shell``, the usdview plugin's Save) goes through an
:class:`EditSession`: the stage, its :class:`~usd_artbody.commands.editor.Editor` (edits go to
the **root layer**) and the journal kept on disk::

    human.usda
    human.usda.artbody-lock   while a process edits it (its pid)
    human.usda.artbody-journal/
        index.json        format, the stage file's name and SHA-256, the undo and redo stacks
        index.next.json   only while a save commits (see "Commit protocol")
        e00001/           one folder per journal entry: its snapshots as .usda layers
            before-0.usda
            after-0.usda

Each entry of :mod:`~usd_artbody.commands.journal` is a list of before/after
:class:`~usd_artbody.commands.journal.Snapshot` s; a snapshot that held a spec is written as a
layer holding the same spec at the same path (a shallow snapshot's own fields are written on
that spec, its property and child order go in ``index.json``), one that held nothing is only a
line in the index. Entries are written once and reused by later saves; entries loaded from disk
read their snapshots only when undone or redone.

**Invalidation.** ``index.json`` records the SHA-256 of the stage file as the journal last left
it. A stage file that no longer matches (edited by hand or by another program, or written by a
run with ``--no-journal``) makes the journal stale: editing commands discard it with a warning
and start a new one, ``undo``/``redo`` refuse with :class:`StaleJournal`.

**Safety.** The journal is read and written only inside its folder: the folder is refused
when it is a symbolic link (:class:`UnsafeJournal`, never followed, never discarded), every
file and entry folder in it is opened relative to the folder's descriptor with
``O_NOFOLLOW``, and every name read from ``index.json`` must be one the journal writes
(``eNNNNN``, ``before-K.usda``, ``after-K.usda``): an absolute path, ``..`` or a separator is
refused, naming the element. Journal files get the stage's permission bits.

**One writer.** :meth:`EditSession.open` takes the stage's lock
(:mod:`usd_artbody.stage.stage_lock`) and holds it until :meth:`EditSession.close`; every save
takes the target's lock, and refuses to overwrite the session's file when it changed since the
session read it.

**Commit protocol** (:meth:`EditSession._commit`): the stage is exported to a flushed temporary
file beside it; the new entries and ``index.next.json`` (naming that file's SHA-256) are
written and flushed; the backup is copied to a flushed temporary file; then the backup and the
stage are renamed into place, ``index.next.json`` is renamed over ``index.json`` and unused
entry folders go. A failure before the stage's rename removes everything written (stage, index
and backup as they were); opening the stage after a crash rolls a leftover ``index.next.json``
forward when the stage is the one it names, else back, and removes the temporary files.

**Outputs.** Writing the edited stage to another file (``-o OUT``, the shell's ``save PATH``)
gives OUT the journal: the source's history (copied, the source's own journal untouched) plus
the new edits, so ``artbody undo OUT`` walks back past the edit that made it.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import re
import shutil
import stat
import weakref
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from pxr import Sdf, Tf, Usd

from usd_artbody.commands.editor import Editor
from usd_artbody.commands.journal import _CHILD_FIELDS, Entry, Journal, Snapshot
from usd_artbody.commands.registry import Result
from usd_artbody.errors import ArtBodyError, CommandError
from usd_artbody.stage import stage_lock
from usd_artbody.stage.safe_output import (
    WriteError,
    check_backup,
    folder_mode,
    mode_for,
    prepare_backup,
    write_all,
    write_error,
)

JOURNAL_SUFFIX = ".artbody-journal"
INDEX = "index.json"
NEXT = "index.next.json"
FORMAT = "artbody-journal/1"
_ENTRY_DIR = re.compile(r"^e(\d{1,9})$")
_SNAPSHOT_FILE = re.compile(r"^(before|after)-\d{1,9}\.usda$")
_OPEN_DIR = os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW | os.O_CLOEXEC


def _remove_tree_at(parent_fd: int, name: str) -> None:
    """Remove the folder *name* of the open folder *parent_fd*, descending by file descriptors
    with no link followed (``shutil.rmtree(dir_fd=...)`` is Python 3.11+; this is 3.10 too)."""
    fd = os.open(name, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW, dir_fd=parent_fd)
    try:
        with os.scandir(fd) as entries:
            for entry in list(entries):
                if entry.is_dir(follow_symlinks=False):
                    _remove_tree_at(fd, entry.name)
                else:
                    os.unlink(entry.name, dir_fd=fd)
    finally:
        os.close(fd)
    os.rmdir(name, dir_fd=parent_fd)


class StaleJournal(CommandError):
    """A stage's journal no longer describes the stage file (or cannot be read)."""


class UnsafeJournal(ArtBodyError):
    """A journal that would make the tool read or write outside it (a symbolic link, a path in
    ``index.json`` that leaves the folder): refused, never followed and never discarded."""


def journal_folder(stage_path: str | os.PathLike[str]) -> Path:
    """The journal folder of a stage file: ``STAGE.artbody-journal`` beside it."""
    p = Path(stage_path)
    return p.with_name(p.name + JOURNAL_SUFFIX)


def stage_temp_name(stage_path: str | os.PathLike[str]) -> str:
    """The fixed name of the temporary file a locked save writes the stage to, beside it."""
    p = Path(stage_path)
    return f".{p.name}.artbody-new{p.suffix}"


def backup_temp_name(stage_path: str | os.PathLike[str]) -> str:
    """The fixed name of the temporary file a locked save writes the backup to, beside it."""
    return f".{Path(stage_path).name}.bak.artbody-new"


def remove_leftovers(stage_path: str | os.PathLike[str]) -> None:
    """Remove the temporary files a killed save of the stage left (call holding its lock)."""
    p = Path(stage_path)
    for name in (stage_temp_name(p), backup_temp_name(p)):
        with contextlib.suppress(FileNotFoundError):
            os.unlink(p.with_name(name))  # a link there is removed, never followed


def file_sha256(path: str | os.PathLike[str]) -> str:
    """SHA-256 of a file's bytes, in hex."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _sha_or_none(path: Path) -> str | None:
    try:
        return file_sha256(path)
    except OSError:
        return None


COMMIT_POINTS = ("exported", "entries", "next", "backup", "finish", "finished")


def _commit_point(point: str) -> None:
    """Reached at each step of a save (:data:`COMMIT_POINTS`, see ``EditSession._commit``);
    nothing to do here: the tests make a save fail or die at each point through it."""


class _Folder:
    """An open folder of the journal: every name in it is opened relative to its descriptor,
    with ``O_NOFOLLOW``, so nothing is read or written through a symbolic link."""

    def __init__(self, fd: int, path: Path) -> None:
        self.fd = fd
        self.path = path

    @classmethod
    def open(cls, path: Path, create_mode: int | None = None) -> _Folder | None:
        """The folder at *path* (None when missing and *create_mode* is None: else made)."""
        try:
            st = os.lstat(path)
        except FileNotFoundError:
            if create_mode is None:
                return None
            try:
                os.mkdir(path, create_mode)
                os.chmod(path, create_mode)  # mkdir's mode is masked by the umask
            except OSError as exc:
                raise write_error(path, exc) from None
            st = os.lstat(path)
        _check_folder(path, st)
        try:
            return cls(os.open(path, _OPEN_DIR), path)
        except OSError as exc:
            raise UnsafeJournal(f"{path}: cannot open the undo journal ({exc.strerror})") from None

    def sub(self, name: str, create_mode: int | None = None) -> _Folder:
        """The folder *name* inside this one (made with *create_mode* when given)."""
        if create_mode is not None:
            os.mkdir(name, create_mode, dir_fd=self.fd)
            os.chmod(name, create_mode, dir_fd=self.fd, follow_symlinks=False)
        path = self.path / name
        try:
            fd = os.open(name, _OPEN_DIR, dir_fd=self.fd)
        except OSError as exc:
            st = self.lstat(name)
            if st is not None and not stat.S_ISDIR(st.st_mode):
                raise UnsafeJournal(f"{path}: not a folder of the undo journal; refused") from None
            raise StaleJournal(f"journal folder {path} is missing ({exc.strerror})") from None
        return _Folder(fd, path)

    def close(self) -> None:
        os.close(self.fd)

    def __enter__(self) -> _Folder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def names(self) -> list[str]:
        return os.listdir(self.fd)

    def lstat(self, name: str) -> os.stat_result | None:
        try:
            return os.stat(name, dir_fd=self.fd, follow_symlinks=False)
        except FileNotFoundError:
            return None

    def read(self, name: str) -> bytes:
        """The bytes of the regular file *name* (a link or anything else is refused)."""
        try:
            fd = os.open(name, os.O_RDONLY | os.O_NOFOLLOW | os.O_CLOEXEC, dir_fd=self.fd)
        except OSError as exc:
            st = self.lstat(name)
            if st is not None and stat.S_ISLNK(st.st_mode):
                raise UnsafeJournal(
                    f"{self.path / name}: a symbolic link in the undo journal; refused"
                ) from None
            raise StaleJournal(f"{self.path / name}: cannot read ({exc.strerror})") from None
        with os.fdopen(fd, "rb") as f:
            if not stat.S_ISREG(os.fstat(f.fileno()).st_mode):
                raise UnsafeJournal(f"{self.path / name}: not a regular file; refused")
            return f.read()

    def write_new(self, name: str, data: bytes, mode: int) -> None:
        """Create the file *name* (replacing a leftover, never following a link), write
        *data*, flush it."""
        with contextlib.suppress(FileNotFoundError):
            os.unlink(name, dir_fd=self.fd)
        flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | os.O_CLOEXEC
        fd = os.open(name, flags, 0o600, dir_fd=self.fd)
        try:
            os.fchmod(fd, mode)
            write_all(fd, data)
            os.fsync(fd)
        finally:
            os.close(fd)

    def replace(self, src: str, dst: str) -> None:
        os.replace(src, dst, src_dir_fd=self.fd, dst_dir_fd=self.fd)

    def unlink(self, name: str) -> None:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(name, dir_fd=self.fd)

    def remove_tree(self, name: str) -> None:
        """Remove the entry folder *name* (a link there is removed, not followed)."""
        st = self.lstat(name)
        if st is None:
            return
        if stat.S_ISDIR(st.st_mode):
            _remove_tree_at(self.fd, name)  # fd-based: never leaves the folder
        else:
            os.unlink(name, dir_fd=self.fd)

    def sync(self) -> None:
        os.fsync(self.fd)


def _check_folder(path: Path, st: os.stat_result) -> None:
    if stat.S_ISLNK(st.st_mode):
        raise UnsafeJournal(
            f"{path}: the undo journal is a symbolic link; refused (artbody never reads or "
            "writes a journal through a link: remove it, or use --no-journal)"
        )
    if not stat.S_ISDIR(st.st_mode):
        raise UnsafeJournal(f"{path}: the undo journal is not a folder; refused")


def _holder_spec(layer: Sdf.Layer, path: Sdf.Path):
    if path == Sdf.Path.absoluteRootPath:
        return layer.pseudoRoot
    return layer.GetPrimAtPath(path) or Sdf.CreatePrimInLayer(layer, path)


def _write_snapshot(snap: Snapshot, folder: _Folder, name: str, mode: int) -> dict[str, Any]:
    meta: dict[str, Any] = {"path": str(snap.path), "deep": snap.deep, "exists": snap.exists}
    if not snap.exists:
        return meta
    layer = Sdf.Layer.CreateAnonymous(".usda")
    snap.copy_into(layer)
    if not snap.deep:
        spec = _holder_spec(layer, snap.path)
        for k, v in snap.info.items():
            spec.SetInfo(k, v)
        meta["children"] = list(snap.children)
        meta["properties"] = list(snap.properties)
        meta["unchanged"] = list(snap.unchanged)  # not in the file: left as they are
    folder.write_new(name, layer.ExportToString().encode("utf-8"), mode)
    meta["file"] = name
    return meta


def _read_snapshot(folder: _Folder, meta: dict[str, Any]) -> Snapshot:
    path = Sdf.Path(meta["path"])
    snap = Snapshot(path, bool(meta["deep"]), bool(meta["exists"]))
    if not snap.exists:
        return snap
    where = folder.path / meta["file"]
    store = Sdf.Layer.CreateAnonymous(".usda")
    try:
        ok = store.ImportFromString(folder.read(meta["file"]).decode("utf-8"))
    except (Tf.ErrorException, UnicodeDecodeError):
        ok = False
    if not ok:
        raise StaleJournal(f"journal snapshot {where} is unreadable")
    snap.store = store
    if not snap.deep:
        spec = _holder_spec(store, path)
        snap.info = {k: spec.GetInfo(k) for k in spec.ListInfoKeys() if k not in _CHILD_FIELDS}
        snap.children = list(meta.get("children", []))
        snap.properties = list(meta.get("properties", []))
        snap.unchanged = [str(n) for n in meta.get("unchanged", [])]
    return snap


def _check_names(index_path: Path, index: dict[str, Any]) -> None:
    """Every folder and file an index names must be a plain name of the journal's own kind
    (``eNNNNN``, ``before-K.usda``/``after-K.usda``): nothing that leaves the folder."""
    for side in ("undo", "redo"):
        for k, m in enumerate(index[side]):
            where = f"{index_path}: {side}[{k}]"
            if not isinstance(m, dict) or not isinstance(m.get("dir"), str):
                raise StaleJournal(f"{where}: unreadable undo journal entry")
            if not _ENTRY_DIR.match(m["dir"]):
                raise UnsafeJournal(
                    f"{where}.dir {m['dir']!r} is not a folder of the journal; refused"
                )
            for half in ("before", "after"):
                snaps = m.get(half)
                if not isinstance(snaps, list):
                    raise StaleJournal(f"{where}: unreadable undo journal entry (no {half})")
                for j, s in enumerate(snaps):
                    if not isinstance(s, dict) or not s.get("exists"):
                        continue
                    file = s.get("file")
                    if not isinstance(file, str) or not _SNAPSHOT_FILE.match(file):
                        raise UnsafeJournal(
                            f"{where}.{half}[{j}].file {file!r} is not a file of the journal; "
                            "refused"
                        )


class StoredEntry(Entry):
    """A journal entry read from disk; its snapshots load on the first undo or redo."""

    def __init__(self, journal: Path, name: str, meta: dict[str, Any]) -> None:
        super().__init__(str(meta["label"]))
        self.journal = journal
        self.name = name
        self.meta = meta
        self.line = str(meta.get("line") or meta["label"])
        self._loaded = False

    @property
    def folder(self) -> Path:
        """The entry's folder (in its journal)."""
        return self.journal / self.name

    def load(self) -> None:
        """Read the snapshots (once), inside the journal only."""
        if self._loaded:
            return
        top = _Folder.open(self.journal)
        if top is None:
            raise StaleJournal(f"the undo journal {self.journal} is gone")
        with top, top.sub(self.name) as folder:
            self.before = [_read_snapshot(folder, m) for m in self.meta["before"]]
            self.after = [_read_snapshot(folder, m) for m in self.meta["after"]]
        self._loaded = True

    def undo(self, layer: Sdf.Layer) -> None:
        self.load()
        super().undo(layer)

    def redo(self, layer: Sdf.Layer) -> None:
        self.load()
        super().redo(layer)


class PreparedJournal:
    """A journal written but not yet in force: new entry folders and ``index.next.json``
    (see :meth:`JournalStore.prepare`). :meth:`finish` puts it in force, :meth:`abort`
    removes it."""

    def __init__(self, store: JournalStore, folder: _Folder, new: list[str], used: set[str]):
        self.store = store
        self.folder = folder
        self.new = new
        self.used = used

    def finish(self) -> None:
        """Rename ``index.next.json`` over ``index.json``, then drop unused entry folders."""
        try:
            _commit_point("finish")
            self.folder.replace(NEXT, INDEX)
            self.folder.sync()
            _commit_point("finished")
            for name in self.folder.names():
                if _ENTRY_DIR.match(name) and name not in self.used:
                    self.folder.remove_tree(name)
        except OSError as exc:
            raise write_error(self.folder.path / INDEX, exc) from None
        finally:
            self.folder.close()

    def abort(self) -> None:
        """Remove what :meth:`JournalStore.prepare` wrote: the old index stays in force."""
        with contextlib.suppress(OSError):
            self.folder.unlink(NEXT)
            for name in self.new:
                self.folder.remove_tree(name)
        self.folder.close()


class JournalStore:
    """The on-disk journal of one stage file (see the module docstring)."""

    def __init__(self, stage_path: str | os.PathLike[str]) -> None:
        self.stage_path = Path(stage_path)
        self.folder = journal_folder(stage_path)
        # Entries whose folders are in this journal: id -> (entry, folder name), and the
        # index records of the entries this store wrote.
        self._known: dict[int, tuple[Entry, str]] = {}
        self._written: dict[int, dict[str, Any]] = {}

    def check(self) -> None:
        """Refuse a journal folder that is a symbolic link or not a folder."""
        with contextlib.suppress(FileNotFoundError):
            _check_folder(self.folder, os.lstat(self.folder))

    def exists(self) -> bool:
        """Whether the stage has a journal (an index, or a half-committed one)."""
        folder = _Folder.open(self.folder)
        if folder is None:
            return False
        with folder:
            return any(folder.lstat(n) is not None for n in (INDEX, NEXT))

    def recover(self) -> str | None:
        """Finish or undo a save that stopped between writing the stage and its index (call
        holding the stage lock): ``index.next.json`` is put in force when the stage file is
        the one it describes ("forward"), else removed ("back"). None: nothing to do."""
        folder = _Folder.open(self.folder)
        if folder is None:
            return None
        with folder:
            if folder.lstat(NEXT) is None:
                return None
            try:
                digest = json.loads(folder.read(NEXT))["stageSha256"]
            except (ValueError, KeyError, TypeError, StaleJournal):
                digest = None
            try:
                if digest is not None and digest == _sha_or_none(self.stage_path):
                    folder.replace(NEXT, INDEX)
                    way = "forward"
                else:
                    folder.unlink(NEXT)
                    way = "back"
                folder.sync()
            except OSError as exc:
                raise write_error(self.folder / INDEX, exc) from None
        return way

    def read_index(self) -> dict[str, Any]:
        """The index, checked against the stage file; raises :class:`StaleJournal` (and
        :class:`UnsafeJournal` for a path that leaves the journal)."""
        name = self.stage_path.name
        index_path = self.folder / INDEX
        folder = _Folder.open(self.folder)
        if folder is None:
            raise StaleJournal(f"{self.folder}: no undo journal")
        try:
            with folder:
                index = json.loads(folder.read(INDEX).decode("utf-8"))
            if index.get("format") != FORMAT:
                raise ValueError(f"format {index.get('format')!r}, expected {FORMAT!r}")
            undo, redo, digest = index["undo"], index["redo"], index["stageSha256"]
        except (ValueError, KeyError, TypeError, AttributeError) as exc:
            raise StaleJournal(f"{self.folder}: unreadable undo journal ({exc})") from None
        if not isinstance(undo, list) or not isinstance(redo, list):
            raise StaleJournal(f"{self.folder}: unreadable undo journal")
        _check_names(index_path, index)
        if _sha_or_none(self.stage_path) != digest:
            raise StaleJournal(
                f"{name} changed since its undo journal was written (edited by hand, by another "
                f"program or with --no-journal): the journal {self.folder.name}/ no longer applies"
            )
        return index

    def load(self, journal: Journal) -> None:
        """Fill *journal*'s undo and redo stacks from disk (raises :class:`StaleJournal`)."""
        index = self.read_index()
        stacks: list[list[Entry]] = []
        for metas in (index["undo"], index["redo"]):
            entries: list[Entry] = []
            for m in metas:
                try:
                    entry = StoredEntry(self.folder, m["dir"], m)
                except (KeyError, TypeError) as exc:
                    raise StaleJournal(f"{self.folder}: unreadable undo journal ({exc})") from None
                self._known[id(entry)] = (entry, entry.name)
                entries.append(entry)
            stacks.append(entries)
        journal.undo_stack, journal.redo_stack = stacks

    def prepare(
        self,
        journal: Journal,
        stage_sha256: str,
        line_of: Callable[[Entry], str] = lambda e: e.label,
    ) -> PreparedJournal:
        """Write *journal* as the next journal of the stage whose new content has
        *stage_sha256*: new entry folders and ``index.next.json``, all flushed, the current
        ``index.json`` untouched. Call holding the stage lock, before renaming the stage."""
        mode = mode_for(self.stage_path)
        folder = _Folder.open(self.folder, create_mode=folder_mode(mode))
        assert folder is not None
        new: list[str] = []
        try:
            serial = max(
                (int(m.group(1)) for n in folder.names() if (m := _ENTRY_DIR.match(n))), default=0
            )
            stacks = []
            for entries in (journal.undo_stack, journal.redo_stack):
                metas = []
                for entry in entries:
                    known = self._known.get(id(entry))
                    if (
                        known is not None
                        and known[0] is entry
                        and folder.lstat(known[1]) is not None
                    ):
                        meta = self._meta(entry, known[1])
                    else:
                        serial += 1
                        name = f"e{serial:05d}"
                        new.append(name)
                        meta = self._write_entry(entry, folder, name, mode)
                        self._known[id(entry)] = (entry, name)
                    metas.append({**meta, "line": line_of(entry)})
                stacks.append(metas)
            _commit_point("entries")
            index = {
                "format": FORMAT,
                "stage": self.stage_path.name,
                "stageSha256": stage_sha256,
                "undo": stacks[0],
                "redo": stacks[1],
            }
            folder.write_new(NEXT, (json.dumps(index, indent=1) + "\n").encode("utf-8"), mode)
            folder.sync()
            _commit_point("next")
        except BaseException as exc:
            PreparedJournal(self, folder, new, set()).abort()
            if isinstance(exc, OSError):
                raise write_error(self.folder, exc) from None
            raise
        used = {m["dir"] for s in stacks for m in s}
        return PreparedJournal(self, folder, new, used)

    def discard(self) -> None:
        """Remove the journal folder (when it no longer applies); a link is refused."""
        self.check()
        if os.path.isdir(self.folder):
            try:
                shutil.rmtree(self.folder)
            except OSError as exc:
                raise write_error(self.folder, exc) from None
        self._known.clear()

    def _meta(self, entry: Entry, name: str) -> dict[str, Any]:
        written = self._written.get(id(entry))
        if written is None and isinstance(entry, StoredEntry):
            return {**entry.meta, "dir": name}
        assert written is not None
        return {**written, "dir": name}

    def _write_entry(self, entry: Entry, top: _Folder, name: str, mode: int) -> dict[str, Any]:
        if isinstance(entry, StoredEntry):
            entry.load()  # an entry of another stage's journal: copied snapshot by snapshot
        meta: dict[str, Any] = {"dir": name, "label": entry.label}
        with top.sub(name, create_mode=folder_mode(mode)) as folder:
            for side in ("before", "after"):
                meta[side] = [
                    _write_snapshot(s, folder, f"{side}-{k}.usda", mode)
                    for k, s in enumerate(getattr(entry, side))
                ]
            folder.sync()
        self._written[id(entry)] = meta
        return meta


class EditSession:
    """A stage opened for editing: its :class:`Editor` (on the root layer) and its journal.

    Parameters
    ----------
    stage
        The stage. Commands run with the **root layer** as edit target, whatever the stage's
        own edit target is (usdview's is the session layer), and restore it after.
    path
        The stage file the session reads and writes (None: an unsaved stage, see ``save``).
    journal
        Keep the journal on disk: load it beside *path* and write it with every ``save``.
    strict
        A stale journal raises :class:`StaleJournal` (for ``undo``/``redo``); otherwise it is
        discarded, with a line in :attr:`warnings`, and a new journal starts.
    load
        Read the journal on disk (False: start a new one, e.g. when the root layer has unsaved
        changes the journal does not know of).
    """

    def __init__(
        self,
        stage: Usd.Stage,
        path: str | os.PathLike[str] | None = None,
        *,
        journal: bool = True,
        strict: bool = False,
        load: bool = True,
    ) -> None:
        self.stage = stage
        self.path = Path(path) if path is not None else None
        self.keep_journal = journal
        self.warnings: list[str] = []
        self._lines: dict[int, tuple[Entry, str]] = {}
        with self._on_root():
            self.editor = Editor(stage)
        self.store = JournalStore(self.path) if (journal and self.path is not None) else None
        self._held: list[Path] = []  # stage locks this session holds (see ``open``)
        self._finalizer: weakref.finalize | None = None
        # The stage file as this session read it: a save over it refuses when it changed since
        # (another writer), rather than lose that writer's update.
        self._read_sha = _sha_or_none(self.path) if self.path is not None else None
        present = False
        if self.path is not None:
            with _lock_if_writable(self.path):
                remove_leftovers(self.path)
                if load and self.store is not None:
                    self.store.check()
                    self.store.recover()
                    present = self.store.exists()
            if present and self.store is not None:
                try:
                    self.store.load(self.editor.journal)
                except StaleJournal as exc:
                    if strict:
                        raise StaleJournal(
                            f"{exc}; remove it, or make an edit (which starts a new journal)"
                        ) from None
                    self.warnings.append(f"{exc}; it was discarded and a new one starts here")
        self._saved = self._marker()

    @classmethod
    def open(
        cls,
        path: str | os.PathLike[str],
        *,
        journal: bool = True,
        strict: bool = False,
        allow_outside: bool = False,
        lock_timeout: float | None = None,
    ) -> EditSession:
        """Open the stage file at *path* for editing (with its journal); its sublayers,
        references, payloads and clips stay inside its folder unless *allow_outside*.

        The session holds the stage's lock (:mod:`usd_artbody.stage.stage_lock`) from here to
        :meth:`close` (or until it is garbage collected, or the process ends): another
        process editing the stage waits up to *lock_timeout* seconds, then fails."""
        from usd_artbody.formats.usd.assets import open_stage

        locked = _acquire_if_writable(Path(path), lock_timeout)
        try:
            stage = open_stage(path, allow_outside=allow_outside)
            session = cls(stage, path, journal=journal, strict=strict)
        except BaseException:
            if locked:
                stage_lock.release(path)
            raise
        if locked:
            session._hold(Path(path))
        return session

    def _hold(self, path: Path) -> None:
        self._held.append(path)
        if self._finalizer is None:
            self._finalizer = weakref.finalize(self, _release_all, self._held)

    def close(self) -> None:
        """Release the stage lock the session holds (also when it is garbage collected)."""
        if self._finalizer is not None:
            self._finalizer()
            self._finalizer = None

    def __enter__(self) -> EditSession:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @classmethod
    def new(cls, path: str | os.PathLike[str] | None = None, *, journal: bool = True):
        """A new empty stage (in memory) that ``save`` writes to *path*."""
        layer = Sdf.Layer.CreateAnonymous(".usda")
        session = cls(Usd.Stage.Open(layer), None, journal=journal)
        session.path = Path(path) if path is not None else None
        return session

    # -- editing --------------------------------------------------------------------------------
    @property
    def journal(self) -> Journal:
        return self.editor.journal

    @contextlib.contextmanager
    def _on_root(self):
        root = self.stage.GetRootLayer()
        if self.stage.GetEditTarget().GetLayer() == root:
            yield
        else:
            with Usd.EditContext(self.stage, root):
                yield

    def run(self, name: str, params: dict[str, Any], line: str | None = None) -> Result:
        """Run a registry command on the root layer; *line* describes it in the journal."""
        top = self._top()
        with self._on_root():
            result = self.editor.run(name, **params)
        entry = self._top()
        if entry is not None and entry is not top:
            self._lines[id(entry)] = (entry, line or name)
        return result

    def undo(self) -> Entry | None:
        """Undo the last command (None: nothing to undo)."""
        with self._on_root():
            return self.editor.undo()

    def redo(self) -> Entry | None:
        """Redo the last undone command (None: nothing to redo)."""
        with self._on_root():
            return self.editor.redo()

    def line_of(self, entry: Entry) -> str:
        """The command line that made *entry* (its label when unknown)."""
        known = self._lines.get(id(entry))
        if known is not None and known[0] is entry:
            return known[1]
        if isinstance(entry, StoredEntry):
            return entry.line
        return entry.label

    def _top(self) -> Entry | None:
        stack = self.editor.journal.undo_stack
        return stack[-1] if stack else None

    def _marker(self) -> tuple[int, int]:
        stack = self.editor.journal.undo_stack
        return len(stack), id(stack[-1]) if stack else 0

    @property
    def dirty(self) -> bool:
        """Whether the stage differs from what was last opened or saved."""
        return self._marker() != self._saved

    # -- saving ---------------------------------------------------------------------------------
    def save(
        self, out: str | os.PathLike[str] | None = None, *, backup: bool | None = None
    ) -> Path:
        """Write the root layer atomically to *out* (default: the session's file), then its
        journal beside it; the session's file becomes *out*.

        ``backup`` keeps a copy of the file being overwritten as ``FILE.bak``; None (the
        default): when *out* is a file this session did not open (``new``/``import -o`` onto
        an existing file). See the module docstring for the commit protocol.
        """
        target = Path(out) if out is not None else self.path
        if target is None:
            raise CommandError("the stage has no file yet: save it to a path")
        self._check_has_body(target)
        from usd_artbody.stage.authoring import output_target

        output_target(target)  # the folder must exist (before its lock is made there)
        own = self.path is not None and _same_file(self.path, target)
        if backup is None:
            backup = not own
        store = self._store_for(target)
        with stage_lock.locked(target):
            if own:
                self._check_unchanged(target)
            store.check()
            backup = backup and target.is_file()
            if backup:
                check_backup(target)
            written, digest = self._commit(target, store, backup)
        self.path, self.store = target, store
        self._read_sha = digest
        self._saved = self._marker()
        return written

    def _commit(self, target: Path, store: JournalStore, backup: bool) -> tuple[Path, str]:
        """Write the stage and its journal so that every crash point is recoverable: (1) the
        stage to a flushed temporary file beside it, (2) the new journal entries and
        ``index.next.json`` naming that file's SHA-256, (3) the backup to a flushed temporary
        file; then (4) the backup and the stage renamed into place, (5) ``index.next.json``
        renamed over ``index.json``, (6) entry folders no longer used removed. Up to (4) the
        old stage and index stand (an open rolls a leftover ``index.next.json`` back); after
        (4) the next open rolls it forward. A failure before (4) removes what was written."""
        from usd_artbody.progress import report
        from usd_artbody.stage.authoring import commit_pending, export_pending

        pending = export_pending(
            self.stage.GetRootLayer(), target, temp_name=stage_temp_name(target)
        )
        prepared = bak = None
        try:
            _commit_point("exported")
            try:
                digest = file_sha256(pending.path)
            except OSError as exc:
                raise write_error(target, exc) from None
            if self.keep_journal:
                prepared = store.prepare(self.editor.journal, digest, self.line_of)
            if backup:
                bak = prepare_backup(target, backup_temp_name(target))
            _commit_point("backup")
            if bak is not None:
                bak.commit()
            written = commit_pending(pending)
        except BaseException as exc:
            pending.discard()
            if bak is not None:
                bak.discard()
            if prepared is not None:
                prepared.abort()
            if isinstance(exc, OSError):
                raise write_error(target, exc) from None
            raise
        report(f"saved {written}")
        if prepared is not None:
            try:
                prepared.finish()
            except (WriteError, OSError) as exc:  # the stage is written: the next open rolls on
                self.warnings.append(f"{exc} (the next edit or undo completes it)")
        else:
            store.discard()  # it cannot describe the file any more
        return written, digest

    def _check_unchanged(self, target: Path) -> None:
        """Refuse to overwrite the session's file when it changed since the session read it."""
        if self._read_sha is not None and _sha_or_none(target) != self._read_sha:
            raise CommandError(
                f"{target}: changed on disk since this session read it (another writer?); "
                "not saved, nothing written: open it again and redo the edit"
            )

    def _check_has_body(self, target: Path) -> None:
        """Refuse to write a stage with no body (nothing made yet, or its creation undone): it
        would be an empty layer, which fails validation (no defaultPrim, no upAxis), and
        every stage the tool writes must pass it. Nothing is written."""
        from usd_artbody.errors import StageError
        from usd_artbody.model.body import Body

        try:
            Body.find(self.stage)
        except StageError:
            raise CommandError(
                f"{target}: not saved: the stage has no body (none made yet, or its creation "
                "undone) and an empty stage is not a valid USD stage; nothing written"
            ) from None

    def _store_for(self, target: Path) -> JournalStore:
        if self.store is not None and _same_file(self.store.stage_path, target):
            return self.store
        return JournalStore(target)


def _acquire_if_writable(path: Path, timeout: float | None = None) -> bool:
    """Take the stage's lock; False (no lock) when its folder cannot be written at all (a
    read-only stage can still be read and listed; saving it fails naming the stage)."""
    try:
        stage_lock.acquire(path, timeout)
    except stage_lock.LockUnavailable:
        return False
    return True


@contextlib.contextmanager
def _lock_if_writable(path: Path) -> Iterator[None]:
    locked = _acquire_if_writable(path)
    try:
        yield
    finally:
        if locked:
            stage_lock.release(path)


def _release_all(paths: list[Path]) -> None:
    while paths:
        stage_lock.release(paths.pop())


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.resolve() == b.resolve()
    except OSError:
        return False
