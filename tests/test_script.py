"""Edit scripts: line syntax (quoting, comments, joint ids, continuations), canonical lines,
``artbody run`` (one transaction, errors naming the line) and ``--record`` replays."""

from __future__ import annotations

import io
import json
from pathlib import Path

import pytest

from tests.helpers import run_cli
from usd_artbody.commands import all_commands
from usd_artbody.errors import CommandError
from usd_artbody.frontends.script import (
    ScriptError,
    format_command,
    parse_line,
    read_lines,
    strip_comment,
)


@pytest.mark.parametrize(
    ("text", "kept"),
    [
        ("rename #2 spine2", "rename #2 spine2"),
        ("delete #5  # the left clavicle", "delete #5  "),
        ("pose l_elbow -45 #comment", "pose l_elbow -45 "),
        ("# a whole-line comment", ""),
        ("  #2 starts the line: a comment", "  "),
        ("add-joint --name 'a # b'", "add-joint --name 'a # b'"),
        ('add-joint --name "x#1"', 'add-joint --name "x#1"'),
        ("rename a#1 b", "rename a#1 b"),
        ("rename a \\# b", "rename a \\# b"),
    ],
)
def test_comments(text: str, kept: str) -> None:
    assert strip_comment(text) == kept


def test_lines_numbers_continuations_and_quotes() -> None:
    text = "# header\n\nrename #2 'spine 2'\nreparent \\\n   #5 #3   # a comment\nundo 2\n"
    lines = read_lines(text, "s.artbody")
    assert [(x.number, x.words) for x in lines] == [
        (3, ["rename", "#2", "spine 2"]),
        (4, ["reparent", "#5", "#3"]),
        (6, ["undo", "2"]),
    ]
    with pytest.raises(ScriptError, match=r"s.artbody:line 2: No closing quotation"):
        read_lines("rename #2 x\nrename #3 'open\n", "s.artbody")


def test_parse_and_canonical_lines() -> None:
    p = parse_line("pose #3 15 0 0 --time 4")
    assert p.name == "pose" and p.params["values"] == [15, 0, 0] and p.params["time"] == 4
    assert format_command(p.name, p.params) == "pose #3 15 0 0 --time 4"
    p = parse_line("set l_knee --limits -10:90.5 --no-limits")
    assert p.params["limits"] == [(-10.0, 90.5)] and p.params["no_limits"] is True
    assert format_command("set", p.params) == "set l_knee --limits -10:90.5 --no-limits"
    p = parse_line("add-joint --name 'l finger' --type ball --at 0 -1e-3 2.5")
    assert format_command("add-joint", p.params) == "add-joint --name 'l finger' --at 0 -0.001 2.5"
    assert parse_line("undo 3").count == 3 and format_command("redo", count=2) == "redo 2"
    assert parse_line("   # nothing") is None
    with pytest.raises(CommandError, match="unknown command 'frobnicate'"):
        parse_line("frobnicate")
    # Values after options, as on the command line (intermixed).
    p = parse_line("key l_elbow --time 10 -30")
    assert p.params["values"] == [-30] and p.params["time"] == 10
    # A read-only line and --json.
    p = parse_line("fk --time 2 --json")
    assert p.name == "fk" and p.params == {"time": 2} and p.json
    with pytest.raises(CommandError, match="pose: the following arguments are required"):
        parse_line("pose")
    with pytest.raises(CommandError, match="undo: takes an optional step count"):
        parse_line("undo twice")


def test_every_command_reads_back_its_canonical_line() -> None:
    """format_command then parse_line gives the same params, for every registry command."""
    samples = {
        "joint": "#7",
        "name": "n1",
        "str": "s",
        "path": "dir with space/f.usda",
        "float": -2.5,
        "int": 3,
        "floats": [1.0, -0.5],
        "strs": ["eye*", "-x y"],
        "vec3": [0.1, -2.0, 3e-7],
        "limits": [(-10.0, 20.0)],
        "bool": True,
    }
    for cmd in all_commands():
        params = {}
        for p in cmd.params:
            params[p.name] = p.choices[-1] if p.kind == "choice" else samples[p.kind]
        line = format_command(cmd.name, params)
        back = parse_line(line)
        assert back.name == cmd.name
        for p in cmd.params:
            got, want = back.params[p.name], params[p.name]
            assert (list(got) if p.kind in ("floats", "vec3", "limits") else got) == want, (
                cmd.name,
                p.name,
                line,
            )


