"""The artbody CLI contract: new, info, fk, editing subcommands, errors and exit codes.

Every stage here is written to disk by the CLI and read back."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pxr import Usd, UsdGeom

from tests.helpers import run_cli
from usd_artbody.stage.validation import validate

REPO = Path(__file__).resolve().parents[1]


def test_new_info_json_contract(human_stage: Path) -> None:
    r = run_cli("info", human_stage, "--json")
    assert r.code == 0, r
    info = json.loads(r.out)
    joints = info["joints"]
    assert len(joints) == 20
    first = joints[0]
    assert set(first) >= {"id", "name", "path", "parent", "type", "axis", "dofs"}
    assert first["parent"] is None and first["type"] == "free"
    knee = next(j for j in joints if j["name"] == "l_knee")
    hip = next(j for j in joints if j["name"] == "l_hip")
    assert knee["parent"] == hip["id"]
    assert knee["dofs"] == [{"name": "rotY", "value": 0.0, "min": 0.0, "max": 150.0}]
    assert first["dofs"][0] == {"name": "transX", "value": 0.0, "min": None, "max": None}
    stage = Usd.Stage.Open(str(human_stage))
    assert UsdGeom.GetStageUpAxis(stage) == "Y"
    assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0
    assert stage.GetDefaultPrim().GetName() == "Human"
    assert stage.GetTimeCodesPerSecond() == 24
    assert validate(stage) == []


def test_info_text_tree(human_stage: Path) -> None:
    r = run_cli("info", human_stage)
    assert r.code == 0
    lines = r.out.splitlines()
    assert lines[0].startswith("/Human  body, 20 joints")
    assert any(line.strip().startswith("#14 l_knee") and "revolute Y" in line for line in lines)


def test_edit_chain_and_pose_at_time(human_stage: Path, tmp_path: Path) -> None:
    out = tmp_path / "a.usda"
    r = run_cli(
        "add-joint",
        human_stage,
        "--parent",
        "l_wrist",
        "--name",
        "l_finger",
        "--type",
        "revolute",
        "--axis",
        "Y",
        "--limits",
        "-10:90",
        "-o",
        out,
    )
    assert r.code == 0, r
    assert "added joint #21" in r.out
    r = run_cli("pose", out, "l_finger", "45", "--time", "4", "--in-place")
    assert r.code == 0, r
    assert (tmp_path / "a.usda.bak").exists()
    r = run_cli("pose", out, "#7", "-45", "--in-place", "--no-backup")
    assert r.code == 0, r
    info = json.loads(run_cli("info", out, "--time", "4", "--json").out)
    finger = next(j for j in info["joints"] if j["name"] == "l_finger")
    assert finger["dofs"][0]["value"] == pytest.approx(45, abs=1e-4)
    assert finger["dofs"][0]["min"] == -10 and finger["dofs"][0]["max"] == 90
    elbow = next(j for j in info["joints"] if j["id"] == 7)
    assert elbow["dofs"][0]["value"] == pytest.approx(-45, abs=1e-4)
    for args in (
        ("rename", out, "l_finger", "l_index"),
        ("reparent", out, "l_index", "l_elbow"),
        ("set", out, "l_index", "--link-length", "0.04", "--limits", "-20:80"),
        ("set-root", out, "--translate", "0", "0.1", "0", "--rotate", "0", "90", "0"),
        ("delete", out, "r_toe"),
    ):
        r = run_cli(*args, "--in-place")
        assert r.code == 0, (args, r)
    info = json.loads(run_cli("info", out, "--json").out)
    names = [j["name"] for j in info["joints"]]
    assert "l_index" in names and "r_toe" not in names and len(names) == 20
    assert validate(Usd.Stage.Open(str(out))) == []


def test_fk_json_world_positions(human_stage: Path, tmp_path: Path) -> None:
    out = tmp_path / "p.usda"
    assert run_cli("pose", human_stage, "l_elbow", "-90", "-o", out).code == 0
    rows = json.loads(run_cli("fk", out, "--json").out)
    by = {r["name"]: r for r in rows}
    assert set(by["l_elbow"]) == {"id", "name", "path", "origin", "end"}
    np.testing.assert_allclose(by["l_elbow"]["origin"], [0.45, 1.45, 0], atol=1e-6)
    # The elbow bends the forearm forward (+Z) by 90 degrees: 0.25 m link.
    np.testing.assert_allclose(by["l_elbow"]["end"], [0.45, 1.45, 0.25], atol=1e-6)
    np.testing.assert_allclose(by["l_wrist"]["origin"], [0.45, 1.45, 0.25], atol=1e-6)


def test_add_joint_at_world_position_cli(human_stage: Path, tmp_path: Path) -> None:
    out = tmp_path / "at.usda"
    r = run_cli(
        "add-joint",
        human_stage,
        "--parent",
        "head",
        "--name",
        "nose",
        "--at",
        "0",
        "1.62",
        "0.1",
        "-o",
        out,
    )
    assert r.code == 0, r
    rows = json.loads(run_cli("fk", out, "--json").out)
    nose = next(x for x in rows if x["name"] == "nose")
    np.testing.assert_allclose(nose["origin"], [0, 1.62, 0.1], atol=1e-6)


@pytest.mark.parametrize(
    "args,needle",
    [
        (("delete", "{stage}", "nosuch"), "no joint named 'nosuch'"),
        (("delete", "{stage}", "#99"), "no joint #99"),
        (("set", "{stage}", "l_knee", "--limits", "10:5"), "min 10 > max 5 for rotY"),
        (("reparent", "{stage}", "chest", "l_wrist"), "cycle"),
        (("pose", "{stage}", "l_knee", "200", "--strict"), "outside its limits"),
        (("pose", "{stage}", "l_knee", "1", "2"), "takes 1 value"),
        (("add-joint", "{stage}", "--parent", "chest", "--name", "l_knee"), "already exists"),
        (("add-joint", "{stage}", "--parent", "chest", "--name", "9bad"), "not a valid"),
        (("rename", "{stage}", "chest", "head"), "already exists"),
    ],
)
def test_errors_one_line_no_output(human_stage: Path, tmp_path: Path, args, needle) -> None:
    out = tmp_path / "never.usda"
    before = human_stage.read_bytes()
    argv = [a.format(stage=human_stage) for a in args]
    r = run_cli(*argv, "-o", out)
    assert r.code == 1, r
    assert needle in r.err
    assert str(human_stage) in r.err  # names the file
    assert len(r.err.strip().splitlines()) == 1 and "Traceback" not in r.err
    assert not out.exists()
    assert human_stage.read_bytes() == before
    assert not list(tmp_path.glob(".never*"))  # no temporary left behind


def test_usage_errors_are_one_line_too(human_stage: Path, tmp_path: Path) -> None:
    out = tmp_path / "never.usda"
    for args, needle in (
        (("set", human_stage, "l_elbow", "--type", "banana"), "invalid choice: 'banana'"),
        (("pose", human_stage), "required: JOINT"),
        (("info", human_stage, "--bogus"), "unrecognized arguments: --bogus"),
    ):
        r = run_cli(*args, "-o", out) if args[0] != "info" else run_cli(*args)
        assert r.code == 2 and needle in r.err, r
        assert len(r.err.strip().splitlines()) == 1 and "--help" in r.err, r.err
        assert not out.exists()


def test_unreadable_and_missing_files(tmp_path: Path) -> None:
    bad = tmp_path / "bad.usda"
    bad.write_text('#usda 1.0\ndef Xform "A" {\n')
    for path, needle in ((bad, "USD cannot open it"), (tmp_path / "none.usda", "no such file")):
        r = run_cli("info", path)
        assert r.code == 1 and needle in r.err and str(path) in r.err, r
    skel = tmp_path / "s.json"
    skel.write_text('{"joints": [{"name": "a", "parent": "zz", "position": [0,0,0]}]}')
    r = run_cli("new", tmp_path / "x.usda", "--from", skel)
    assert r.code == 1 and "s.json" in r.err and "joints[0] (a)" in r.err, r
    assert not (tmp_path / "x.usda").exists()
    r = run_cli("info", tmp_path / "x.usda", "--bogus")
    assert r.code == 2


def test_skeleton_file_round_trip(human_stage: Path, tmp_path: Path) -> None:
    skel = tmp_path / "human.json"
    assert run_cli("export-skeleton", human_stage, "-o", skel).code == 0
    copy = tmp_path / "copy.usda"
    assert run_cli("new", copy, "--from", skel).code == 0
    a = json.loads(run_cli("fk", human_stage, "--json").out)
    b = json.loads(run_cli("fk", copy, "--json").out)
    assert [x["name"] for x in a] == [x["name"] for x in b]
    np.testing.assert_allclose([x["end"] for x in a], [x["end"] for x in b], atol=1e-6)
    ia = json.loads(run_cli("info", human_stage, "--json").out)["joints"]
    ib = json.loads(run_cli("info", copy, "--json").out)["joints"]
    assert [(j["type"], j["axis"], j["dofs"]) for j in ia] == [
        (j["type"], j["axis"], j["dofs"]) for j in ib
    ]


def test_quadruped_template(tmp_path: Path) -> None:
    out = tmp_path / "dog.usda"
    assert run_cli("new", out, "--template", "quadruped").code == 0
    info = json.loads(run_cli("info", out, "--json").out)
    assert len(info["joints"]) == 23
    assert validate(Usd.Stage.Open(str(out))) == []
    assert run_cli("check", out).code == 0


def test_help_lists_every_command() -> None:
    r = run_cli("--help")
    assert r.code == 0
    for name in (
        "new",
        "info",
        "fk",
        "add-joint",
        "delete",
        "rename",
        "reparent",
        "set",
        "set-root",
        "pose",
        "check",
    ):
        assert name in r.out
    r = run_cli("add-joint", "--help")
    assert "--at X Y Z" in r.out and "--limits MIN:MAX" in r.out


@pytest.mark.slow
def test_console_script_runs_in_a_subprocess(tmp_path: Path) -> None:
    """The installed entry point (or the module) works as a separate process."""
    out = tmp_path / "s.usda"
    exe = [sys.executable, "-m", "usd_artbody.frontends.cli"]
    env = dict(os.environ)
    env["PYTHONPATH"] = str(Path(__file__).resolve().parents[1])
    r = subprocess.run(
        [*exe, "new", str(out)], capture_output=True, text=True, env=env, timeout=120
    )
    assert r.returncode == 0, r.stderr
    r = subprocess.run(
        [*exe, "delete", str(out), "nosuch", "-o", str(tmp_path / "o.usda")],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert r.returncode == 1 and "Traceback" not in r.stderr


def test_values_before_or_after_options(human_stage: Path, tmp_path: Path) -> None:
    out = tmp_path / "k.usda"
    r = run_cli("key", human_stage, "l_elbow", "--time", "10", "-30", "-o", out)
    assert r.code == 0, r
    r2 = run_cli("key", human_stage, "l_elbow", "-30", "--time", "10", "-o", tmp_path / "k2.usda")
    assert r2.code == 0, r2
    for path in (out, tmp_path / "k2.usda"):
        info = json.loads(run_cli("info", path, "--time", "10", "--json").out)
        elbow = next(j for j in info["joints"] if j["name"] == "l_elbow")
        assert elbow["dofs"][0]["value"] == pytest.approx(-30)


def _read_only_dir(path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A folder nobody may write in. Root writes anyway: then the temporary file the writer
    makes there fails as the system would fail it (EACCES naming the hidden temp file)."""
    import errno
    import tempfile

    path.mkdir()
    path.chmod(0o555)
    if os.access(path, os.W_OK):
        real = tempfile.mkstemp

        def refuse(*args, dir=None, prefix="", suffix="", **kw):
            if dir is not None and Path(dir).resolve() == path.resolve():
                name = str(Path(dir) / f"{prefix}x1y2z3{suffix}")
                raise PermissionError(errno.EACCES, "Permission denied", name)
            return real(*args, dir=dir, prefix=prefix, suffix=suffix, **kw)

        monkeypatch.setattr(tempfile, "mkstemp", refuse)
        real_open = os.open

        def refuse_open(file, flags, *args, **kw):
            inside = Path(os.fsdecode(file)).resolve().parent == path.resolve()
            if inside and flags & os.O_CREAT:
                raise PermissionError(errno.EACCES, "Permission denied", os.fsdecode(file))
            return real_open(file, flags, *args, **kw)

        monkeypatch.setattr(os, "open", refuse_open)
    return path


