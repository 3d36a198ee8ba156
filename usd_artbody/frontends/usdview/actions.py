"""What the ArtBody menu does in usdview: every registry command, Undo, Redo, Save.

The read-only commands (Inspect: ``info``, ``fk``, ``check``) and the exports (``export-skel``,
``export-mesh``, ``export-skeleton``, ``export-bvh``, ``render``) are the same registry commands
the CLI, scripts and the shell run: their output file starts beside the stage's file; their
result goes to the status bar, a result of several lines to the console as well.

Imported only by the plugin container (:mod:`usd_artbody.frontends.usdview`); it needs no Qt
itself (dialogs are :mod:`.prompt`'s).

- A command asks for its parameters (:func:`.prompt.ask`), with defaults from usdview: the
  joint parameters start as the selected joints by ``#id``, in selection order (usdview's
  focus prim, ``usdviewApi.prim``, is the first selected: click the joint, then ctrl-click
  ``reparent``'s new PARENT). usdview's selection is never empty (nothing selected is the
  pseudo-root ``/``, which is no joint). usdview's frame (``usdviewApi.frame``) is never
  ``Usd.TimeCode.Default()`` (a static stage shows frame 0), so a ``time`` the command may
  leave out (``pose``, ``ik``: "key at this time") starts as the frame only when the stage has
  a time range; on a static stage it starts empty and OK edits the default (static) pose; type
  a time to key. A ``time`` the command needs (``key``, ``unkey``) always starts as the frame.
- After an edit that names a prim (a new body or joint) usdview selects just that prim
  (``selection.setPrim``, one batched change: clearing then adding would leave ``['/', new]``);
  usdview itself drops deleted prims from its selection when the stage changes.
- Edits go to the stage's **root layer** (the asset), not usdview's session layer; they stay
  in memory until **ArtBody ▸ Save** writes the root layer to its file atomically, with the
  undo journal beside it (so ``artbody undo FILE`` works after a usdview session and usdview
  picks up a journal the CLI left). **Save As...** writes elsewhere; later Saves go there.
- Undo and Redo walk one journal per stage, kept by the plugin (multi-level, by joint id).
- Results and errors go to usdview's status bar (``PrintStatus``) and the console.
"""

from __future__ import annotations

import sys
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pxr import Usd

from usd_artbody.commands import registry
from usd_artbody.commands.journal_store import EditSession
from usd_artbody.errors import ArtBodyError, CommandError
from usd_artbody.frontends.script import (
    ParsedLine,
    editing_commands,
    format_number,
    parse_words,
    run_parsed,
)
from usd_artbody.frontends.usdview import prompt
from usd_artbody.model import schema as S
from usd_artbody.stage.authoring import has_api

MENU = "ArtBody"
GROUPS = ("Joints", "Pose", "Animation", "Binding", "Inspect", "Export")
PREFIX = "ArtBody."

DISPLAY = {
    "new-body": "New Body...",
    "add-joint": "Add Joint...",
    "delete": "Delete Joint...",
    "rename": "Rename Joint...",
    "reparent": "Reparent Joint...",
    "move": "Move Joint...",
    "set": "Set Joint Properties...",
    "set-root": "Set Root Transform...",
    "pose": "Pose Joint...",
    "key": "Set Key...",
    "unkey": "Remove Key...",
    "time-range": "Time Range...",
    "motion": "Apply BVH Motion...",
    "import": "Import Geometry...",
    "import-rig": "Import Rig (glTF)...",
    "export-gltf": "glTF...",
    "bind": "Bind Geometry...",
    "bind-report": "Binding Report...",
    "ik": "Solve IK...",
    "info": "Joint Tree...",
    "fk": "World Positions...",
    "check": "Validate...",
    "export-skel": "UsdSkel...",
    "export-mesh": "Meshes...",
    "export-skeleton": "Skeleton JSON...",
    "export-bvh": "BVH...",
    "render": "Picture...",
    "export-physics": "Physics...",
}

# The output file an export starts with: the stage's file with this suffix.
OUTPUT_SUFFIX = {
    "export-skel": ".skel.usda",
    "export-mesh": ".glb",
    "export-skeleton": ".json",
    "export-bvh": ".bvh",
    "render": ".png",
}

_MULTI = ("floats", "vec3", "limits")


def display_name(cmd: registry.Command) -> str:
    """The menu text of a command."""
    return DISPLAY.get(cmd.name) or cmd.name.replace("-", " ").title() + "..."


