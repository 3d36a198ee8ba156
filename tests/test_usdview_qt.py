"""The usdview plugin's Qt dialogs for real: PySide6 through usdview's ``pxr.Usdviewq.qt``.

The plugin is loaded in the stand-in host (tests/usdview_standin/) as in test_usdview_plugin.py,
but with no prompt function: every menu item opens the real dialog of
``usd_artbody.frontends.usdview.prompt`` (Qt's offscreen platform, no display). The test answers
it as a user would (types into line edits, ticks check boxes, picks in combo boxes, clicks OK or
Cancel) from a timer that runs inside the dialog's own event loop, closes the error message box
the same way, and checks what reached the stage's file on disk.

PySide6 is in the ``test`` extra: without it this module fails to import (it is not skipped).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import traceback
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest
from pxr import Gf, Sdf, Usd

from tests import usdview_standin
from tests.helpers import REPO, run_cli

pytest.importorskip(
    "PySide6", reason="PySide6 (usdview's Qt) is a test dependency: pip install -e .[test]"
)
import shiboken6
from PySide6 import QtCore, QtGui, QtTest, QtWidgets

ELBOW = "/Human/pelvis/spine/chest/l_clavicle/l_shoulder/l_elbow"
WRIST = f"{ELBOW}/l_wrist"
OK = QtWidgets.QDialogButtonBox.StandardButton.Ok
CANCEL = QtWidgets.QDialogButtonBox.StandardButton.Cancel

Step = Callable[[QtWidgets.QWidget], None]


@pytest.fixture(scope="module")
def qapp() -> QtWidgets.QApplication:
    os.environ["QT_QPA_PLATFORM"] = "offscreen"  # before the QApplication: no display needed
    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication(["usdview"])
    assert app.platformName() == "offscreen"
    return app


@pytest.fixture
def window(qapp) -> Iterator[QtWidgets.QMainWindow]:
    """usdview's main window (``usdviewApi.qMainWindow``): the dialogs' parent."""
    w = QtWidgets.QMainWindow()
    w.setWindowTitle("usdview")
    yield w
    w.close()
    w.deleteLater()
    _flush_deletes()


@pytest.fixture
def open_host(window) -> Iterator[Callable[[Path], usdview_standin.UsdviewHost]]:
    """``open_host(stage file)``: the stand-in usdview with the plugin loaded, no prompt
    function set (so the plugin asks with its Qt dialog)."""
    host_cls = usdview_standin.host()
    from usd_artbody.frontends.usdview import prompt

    assert prompt.set_prompt(None) is None  # no prompt function left by another test

    def make(stage_file: Path) -> usdview_standin.UsdviewHost:
        return host_cls(stage_file, qMainWindow=window)

    yield make
    prompt.set_prompt(None)


def _flush_deletes() -> None:
    QtCore.QCoreApplication.sendPostedEvents(None, QtCore.QEvent.Type.DeferredDelete)


# -- answering modal windows --------------------------------------------------------------------
class ModalDriver:
    """Answers the modal windows the plugin opens: one step per window, in order.

    ``exec()`` blocks the menu item until its window closes, so the steps run from a timer inside
    that window's event loop. A step that raises (a failed assert) or a window nobody expected is
    recorded and the window closed, so a failure never hangs the test; a window a step left open
    is closed after ``PATIENCE_MS``.
    """

    PATIENCE_MS = 10_000

    def __init__(self, steps: list[Step]) -> None:
        self.steps = list(steps)
        self.windows: list[tuple[str, str]] = []  # (class, title) of each window answered
        self.errors: list[str] = []
        self._current: QtWidgets.QWidget | None = None
        self._clock = QtCore.QElapsedTimer()
        self.timer = QtCore.QTimer()
        self.timer.setInterval(10)
        self.timer.timeout.connect(self._tick)

    def _tick(self) -> None:
        current = self._current
        if current is not None and (not shiboken6.isValid(current) or not current.isVisible()):
            self._current = current = None
        w = QtWidgets.QApplication.activeModalWidget()
        if w is None:
            return
        if current is not None and w is current:  # answered, still open
            if self._clock.elapsed() > self.PATIENCE_MS:
                self.errors.append(f"{type(w).__name__} {w.windowTitle()!r} stayed open")
                w.reject()
            return
        self._current = w
        self._clock.start()
        self.windows.append((type(w).__name__, w.windowTitle()))
        if not self.steps:
            self.errors.append(f"unexpected {type(w).__name__} {w.windowTitle()!r}")
            w.reject()
            return
        step = self.steps.pop(0)
        try:
            step(w)
        except Exception:
            self.errors.append(f"{type(w).__name__} {w.windowTitle()!r}:\n{traceback.format_exc()}")
            if w.isVisible():
                w.reject()


@contextmanager
def answering(*steps: Step) -> Iterator[ModalDriver]:
    """Answer the windows opened inside the block with *steps*; each step must have run."""
    driver = ModalDriver(list(steps))
    driver.timer.start()
    try:
        yield driver
    finally:
        driver.timer.stop()
    assert not driver.errors, "\n".join(driver.errors)
    assert not driver.steps, f"{len(driver.steps)} window(s) never opened; saw {driver.windows}"
    assert QtWidgets.QApplication.activeModalWidget() is None


def run_item(host, *path: str, steps: tuple[Step, ...] = ()) -> str:
    """Click the ArtBody menu item at *path*, answering its windows; usdview's status line."""
    with answering(*steps):
        host.trigger("ArtBody", *path)
    return host.api.status[-1]


