"""`artbody edit` in real headless Chromium (Playwright driving Debian's /usr/bin/chromium).

Every action is done the way a user does it in the page (list, clicks on the skin, slider
keys, typed values, the gizmo, buttons); the checks are against independent references: the
stage `artbody run` writes from the recorded lines (byte for byte), `artbody undo` on the
saved file, and our FK for the scene nodes' transforms.

Without chromium (or viser / playwright) these tests skip, saying why; with ``CI`` set they
fail instead. ``ARTBODY_EDITOR_SHOTS=DIR`` writes the before/after screenshots to DIR (the
README's pictures: ``docs/images/editor_*.png``).
"""

from __future__ import annotations

import os
import shutil
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import run_cli, write_mannequin
from tests.test_editor_stage_thread import make_bound

CHROMIUM = Path("/usr/bin/chromium")
pytestmark = pytest.mark.browser


def _need(ok: bool, why: str) -> None:
    if not ok:
        if os.environ.get("CI"):
            pytest.fail(f"CI: {why}")
        pytest.skip(why)


@pytest.fixture(scope="module")
def browser() -> Iterator[object]:
    _need(CHROMIUM.exists(), f"no Chromium at {CHROMIUM} (apt-get install chromium)")
    try:
        import viser  # noqa: F401
        from playwright.sync_api import sync_playwright
    except ImportError as exc:
        _need(False, f"the browser tests need usd-artbody[edit] and playwright: {exc}")
        raise
    with sync_playwright() as p:
        b = p.chromium.launch(
            executable_path=str(CHROMIUM),
            headless=True,
            args=["--no-sandbox", "--enable-unsafe-swiftshader"],
        )
        try:
            yield b
        finally:
            b.close()


def wait_until(cond: Callable[[], object], what: str, timeout: float = 90.0) -> object:
    """Poll *cond* until it is truthy (browsers on a loaded machine are slow)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = cond()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


class Session:
    """An editor on *stage* and a page on it; closes both."""

    def __init__(self, browser, stage: Path) -> None:
        from usd_artbody.frontends.editor import EditorServer

        self.editor = EditorServer(stage)
        self.page = browser.new_page(viewport={"width": 1280, "height": 860})
        self.open()

    def open(self) -> None:
        page = self.page
        page.goto(self.editor.url)
        page.wait_for_function(
            "() => !document.body.innerText.includes('Connecting...')", timeout=90_000
        )
        self.wait_node("/artbody")
        toast = page.locator(".mantine-Notification-closeButton")
        try:  # close the "software WebGL" toast over the top-left corner
            toast.first.click(timeout=10_000)
        except Exception:
            pass

    def wait_node(self, name: str) -> None:
        self.page.wait_for_function(
            "(n) => { const m = window.__viserMutable;"
            " return m && m.nodeRefFromName && m.nodeRefFromName[n] != null; }",
            arg=name,
            timeout=90_000,
        )

    @property
    def lines(self) -> list[str]:
        return self.editor.thread.lines

    def settled(self) -> None:
        """Every job queued so far has been applied (and the page told)."""
        self.editor.thread.call(lambda s: None).result(120)

    def wait_line(self, n: int, what: str) -> str:
        wait_until(lambda: len(self.lines) >= n, what)
        self.settled()
        return self.lines[n - 1]

    def gui_input(self, label: str):
        row = self.page.locator("label", has_text=label).first.locator(
            "xpath=ancestor::div[contains(@class, 'Flex-root')][1]"
        )
        return row.locator("input:not([type='hidden'])")

    def choose(self, label: str, option: str) -> None:
        self.gui_input(label).first.click()
        self.page.locator("div[role='option']", has_text=option).first.click()

    def click_button(self, name: str) -> None:
        self.page.get_by_role("button", name=name, exact=True).click()

    def screen_of(self, node: str) -> tuple[float, float]:
        """Where the centre of a mesh node's bounding box is on the page."""
        xy = self.page.evaluate(
            """(n) => {
              const m = window.__viserMutable; const obj = m.nodeRefFromName[n];
              let mesh = null; obj.traverse((c) => { if (!mesh && c.isMesh) mesh = c; });
              mesh.geometry.computeBoundingBox();
              const p = mesh.geometry.boundingBox.getCenter(mesh.position.clone());
              p.applyMatrix4(mesh.matrixWorld).project(m.camera);
              const r = m.canvas ? m.canvas.getBoundingClientRect()
                : document.querySelector('canvas').getBoundingClientRect();
              return [r.left + (p.x + 1) / 2 * r.width, r.top + (1 - p.y) / 2 * r.height];
            }""",
            node,
        )
        return float(xy[0]), float(xy[1])

    def node_pose(self, name: str) -> tuple[list[float], list[float]]:
        """(position, wxyz) of a scene node's three.js object, in its parent's frame."""
        got = self.page.evaluate(
            """(n) => { const o = window.__viserMutable.nodeRefFromName[n];
              return [o.position.toArray(), [o.quaternion.w, o.quaternion.x, o.quaternion.y,
                      o.quaternion.z]]; }""",
            name,
        )
        return got[0], got[1]

    def shot(self, name: str) -> None:
        folder = os.environ.get("ARTBODY_EDITOR_SHOTS")
        if folder:
            Path(folder).mkdir(parents=True, exist_ok=True)
            self.page.wait_for_timeout(1500)
            self.page.screenshot(path=str(Path(folder) / name))

    def close(self) -> None:
        self.page.close()
        self.editor.close()