class ArtBodyPlugin:
    """The plugin's state: one :class:`EditSession` (editor and journal) per stage."""

    def __init__(self) -> None:
        self._sessions: list[tuple[Usd.Stage, EditSession]] = []
        self.commands: dict[str, Any] = {}  # command plugin name -> CommandPlugin

    # -- registration ---------------------------------------------------------------------------
    def register(self, plug_registry: Any) -> None:
        """Register every command with usdview's ``PluginRegistry``."""

        def add(name: str, display: str, fn: Callable[[Any], None], description: str) -> None:
            self.commands[name] = plug_registry.registerCommandPlugin(
                PREFIX + name, display, self._guard(display, fn), description
            )

        for cmd in editing_commands():
            add(cmd.name, display_name(cmd), self._command_callback(cmd), cmd.help)
        for name, display, fn, help_text in self._extras():
            add(name, display, fn, help_text)

    def _extras(self) -> list[tuple[str, str, Callable[[Any], None], str]]:
        return [
            ("undo", "Undo", lambda api: self._journal(api, "undo"), "undo the last edit"),
            ("redo", "Redo", lambda api: self._journal(api, "redo"), "redo the last undone edit"),
            ("save", "Save", self._save, "write the root layer to its file, with the journal"),
            ("save-as", "Save As...", self._save_as, "write the root layer to another file"),
        ]

    def build_menu(self, ui_builder: Any) -> Any:
        """The ArtBody menu: a submenu per group (Joints, Pose, Animation, Binding, Inspect,
        Export), then Undo, Redo, Save, Save As."""
        menu = ui_builder.findOrCreateMenu(MENU)
        groups: dict[str, list[str]] = {g: [] for g in GROUPS}
        for cmd in editing_commands():
            groups.setdefault(cmd.group, []).append(cmd.name)
        for group, names in groups.items():
            sub = menu.findOrCreateSubmenu(group)
            for name in names:
                sub.addItem(self.commands[name])
        menu.addSeparator()
        menu.addItem(self.commands["undo"])
        menu.addItem(self.commands["redo"])
        menu.addSeparator()
        menu.addItem(self.commands["save"])
        menu.addItem(self.commands["save-as"])
        return menu

    # -- sessions -------------------------------------------------------------------------------
    def session(self, api: Any) -> EditSession:
        """The edit session of usdview's current stage (made on first use)."""
        stage = api.stage
        if stage is None:
            raise CommandError("no stage is open")
        for known, session in self._sessions:
            if known == stage:
                return session
        root = stage.GetRootLayer()
        path = root.realPath or None
        # The journal on disk describes the file: only load it when the root layer is unedited.
        session = EditSession(stage, path, journal=path is not None, load=not root.dirty)
        for w in session.warnings:
            self._status(api, w)
        self._sessions.append((stage, session))
        return session

    # -- callbacks ------------------------------------------------------------------------------
    def _guard(self, display: str, fn: Callable[[Any], None]) -> Callable[[Any], None]:
        title = f"{MENU}: {display.rstrip('.')}"

        def callback(api: Any) -> None:
            try:
                fn(api)
            except ArtBodyError as exc:
                self._status(api, f"error: {exc}")
                prompt.tell(title, str(exc), getattr(api, "qMainWindow", None), error=True)
            except Exception as exc:  # a bug: say so, keep usdview running
                traceback.print_exc(file=sys.stderr)
                self._status(api, f"internal error: {type(exc).__name__}: {exc}")

        return callback

    def _status(self, api: Any, message: str) -> None:
        first = message.splitlines()[0] if message else ""
        if "\n" in message:
            print(message)
        api.PrintStatus(f"{MENU}: {first}")

    def _command_callback(self, cmd: registry.Command) -> Callable[[Any], None]:
        def run(api: Any) -> None:
            self.run_command(api, cmd)

        return run

    def run_command(self, api: Any, cmd: registry.Command) -> None:
        """Ask for *cmd*'s parameters, run it on the root layer, report."""
        session = self.session(api)
        fields = self.fields(api, cmd)
        answers = prompt.ask(f"{MENU}: {display_name(cmd).rstrip('.')}", fields, _window(api))
        if answers is None:
            self._status(api, f"{cmd.name} cancelled")
            return
        parsed = parse_words([cmd.name, *_words(cmd, fields, answers)])
        result = run_parsed(session, parsed)
        self._status(api, result.message)
        data = result.data
        self._select(api, data.get("path") if isinstance(data, dict) and cmd.edits else None)

    def fields(self, api: Any, cmd: registry.Command) -> list[prompt.Field]:
        """The form of *cmd*, with defaults from usdview's selection and frame."""
        joint_params = [p for p in cmd.params if p.kind == "joint"]
        joints = _selected_joints(api)
        out = []
        for p in cmd.params:
            default = ""
            if p.kind == "joint":
                k = joint_params.index(p)
                default = joints[k] if k < len(joints) else ""
            elif p.name == "output" and cmd.name in OUTPUT_SUFFIX:
                default = self._beside(api, OUTPUT_SUFFIX[cmd.name])
            elif p.name == "time":
                default = _frame_default(api, required=p.required)
            elif p.kind == "bool":
                default = "1" if p.default else ""
            elif p.default is not None:
                default = " ".join(_answer_words(p, p.default))
            label = (p.metavar if p.positional and p.metavar else p.name).replace("_", " ")
            out.append(prompt.Field(p.name, label, p.kind, p.help, default, p.choices, p.required))
        return out

    def _select(self, api: Any, path: str | None) -> None:
        """Select just the prim at *path* when there is one; else only drop selected paths
        whose prims are gone (usdview does so itself on a resync; doing it again is harmless)."""
        selection = api.dataModel.selection
        prim = api.stage.GetPrimAtPath(path) if path else None
        if prim:
            selection.setPrim(prim)  # batched: [prim], the focus prim
        elif any(not p for p in api.selectedPrims):
            prune = getattr(selection, "removeUnpopulatedPrims", None)
            if prune is not None:
                prune()

    def _journal(self, api: Any, verb: str) -> None:
        session = self.session(api)
        result = run_parsed(session, ParsedLine(verb), strict=False)
        self._status(api, result.message)
        self._select(api, None)

    def _save(self, api: Any) -> None:
        session = self.session(api)
        if session.path is None:
            self._save_as(api)
            return
        out = session.save()
        self._status(api, f"saved {out} (root layer) and its undo journal")

    def _save_as(self, api: Any) -> None:
        session = self.session(api)
        default = str(session.path) if session.path else ""
        path = self._ask_path(api, "Save As", default, "the .usda/.usdc/.usd file to write")
        if path is None:
            return
        out = session.save(path)
        self._status(api, f"saved {out} (root layer) and its undo journal; Save writes there")

    def _ask_path(self, api: Any, what: str, default: str, help_text: str, extra=()):
        fields = [prompt.Field("output", "output", "path", help_text, default, (), True), *extra]
        answers = prompt.ask(f"{MENU}: {what}", fields, _window(api))
        if answers is None:
            self._status(api, f"{what.lower()} cancelled")
            return None
        path = str(answers.get("output", default) or "").strip()
        if not path:
            raise CommandError(f"{what.lower()}: no file given")
        return (path, answers) if extra else path

    def _beside(self, api: Any, suffix: str) -> str:
        root = api.stage.GetRootLayer()
        base = Path(root.realPath) if root.realPath else Path.cwd() / "stage.usda"
        return str(base.with_name(base.stem + suffix))