def form_of(dialog: QtWidgets.QDialog) -> dict[str, QtWidgets.QWidget]:
    """The dialog's field widgets by field name (their objectName), in form order."""
    layout = dialog.layout()
    assert isinstance(layout, QtWidgets.QFormLayout)
    out = {}
    for row in range(layout.rowCount()):
        item = layout.itemAt(row, QtWidgets.QFormLayout.ItemRole.FieldRole)
        w = item.widget() if item is not None else None
        if w is not None and w.objectName():
            out[w.objectName()] = w
    return out


def labels_of(dialog: QtWidgets.QDialog) -> list[str]:
    layout = dialog.layout()
    out = []
    for row in range(layout.rowCount()):
        item = layout.itemAt(row, QtWidgets.QFormLayout.ItemRole.LabelRole)
        if item is not None and item.widget() is not None:
            out.append(item.widget().text())
    return out


def fill(
    title: str,
    parent: QtWidgets.QWidget,
    values: dict[str, str | bool] | None = None,
    button=OK,
    check: Callable[[QtWidgets.QDialog], None] | None = None,
) -> Step:
    """A step answering a form: checks it is the plugin's dialog *title* on *parent*, runs
    *check*, types text into line edits (``QTest.keyClicks``, after clearing), sets check boxes
    (clicking them), picks combo box items, then clicks *button*."""

    def step(w: QtWidgets.QWidget) -> None:
        assert type(w) is QtWidgets.QDialog, type(w)
        assert w.windowTitle() == title and w.isModal()
        assert w.parentWidget() is parent
        if check is not None:
            check(w)
        fields = form_of(w)
        for name, value in (values or {}).items():
            field = fields[name]
            if isinstance(field, QtWidgets.QCheckBox):
                assert isinstance(value, bool)
                if field.isChecked() != value:
                    field.click()
                assert field.isChecked() == value
            elif isinstance(field, QtWidgets.QComboBox):
                index = field.findText(str(value))
                assert index >= 0, (name, value)
                field.setCurrentIndex(index)
            else:
                assert isinstance(field, QtWidgets.QLineEdit)
                field.clear()
                QtTest.QTest.keyClicks(field, str(value))
                assert field.text() == value
        boxes = w.findChildren(QtWidgets.QDialogButtonBox)
        assert len(boxes) == 1
        push = boxes[0].button(button)
        assert push is not None and push.isVisible() and push.isEnabled()
        push.click()
        assert not w.isVisible()

    return step


def error_box(title: str, parent: QtWidgets.QWidget, *words: str) -> Step:
    """A step closing the plugin's error message box (``prompt.tell``), after checking it."""

    def step(w: QtWidgets.QWidget) -> None:
        assert isinstance(w, QtWidgets.QMessageBox), type(w)
        assert w.icon() == QtWidgets.QMessageBox.Icon.Warning
        assert w.windowTitle() == title and w.parentWidget() is parent
        text = w.text()
        for word in words:
            assert word in text, (word, text)
        ok = w.button(QtWidgets.QMessageBox.StandardButton.Ok)
        assert ok is not None
        ok.click()

    return step


def disk_layer(path: Path) -> Sdf.Layer:
    """The file as it is on disk (not the layer usdview has open)."""
    return Sdf.Layer.OpenAsAnonymous(str(path))


