"""Keep a stage's undo journal across separate runs, in a folder beside the stage file.

Every front end that edits a stage *file* (the ``artbody`` editing subcommands, ``artbody run``,
``artbody undo``/``redo``, ``artbody shell``, the usdview plugin's Save) goes through an
:class:`EditSession`: the stage, its :class:`~usd_artbody.commands.editor.Editor` (edits go to
the **root layer**) and the journal kept on disk::

    human.usda
    human.usda.artbody-journal/
        index.json        format, the stage file's name and SHA-256, the undo and redo stacks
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
and start a new one, ``undo``/``redo`` refuse with :class:`StaleJournal`. Journals are not
locked: one writer at a time.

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
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pxr import Sdf, Usd

from usd_artbody.commands.editor import Editor
from usd_artbody.commands.journal import _CHILD_FIELDS, Entry, Journal, Snapshot
from usd_artbody.commands.registry import Result
from usd_artbody.errors import ArtBodyError, CommandError

JOURNAL_SUFFIX = ".artbody-journal"
INDEX = "index.json"
FORMAT = "artbody-journal/1"
_ENTRY_DIR = re.compile(r"^e(\d+)$")


class StaleJournal(CommandError):
    """A stage's journal no longer describes the stage file (or cannot be read)."""


def journal_folder(stage_path: str | os.PathLike[str]) -> Path:
    """The journal folder of a stage file: ``STAGE.artbody-journal`` beside it."""
    p = Path(stage_path)
    return p.with_name(p.name + JOURNAL_SUFFIX)


