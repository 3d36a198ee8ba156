"""Data loss and writes outside (issue 12): the journal, backups, the stage lock and the commit
protocol of a save, each reproducer of the issue run as written, plus a failure injected or a
process killed at every commit point, two processes writing one stage, and a full disk."""

from __future__ import annotations

import errno
import hashlib
import json
import os
import stat
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from tests.conftest import REPO, run_cli
from usd_artbody.commands import journal_store
from usd_artbody.commands.journal_store import COMMIT_POINTS, INDEX, NEXT, journal_folder
from usd_artbody.stage import stage_lock


def _tree(folder: Path) -> dict[str, str]:
    """Every file under *folder* (links as 'link -> target'), by relative path: its SHA-256."""
    out = {}
    for p in sorted(folder.rglob("*")):
        rel = str(p.relative_to(folder))
        if p.is_symlink():
            out[rel] = f"link -> {os.readlink(p)}"
        elif p.is_file():
            out[rel] = hashlib.sha256(p.read_bytes()).hexdigest()
        else:
            out[rel] = "dir"
    return out


def _history(stage: Path) -> list[str]:
    r = run_cli("undo", stage, "--list")
    assert r.code == 0, r
    return r.out.splitlines()


def _one_line_error(r, *needles: str) -> None:
    assert r.code == 1, r
    lines = r.err.strip().splitlines()
    assert len(lines) == 1, r.err
    for n in needles:
        assert n in lines[0], (n, lines[0])
    assert "Traceback" not in r.err and "internal error" not in r.err


@pytest.fixture
def stage(tmp_path: Path) -> Path:
    """A human20 stage with a two-entry history (new, pose l_knee 30)."""
    path = tmp_path / "h.usda"
    assert run_cli("new", path).code == 0
    assert run_cli("pose", path, "l_knee", "30", "--in-place").code == 0
    return path


# -- symbolic links ---------------------------------------------------------------------------
def test_a_linked_journal_is_refused_and_its_target_untouched(tmp_path: Path) -> None:
    victim = tmp_path / "victim"
    (victim / "e1").mkdir(parents=True)
    (victim / "e1" / "thesis.tex").write_text("x\n")
    h = tmp_path / "h.usda"
    assert run_cli("new", h, "--no-journal").code == 0
    journal_folder(h).symlink_to("victim")
    before, stage_bytes = _tree(victim), h.read_bytes()
    for args in (
        ("pose", h, "l_knee", "30", "--in-place"),
        ("pose", h, "l_knee", "30", "--in-place", "--no-journal"),  # would remove a stale one
        ("undo", h),
        ("pose", h, "l_knee", "30", "-o", tmp_path / "o.usda"),  # reads the source's journal
    ):
        r = run_cli(*args)
        _one_line_error(r, "h.usda.artbody-journal", "symbolic link", "refused")
    assert _tree(victim) == before and h.read_bytes() == stage_bytes
    assert not (tmp_path / "o.usda").exists()


def test_undo_through_a_journal_linked_after_the_edits(stage: Path, tmp_path: Path) -> None:
    folder = journal_folder(stage)
    moved = tmp_path / "elsewhere"
    folder.rename(moved)
    folder.symlink_to(moved)
    before = _tree(moved)
    _one_line_error(run_cli("undo", stage), "symbolic link")
    assert _tree(moved) == before


def test_a_linked_backup_is_refused(tmp_path: Path) -> None:
    h = tmp_path / "h.usda"
    assert run_cli("new", h).code == 0
    v = tmp_path / "v.txt"
    v.write_text("KEEP\n")
    (tmp_path / "h.usda.bak").symlink_to("v.txt")
    before = _tree(tmp_path)
    r = run_cli("pose", h, "l_knee", "30", "--in-place")
    _one_line_error(r, "h.usda.bak", "symbolic link")
    assert v.read_text() == "KEEP\n" and _tree(tmp_path) == before
    r = run_cli("new", h)  # 'new' onto an existing file keeps a .bak too
    _one_line_error(r, "h.usda.bak", "symbolic link")
    assert v.read_text() == "KEEP\n" and _tree(tmp_path) == before


