"""Multi-level undo/redo as a journal of the Sdf specs each command touched.

Before a command edits a spec it *touches* it: the journal copies the spec as it is into an
anonymous layer (``Sdf.CopySpec``). When the command ends, the journal copies the same specs
again, as they are after it. Undo writes the "before" copies back, redo the "after" copies;
nothing else in the layer is read or written, so the cost is the size of what the command
changed, not the size of the stage.

Two kinds of touch:

- **deep** (``touch(path, deep=True)``): the prim and its whole subtree, for prims a command
  creates, deletes or moves (restoring removes what is there and copies the subtree back);
- **shallow** (the default): the prim's own fields and properties (values and time samples)
  and the order of its children, for prims a command changes in place or whose children it
  adds or removes. ``Sdf.Path.absoluteRootPath`` shallowly is the layer's metadata
  (defaultPrim, upAxis, time codes...) and the order of its root prims.

Because joints are named by id and resolved to prim paths when a command runs (the paper's
ObjIdPath), "change a node, delete it, undo, undo" finds the node again: the undo puts back
the same specs, id included.
"""

from __future__ import annotations

import itertools
import sys
import weakref
from dataclasses import dataclass, field

from pxr import Sdf

_CHILD_FIELDS = {"primChildren", "properties"}

_shared: Sdf.Layer | None = None
_numbers = itertools.count()


def _shared_store() -> Sdf.Layer:
    """The one anonymous layer holding every shallow snapshot's properties, each under its own
    root prim ``/_sN`` (an anonymous layer each took ~3 KB before anything was in it, two per
    command: most of a ``pose`` entry's memory)."""
    global _shared
    if _shared is None:
        _shared = Sdf.Layer.CreateAnonymous("artbody-journal.usda")
    return _shared


def _release(path: Sdf.Path) -> None:
    """Drop a collected snapshot's prim from the shared store."""
    store = _shared
    if store is not None and store.GetPrimAtPath(path) is not None:
        del store.pseudoRoot.nameChildren[path.name]


def _spec(layer: Sdf.Layer, path: Sdf.Path):
    if path == Sdf.Path.absoluteRootPath:
        return layer.pseudoRoot
    return layer.GetPrimAtPath(path)


