"""The Editor: a stage, its body, a journal, and ``run(command, **params)`` with undo/redo.

This is the Python front end (``usd_artbody.commands``) and what the CLI, scripts, the shell
and the usdview plugin all call::

    from pxr import Usd
    from usd_artbody.commands import Editor

    ed = Editor(Usd.Stage.CreateNew("arm.usda"))
    ed.run("new-body", template="human20")
    ed.run("pose", joint="l_elbow", values=[-45])
    ed.add_joint(parent="#9", name="l_finger", type="revolute", axis="Y")  # same thing
    ed.undo(); ed.redo()
    ed.stage.Save()

Edits go to the stage's edit target layer (the root layer unless the caller chose another).
"""

from __future__ import annotations

from typing import Any

from pxr import Sdf, Usd

from usd_artbody.commands import registry
from usd_artbody.commands.journal import Entry, Journal, Recorder
from usd_artbody.errors import ArtBodyError, CommandError
from usd_artbody.model.body import Body


class Editor:
    """Runs registered commands on one stage with a multi-level undo journal."""

    def __init__(self, stage: Usd.Stage, body_path: str | Sdf.Path | None = None) -> None:
        self.stage = stage
        self.body_path = None if body_path is None else Sdf.Path(str(body_path))
        self.journal = Journal(self.layer)
        self._recorder: Recorder | None = None
        self.history: list[str] = []

    @property
    def layer(self) -> Sdf.Layer:
        """The layer commands write to (the stage's edit target)."""
        return self.stage.GetEditTarget().GetLayer()

    @property
    def body(self) -> Body:
        """The body edited (found afresh every time: prims come and go with undo)."""
        return Body.find(self.stage, self.body_path)

    def touch(self, path: Sdf.Path | str, deep: bool = False) -> None:
        """Called by commands before they change the spec at *path* (see the journal)."""
        if self._recorder is None:
            raise RuntimeError("touch() outside a running command")
        self._recorder.touch(path, deep)

    def run(self, name: str, /, **params: Any) -> registry.Result:
        """Run the command *name* with *params*; an editing command becomes one undo step.

        A command that fails, or whose Result is not ``ok``, leaves the layer exactly as it was.
        Read-only and export commands (``edits=False``) make no undo step.
        """
        cmd = registry.get(name)
        known = {p.name for p in cmd.params}
        unknown = set(params) - known
        if unknown:
            raise CommandError(f"{cmd.name}: unknown parameter(s) {', '.join(sorted(unknown))}")
        missing = [p.name for p in cmd.params if p.required and params.get(p.name) is None]
        if missing:
            raise CommandError(f"{cmd.name}: missing {', '.join(missing)}")
        args = {p.name: params.get(p.name, p.default) for p in cmd.params}
        for p in cmd.params:  # no OS call takes a NUL in a file name (Python raises ValueError)
            if p.kind == "path" and isinstance(args[p.name], str) and "\0" in args[p.name]:
                what = p.metavar or p.name if p.positional else p.flag
                raise CommandError(
                    f"{cmd.name}: {what} {args[p.name]!r}: a file name cannot hold a NUL character"
                )
        if self._recorder is not None:
            raise RuntimeError("commands do not nest")
        if not cmd.edits:  # read-only and export commands: no journal entry, no history
            try:
                return cmd.run(self, **args)
            except ArtBodyError:
                raise
            except Exception as exc:
                if "Tf" in type(exc).__module__ + type(exc).__name__:
                    raise CommandError(f"{cmd.name}: USD refused: {exc}") from exc
                raise
        self._recorder = Recorder(self.layer, cmd.name)
        try:
            result = cmd.run(self, **args)
        except BaseException as exc:
            self._recorder.rollback()
            self._recorder = None
            if isinstance(exc, ArtBodyError):
                raise
            if isinstance(exc, Exception) and "Tf" in type(exc).__module__ + type(exc).__name__:
                raise CommandError(f"{cmd.name}: USD refused the edit: {exc}") from exc
            raise
        if not result.ok:  # the command did not do what was asked (ik not reached): undo it
            self._recorder.rollback()
            self._recorder = None
            return result
        entry = self._recorder.finish()
        self._recorder = None
        if entry.before:
            self.journal.push(entry)
        self.history.append(cmd.name)
        return result

    def undo(self) -> Entry | None:
        """Undo the last command (None when there is none)."""
        return self.journal.undo()

    def redo(self) -> Entry | None:
        """Redo the last undone command (None when there is none)."""
        return self.journal.redo()

    def __getattr__(self, attr: str):
        if attr.startswith("_"):
            raise AttributeError(attr)
        try:
            cmd = registry.get(attr)
        except CommandError:
            raise AttributeError(attr) from None

        def call(**params: Any) -> registry.Result:
            return self.run(cmd.name, **params)

        call.__doc__ = cmd.help
        call.__name__ = cmd.py_name
        return call