def test_a_linked_lock_file_is_refused(tmp_path: Path) -> None:
    h = tmp_path / "h.usda"
    assert run_cli("new", h).code == 0
    v = tmp_path / "v.txt"
    v.write_text("KEEP\n")
    stage_lock.lock_path(h).symlink_to("v.txt")
    _one_line_error(run_cli("pose", h, "l_knee", "30", "--in-place"), "lock", "symbolic link")
    assert v.read_text() == "KEEP\n"


def test_links_inside_the_journal_are_refused(stage: Path, tmp_path: Path) -> None:
    folder = journal_folder(stage)
    outside = tmp_path / "outside"
    (folder / "e00002").rename(outside)
    (folder / "e00002").symlink_to(outside)
    before = stage.read_bytes()
    _one_line_error(run_cli("undo", stage), "e00002", "refused")
    (folder / "e00002").unlink()
    (folder / "e00002").mkdir()
    (folder / "e00002" / "before-0.usda").symlink_to(outside / "before-0.usda")
    (folder / "e00002" / "after-0.usda").symlink_to(outside / "after-0.usda")
    _one_line_error(run_cli("undo", stage), "before-0.usda", "symbolic link", "refused")
    assert stage.read_bytes() == before


# -- index.json tampering ---------------------------------------------------------------------
def _tamper(stage: Path, edit) -> None:
    index = journal_folder(stage) / INDEX
    data = json.loads(index.read_text())
    edit(data)
    index.write_text(json.dumps(data))


def test_an_absolute_snapshot_path_in_the_index_is_refused(stage: Path, tmp_path: Path) -> None:
    outside = tmp_path / "outside.usda"
    outside.write_text('#usda 1.0\ndef Xform "Intruder" {}\n')

    def point_out(data):
        data["undo"][-1]["before"][0]["file"] = str(outside)

    _tamper(stage, point_out)
    before = stage.read_bytes()
    r = run_cli("undo", stage)
    _one_line_error(r, "index.json", "undo[1].before[0].file", str(outside), "refused")
    assert stage.read_bytes() == before and b"Intruder" not in stage.read_bytes()
    for bad in ("../outside.usda", "e00001/../../outside.usda", "before-0.usda/x"):

        def relative(data, bad=bad):
            data["undo"][-1]["before"][0]["file"] = bad

        _tamper(stage, relative)
        _one_line_error(run_cli("undo", stage), "refused", repr(bad))


def test_an_entry_folder_outside_is_never_copied(stage: Path, tmp_path: Path) -> None:
    secret = tmp_path / "secret"
    secret.mkdir()
    (secret / "before-0.usda").write_text("#usda 1.0\n")
    (secret / "private.txt").write_text("do not copy\n")

    def point_out(data):
        data["undo"][0]["dir"] = "../secret"

    _tamper(stage, point_out)
    before = _tree(tmp_path)
    for args in (
        ("pose", stage, "l_elbow", "10", "--in-place"),
        ("pose", stage, "l_elbow", "10", "-o", tmp_path / "o.usda"),
        ("undo", stage),
    ):
        _one_line_error(run_cli(*args), "index.json", "undo[0].dir", "'../secret'", "refused")
    assert _tree(tmp_path) == before  # nothing written anywhere, secret not copied


# -- permissions ------------------------------------------------------------------------------
def test_overwritten_files_keep_their_permissions(stage: Path, tmp_path: Path) -> None:
    os.chmod(stage, 0o600)
    assert run_cli("pose", stage, "l_knee", "10", "--in-place").code == 0
    mode = stat.S_IMODE(stage.stat().st_mode)
    assert mode == 0o600
    assert stat.S_IMODE((tmp_path / "h.usda.bak").stat().st_mode) == 0o600
    folder = journal_folder(stage)
    index = json.loads((folder / INDEX).read_text())
    newest = folder / index["undo"][-1]["dir"]
    assert stat.S_IMODE((folder / INDEX).stat().st_mode) == 0o600
    assert {stat.S_IMODE(p.stat().st_mode) for p in newest.iterdir()} == {0o600}
    assert stat.S_IMODE(newest.stat().st_mode) == 0o700
    out = tmp_path / "o.usda"
    assert run_cli("new", out).code == 0
    os.chmod(out, 0o640)
    assert run_cli("new", out, "--template", "human20").code == 0  # over an existing file
    assert stat.S_IMODE(out.stat().st_mode) == 0o640
    assert stat.S_IMODE((tmp_path / "o.usda.bak").stat().st_mode) == 0o640