def _script(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "edits.artbody"
    path.write_text(text)
    return path


def test_run_applies_a_script(human_stage: Path, tmp_path: Path) -> None:
    script = _script(
        tmp_path,
        "rename #2 spine2\npose #3 15 0 0 --time 4\n# keep the knee\nset l_knee --limits 0:120"
        "\ndelete #5\nundo\nredo\nundo\n",
    )
    out = tmp_path / "out.usda"
    r = run_cli("run", human_stage, script, "-o", out)
    assert r.code == 0, r
    assert r.out.splitlines()[0].startswith(f"{script}:line 1: renamed #2")
    assert r.out.splitlines()[-1] == f"{out}: ran 7 line(s) of {script}"
    info = json.loads(run_cli("info", out, "--time", "4", "--json").out)
    names = [j["name"] for j in info["joints"]]
    assert "spine2" in names and "l_clavicle" in names  # the delete was undone at the end
    chest = next(j for j in info["joints"] if j["id"] == 3)
    assert [d["value"] for d in chest["dofs"]] == pytest.approx([15, 0, 0], abs=1e-4)
    knee = next(j for j in info["joints"] if j["name"] == "l_knee")
    assert knee["dofs"][0]["max"] == 120
    # The script's undo reaches past the script into the stage's history: the journal of OUT
    # holds new-body and the script's edits (with the undone delete on the redo side).
    r = run_cli("undo", out, "--list")
    assert r.out.split()[-1] == "#5" and "undone  delete #5" in r.out, r


def test_script_errors_name_the_line_and_write_nothing(human_stage: Path, tmp_path: Path) -> None:
    before = human_stage.read_bytes()
    out = tmp_path / "never.usda"
    cases = [
        ("rename #2 spine2\n\nrename chest head\n", "line 3: rename: a joint named 'head'"),
        ("delete #99\n", "line 1:"),
        ("pose l_elbow\n", "line 1: pose: the following arguments are required: VALUE"),
        ("export-skel x.usda\n", "line 1: export-skel: the following arguments are required: -o"),
        ("frobnicate\n", "line 1: unknown command 'frobnicate'"),
        ("rename #2 'x\n", "line 1: No closing quotation"),
        ("undo 2\n", "line 1: undo: only 1 step(s) to undo"),
        ("redo\n", "line 1: redo: nothing to redo"),
    ]
    human_journal = human_stage.with_name(human_stage.name + ".artbody-journal")
    for text, needle in cases:
        script = _script(tmp_path, text)
        r = run_cli("run", human_stage, script, "-o", out)
        assert r.code == 1, (text, r)
        assert f"{script}:{needle}" in r.err, (text, r.err)
        assert len(r.err.strip().splitlines()) == 1 and "Traceback" not in r.err
        assert not out.exists() and not Path(str(out) + ".artbody-journal").exists()
        assert human_stage.read_bytes() == before
    assert human_journal.is_dir()  # untouched by the failed runs
    assert not list(tmp_path.glob(".never*"))


def test_run_in_place_and_from_stdin(human_stage: Path, tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setattr("sys.stdin", io.StringIO("rename l_knee knee_l\n"))
    r = run_cli("run", human_stage, "-", "--in-place", "--no-backup")
    assert r.code == 0, r
    assert "<stdin>:line 1: renamed" in r.out
    assert "knee_l" in human_stage.read_text()
    r = run_cli("run", human_stage, tmp_path / "missing.artbody", "--in-place")
    assert r.code == 1 and "missing.artbody: cannot read the script" in r.err, r


def test_run_starts_from_a_stage_that_does_not_exist(tmp_path: Path) -> None:
    """As the shell does: a missing STAGE is an empty stage; -o OUT or --in-place writes it, a
    failing script writes nothing, and the journal starts at the script's first line."""
    from tests.helpers import write_mannequin

    geo = write_mannequin(tmp_path)
    script = tmp_path / "s.artbody"
    script.write_text(f"import {geo}\nnew-body --template human20\npose l_elbow -30\n")
    out = tmp_path / "out.usda"
    r = run_cli("run", tmp_path / "none.usda", script, "-o", out)
    assert r.code == 0, r
    assert "on a new stage (" in r.out and "none.usda did not exist" in r.out
    assert not (tmp_path / "none.usda").exists()
    r = run_cli("undo", out, "--list")
    assert r.code == 0, r
    assert [ln.split(None, 2)[2] for ln in r.out.splitlines()] == [
        f"import {geo}",
        "new-body --template human20",
        "pose l_elbow -30",
    ]
    # --in-place creates STAGE itself, and gives the same file as -o.
    fresh = tmp_path / "fresh.usda"
    r = run_cli("run", fresh, script, "--in-place")
    assert r.code == 0, r
    assert fresh.read_text() == out.read_text()
    assert not (tmp_path / "fresh.usda.bak").exists()
    # The first failing line: nothing is written, not even the new stage.
    script.write_text("new-body --template human20\nrename nobody x\n")
    r = run_cli("run", tmp_path / "never.usda", script, "--in-place")
    assert r.code == 1 and "s.artbody:line 2" in r.err, r
    assert not list(tmp_path.glob("never*"))


def test_record_replays_a_cli_session(human_stage: Path, tmp_path: Path) -> None:
    """--record on each CLI run gives a script that rebuilds the same stage with 'run'."""
    rec = tmp_path / "session.artbody"
    stage = tmp_path / "edited.usda"
    steps = [
        ("new", stage, "--template", "quadruped"),
        (
            "add-joint",
            stage,
            "--parent",
            "#2",
            "--name",
            "stub",
            "--type",
            "revolute",
            "--limits",
            "-5:5",
        ),
        ("pose", stage, "#3", "-12.5", "0", "3", "--time", "2"),
        ("set-root", stage, "--translate", "0", "-1", "2", "--scale", "2"),
        ("key", stage, "#3", "--time", "6", "--interpolation", "cubic"),
        ("rename", stage, "stub", "stump"),
        ("undo", stage),
        ("redo", stage),
        ("time-range", stage, "0", "48", "--fps", "30"),
    ]
    for step in steps:
        extra = () if step[0] in ("new", "undo", "redo") else ("--in-place", "--no-backup")
        r = run_cli(*step, *extra, "--record", rec)
        assert r.code == 0, (step, r)
    lines = rec.read_text().splitlines()
    assert lines[0] == "new-body --template quadruped"
    assert lines[2] == "pose #3 -12.5 0 3 --time 2"
    assert lines[6:8] == ["undo", "redo"]
    replay = tmp_path / "replay.usda"  # from a stage that does not exist: an empty one
    r = run_cli(
        "run", tmp_path / "new.usda", rec, "-o", replay, "--record", tmp_path / "again.artbody"
    )
    assert r.code == 0, r
    assert replay.read_text() == stage.read_text()
    assert (tmp_path / "again.artbody").read_text() == rec.read_text()
    r = run_cli("rename", stage, "#3", "x", "--in-place", "--record", tmp_path / "no/such.txt")
    assert r.code == 1 and "folder of the --record script does not exist" in r.err, r


def test_the_guides_script_runs(human_stage: Path, tmp_path: Path) -> None:
    guide = (Path(__file__).resolve().parents[1] / "docs" / "guide.md").read_text()
    block = guide.split("```text\n# edits.artbody\n", 1)[1].split("```", 1)[0]
    script = _script(tmp_path, block)
    r = run_cli("run", human_stage, script, "-o", tmp_path / "edited.usda")
    assert r.code == 0, r
    assert len(read_lines(block)) == 7
    text = (tmp_path / "edited.usda").read_text()
    assert "l_finger" in text and "spine2" in text and "r_wrist" not in text