def file_sha256(path: str | os.PathLike[str]) -> str:
    """SHA-256 of a file's bytes, in hex."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _write_text_atomic(path: Path, text: str) -> None:
    from usd_artbody.stage.authoring import atomic_output

    with atomic_output(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def _holder_spec(layer: Sdf.Layer, path: Sdf.Path):
    if path == Sdf.Path.absoluteRootPath:
        return layer.pseudoRoot
    return layer.GetPrimAtPath(path) or Sdf.CreatePrimInLayer(layer, path)


def _write_snapshot(snap: Snapshot, file: Path) -> dict[str, Any]:
    meta: dict[str, Any] = {"path": str(snap.path), "deep": snap.deep, "exists": snap.exists}
    if not snap.exists:
        return meta
    layer = Sdf.Layer.CreateAnonymous(".usda")
    if snap.store is not None:
        layer.TransferContent(snap.store)
    if not snap.deep:
        spec = _holder_spec(layer, snap.path)
        for k, v in snap.info.items():
            spec.SetInfo(k, v)
        meta["children"] = list(snap.children)
        meta["properties"] = list(snap.properties)
    if not layer.Export(str(file)):
        raise ArtBodyError(f"{file}: USD could not write the journal snapshot")
    meta["file"] = file.name
    return meta


def _read_snapshot(folder: Path, meta: dict[str, Any]) -> Snapshot:
    path = Sdf.Path(meta["path"])
    snap = Snapshot(path, bool(meta["deep"]), bool(meta["exists"]))
    if not snap.exists:
        return snap
    file = folder / meta["file"]
    store = Sdf.Layer.OpenAsAnonymous(str(file)) if file.is_file() else None
    if store is None:
        raise StaleJournal(f"journal snapshot {file} is missing or unreadable")
    snap.store = store
    if not snap.deep:
        spec = _holder_spec(store, path)
        snap.info = {k: spec.GetInfo(k) for k in spec.ListInfoKeys() if k not in _CHILD_FIELDS}
        snap.children = list(meta.get("children", []))
        snap.properties = list(meta.get("properties", []))
    return snap


class StoredEntry(Entry):
    """A journal entry read from disk; its snapshots load on the first undo or redo."""

    def __init__(self, folder: Path, meta: dict[str, Any]) -> None:
        super().__init__(str(meta["label"]))
        self.folder = folder
        self.meta = meta
        self.line = str(meta.get("line") or meta["label"])
        self._loaded = False

    def load(self) -> None:
        """Read the snapshots (once)."""
        if self._loaded:
            return
        self.before = [_read_snapshot(self.folder, m) for m in self.meta["before"]]
        self.after = [_read_snapshot(self.folder, m) for m in self.meta["after"]]
        self._loaded = True

    def undo(self, layer: Sdf.Layer) -> None:
        self.load()
        super().undo(layer)

    def redo(self, layer: Sdf.Layer) -> None:
        self.load()
        super().redo(layer)


class JournalStore:
    """The on-disk journal of one stage file (see the module docstring)."""

    def __init__(self, stage_path: str | os.PathLike[str]) -> None:
        self.stage_path = Path(stage_path)
        self.folder = journal_folder(stage_path)
        # Entries whose folders are in this journal: id -> (entry, folder name), and the
        # index records of the entries this store wrote.
        self._known: dict[int, tuple[Entry, str]] = {}
        self._written: dict[int, dict[str, Any]] = {}

    def exists(self) -> bool:
        return (self.folder / INDEX).is_file()

    def read_index(self) -> dict[str, Any]:
        """The index, checked against the stage file; raises :class:`StaleJournal`."""
        name = self.stage_path.name
        try:
            index = json.loads((self.folder / INDEX).read_text(encoding="utf-8"))
            if index.get("format") != FORMAT:
                raise ValueError(f"format {index.get('format')!r}, expected {FORMAT!r}")
            undo, redo, digest = index["undo"], index["redo"], index["stageSha256"]
        except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
            raise StaleJournal(f"{self.folder}: unreadable undo journal ({exc})") from None
        if not self.stage_path.is_file() or file_sha256(self.stage_path) != digest:
            raise StaleJournal(
                f"{name} changed since its undo journal was written (edited by hand, by another "
                f"program or with --no-journal): the journal {self.folder.name}/ no longer applies"
            )
        if not isinstance(undo, list) or not isinstance(redo, list):
            raise StaleJournal(f"{self.folder}: unreadable undo journal")
        return index

    def load(self, journal: Journal) -> None:
        """Fill *journal*'s undo and redo stacks from disk (raises :class:`StaleJournal`)."""
        index = self.read_index()
        stacks = []
        for metas in (index["undo"], index["redo"]):
            entries = []
            for m in metas:
                try:
                    folder = self.folder / str(m["dir"])
                    entry = StoredEntry(folder, m)
                except (KeyError, TypeError) as exc:
                    raise StaleJournal(f"{self.folder}: unreadable undo journal ({exc})") from None
                self._known[id(entry)] = (entry, folder.name)
                entries.append(entry)
            stacks.append(entries)
        journal.undo_stack, journal.redo_stack = stacks

    def save(self, journal: Journal, line_of: Callable[[Entry], str] = lambda e: e.label) -> None:
        """Write *journal* as the journal of the stage file (call after writing the stage)."""
        self.folder.mkdir(exist_ok=True)
        names = [p.name for p in self.folder.iterdir()]
        serial = max((int(m.group(1)) for n in names if (m := _ENTRY_DIR.match(n))), default=0)
        stacks = []
        for entries in (journal.undo_stack, journal.redo_stack):
            metas = []
            for entry in entries:
                known = self._known.get(id(entry))
                if known is not None and known[0] is entry and (self.folder / known[1]).is_dir():
                    meta = self._meta(entry, known[1])
                else:
                    serial += 1
                    meta = self._write_entry(entry, self.folder / f"e{serial:05d}")
                    self._known[id(entry)] = (entry, meta["dir"])
                metas.append({**meta, "line": line_of(entry)})
            stacks.append(metas)
        index = {
            "format": FORMAT,
            "stage": self.stage_path.name,
            "stageSha256": file_sha256(self.stage_path),
            "undo": stacks[0],
            "redo": stacks[1],
        }
        _write_text_atomic(self.folder / INDEX, json.dumps(index, indent=1) + "\n")
        used = {m["dir"] for s in stacks for m in s}
        for p in self.folder.iterdir():
            if _ENTRY_DIR.match(p.name) and p.name not in used:
                shutil.rmtree(p, ignore_errors=True)

    def discard(self) -> None:
        """Remove the journal folder (when it no longer applies)."""
        if self.folder.is_dir():
            shutil.rmtree(self.folder, ignore_errors=True)
        self._known.clear()

    def _meta(self, entry: Entry, name: str) -> dict[str, Any]:
        if isinstance(entry, StoredEntry):
            return {**entry.meta, "dir": name}
        return {**self._written[id(entry)], "dir": name}

    def _write_entry(self, entry: Entry, folder: Path) -> dict[str, Any]:
        if isinstance(entry, StoredEntry) and entry.folder.is_dir():
            shutil.copytree(entry.folder, folder)  # an entry of another stage's journal
            return {**entry.meta, "dir": folder.name}
        folder.mkdir()
        meta: dict[str, Any] = {"dir": folder.name, "label": entry.label}
        for side in ("before", "after"):
            meta[side] = [
                _write_snapshot(s, folder / f"{side}-{k}.usda")
                for k, s in enumerate(getattr(entry, side))
            ]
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
        if load and self.store is not None and self.store.exists():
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
    ) -> EditSession:
        """Open the stage file at *path* for editing (with its journal); its sublayers,
        references, payloads and clips stay inside its folder unless *allow_outside*."""
        from usd_artbody.stage.authoring import open_stage

        stage = open_stage(path, allow_outside=allow_outside)
        return cls(stage, path, journal=journal, strict=strict)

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
    def save(self, out: str | os.PathLike[str] | None = None, *, backup: bool = False) -> Path:
        """Write the root layer atomically to *out* (default: the session's file), then its
        journal beside it; the session's file becomes *out*.

        ``backup`` keeps a copy of the file being overwritten as ``FILE.bak``.
        """
        from usd_artbody.stage.authoring import save_layer

        target = Path(out) if out is not None else self.path
        if target is None:
            raise CommandError("the stage has no file yet: save it to a path")
        self._check_has_body(target)
        if backup and target.is_file():
            shutil.copy2(target, target.with_name(target.name + ".bak"))
        written = save_layer(self.stage.GetRootLayer(), target)
        store = self._store_for(target)
        if self.keep_journal:
            store.save(self.editor.journal, self.line_of)
        else:
            store.discard()  # it cannot describe the file any more
        self.path, self.store = target, store
        self._saved = self._marker()
        return written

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


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.resolve() == b.resolve()
    except OSError:
        return False