def test_a_new_file_gets_the_umask_default(tmp_path: Path) -> None:
    old = os.umask(0o027)
    try:
        assert run_cli("new", tmp_path / "n.usda").code == 0
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "n.usda").stat().st_mode) == 0o640
    index = journal_folder(tmp_path / "n.usda") / INDEX
    assert stat.S_IMODE(index.stat().st_mode) == 0o640


def test_new_and_import_onto_an_existing_file_keep_a_backup(tmp_path: Path) -> None:
    out = tmp_path / "o.usda"
    assert run_cli("new", out).code == 0
    first = out.read_bytes()
    assert run_cli("new", out, "--template", "human20", "--name", "Other").code == 0
    assert (tmp_path / "o.usda.bak").read_bytes() == first
    second = out.read_bytes()
    tetra = REPO / "tests" / "data" / "meshes" / "tetra.off"
    assert run_cli("import", tetra, "-o", out).code == 0
    assert (tmp_path / "o.usda.bak").read_bytes() == second


# -- the stage lock ---------------------------------------------------------------------------
def _artbody(*args: str | Path, env: dict[str, str] | None = None) -> subprocess.Popen:
    full = {**os.environ, "PYTHONPATH": str(REPO), **(env or {})}
    cmd = [sys.executable, "-m", "usd_artbody.frontends.cli", *map(str, args)]
    return subprocess.Popen(cmd, env=full, stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def test_a_second_writer_waits_and_no_update_is_lost(stage: Path) -> None:
    poses = {"l_elbow": -25, "r_elbow": -35, "r_knee": 45, "l_toe": 15, "r_toe": 25, "l_knee": 60}
    start = stage.read_bytes()
    names = list(poses)
    for k in range(0, len(names), 2):  # two processes at once, three times
        procs = [_artbody("pose", stage, j, str(poses[j]), "--in-place") for j in names[k : k + 2]]
        for p in procs:
            _out, err = p.communicate(timeout=120)
            assert p.returncode == 0, err.decode()
    info = run_cli("info", stage).out
    for j, v in poses.items():  # every update is in the stage ...
        line = next(x for x in info.splitlines() if f" {j} " in x)
        assert f"rotY={v}[" in line, (j, line)
    history = _history(stage)  # ... and in its history
    assert len(history) == 2 + len(poses), history
    for j in poses:
        assert sum(f"pose {j} " in line for line in history[2:]) == 1, (j, history)
    assert run_cli("undo", stage, "-n", str(len(poses))).code == 0
    assert stage.read_bytes() == start  # the history walks back to the stage before them
    assert not stage_lock.lock_path(stage).exists()  # released and removed


def test_a_held_lock_fails_in_one_line_naming_the_holder(stage: Path) -> None:
    before = stage.read_bytes()
    stage_lock.acquire(stage)
    try:
        p = _artbody("pose", stage, "l_knee", "5", "--in-place", env={"ARTBODY_LOCK_TIMEOUT": "1"})
        _out, err = p.communicate(timeout=120)
    finally:
        stage_lock.release(stage)
    lines = err.decode().strip().splitlines()
    assert p.returncode == 1 and len(lines) == 1, err
    assert f"pid {os.getpid()}" in lines[0] and "h.usda is being edited" in lines[0]
    assert stage.read_bytes() == before


def test_a_session_refuses_to_overwrite_a_stage_changed_behind_it(stage: Path) -> None:
    from usd_artbody.commands.journal_store import EditSession

    first = EditSession.open(stage)
    first.run("pose", {"joint": "l_elbow", "values": [-10.0]})
    second_run = run_cli("pose", stage, "r_elbow", "-10", "--in-place")  # same process: re-entrant
    assert second_run.code == 0
    with pytest.raises(journal_store.CommandError, match="changed on disk since this session"):
        first.save()
    first.close()
    assert any("pose r_elbow" in line for line in _history(stage))


# -- the commit protocol: a failure at every point --------------------------------------------
@pytest.mark.parametrize("point", COMMIT_POINTS)
def test_a_failure_at_each_commit_point_loses_nothing(stage: Path, point: str, monkeypatch) -> None:
    folder = stage.parent
    before_tree, before_history = _tree(folder), _history(stage)

    def fail(p: str) -> None:
        if p == point:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(journal_store, "_commit_point", fail)
    r = run_cli("pose", stage, "l_elbow", "-40", "--in-place")
    monkeypatch.undo()
    late = COMMIT_POINTS.index(point) >= COMMIT_POINTS.index("finish")
    if late:  # the stage is in place; the index follows on the next open
        assert r.code == 0, r
    else:
        _one_line_error(r, "cannot write", "No space left on device")
        assert _tree(folder) == before_tree  # stage, journal, backup: as they were; no temp
    history = _history(stage)
    assert history[: len(before_history)] == before_history
    assert len(history) == len(before_history) + late
    r = run_cli("pose", stage, "r_elbow", "-40", "--in-place")
    assert r.code == 0 and "discarded" not in r.err, r
    assert _history(stage)[: len(history)] == history
    assert len(_history(stage)) == len(history) + 1
    names = {p.name for p in journal_folder(stage).iterdir()}
    index = json.loads((journal_folder(stage) / INDEX).read_text())
    assert names == {INDEX} | {m["dir"] for m in index["undo"] + index["redo"]}
    assert sorted(p.name for p in folder.iterdir()) == sorted(
        ["h.usda", "h.usda.bak", "h.usda.artbody-journal"]
    )


_KILLER = textwrap.dedent(
    """
    import os, sys
    from usd_artbody.commands import journal_store
    from usd_artbody.frontends import cli

    def die(point):
        if point == sys.argv[1]:
            os._exit(9)

    journal_store._commit_point = die
    sys.exit(cli.main(sys.argv[2:]))
    """
)


@pytest.mark.parametrize("point", COMMIT_POINTS)
def test_a_kill_at_each_commit_point_is_recovered(stage: Path, point: str) -> None:
    old_stage, before_history = stage.read_bytes(), _history(stage)
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    args = ["pose", str(stage), "l_elbow", "-40", "--in-place"]
    p = subprocess.run(
        [sys.executable, "-c", _KILLER, point, *args], env=env, capture_output=True, timeout=120
    )
    assert p.returncode == 9, p.stderr.decode()
    late = COMMIT_POINTS.index(point) >= COMMIT_POINTS.index("finish")
    assert (stage.read_bytes() != old_stage) == late
    history = _history(stage)  # a consistent journal: not stale, undo works
    assert history[: len(before_history)] == before_history
    assert len(history) == len(before_history) + late
    assert not (journal_folder(stage) / NEXT).exists()  # rolled forward or back
    r = run_cli("pose", stage, "r_elbow", "-40", "--in-place")
    assert r.code == 0 and "discarded" not in r.err, r
    assert len(_history(stage)) == len(history) + 1
    r = run_cli("undo", stage, "-n", str(len(history) - len(before_history) + 1))
    assert r.code == 0, r
    assert stage.read_bytes() == old_stage  # undo walks back exactly to the stage before
    assert not any(p.name.startswith(".") for p in stage.parent.iterdir())  # no temp left


# -- a full disk, unwritable outputs ----------------------------------------------------------
def _mount(mnt: Path, options: str) -> bool:
    mnt.mkdir()
    r = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(mnt)], capture_output=True
    )
    return r.returncode == 0


