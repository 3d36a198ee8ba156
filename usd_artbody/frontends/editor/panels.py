"""The editor's GUI: every control that edits is one registry command on the stage thread.

Controls (viser GUI handles) and what they send:

- **Joints**: the joint tree as a list (a dropdown; clicking a piece of skin selects its joint
  too), the selected joint's values, type, limits and link; rename, reparent, delete and
  ``set`` (type, axis, limits, link length);
- **Move joint**: with *move on click* ticked, a click on the mesh moves the selected joint
  (its subtree with it) to the depth centre of the mesh under the cursor (``move --at``);
- **Add joint**: with *place on click* ticked, a click on the mesh adds a joint under the
  selected one at the depth centre of the mesh under the cursor (``add-joint --at``);
- **Pose**: one slider per DOF, its range the joint's limits (``pose``; a drag is one step);
- **Animation**: the current frame, a timeline marking the selected joint's keys, play/stop,
  ``key`` at the current frame;
- **IK**: a gizmo at the selected joint's link end; releasing it sends one ``ik``;
- **Bind**: ``bind`` the stage's imported geometry, with the candidate-table picture and the
  per-case counts;
- **History**: undo, redo and the list of lines done and undone (the CLI's journal); save; quit
  (offering to save when there are unsaved edits).

Selection, the current frame and the camera are view state, not commands. Values the program
sets (after an undo, a reload, a new selection) fire viser's ``on_update`` with no client: those
are ignored, so they never come back as commands.
"""

from __future__ import annotations

import tempfile
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from usd_artbody.commands.journal_store import EditSession
from usd_artbody.frontends.editor.picking import depth_centre, to_frame
from usd_artbody.frontends.editor.scene import Piece, SceneView, Snapshot
from usd_artbody.frontends.editor.stage_thread import Outcome, StageThread
from usd_artbody.model.body import Body

if TYPE_CHECKING:  # viser is an optional extra (usd-artbody[edit])
    import viser

JOINT_TYPES = ("revolute", "prismatic", "cylindrical", "universal", "ball", "free", "fixed")
AXES = ("X", "Y", "Z")
NO_JOINT = "(none)"


@dataclass
class JointInfo:
    """What the panel shows of one joint (read on the stage thread)."""

    id: int
    name: str
    type: str
    axis: str
    dof_names: list[str]
    dof_kinds: list[str]  # "rotate" or "translate" per DOF
    values: list[float]
    lo: list[float]
    hi: list[float]
    link_length: float
    parent: int | None
    animated: bool


def _from_program(event: Any) -> bool:
    """An update the program made (setting ``handle.value``): not a user action."""
    return getattr(event, "client_id", None) is None


def _label(jid: int, name: str, depth: int) -> str:
    return f"{'  ' * depth}#{jid} {name}"


def read_joint(session: EditSession, jid: int, time: float | None) -> JointInfo | None:
    """The joint #*jid*'s values at *time* (None: it is gone)."""
    try:
        body = Body.find(session.stage)
        j = body.joint(f"#{jid}")
    except Exception:
        return None
    lo, hi = j.limits
    dofs = j.dofs
    tc = None if time is None else time
    values = [round(float(v), 6) for v in j.dof_values(tc)]  # float noise of the quaternions
    parent = j.parent
    animated = any(a.GetNumTimeSamples() for a in j.prim.GetAttributes())
    has = len(lo) == len(dofs)
    return JointInfo(
        j.id,
        j.name,
        j.joint_type,
        j.axis,
        [d.name for d in dofs],
        ["translate" if d.name.startswith("trans") else "rotate" for d in dofs],
        values,
        [float(v) for v in lo] if has else [],
        [float(v) for v in hi] if has else [],
        float(j.link_length),
        parent.id if parent is not None else None,
        animated,
    )