@pytest.mark.parametrize(
    "args",
    [
        ("export-bvh", "{stage}", "-o", "{out}"),
        ("pose", "{stage}", "l_elbow", "-20", "-o", "{out}"),
    ],
    ids=["export", "edit"],
)
def test_unwritable_output_is_one_line_naming_it(
    human_stage: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, args: tuple
) -> None:
    folder = _read_only_dir(tmp_path / "ro", monkeypatch)
    out = folder / ("m.bvh" if args[0] == "export-bvh" else "p.usda")
    try:
        r = run_cli(*(a.format(stage=human_stage, out=out) for a in args))
    finally:
        folder.chmod(0o755)
    assert r.code == 1 and r.out == "", r
    assert r.err.count("\n") == 1 and f"cannot write {out}: Permission denied" in r.err, r
    assert ".tmp" not in r.err and "internal error" not in r.err
    assert list(folder.iterdir()) == []


def test_python_warnings_are_one_line(tmp_path: Path) -> None:
    # --from-file is the old spelling of --from: it still works, with one warning line.
    r = run_cli("new", tmp_path / "a.usda", "--from-file", REPO / "examples" / "arm.json")
    assert r.code == 0, r
    assert r.err == "artbody: warning: --from-file is deprecated: use --from\n", r
    r = run_cli("new", tmp_path / "b.usda", "--from", REPO / "examples" / "arm.json")
    assert r.code == 0 and r.err == "", r
    assert (tmp_path / "a.usda").read_text() == (tmp_path / "b.usda").read_text()