@dataclass
class Snapshot:
    """A copy of one touched spec (deep: subtree; shallow: own fields, properties, order)."""

    path: Sdf.Path
    deep: bool
    exists: bool
    store: Sdf.Layer | None = None
    info: dict = field(default_factory=dict)
    children: list[str] = field(default_factory=list)
    properties: list[str] = field(default_factory=list)
    store_path: Sdf.Path | None = None
    """Where in :attr:`store` the spec's copy is (None: at :attr:`path`, in a layer of its own;
    shallow snapshots share :func:`_shared_store`)."""
    unchanged: list[str] = field(default_factory=list)
    """Properties (of :attr:`properties`) the command left as they were: not kept in
    :attr:`store` (the before and after copies would be equal), and left as they are by a
    restore. Most commands change one or two of a prim's dozen attributes; copying them all
    twice took ~18 KB a ``pose``."""

    @classmethod
    def take(cls, layer: Sdf.Layer, path: Sdf.Path, deep: bool) -> Snapshot:
        spec = _spec(layer, path)
        snap = cls(path, deep, spec is not None)
        if spec is None:
            return snap
        if deep:
            snap.store = Sdf.Layer.CreateAnonymous(".usda")
            if path.GetParentPath() != Sdf.Path.absoluteRootPath:
                Sdf.CreatePrimInLayer(snap.store, path.GetParentPath())
            if not Sdf.CopySpec(layer, path, snap.store, path):
                raise RuntimeError(f"journal: cannot copy {path}")
            return snap
        # names interned: the same few dozen strings in every entry, not a copy each
        snap.info = {
            sys.intern(k): spec.GetInfo(k) for k in spec.ListInfoKeys() if k not in _CHILD_FIELDS
        }
        snap.children = [sys.intern(c.name) for c in spec.nameChildren]
        if path != Sdf.Path.absoluteRootPath:  # the root's fields are all in info
            snap.store = _shared_store()
            snap.store_path = Sdf.Path(f"/_s{next(_numbers)}")
            Sdf.CreatePrimInLayer(snap.store, snap.store_path)
            weakref.finalize(snap, _release, snap.store_path)
            for prop in spec.properties:
                snap.properties.append(sys.intern(prop.name))
                Sdf.CopySpec(layer, prop.path, snap.store, snap.stored(prop.name))
        return snap

    def stored(self, name: str) -> Sdf.Path:
        """The path in :attr:`store` of property *name*'s copy."""
        return (self.store_path or self.path).AppendProperty(name)

    def copy_into(self, layer: Sdf.Layer) -> None:
        """Write the stored specs into the empty *layer* at their own paths (the journal
        files hold one snapshot each, at its own path)."""
        if self.store is None:
            return
        if self.store_path is None:
            layer.TransferContent(self.store)
            return
        Sdf.CreatePrimInLayer(layer, self.path)
        for name in self.properties:
            if name not in self.unchanged:
                Sdf.CopySpec(self.store, self.stored(name), layer, self.path.AppendProperty(name))

    def restore(self, layer: Sdf.Layer) -> None:
        """Make the spec in *layer* what it was when the snapshot was taken."""
        if self.deep:
            self._restore_deep(layer)
        else:
            self._restore_shallow(layer)

    def _restore_deep(self, layer: Sdf.Layer) -> None:
        current = layer.GetPrimAtPath(self.path)
        if current is not None:
            parent = _spec(layer, self.path.GetParentPath())
            del parent.nameChildren[self.path.name]
        if self.exists:
            parent_path = self.path.GetParentPath()
            if (
                parent_path != Sdf.Path.absoluteRootPath
                and layer.GetPrimAtPath(parent_path) is None
            ):
                Sdf.CreatePrimInLayer(layer, parent_path)
            if not Sdf.CopySpec(self.store, self.path, layer, self.path):
                raise RuntimeError(f"journal: cannot restore {self.path}")

    def _restore_shallow(self, layer: Sdf.Layer) -> None:
        spec = _spec(layer, self.path)
        if spec is None:
            if not self.exists:
                return
            spec = Sdf.CreatePrimInLayer(layer, self.path)
        elif not self.exists:
            # A shallow touch of a prim that did not exist: remove what the command made.
            parent = _spec(layer, self.path.GetParentPath())
            del parent.nameChildren[self.path.name]
            return
        for k in spec.ListInfoKeys():
            if k not in _CHILD_FIELDS and k not in self.info:
                spec.ClearInfo(k)
        for k, v in self.info.items():
            if not spec.HasInfo(k) or spec.GetInfo(k) != v:
                spec.SetInfo(k, v)
        if self.path != Sdf.Path.absoluteRootPath:
            self._restore_properties(layer, spec)
        _reorder_children(layer, spec, self.children)

    def _restore_properties(self, layer: Sdf.Layer, spec) -> None:
        """Make *spec*'s properties :attr:`properties`, in that order: the stored ones copied
        back (in place where they exist, which keeps their place), the unchanged ones left."""
        keep = set(self.unchanged)
        wanted = set(self.properties)
        current = [p.name for p in spec.properties]
        staying = [n for n in current if n in wanted]
        in_order = staying + [n for n in self.properties if n not in set(staying)]
        if not keep.issubset(current):
            missing = sorted(keep.difference(current))
            raise RuntimeError(f"journal: {self.path} lost {missing} (not this journal's layer?)")
        stash = None
        if in_order != self.properties:
            # a property the command removed goes back in the middle: rebuild them all
            stash = Sdf.Layer.CreateAnonymous(".usda")
            Sdf.CreatePrimInLayer(stash, self.path)
            for name in self.unchanged:
                prop_path = self.path.AppendProperty(name)
                Sdf.CopySpec(layer, prop_path, stash, prop_path)
            wanted = set()
        for prop in list(spec.properties):
            if prop.name not in wanted:
                spec.RemoveProperty(prop)
        for name in self.properties:
            prop_path = self.path.AppendProperty(name)
            if name not in keep:
                Sdf.CopySpec(self.store, self.stored(name), layer, prop_path)
            elif stash is not None:
                Sdf.CopySpec(stash, prop_path, layer, prop_path)


def _reorder_children(layer: Sdf.Layer, spec, order: list[str]) -> None:
    """Put the children of *spec* in *order* (names not in *order* keep their place after)."""
    current = [c.name for c in spec.nameChildren]
    wanted = [n for n in order if n in current] + [n for n in current if n not in order]
    if current == wanted:
        return
    # Moving a prim away and back appends it: do that for every child from the first mismatch.
    first = next(i for i, (a, b) in enumerate(zip(current, wanted, strict=True)) if a != b)
    base = spec.path
    for name in wanted[first:]:
        src = base.AppendChild(name)
        tmp = base.AppendChild(f"_artbody_reorder_{name}")
        for a, b in ((src, tmp), (tmp, src)):
            edit = Sdf.BatchNamespaceEdit()
            edit.Add(a, b)
            if not layer.Apply(edit):
                raise RuntimeError(f"journal: cannot reorder {src}")