class Panels:
    """Builds the GUI on *server* and routes its actions to *thread*."""

    def __init__(self, server, thread: StageThread, scene: SceneView, title: str) -> None:
        self.server = server
        self.thread = thread
        self.scene = scene
        self.selected: int | None = None
        self.frame: float = 0.0
        self.frames: tuple[float, float] = (0.0, 48.0)
        self.quit_requested = threading.Event()
        self.last_message = ""
        self._info: JointInfo | None = None
        self._sliders: list[Any] = []
        self._slider_key: tuple | None = None
        self._timeline: viser.GuiSliderHandle[float] | None = None
        self._timeline_key: tuple | None = None
        self._joint_labels: dict[str, int] = {}
        self._playing = threading.Event()
        self._report_dir = Path(tempfile.mkdtemp(prefix="artbody-edit-"))
        thread.own_folders.append(str(self._report_dir))
        self._bind_image = None
        scene.on_piece_click = self._piece_clicked
        self._build(title)

    # -- layout ---------------------------------------------------------------------------------
    def _build(self, title: str) -> None:
        gui = self.server.gui
        gui.configure_theme(show_share_button=False, control_width="large", show_logo=False)
        gui.add_markdown(f"**{title}**")
        self.status = gui.add_markdown("loading…")
        with gui.add_folder("Joints"):
            self.joint_list = gui.add_dropdown("joint", [NO_JOINT], initial_value=NO_JOINT)
            self.joint_text = gui.add_markdown("")
            self.name_box = gui.add_text("name", "")
            self.rename_button = gui.add_button("Rename")
            self.type_box = gui.add_dropdown("type", JOINT_TYPES, initial_value="ball")
            self.axis_box = gui.add_dropdown("axis", AXES, initial_value="X")
            self.limits_box = gui.add_text("limits", "", hint="MIN:MAX per DOF; empty: none")
            self.link_box = gui.add_number("link length", 0.0, step=0.01)
            self.set_button = gui.add_button("Apply type, axis, limits, link")
            self.parent_box = gui.add_dropdown("parent", [NO_JOINT], initial_value=NO_JOINT)
            self.reparent_button = gui.add_button("Reparent")
            self.move_box = gui.add_checkbox("move on click", False)
            self.delete_button = gui.add_button("Delete joint", color="red")
        with gui.add_folder("Add joint"):
            self.place_box = gui.add_checkbox("place on click", False)
            self.new_name = gui.add_text("new name", "joint1")
            self.new_type = gui.add_dropdown("new type", JOINT_TYPES, initial_value="ball")
        self.pose_folder = gui.add_folder("Pose")
        with gui.add_folder("Animation"):
            self.frame_box = gui.add_number("frame", 0.0, step=1.0)
            self.timeline_folder = gui.add_folder("Timeline", expand_by_default=True)
            self.key_button = gui.add_button("Key")
            self.play_button = gui.add_button("Play")
        with gui.add_folder("IK"):
            self.ik_box = gui.add_checkbox("IK gizmo", False)
            self.ik_root = gui.add_dropdown("IK root", [NO_JOINT], initial_value=NO_JOINT)
            self.ik_key = gui.add_checkbox("key after IK", False)
        with gui.add_folder("Bind"):
            self.bind_button = gui.add_button("Bind")
            self.bind_text = gui.add_markdown("")
            self.bind_folder = gui.add_folder("Candidate table", expand_by_default=True)
        with gui.add_folder("History"):
            self.undo_button = gui.add_button("Undo")
            self.redo_button = gui.add_button("Redo")
            self.history = gui.add_markdown("")
        self.save_button = gui.add_button("Save", color="green")
        self.quit_button = gui.add_button("Quit")
        self.gizmo: viser.TransformControlsHandle | None = None
        self._wire()

    def _wire(self) -> None:
        self.joint_list.on_update(self._on_joint_list)
        self.rename_button.on_click(self._on_rename)
        self.set_button.on_click(self._on_set)
        self.reparent_button.on_click(self._on_reparent)
        self.delete_button.on_click(self._on_delete)
        self.frame_box.on_update(self._on_frame)
        self.key_button.on_click(self._on_key)
        self.play_button.on_click(self._on_play)
        self.ik_box.on_update(self._on_ik_box)
        self.bind_button.on_click(self._on_bind)
        self.undo_button.on_click(self._on_undo)
        self.redo_button.on_click(self._on_redo)
        self.save_button.on_click(self._on_save)
        self.quit_button.on_click(self._on_quit)

    # -- actions (viser's threads: they only queue work) ------------------------------------------
    def command(self, name: str, params: dict[str, Any], merge: Any = None):
        """Queue one registry command (every edit in the page goes through here)."""
        return self.thread.submit(name, params, merge=merge)

    def _ref(self) -> str | None:
        return None if self.selected is None else f"#{self.selected}"

    async def _on_joint_list(self, event) -> None:
        if _from_program(event):
            return
        self.select(self._joint_labels.get(self.joint_list.value))

    def select(self, jid: int | None) -> None:
        """Select joint #*jid* (view state): the panel shows it, the sliders follow it."""
        self.selected = jid
        self.scene.select(jid)
        self.thread.call(lambda s: self._sync_joint(s))

    async def _on_rename(self, event) -> None:
        if self._ref():
            self.command("rename", {"joint": self._ref(), "new_name": self.name_box.value})

    async def _on_set(self, event) -> None:
        if not self._ref():
            return
        params: dict[str, Any] = {
            "joint": self._ref(),
            "type": self.type_box.value,
            "axis": self.axis_box.value,
            "link_length": float(self.link_box.value),
        }
        text = self.limits_box.value.strip()
        if text:
            try:
                params["limits"] = [
                    (float(a), float(b)) for a, b in (w.split(":") for w in text.split())
                ]
            except ValueError:
                self._status(f"limits: {text!r} is not MIN:MAX per DOF")
                return
        else:
            params["no_limits"] = True
        info = self._info
        if info is not None:  # send only what changed: the line reads as the user's edit
            if params["type"] == info.type:
                del params["type"]
            if params["axis"] == info.axis:
                del params["axis"]
            if abs(params["link_length"] - info.link_length) < 1e-12:
                del params["link_length"]
            old = [(a, b) for a, b in zip(info.lo, info.hi, strict=True)]
            if params.get("limits") == old or (params.get("no_limits") and not old):
                params.pop("limits", None)
                params.pop("no_limits", None)
        if len(params) > 1:
            self.command("set", params)

    async def _on_reparent(self, event) -> None:
        parent = self._joint_labels.get(self.parent_box.value)
        if self._ref() and parent is not None:
            self.command("reparent", {"joint": self._ref(), "parent": f"#{parent}"})

    async def _on_delete(self, event) -> None:
        if self._ref():
            self.command("delete", {"joint": self._ref()})

    def _pose_time(self) -> float | None:
        info = self._info
        return self.frame if info is not None and info.animated else None

    async def _on_slider(self, event) -> None:
        if _from_program(event) or self._info is None:
            return
        info = self._info
        values = [float(s.value) for s in self._sliders]
        self.command(
            "pose",
            {"joint": f"#{info.id}", "values": values, "time": self._pose_time()},
            merge=("pose", info.id, self._pose_time()),
        )

    async def _on_key(self, event) -> None:
        if self._info is None:
            return
        values = [float(s.value) for s in self._sliders]
        self.command("key", {"joint": f"#{self._info.id}", "values": values, "time": self.frame})

    async def _on_frame(self, event) -> None:
        if _from_program(event):
            return
        self.set_frame(float(self.frame_box.value))

    def set_frame(self, frame: float) -> None:
        """Show the stage at *frame* (view state)."""
        self.frame = float(frame)
        self.thread.call(lambda s: self._sync_all(s))

    async def _on_timeline(self, event) -> None:
        if _from_program(event) or self._timeline is None:
            return
        self.set_frame(float(self._timeline.value))

    async def _on_play(self, event) -> None:
        if self._playing.is_set():
            self._playing.clear()
            return
        self._playing.set()
        threading.Thread(target=self._play, daemon=True).start()

    def _play(self) -> None:
        start, end = self.frames
        frame = self.frame
        self.play_button.label = "Stop"
        while self._playing.is_set():
            frame = start if frame >= end else frame + 1
            self.set_frame(frame)
            self.thread.call(lambda s: None).result(30)  # one frame shown before the next
            threading.Event().wait(1 / 24)
        self.play_button.label = "Play"

    async def _on_ik_box(self, event) -> None:
        self.thread.call(lambda s: self._sync_gizmo())

    async def _on_gizmo(self, event) -> None:
        if _from_program(event) or event.phase != "end" or self._info is None:
            return
        assert self.gizmo is not None  # only the gizmo's own updates call this
        target = [float(v) for v in self.gizmo.position]  # the handle, not the page's node
        root = self._joint_labels.get(self.ik_root.value)
        params: dict[str, Any] = {
            "effector": f"#{self._info.id}",
            "target": target,
            "time": self.frame if (self._info.animated or self.ik_key.value) else None,
            "key": bool(self.ik_key.value),
        }
        if root is not None:
            params["root"] = f"#{root}"
        self.command("ik", params)

    async def _on_bind(self, event) -> None:
        picture = self._report_dir / "candidate_table.png"
        params: dict[str, Any] = {}
        try:
            import matplotlib  # noqa: F401

            params["report_picture"] = str(picture)
        except ImportError:
            pass
        self.command("bind", params)

    async def _on_undo(self, event) -> None:
        self.thread.undo()

    async def _on_redo(self, event) -> None:
        self.thread.redo()

    async def _on_save(self, event) -> None:
        self.thread.save()

    async def _on_quit(self, event) -> None:
        if not self.thread.dirty:
            self.quit_requested.set()
            return
        with event.client.gui.add_modal("Unsaved edits") as modal:
            event.client.gui.add_markdown("The stage has edits that are not saved.")
            save = event.client.gui.add_button("Save and quit", color="green")
            drop = event.client.gui.add_button("Quit without saving", color="red")
            cancel = event.client.gui.add_button("Cancel")

        @save.on_click
        def _(_e) -> None:
            modal.close()
            if self.thread.save().result(120).ok:
                self.quit_requested.set()

        @drop.on_click
        def _(_e) -> None:
            modal.close()
            self.quit_requested.set()

        @cancel.on_click
        def _(_e) -> None:
            modal.close()

    def _piece_clicked(self, piece: Piece, event) -> None:
        if _from_program(event):
            return
        if self.move_box.value and self.selected is not None:
            self.thread.call(lambda s: self._place(piece, event, move=True))
            return
        if not self.place_box.value:
            if piece.joint_id is not None:
                self.select(piece.joint_id)
            return
        self.thread.call(lambda s: self._place(piece, event))

    # -- stage thread: placing, syncing ---------------------------------------------------------
    def _place(self, piece: Piece, event, move: bool = False) -> None:
        """Add a joint (or, with *move*, move the selected one) at the depth centre of *piece*
        under the click's ray: one ``add-joint --at`` (``move --at``) command."""
        snap = self.scene.last
        if snap is None:
            return
        frame = snap.root
        if piece.joint_id is not None and snap.rig is not None:
            i = int(np.flatnonzero(snap.rig.ids == piece.joint_id)[0])
            frame = snap.root @ snap.body_space[i]
        origin = to_frame(frame, event.ray_origin)
        direction = to_frame(frame, event.ray_direction, vector=True)
        local = depth_centre(piece.vertices, piece.faces, origin, direction)
        if local is None:
            self._status("the click missed the mesh")
            return
        at = (frame[:3, :3] @ local + frame[:3, 3]).tolist()
        if move and self.selected is not None:
            self.command("move", {"joint": f"#{self.selected}", "at": [float(v) for v in at]})
            return
        params: dict[str, Any] = {
            "name": self.new_name.value,
            "type": self.new_type.value,
            "at": [float(v) for v in at],
        }
        if self.selected is not None:
            params["parent"] = f"#{self.selected}"
        future = self.command("add-joint", params)
        future.add_done_callback(lambda f: self._added(f.result()))

    def _added(self, outcome: Outcome) -> None:
        if outcome.ok and "id" in outcome.data:
            self.select(int(outcome.data["id"]))

    def on_change(self, outcome: Outcome) -> None:
        """After a command changed the stage (stage thread): show the stage as it is now."""
        self._sync_all(self.thread.session)

    def on_outcome(self, outcome: Outcome) -> None:
        """Every job's result goes to the status line; saves and edits refresh the history."""
        if outcome.kind == "call" and outcome.ok:
            return
        if outcome.error:
            self._status(f"⚠ {outcome.error}")
        else:
            self._status(outcome.message)
        if outcome.kind == "command" and outcome.line and outcome.line.startswith("bind"):
            self._show_bind(outcome)
        self._sync_history(self.thread.session)

    def _status(self, text: str) -> None:
        self.last_message = text
        dirty = " (unsaved edits)" if self.thread.dirty else ""
        self.status.content = f"{text}{dirty}"

    def _sync_all(self, session: EditSession) -> None:
        self.scene.refresh(session.stage, self.frame)
        snap = self.scene.last
        if snap is not None:
            self._sync_list(snap)
            self._sync_camera()
        self._sync_joint(session)
        self._sync_history(session)

    def _sync_list(self, snap: Snapshot) -> None:
        rig = snap.rig
        labels: dict[str, int | None] = {NO_JOINT: None}
        if rig is not None:
            depth = np.zeros(rig.count, dtype=int)
            for i in range(rig.count):
                depth[i] = depth[rig.parents[i]] + 1 if rig.parents[i] >= 0 else 0
                labels[_label(int(rig.ids[i]), rig.names[i], int(depth[i]))] = int(rig.ids[i])
        self._joint_labels = {k: v for k, v in labels.items() if v is not None}
        options = tuple(labels)
        if self.selected is not None and self.selected not in self._joint_labels.values():
            self.selected = None
            self.scene.select(None)
        for box in (self.joint_list, self.parent_box, self.ik_root):
            if tuple(box.options) != options:
                box.options = options
        current = next((k for k, v in labels.items() if v == self.selected), NO_JOINT)
        if self.joint_list.value != current:
            self.joint_list.value = current

    def _sync_joint(self, session: EditSession) -> None:
        self.scene.select(self.selected)
        current = next((k for k, v in self._joint_labels.items() if v == self.selected), NO_JOINT)
        if self.joint_list.value != current:
            self.joint_list.value = current
        info = read_joint(session, self.selected, self.frame) if self.selected else None
        self._info = info
        if info is None:
            self.joint_text.content = "no joint selected: pick one in the list or click its skin"
        else:
            lims = " ".join(f"{a:g}:{b:g}" for a, b in zip(info.lo, info.hi, strict=True))
            vals = ", ".join(f"{n}={v:g}" for n, v in zip(info.dof_names, info.values, strict=True))
            parent = f"#{info.parent}" if info.parent is not None else "the body"
            self.joint_text.content = (
                f"**#{info.id} {info.name}**: {info.type}, axis {info.axis}, under {parent}  \n"
                f"values: {vals or '(no DOF)'}  \nlimits: {lims or 'none'}  \n"
                f"link: {info.link_length:g}" + ("  \nkeyed" if info.animated else "")
            )
            self._set(self.name_box, info.name)
            self._set(self.type_box, info.type)
            self._set(self.axis_box, info.axis)
            self._set(self.limits_box, lims)
            self._set(self.link_box, info.link_length)
            parent_label = next(
                (k for k, v in self._joint_labels.items() if v == info.parent), NO_JOINT
            )
            self._set(self.parent_box, parent_label)
        self._sync_sliders(info)
        self._sync_timeline()
        self._sync_gizmo()

    @staticmethod
    def _set(handle, value) -> None:
        if handle.value != value:
            handle.value = value

    def _sync_sliders(self, info: JointInfo | None) -> None:
        extent = self.scene.extent
        key = None
        if info is not None:
            ranges = []
            for k, kind in enumerate(info.dof_kinds):
                if info.lo:
                    ranges.append((info.lo[k], info.hi[k]))
                elif kind == "translate":
                    ranges.append((-extent, extent))
                else:
                    ranges.append((-180.0, 180.0))
            key = (info.id, tuple(info.dof_names), tuple(ranges))
        if key != self._slider_key:
            for s in self._sliders:
                s.remove()
            self._sliders = []
            self._slider_key = key
            if info is not None and key is not None:
                with self.pose_folder:
                    for name, (lo, hi), v in zip(info.dof_names, key[2], info.values, strict=True):
                        step = 1.0 if hi - lo > 10 else (hi - lo) / 100 or 0.01
                        s = self.server.gui.add_slider(
                            name, min=lo, max=hi, step=step, initial_value=min(max(v, lo), hi)
                        )
                        s.on_update(self._on_slider)
                        self._sliders.append(s)
            return
        if info is not None:
            for s, v in zip(self._sliders, info.values, strict=True):
                self._set(s, min(max(v, s.min), s.max))

    def _sync_timeline(self) -> None:
        snap = self.scene.last
        keys: list[float] = []
        if snap is not None:
            if self.selected is not None and self.selected in snap.keyed:
                keys = snap.keyed[self.selected]
            else:
                keys = sorted({t for ts in snap.keyed.values() for t in ts})
        stage = self.thread.session.stage
        start, end = stage.GetStartTimeCode(), stage.GetEndTimeCode()
        if end <= start:
            start, end = (min(keys), max(keys)) if len(keys) > 1 else (0.0, 48.0)
        start, end = min(start, self.frame, *keys), max(end, self.frame, *keys)
        self.frames = (float(start), float(end))
        key = (self.frames, tuple(keys))
        if key != self._timeline_key:
            if self._timeline is not None:
                self._timeline.remove()
            with self.timeline_folder:
                self._timeline = timeline = self.server.gui.add_slider(
                    "time",
                    min=float(start),
                    max=float(end),
                    step=1.0,
                    initial_value=float(self.frame),
                    marks=tuple((float(k), "◆") for k in keys) or None,
                )
            timeline.on_update(self._on_timeline)
            self._timeline_key = key
        self._set(self._timeline, float(self.frame))
        self._set(self.frame_box, float(self.frame))

    def _sync_gizmo(self) -> None:
        snap = self.scene.last
        show = bool(self.ik_box.value) and self._info is not None and snap is not None
        if not show:
            if self.gizmo is not None:
                self.gizmo.visible = False
            return
        assert snap is not None and snap.rig is not None and self._info is not None
        i = int(np.flatnonzero(snap.rig.ids == self._info.id)[0])
        _, end = snap.rig.link_points(snap.root @ snap.body_space)
        if self.gizmo is None:
            self.gizmo = gizmo = self.server.scene.add_transform_controls(
                "/ik_target",
                scale=0.15 * self.scene.extent,
                disable_rotations=True,
                position=end[i],
            )
            gizmo.on_update(self._on_gizmo)
        else:
            self.gizmo.position = end[i]
            self.gizmo.visible = True

    def _sync_camera(self) -> None:
        extent = self.scene.extent
        for client in self.server.get_clients().values():
            cam = client.camera
            if abs(cam.far - 50 * extent) > 1e-9 * extent:
                cam.near, cam.far = 0.002 * extent, 50 * extent

    def _sync_history(self, session: EditSession) -> None:
        journal = session.journal
        done = [session.line_of(e) for e in journal.undo_stack]
        undone = [session.line_of(e) for e in reversed(journal.redo_stack)]
        rows = [f"{k}. {line}" for k, line in enumerate(done, 1)]
        rows += [f"{k}. ~~{line}~~ (undone)" for k, line in enumerate(undone, len(done) + 1)]
        self.history.content = "  \n".join(rows[-40:]) or "no edits yet"
        self.undo_button.disabled = not done
        self.redo_button.disabled = not undone

    def _show_bind(self, outcome: Outcome) -> None:
        cases = outcome.data.get("cases") or {}
        counts = ", ".join(f"{k}: {v}" for k, v in cases.items())
        self.bind_text.content = f"{outcome.message}  \nper case: {counts or '—'}"
        picture = self._report_dir / "candidate_table.png"
        if picture.is_file():
            import imageio.v3 as iio

            image = iio.imread(picture)
            if self._bind_image is not None:
                self._bind_image.remove()
            with self.bind_folder:
                self._bind_image = self.server.gui.add_image(image[..., :3])