def copy_with_journal(src: Path, dst: Path) -> Path:
    shutil.copy(src, dst)
    journal = src.with_name(src.name + ".artbody-journal")
    if journal.exists():
        shutil.copytree(journal, dst.with_name(dst.name + ".artbody-journal"))
    return dst


def replay(original: Path, lines: list[str], folder: Path, name: str) -> bytes:
    """What `artbody run` writes from *lines* on a copy of *original*."""
    copy = copy_with_journal(original, folder / name)
    script = folder / f"{name}.artbody"
    script.write_text("\n".join(lines) + "\n")
    r = run_cli("run", copy, script, "--in-place")
    assert r.code == 0, r
    return copy.read_bytes()


def joint_value(session: Session, ref: str, time: float | None = None) -> list[float]:
    return (
        session.editor.thread.call(lambda s: s.editor.body.joint(ref).dof_values(time).tolist())
        .result(60)
        .value
    )


@pytest.fixture
def folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_edit_in_the_page_saves_what_artbody_run_writes(browser, folder: Path) -> None:
    stage = make_bound(folder)
    original = copy_with_journal(stage, folder / "original.usda")
    s = Session(browser, stage)
    try:
        s.shot("editor_before.png")
        # Pick a joint from the list: the panel shows it, one slider per DOF.
        s.choose("joint", "#7 l_elbow")
        wait_until(lambda: s.editor.panels.selected == 7, "l_elbow selected")
        s.settled()
        slider = s.page.locator("[role='slider'][aria-valuemin='-150']").first  # rotY's range
        slider.wait_for(timeout=30_000)
        s.page.wait_for_timeout(500)
        # The slider by keyboard: two steps down are ONE pose command (a drag is one step).
        (start,) = joint_value(s, "l_elbow")
        slider.focus()
        s.page.keyboard.press("ArrowLeft")
        s.page.keyboard.press("ArrowLeft")
        want = start - 2
        wait_until(
            lambda: joint_value(s, "l_elbow") == pytest.approx([want], abs=1e-4), "two steps"
        )
        s.settled()
        assert len(s.lines) == 1 and s.lines[0].startswith(f"pose #7 {want:g}"), s.lines
        # A typed value (the slider's number box).
        box = s.gui_input("rotY").last
        box.fill("-45")
        box.press("Enter")
        wait_until(lambda: joint_value(s, "l_elbow") == pytest.approx([-45], abs=1e-4), "-45")
        assert len(s.lines) == 1  # still the same slider gesture: one line, one step
        # Pick a joint by clicking its skin (the head's piece).
        head = next(p for p in s.editor.scene.pieces if p.prim_path.endswith("/head"))
        s.page.mouse.click(*s.screen_of(head.node))
        wait_until(lambda: s.editor.panels.selected == 4, "head selected by its skin")
        # Add a joint by clicking the mesh: at the depth centre of the head under the cursor.
        s.gui_input("place on click").first.check()
        name = s.gui_input("new name").first
        name.fill("nose")
        name.press("Enter")
        wait_until(lambda: s.editor.panels.new_name.value == "nose", "the new name")
        x, y = s.screen_of(head.node)
        s.page.mouse.click(x, y + 6)
        line = s.wait_line(2, "add-joint")
        assert line.startswith("add-joint --parent #4 --name nose --at "), line
        s.gui_input("place on click").first.uncheck()
        _check_depth_centre(s, head)
        # Key at two frames.
        s.choose("joint", "#14 l_knee")
        wait_until(lambda: s.editor.panels.selected == 14, "l_knee selected")
        for frame, value in ((10, 30), (20, 90)):
            fbox = s.gui_input("frame").first
            fbox.fill(str(frame))
            fbox.press("Enter")
            wait_until(lambda f=frame: s.editor.panels.frame == f, f"frame {frame}")
            s.settled()
            kbox = s.gui_input("rotY").last
            kbox.fill(str(value))
            kbox.press("Enter")
            wait_until(
                lambda v=value: (
                    s.editor.panels._info is not None
                    and s.editor.panels._info.values == pytest.approx([v], abs=1e-4)
                ),
                f"knee {value}",
            )
            n = len(s.lines)
            s.click_button("Key")
            assert s.wait_line(n + 1, "key") == f"key #14 {value} --time {frame}"
        assert joint_value(s, "l_knee", 10) == pytest.approx([30], abs=1e-4)
        assert joint_value(s, "l_knee", 20) == pytest.approx([90], abs=1e-4)
        assert s.page.locator(".mantine-Slider-mark").count() >= 2  # keys on the timeline
        # IK: drag the gizmo on the left wrist; one ik command when the drag ends.
        s.choose("joint", "#8 l_wrist")
        wait_until(lambda: s.editor.panels.selected == 8, "l_wrist selected")
        s.gui_input("IK gizmo").first.check()
        s.wait_node("/ik_target")
        n = len(s.lines)
        _drag_gizmo(s)
        line = s.wait_line(n + 1, "ik")
        assert line.startswith("ik --effector #8 --target "), line
        assert len(s.lines) == n + 1
        # Undo, redo.
        s.click_button("Undo")
        s.wait_line(n + 2, "undo")
        s.click_button("Redo")
        assert s.wait_line(n + 3, "redo") == "redo"
        s.click_button("Save")
        wait_until(lambda: not s.editor.thread.dirty, "saved")
        s.settled()
        s.shot("editor_after.png")
        lines = list(s.lines)
    finally:
        s.close()
    assert stage.read_bytes() == replay(original, lines, folder, "replayed.usda")
    # `artbody undo` on the saved file steps back through the browser's edits.
    undone = replay(original, [*lines, "undo"], folder, "undone.usda")
    r = run_cli("undo", stage)
    assert r.code == 0, r
    assert stage.read_bytes() == undone
    r = run_cli("undo", "--list", stage)
    assert lines[-3] in r.out.splitlines()[-1]  # the ik, now undone
    assert "done    pose #7 -45" in r.out