def _window(api: Any) -> Any:
    return getattr(api, "qMainWindow", None)


def _truthy(value: Any) -> bool:
    if isinstance(value, str):
        return value.strip().lower() in ("1", "true", "yes", "on", "y")
    return bool(value)


def _frame_default(api: Any, required: bool) -> str:
    """The text a ``time`` field starts with: usdview's frame when the command needs a time
    (*required*) or the stage has a time range; else empty (a static stage's frame 0 is no
    request to key)."""
    frame = api.frame
    if frame is None or frame.IsDefault():
        return ""
    if required or api.stage.HasAuthoredTimeCodeRange():
        return format_number(frame.GetValue())
    return ""


def _selected_joints(api: Any) -> list[str]:
    """``#id`` s of the selected joints in selection order: usdview's focus prim
    (``usdviewApi.prim``) is the first selected path; the pseudo-root and other prims that are
    no joints are left out, as are paths whose prims are gone."""
    prims = [p for p in (api.selectedPrims or []) if p and p.IsValid()]
    out = []
    for prim in prims:
        if has_api(prim, S.JOINT_API):
            attr = prim.GetAttribute(S.JOINT_ID)
            jid = attr.Get() if attr else None
            ref = f"#{jid}" if jid is not None else str(prim.GetPath())
            if ref not in out:
                out.append(ref)
    return out


def _words(cmd: registry.Command, fields: list[prompt.Field], answers: dict[str, Any]):
    """The command-line words of a form's answers (then parsed like a script line)."""
    by_name = {p.name: p for p in cmd.params}
    positional: list[str] = []
    options: list[str] = []
    for f in fields:
        p = by_name[f.name]
        value = answers.get(f.name, f.default)
        if p.kind == "bool":
            if _truthy(value) != bool(p.default):  # on by default: --no-FLAG turns it off
                options.append(p.flag if _truthy(value) else "--no-" + p.flag[2:])
            continue
        if p.kind == "strs":  # repeatable: the option once per value ("a, b" or a list)
            many = value if isinstance(value, (list, tuple)) else str(value or "").split(",")
            options += [f"{p.flag}={v}" for v in (str(v).strip() for v in many) if v]
            continue
        words = _answer_words(p, value)
        if not words:
            if p.positional and p.required:  # later words would take its place: refuse
                hint = " (select a joint or type one)" if p.kind == "joint" else ""
                raise CommandError(f"{cmd.name}: {f.label} is empty{hint}")
            continue
        if p.positional:
            positional += words
        elif len(words) == 1 and words[0].startswith("-") and p.kind not in _MULTI:
            options.append(f"{p.flag}={words[0]}")
        else:
            options += [p.flag, *words]
    return positional + options


def _answer_words(p: registry.Param, value: Any) -> list[str]:
    if value is None:
        return []
    if isinstance(value, str):
        text = value.strip()
        if not text:
            return []
        if p.kind in _MULTI:
            return text.replace(",", " ").split()
        return [text]
    if isinstance(value, (list, tuple)):
        if p.kind == "limits":
            return [f"{format_number(lo)}:{format_number(hi)}" for lo, hi in value]
        return [format_number(v) for v in value]
    if isinstance(value, (int, float)):
        return [format_number(value)]
    return [str(value)]
