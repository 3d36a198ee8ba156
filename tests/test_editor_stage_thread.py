"""The browser editor's stage thread, without a browser: commands in order, each one a line
that `artbody run` turns into the same file, byte for byte; a slider drag is one step; the
journal is the CLI's (`artbody undo` walks back through the editor's edits)."""

from __future__ import annotations

import re
import shutil
import signal
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from tests.helpers import run_cli, write_mannequin
from usd_artbody.commands.journal_store import EditSession
from usd_artbody.frontends.editor.picking import depth_centre
from usd_artbody.frontends.editor.scene import triangles
from usd_artbody.frontends.editor.stage_thread import StageThread
from usd_artbody.kinematics.rig import Rig, read_local
from usd_artbody.model.body import Body


def make_bound(folder: Path) -> Path:
    """The demo's four steps up to the binding, written by `artbody run`."""
    write_mannequin(folder)
    script = folder / "make.artbody"
    script.write_text("import mannequin.usda\nnew-body --template human20\nbind\n")
    stage = folder / "bound.usda"
    r = run_cli("run", stage, script, "--in-place")
    assert r.code == 0, r
    return stage


@pytest.fixture
def bound(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.chdir(tmp_path)
    return make_bound(tmp_path)


def elbow_rotation(path: Path, time: float | None = None) -> np.ndarray:
    session = EditSession.open(path, journal=False)
    try:
        return session.editor.body.joint("l_elbow").dof_values(time)
    finally:
        session.close()


def test_lines_replay_to_the_same_file(bound: Path, tmp_path: Path) -> None:
    original = tmp_path / "original.usda"
    shutil.copy(bound, original)
    shutil.copytree(
        bound.with_name(bound.name + ".artbody-journal"),
        original.with_name(original.name + ".artbody-journal"),
    )
    session = EditSession.open(bound)
    changes: list[str] = []
    thread = StageThread(session, on_change=lambda o: changes.append(o.line or ""))
    try:
        futures = [
            thread.submit("rename", {"joint": "head", "new_name": "skull"}),
            thread.submit("pose", {"joint": "l_elbow", "values": [-30.5]}),
            thread.submit("key", {"joint": "l_knee", "values": [40], "time": 12}),
            thread.submit("key", {"joint": "l_knee", "values": [0], "time": 24}),
            thread.submit(
                "ik",
                {
                    "effector": "l_wrist",
                    "target": [35, 155, 25],
                    "root": "l_shoulder",
                    "time": 24,
                    "key": True,
                },
            ),
            thread.undo(),
            thread.redo(),
            thread.submit("set", {"joint": "#3", "limits": [(-10, 20), (-5, 5), (0, 1)]}),
        ]
        outcomes = [f.result(120) for f in futures]
        bad = thread.submit("rename", {"joint": "nosuch", "new_name": "x"}).result(60)
        saved = thread.save().result(120)
    finally:
        thread.stop()
        session.close()
    assert all(o.ok for o in outcomes), [o.error for o in outcomes]
    assert not bad.ok and "nosuch" in bad.error  # a failure is reported, not recorded
    assert saved.ok
    assert thread.lines[:2] == ["rename head skull", "pose l_elbow -30.5"]
    assert thread.lines[5:7] == ["undo", "redo"]
    assert len(thread.lines) == 8 and len(changes) == 8
    script = tmp_path / "recorded.artbody"
    script.write_text("\n".join(thread.lines) + "\n")
    r = run_cli("run", original, script, "--in-place")
    assert r.code == 0, r
    assert bound.read_bytes() == original.read_bytes()
    # The journal is the CLI's: `artbody undo` on the saved file takes back the editor's
    # last edit (the limits), then the IK's keys.
    before = bound.read_bytes()
    r = run_cli("undo", bound)
    assert r.code == 0, r
    assert bound.read_bytes() != before
    r = run_cli("undo", "--list", bound)
    assert "   8  done    ik --effector l_wrist --target 35 155 25" in r.out
    assert "   9  undone  set #3 --limits -10:20 -5:5 0:1" in r.out


def test_a_drag_is_one_step_and_one_line(bound: Path) -> None:
    session = EditSession.open(bound)
    thread = StageThread(session)
    try:
        depth = len(session.journal.undo_stack)
        for v in (-5, -10, -20, -42):
            thread.submit("pose", {"joint": "l_elbow", "values": [v]}, merge=("pose", 7))
        thread.submit("pose", {"joint": "r_elbow", "values": [-3]}, merge=("pose", 11))
        thread.submit("pose", {"joint": "l_elbow", "values": [-50]}, merge=("pose", 7))
        thread.call(lambda s: None).result(120)
        assert thread.lines == ["pose l_elbow -42", "pose r_elbow -3", "pose l_elbow -50"]
        assert len(session.journal.undo_stack) == depth + 3
        assert thread.undo().result(60).ok
        value = thread.call(lambda s: s.editor.body.joint("l_elbow").dof_values()).result(60).value
        assert value.tolist() == pytest.approx([-42.0], abs=1e-4)
        assert thread.undo().result(60).ok and thread.undo().result(60).ok
        value = thread.call(lambda s: s.editor.body.joint("l_elbow").dof_values()).result(60).value
        assert value.tolist() == pytest.approx([0.0], abs=1e-4)  # the whole drag went in one step
    finally:
        thread.stop()
        session.close()


def test_submissions_from_many_threads_apply_one_at_a_time(bound: Path) -> None:
    session = EditSession.open(bound)
    inside = []
    active = threading.Lock()

    def probe(s: EditSession) -> None:
        assert active.acquire(blocking=False), "two jobs ran at once"
        inside.append(threading.current_thread().name)
        active.release()

    thread = StageThread(session)
    try:
        workers = [
            threading.Thread(target=lambda k=k: [thread.call(probe) for _ in range(20)])
            for k in range(6)
        ]
        for w in workers:
            w.start()
        for w in workers:
            w.join()
        thread.call(lambda s: None).result(60)
    finally:
        thread.stop()
        session.close()
    assert len(inside) == 120 and set(inside) == {"artbody-stage"}


def test_scene_frames_are_our_fk(bound: Path) -> None:
    from usd_artbody.frontends.editor.scene import snapshot

    session = EditSession.open(bound, journal=False)
    try:
        session.run("pose", {"joint": "l_elbow", "values": [-60]})
        snap = snapshot(session.stage, None)
        body = Body.find(session.stage)
        rig = Rig.from_body(body)
        world = rig.world_matrices(*read_local(body, rig, None))
    finally:
        session.close()
    np.testing.assert_allclose(snap.root @ snap.body_space, world, atol=1e-9)


def test_depth_centre_is_inside_the_limb() -> None:
    import trimesh

    box = trimesh.creation.box(extents=(2.0, 4.0, 6.0))
    hit = depth_centre(box.vertices, box.faces, np.array([0.3, 0.5, 10.0]), np.array([0, 0, -1]))
    np.testing.assert_allclose(hit, [0.3, 0.5, 0.0], atol=1e-9)  # not the surface at z=3
    assert (
        depth_centre(box.vertices, box.faces, np.array([5.0, 0, 10]), np.array([0, 0, -1])) is None
    )
    quads = triangles(np.array([4, 3]), np.array([0, 1, 2, 3, 4, 5, 6]))
    assert sorted(quads.tolist()) == [[0, 1, 2], [0, 2, 3], [4, 5, 6]]


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_artbody_edit_serves_locally_and_stops_cleanly_on_a_signal(tmp_path, sig) -> None:
    """`artbody edit STAGE --no-open`: first line `serving STAGE at http://127.0.0.1:PORT/`, the
    page answers there, and SIGINT/SIGTERM stop it with exit 0, the stage file untouched."""
    pytest.importorskip("viser", reason="the browser editor needs viser: pip install '.[edit]'")
    import urllib.request

    stage = tmp_path / "h.usda"
    assert run_cli("new", stage).code == 0
    before = stage.read_bytes()
    proc = subprocess.Popen(
        [sys.executable, "-m", "usd_artbody.frontends.cli", "edit", str(stage), "--no-open"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
    )
    try:
        first = proc.stdout.readline()
        m = re.fullmatch(rf"serving {re.escape(str(stage))} at (http://127\.0\.0\.1:\d+/)\n", first)
        assert m, first
        with urllib.request.urlopen(m.group(1), timeout=30) as page:
            assert page.status == 200 and b"<html" in page.read().lower()
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, (out, err)
    assert out.strip().endswith("stopped"), out
    assert stage.read_bytes() == before