def orient_on_disk(path: Path, prim: str = ELBOW) -> Gf.Quatf:
    layer = disk_layer(path)  # held: a spec does not keep its layer alive
    spec = layer.GetAttributeAtPath(f"{prim}.xformOp:orient")
    assert spec is not None, (path, prim)
    return spec.default


def _close(a: Gf.Quatf, b: Gf.Quatf) -> bool:
    d = [abs(x - y) for x, y in zip((a.real, *a.imaginary), (b.real, *b.imaginary), strict=True)]
    return max(d) < 1e-6


# -- the tests ----------------------------------------------------------------------------------
def test_the_plugin_gets_pyside6_through_usdviews_qt_module(qapp, open_host) -> None:
    from pxr.Usdviewq import qt

    from usd_artbody.frontends.usdview import prompt

    assert qt.PySideModule == "PySide6"
    assert qt.QtWidgets is QtWidgets and qt.QtCore is QtCore and qt.QtGui is QtGui
    assert qt.QtActionWidgets is QtGui  # Qt 6: QAction lives in QtGui
    assert qt.QGLWidget.__name__ == "QOpenGLWidget" and qt.QGLFormat is QtGui.QSurfaceFormat
    assert prompt.qt_widgets() is QtWidgets


def test_pose_typed_in_the_dialog_reaches_the_file(
    open_host, window, human_stage: Path, tmp_path: Path
) -> None:
    oracle = shutil.copy(human_stage, tmp_path / "oracle.usda")  # the same edit by the CLI
    assert run_cli("pose", "--in-place", oracle, "l_elbow", "-45").code == 0
    host = open_host(human_stage)
    host.select(ELBOW)
    seen: dict[str, object] = {}

    def check(dialog: QtWidgets.QDialog) -> None:
        fields = form_of(dialog)
        assert list(fields) == ["joint", "values", "time", "strict"]
        assert labels_of(dialog) == ["JOINT *", "VALUE *", "time", "strict"]
        joint, values, time, strict = fields.values()
        assert isinstance(joint, QtWidgets.QLineEdit) and joint.text() == "#7"  # the selection
        assert isinstance(values, QtWidgets.QLineEdit) and values.text() == ""
        assert values.placeholderText() == values.toolTip() == "one value per DOF, in DOF order"
        # A static stage: usdview's frame is 0, not a request to key; OK poses the default.
        assert host.api.frame == Usd.TimeCode(0.0)
        assert isinstance(time, QtWidgets.QLineEdit) and time.text() == ""
        assert isinstance(strict, QtWidgets.QCheckBox) and not strict.isChecked()
        seen["checked"] = True

    status = run_item(
        host,
        "Pose",
        "Pose Joint...",
        steps=(fill("ArtBody: Pose Joint", window, {"values": "-45"}, check=check),),
    )
    assert seen == {"checked": True}
    assert status == "ArtBody: posed #7 l_elbow: rotY=-45"
    orient = host.stage.GetPrimAtPath(ELBOW).GetAttribute("xformOp:orient")
    assert orient.GetNumTimeSamples() == 0  # no time sample on the static asset
    # In memory on the root layer (not usdview's session layer); the file is written by Save.
    root = host.stage.GetRootLayer()
    assert host.stage.GetSessionLayer().ExportToString() == "#usda 1.0\n\n"
    assert root.dirty and not _close(orient_on_disk(human_stage), orient_on_disk(oracle))
    assert run_item(host, "Save").startswith(f"ArtBody: saved {human_stage}")  # no dialog
    on_disk = orient_on_disk(human_stage)
    want = Gf.Quatf(Gf.Rotation(Gf.Vec3d(0, 1, 0), -45).GetQuat())
    assert _close(on_disk, want), (on_disk, want)
    assert _close(on_disk, orient_on_disk(oracle))  # what `artbody pose` writes
    # The dialog does not stay behind on usdview's main window.
    _flush_deletes()
    assert window.findChildren(QtWidgets.QDialog) == []