@pytest.fixture
def small_disk(tmp_path: Path):
    """A 2 MiB tmpfs (None where this machine refuses to mount one)."""
    mnt = tmp_path / "disk"
    if not _mount(mnt, "size=2m"):
        yield None
        return
    try:
        yield mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)], check=False)


def _fill(disk: Path, leave: int) -> None:
    """Fill *disk* until *leave* bytes are free."""
    (disk / "filler").unlink(missing_ok=True)
    st = os.statvfs(disk)
    with open(disk / "filler", "wb") as f:
        f.write(b"\0" * max(0, st.f_bavail * st.f_frsize - leave))


def _without_filler(folder: Path) -> dict[str, str]:
    return {k: v for k, v in _tree(folder).items() if k != "filler"}


def _check_full_disk_edit(stage: Path, r, before: dict[str, str], history: list[str]) -> bool:
    """One edit onto a (nearly) full disk: done, or one line, exit 1, nothing changed."""
    if r.code == 0:
        assert len(_history(stage)) == len(history) + 1
        return False
    _one_line_error(r, "cannot write", str(stage.parent), "No space left on device")
    assert _without_filler(stage.parent) == before
    assert _history(stage) == history
    return True


def test_a_full_disk_is_one_line_and_leaves_nothing(small_disk, tmp_path: Path, monkeypatch):
    if small_disk is None:  # mounting refused here: ENOSPC injected at every flush instead
        stage = tmp_path / "h.usda"
        assert run_cli("new", stage).code == 0
        _fail_each_flush(stage, monkeypatch)
        return
    disk = small_disk
    stage = disk / "h.usda"
    assert run_cli("new", stage).code == 0
    outcomes = []
    for leave in (0, 4096, 8192, 16384, 20480, 24576, 32768, 40960, 49152, 65536, 98304):
        _fill(disk, leave)
        before, history = _without_filler(disk), _history(stage)
        r = run_cli("pose", stage, "l_knee", str(len(outcomes)), "--in-place")
        outcomes.append(_check_full_disk_edit(stage, r, before, history))
    assert any(outcomes) and not all(outcomes), outcomes  # some refused, some done
    tetra = REPO / "tests" / "data" / "meshes" / "tetra.off"
    _fill(disk, 0)
    before = _without_filler(disk)
    r = run_cli("import", tetra, "-o", disk / "imp.usda")
    _one_line_error(r, "cannot write", "imp.usda", "No space left on device")
    assert _without_filler(disk) == before  # no output, no journal, no temporary file
    (disk / "filler").unlink()
    r = run_cli("pose", stage, "l_elbow", "10", "--in-place")
    assert r.code == 0 and "discarded" not in r.err, r