def test_messages_name_flags_not_keywords(tmp_path: Path) -> None:
    (tmp_path / "sub").mkdir()
    (tmp_path / "outside.iv").write_text("#Inventor V2.1 ascii\n\nCube { }\n")
    model = tmp_path / "sub" / "model.iv"
    model.write_text('#Inventor V2.1 ascii\n\nSeparator { File { name "../outside.iv" } }\n')
    r = run_cli("import", model, "-o", tmp_path / "m.usda")
    assert r.code == 1 and r.err.count("\n") == 1, r
    assert "--allow-outside" in r.err and "allow_outside" not in r.err, r
    r = run_cli("import", model, "-o", tmp_path / "m.usda", "--allow-outside")
    assert r.code == 0, r


def _hold_lock(stage: Path) -> subprocess.Popen:
    """Another process holding *stage*'s lock until its stdin closes."""
    code = (
        "import sys; from usd_artbody.stage import stage_lock; "
        f"stage_lock.acquire({str(stage)!r}); print('held', flush=True); sys.stdin.read()"
    )
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    p = subprocess.Popen(
        [sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=env
    )
    assert p.stdout is not None and p.stdout.readline().strip() == b"held"
    return p


def test_lock_timeout_option(human_stage: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """--lock-timeout SECONDS is how long an edit waits for another process's lock; it wins
    over ARTBODY_LOCK_TIMEOUT and leaves it as it was."""
    import time

    monkeypatch.setenv("ARTBODY_LOCK_TIMEOUT", "60")
    before = human_stage.read_bytes()
    holder = _hold_lock(human_stage)
    try:
        t0 = time.perf_counter()
        r = run_cli("--lock-timeout", "0.4", "pose", human_stage, "l_knee", "5", "--in-place")
        waited = time.perf_counter() - t0
    finally:
        holder.communicate(b"", timeout=30)
    assert r.code == 1 and r.err.count("\n") == 1 and "being edited" in r.err, r
    assert 0.4 <= waited < 20, waited
    assert human_stage.read_bytes() == before
    assert os.environ["ARTBODY_LOCK_TIMEOUT"] == "60"
    # Released: the same edit goes through.
    assert (
        run_cli("--lock-timeout", "0", "pose", human_stage, "l_knee", "5", "--in-place").code == 0
    )
    r = run_cli("--lock-timeout", "soon", "info", human_stage)
    assert r.code == 2 and r.err.count("\n") == 1 and "soon" in r.err, r


def test_warnings_after_a_save_are_one_line_each(
    human_stage: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A journal that could not be completed after the stage was written: the save succeeds
    and the CLI prints the session's warning as one 'artbody: warning:' line."""
    from usd_artbody.commands import journal_store

    def fail(self) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(journal_store.PreparedJournal, "finish", fail)
    out = tmp_path / "posed.usda"
    r = run_cli("pose", human_stage, "l_knee", "5", "-o", out)
    assert r.code == 0 and out.is_file(), r
    lines = r.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("artbody: warning: "), r
    assert "No space left" in lines[0] and "next edit" in lines[0]