def _attribute_fields(spec) -> dict | None:
    """An attribute spec's fields (values and time samples included); None for anything else
    and for connections (list proxies, which do not compare by value)."""
    if not isinstance(spec, Sdf.AttributeSpec):
        return None
    keys = spec.ListInfoKeys()
    if "connectionPaths" in keys:
        return None
    return {k: spec.GetInfo(k) for k in keys}


def _same(a: dict | None, b: dict | None) -> bool:
    if a is None or b is None or a.keys() != b.keys():
        return False
    try:
        return all(bool(a[k] == b[k]) for k in a)
    except (TypeError, ValueError):
        return False


def _drop_unchanged(before: Snapshot, after: Snapshot) -> None:
    """Leave out of both shallow copies of a prim the attributes equal in both, and let the
    two share what is equal (field values, property and child names)."""
    if before.deep or not (before.exists and after.exists):
        return
    if after.info == before.info:
        after.info = before.info
    if after.children == before.children:
        after.children = before.children
    if before.store is None or after.store is None:
        return
    b_prim = before.store.GetPrimAtPath(before.store_path or before.path)
    a_prim = after.store.GetPrimAtPath(after.store_path or after.path)
    both = set(after.properties)
    unchanged = []
    for name in [n for n in before.properties if n in both]:
        b_prop, a_prop = b_prim.properties.get(name), a_prim.properties.get(name)
        if b_prop is None or a_prop is None:
            continue
        if _same(_attribute_fields(b_prop), _attribute_fields(a_prop)):
            b_prim.RemoveProperty(b_prop)
            a_prim.RemoveProperty(a_prop)
            unchanged.append(name)
    before.unchanged = after.unchanged = unchanged
    if after.properties == before.properties:
        after.properties = before.properties


@dataclass
class Entry:
    """One journal entry: what one command changed, as before/after snapshots."""

    label: str
    before: list[Snapshot] = field(default_factory=list)
    after: list[Snapshot] = field(default_factory=list)

    def _order(self, snaps: list[Snapshot]) -> list[Snapshot]:
        # Deep restores first (they recreate prims), then shallow ones (fields, order).
        return [s for s in snaps if s.deep] + [s for s in snaps if not s.deep]

    def undo(self, layer: Sdf.Layer) -> None:
        with Sdf.ChangeBlock():
            for s in self._order(list(reversed(self.before))):
                s.restore(layer)

    def redo(self, layer: Sdf.Layer) -> None:
        with Sdf.ChangeBlock():
            for s in self._order(self.after):
                s.restore(layer)


class Recorder:
    """Collects the touches of one running command."""

    def __init__(self, layer: Sdf.Layer, label: str) -> None:
        self.layer = layer
        self.entry = Entry(label)
        self._seen: set[tuple[Sdf.Path, bool]] = set()

    def touch(self, path: Sdf.Path | str, deep: bool = False) -> None:
        """Record the spec at *path* as it is now, before the command changes it."""
        key = (Sdf.Path(path), deep)
        if key in self._seen:
            return
        self._seen.add(key)
        self.entry.before.append(Snapshot.take(self.layer, key[0], deep))

    def finish(self) -> Entry:
        """Take the after-copies of everything touched and return the entry."""
        self.entry.after = [Snapshot.take(self.layer, s.path, s.deep) for s in self.entry.before]
        for before, after in zip(self.entry.before, self.entry.after, strict=True):
            _drop_unchanged(before, after)
        return self.entry

    def rollback(self) -> None:
        """Undo what a failed command did so far."""
        self.entry.undo(self.layer)


class Journal:
    """Undo and redo stacks of :class:`Entry` for one layer."""

    def __init__(self, layer: Sdf.Layer) -> None:
        self.layer = layer
        self.undo_stack: list[Entry] = []
        self.redo_stack: list[Entry] = []

    def push(self, entry: Entry) -> None:
        self.undo_stack.append(entry)
        self.redo_stack.clear()

    def undo(self) -> Entry | None:
        """Undo the last command; None when there is nothing to undo."""
        if not self.undo_stack:
            return None
        entry = self.undo_stack.pop()
        entry.undo(self.layer)
        self.redo_stack.append(entry)
        return entry

    def redo(self) -> Entry | None:
        """Redo the last undone command; None when there is nothing to redo."""
        if not self.redo_stack:
            return None
        entry = self.redo_stack.pop()
        entry.redo(self.layer)
        self.undo_stack.append(entry)
        return entry