def _check_depth_centre(s: Session, head) -> None:
    """The new joint is half-way through the head along the camera's ray, not on its skin."""
    from usd_artbody.frontends.editor.picking import ray_hits

    cam = np.array(s.page.evaluate("() => window.__viserMutable.camera.position.toArray()"))
    snap = s.editor.scene.last
    i = int(np.flatnonzero(snap.rig.ids == 4)[0])
    m = snap.root @ snap.body_space[i]
    verts = head.vertices @ m[:3, :3].T + m[:3, 3]
    nose = snap.rig.ids.tolist().index(int(snap.rig.ids.max()))
    world = (snap.root @ snap.body_space[nose])[:3, 3]
    d = (world - cam) / np.linalg.norm(world - cam)
    hits = ray_hits(verts, head.faces, cam, d)
    assert len(hits) >= 2
    along = float(np.dot(world - cam, d))
    assert hits[0] < along < hits[-1]
    assert along == pytest.approx(0.5 * (hits[0] + hits[1]), abs=1e-3 * s.editor.scene.extent)


def _drag_gizmo(s: Session) -> None:
    """Drag the gizmo's green (Y) arrow by 40 px: found on the screen near the gizmo's origin."""
    import io

    import imageio.v3 as iio

    o = np.array(
        s.page.evaluate(
            """() => { const m = window.__viserMutable;
              const g = m.nodeRefFromName['/ik_target']; g.updateMatrixWorld(true);
              const r = document.querySelector('canvas').getBoundingClientRect();
              const v = m.camera.position.clone().setFromMatrixPosition(g.matrixWorld)
                .project(m.camera);
              return [r.left + (v.x + 1) / 2 * r.width, r.top + (1 - v.y) / 2 * r.height]; }"""
        )
    )

    def green() -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        img = iio.imread(io.BytesIO(s.page.screenshot()))[..., :3].astype(int)
        r, g, b = img[..., 0], img[..., 1], img[..., 2]
        ys, xs = np.nonzero((g > 150) & (g > r + 50) & (g > b + 30))
        near = np.hypot(xs - o[0], ys - o[1]) < 150
        return (xs, ys, near) if near.sum() > 10 else None

    xs, ys, near = wait_until(green, "the gizmo's green arrow on the screen", timeout=60)
    pts = np.stack([xs[near], ys[near]], axis=1).astype(float)
    far = pts[np.argmax(np.linalg.norm(pts - o, axis=1))]
    grab = o + 0.7 * (far - o)
    grab = pts[np.argmin(np.linalg.norm(pts - grab, axis=1))]  # on an arrow pixel
    away = (far - o) / np.linalg.norm(far - o)
    s.page.mouse.move(*grab)
    s.page.mouse.down()
    s.page.mouse.move(*(grab + 40 * away), steps=10)
    s.page.mouse.up()