def test_a_write_error_at_every_flush_leaves_nothing(stage: Path, monkeypatch) -> None:
    """The same guarantee without a small disk: ENOSPC from the k-th ``fsync`` of a save (a
    full disk often shows there first), for every k until a save gets through."""
    _fail_each_flush(stage, monkeypatch)


def _fail_each_flush(stage: Path, monkeypatch) -> None:
    real_fsync = os.fsync
    failed = 0
    for k in range(1, 40):
        calls = [0]

        def fsync(fd: int, k=k, calls=calls) -> None:
            calls[0] += 1
            if calls[0] == k:
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            real_fsync(fd)

        before, history = _tree(stage.parent), _history(stage)
        monkeypatch.setattr(os, "fsync", fsync)
        r = run_cli("pose", stage, "l_knee", str(k), "--in-place")
        monkeypatch.setattr(os, "fsync", real_fsync)
        if not _check_full_disk_edit(stage, r, before, history):
            break
        failed += 1
    assert failed >= 4, failed  # stage, entry files, index, backup each flushed at least once
    assert r.code == 0


def test_an_unwritable_output_is_one_line_naming_it(
    tmp_path: Path, human_stage: Path, monkeypatch
) -> None:
    ro = tmp_path / "ro"
    mounted = _mount(ro, "ro,size=1m")
    if not mounted:  # mounting refused here: EROFS injected for every file made under ro/
        real_open = os.open

        def ro_open(path, flags, *args, **kwargs):
            if str(path).startswith(str(ro)) and flags & (os.O_WRONLY | os.O_RDWR | os.O_CREAT):
                raise OSError(errno.EROFS, os.strerror(errno.EROFS), str(path))
            return real_open(path, flags, *args, **kwargs)

        monkeypatch.setattr(os, "open", ro_open)
    try:
        for args, name in (
            (("new", ro / "n.usda"), "n.usda"),
            (("pose", human_stage, "l_knee", "3", "-o", ro / "p.usda"), "p.usda"),
            (("export-skeleton", human_stage, "-o", ro / "s.json"), "s.json"),
        ):
            r = run_cli(*args)
            _one_line_error(r, "cannot write", str(ro / name), "Read-only file system")
    finally:
        if mounted:
            subprocess.run(["umount", "-l", str(ro)], check=False)