def test_a_key_at_the_current_frame(open_host, window, human_stage: Path) -> None:
    assert run_cli("time-range", human_stage, "0", "24", "--in-place").code == 0
    host = open_host(human_stage)  # a stage with a time range: usdview's frame is the time
    host.select("/Human/pelvis/l_hip/l_knee")
    host.set_frame(12)

    def check(dialog: QtWidgets.QDialog) -> None:
        fields = form_of(dialog)
        assert fields["joint"].text() == "#14" and fields["time"].text() == "12"

    status = run_item(
        host,
        "Pose",
        "Pose Joint...",
        steps=(fill("ArtBody: Pose Joint", window, {"values": "40"}, check=check),),
    )
    assert status == "ArtBody: posed #14 l_knee: rotY=40 at time 12"
    run_item(host, "Save")
    layer = disk_layer(human_stage)
    spec = layer.GetAttributeAtPath("/Human/pelvis/l_hip/l_knee.xformOp:orient")
    assert 12.0 in spec.GetInfo("timeSamples")
    stage = Usd.Stage.Open(layer)
    got = stage.GetPrimAtPath("/Human/pelvis/l_hip/l_knee").GetAttribute("xformOp:orient").Get(12)
    assert _close(got, Gf.Quatf(Gf.Rotation(Gf.Vec3d(0, 1, 0), 40).GetQuat()))


def test_cancel_and_escape_change_nothing(open_host, window, human_stage: Path) -> None:
    elsewhere = human_stage.with_name("elsewhere.usda")
    before = human_stage.read_bytes()
    host = open_host(human_stage)
    root = host.stage.GetRootLayer()
    text = root.ExportToString()
    host.select(ELBOW)
    status = run_item(
        host,
        "Pose",
        "Pose Joint...",
        steps=(fill("ArtBody: Pose Joint", window, {"values": "-60"}, button=CANCEL),),
    )
    assert status == "ArtBody: pose cancelled"

    def escape(w: QtWidgets.QWidget) -> None:
        name = form_of(w)["new_name"]
        QtTest.QTest.keyClicks(name, "elbow_l")
        QtTest.QTest.keyClick(w, QtCore.Qt.Key.Key_Escape)
        assert not w.isVisible()

    status = run_item(host, "Joints", "Rename Joint...", steps=(escape,))
    assert status == "ArtBody: rename cancelled"
    status = run_item(
        host,
        "Save As...",
        steps=(fill("ArtBody: Save As", window, {"output": str(elsewhere)}, button=CANCEL),),
    )
    assert status == "ArtBody: save as cancelled"
    assert root.ExportToString() == text and not root.dirty
    assert host.stage.GetPrimAtPath(ELBOW)
    assert human_stage.read_bytes() == before
    assert not elsewhere.exists()


def test_bad_values_show_the_error_box(open_host, window, human_stage: Path) -> None:
    before = human_stage.read_bytes()
    host = open_host(human_stage)
    root = host.stage.GetRootLayer()
    text = root.ExportToString()
    host.select(ELBOW)
    title = "ArtBody: Pose Joint"
    for values, words in (
        ({"values": "1 2 3"}, ("takes 1 value(s)",)),
        ({"values": "abc"}, ("invalid float value", "'abc'")),
        ({"values": "-170", "strict": True}, ("-170 is outside its limits [-150, 0]",)),
        ({"values": "-30", "joint": ""}, ("JOINT is empty", "select a joint")),
        ({"values": "-30", "joint": "no_such_joint"}, ("no_such_joint",)),
    ):
        status = run_item(
            host,
            "Pose",
            "Pose Joint...",
            steps=(fill(title, window, values), error_box(title, window, *words)),
        )
        assert status.startswith("ArtBody: error: ") and words[0] in status, status
    assert root.ExportToString() == text  # nothing was changed
    # Not strict, the value is clamped to the limits.
    status = run_item(
        host, "Pose", "Pose Joint...", steps=(fill(title, window, {"values": "-170"}),)
    )
    assert status == "ArtBody: posed #7 l_elbow: rotY=-150 (clamped to limits)"
    # A Save As to a folder that is not there: the error box, and the file untouched.
    nowhere = human_stage.parent / "no" / "x.usda"
    status = run_item(
        host,
        "Save As...",
        steps=(
            fill("ArtBody: Save As", window, {"output": str(nowhere)}),
            error_box("ArtBody: Save As", window, "the output folder does not exist"),
        ),
    )
    assert status == f"ArtBody: error: {nowhere}: the output folder does not exist"
    assert human_stage.read_bytes() == before