def test_bind_in_the_page(browser, folder: Path) -> None:
    write_mannequin(folder)
    script = folder / "make.artbody"
    script.write_text("import mannequin.usda\nnew-body --template human20\n")
    stage = folder / "imported.usda"
    assert run_cli("run", stage, script, "--in-place").code == 0
    original = copy_with_journal(stage, folder / "original.usda")
    s = Session(browser, stage)
    try:
        assert all(p.joint_id is None for p in s.editor.scene.pieces)  # only geometry yet
        s.click_button("Bind")
        line = s.wait_line(1, "bind")
        assert line == "bind"  # the page's candidate-table picture is drawn, not recorded
        wait_until(lambda: "per case" in s.editor.panels.bind_text.content, "bind report")
        text = s.editor.panels.bind_text.content
        assert "case 1" in text or "one-to-one" in text or ": " in text.split("per case")[1]
        s.page.locator("img").last.wait_for(timeout=60_000)  # the candidate table picture
        assert sum(p.joint_id is not None for p in s.editor.scene.pieces) == 22
        s.click_button("Save")
        wait_until(lambda: not s.editor.thread.dirty, "saved")
        lines = list(s.lines)
    finally:
        s.close()
    assert stage.read_bytes() == replay(original, lines, folder, "replayed.usda")


def test_the_page_shows_what_the_stage_holds(browser, folder: Path) -> None:
    from usd_artbody.commands.journal_store import EditSession
    from usd_artbody.kinematics.rig import Rig, read_local
    from usd_artbody.kinematics.rotations import matrix_to_quat

    stage = make_bound(folder)
    r = run_cli("pose", stage, "l_elbow", "-70", "--in-place")
    assert r.code == 0, r
    r = run_cli("pose", stage, "r_knee", "35", "--in-place")
    assert r.code == 0, r
    session = EditSession.open(stage, journal=False)
    body = session.editor.body
    rig = Rig.from_body(body)
    fk = rig.world_matrices(*read_local(body, rig, 0.0), space="body")
    session.close()
    s = Session(browser, stage)
    try:
        for _ in range(2):  # as loaded, and after a reload of the page
            for i, jid in enumerate(rig.ids):
                node = f"/artbody/j{int(jid)}"
                s.wait_node(node)
                pos, wxyz = s.node_pose(node)
                np.testing.assert_allclose(pos, fk[i][:3, 3], atol=1e-4)
                q = matrix_to_quat(fk[i][:3, :3])
                assert abs(abs(float(np.dot(q, wxyz))) - 1) < 1e-6, (node, q, wxyz)
            s.page.reload()
            s.open()
    finally:
        s.close()