def test_combo_boxes_and_check_boxes(open_host, window, human_stage: Path) -> None:
    host = open_host(human_stage)
    host.select(WRIST)

    def check_add(dialog: QtWidgets.QDialog) -> None:
        fields = form_of(dialog)
        assert fields["parent"].text() == "#8"
        kind = fields["type"]
        assert isinstance(kind, QtWidgets.QComboBox) and kind.currentText() == "ball"
        items = [kind.itemText(i) for i in range(kind.count())]
        assert "revolute" in items and "" not in items  # a default: no empty item
        axis = fields["axis"]
        assert [axis.itemText(i) for i in range(axis.count())] == ["X", "Y", "Z"]
        assert labels_of(dialog)[:2] == ["parent", "name *"]

    status = run_item(
        host,
        "Joints",
        "Add Joint...",
        steps=(
            fill(
                "ArtBody: Add Joint",
                window,
                {"name": "l_finger", "type": "revolute", "axis": "Z", "limits": "-10:90"},
                check=check_add,
            ),
        ),
    )
    finger = f"{WRIST}/l_finger"
    assert status == f"ArtBody: added joint #21 {finger}", status
    assert [p.GetPath().pathString for p in host.api.selectedPrims] == [finger]

    def check_set(dialog: QtWidgets.QDialog) -> None:
        fields = form_of(dialog)
        assert fields["joint"].text() == "#21"  # the new joint, selected
        kind = fields["type"]
        assert kind.itemText(0) == "" and kind.currentText() == ""  # no default: keep the type
        assert isinstance(fields["no_limits"], QtWidgets.QCheckBox)

    run_item(host, "Save")
    layer = disk_layer(human_stage)
    prim = layer.GetPrimAtPath(finger)
    assert prim.attributes["artbody:jointType"].default == "revolute"
    assert prim.attributes["artbody:axis"].default == "Z"
    assert list(prim.attributes["artbody:limits:min"].default) == [-10]
    assert list(prim.attributes["artbody:limits:max"].default) == [90]
    status = run_item(
        host,
        "Joints",
        "Set Joint Properties...",
        steps=(
            fill("ArtBody: Set Joint Properties", window, {"no_limits": True}, check=check_set),
        ),
    )
    assert status == "ArtBody: set limits on #21 l_finger"
    run_item(host, "Save")
    layer = disk_layer(human_stage)
    prim = layer.GetPrimAtPath(finger)
    assert prim.attributes["artbody:jointType"].default == "revolute"  # kept
    assert len(prim.attributes["artbody:limits:min"].default) == 0  # removed
    # The export dialog's check box: smooth weights, to a file typed in.
    out = human_stage.with_name("typed.skel.usda")
    status = run_item(
        host,
        "Export",
        "UsdSkel...",
        steps=(fill("ArtBody: UsdSkel", window, {"output": str(out), "smooth": True}),),
    )
    assert status == f"ArtBody: exported the UsdSkel form (smooth weights) to {out}", status
    assert Usd.Stage.Open(str(out)).GetPrimAtPath("/Human/Skel")


@pytest.mark.slow
def test_no_qapplication_is_no_way_to_ask_not_an_abort(tmp_path: Path) -> None:
    """``pxr.Usdviewq.qt`` imports but no QApplication runs (a script): Qt would abort the
    whole process at the first widget; the plugin says it cannot ask instead."""
    stage = tmp_path / "human.usda"
    assert run_cli("new", stage).code == 0
    code = (
        "from tests import usdview_standin\n"
        "from PySide6 import QtWidgets\n"
        f"host = usdview_standin.host()({str(stage)!r})\n"
        "from usd_artbody.errors import CommandError\n"
        "from usd_artbody.frontends.usdview import prompt\n"
        "assert QtWidgets.QApplication.instance() is None\n"
        "try:\n"
        "    prompt.ask('t', [prompt.Field('x', 'x', 'str', 'a value')])\n"
        "except CommandError as e:\n"
        "    print(e)\n"
        "prompt.tell('t', 'a message')\n"
        f"host.select({ELBOW!r})\n"
        "host.trigger('ArtBody', 'Pose', 'Pose Joint...')\n"
        "print(host.api.status[-1])\n"
    )
    env = {**os.environ, "QT_QPA_PLATFORM": "offscreen"}
    r = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, env=env, timeout=300
    )
    assert r.returncode == 0, (r.returncode, r.stderr)
    lines = r.stdout.splitlines()
    assert len(lines) == 2 and lines[0].startswith("cannot ask for parameters"), lines
    assert lines[1].startswith("ArtBody: error: cannot ask for parameters"), lines
