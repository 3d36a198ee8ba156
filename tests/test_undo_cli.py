"""Undo across separate CLI runs: the journal beside the stage, its invalidation, -o OUT.

Every stage is written and read back by the CLI on disk; undo through the disk journal must
give the same bytes as undo in one process."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from pxr import Sdf, Usd

from tests.helpers import DATA, run_cli
from usd_artbody.commands import Editor
from usd_artbody.commands.journal_store import INDEX, journal_folder
from usd_artbody.frontends.script import parse_line

EDITS = [
    "add-joint --parent l_wrist --name l_finger --type revolute --axis Y --limits -10:90",
    "time-range 0 48 --fps 30",
    "key l_finger 30 --time 8",
    "pose #3 15 -5 0",
    "set-root --translate 0 1 2 --rotate 0 90 0",
    f"import {DATA / 'meshes' / 'tetra.off'}",
    "rename l_finger finger",
    "reparent finger #7",
    "set finger --type ball",
    "delete #12",
]


def _cli_edit(stage: Path, line: str) -> None:
    name, *rest = line.split()
    if name == "import":  # 'artbody import' makes a new stage: into this one, run a script
        script = stage.with_name("one.artbody")
        script.write_text(line + "\n")
        # The mesh is in the project's tests/data, outside the stage's folder: the user's own
        # command line lets the script read it.
        r = run_cli("run", stage, script, "--in-place", "--no-backup", "--allow-outside")
    else:
        r = run_cli(name, stage, *rest, "--in-place", "--no-backup")
    assert r.code == 0, (line, r)


def test_undo_redo_across_runs_equals_undo_in_one_process(human_stage: Path) -> None:
    # In one process: the texts after each edit.
    layer = Sdf.Layer.CreateAnonymous(".usda")
    layer.ImportFromString(human_stage.read_text())
    ed = Editor(Usd.Stage.Open(layer))
    texts = [layer.ExportToString()]
    for line in EDITS:
        p = parse_line(line)
        ed.run(p.name, **p.params)
        texts.append(layer.ExportToString())
    # Across runs: each edit one CLI run, then undo to the start and redo to the end.
    for line in EDITS:
        _cli_edit(human_stage, line)
    assert human_stage.read_text() == texts[-1]
    for k in range(len(EDITS), 0, -1):
        r = run_cli("undo", human_stage)
        assert r.code == 0, r
        assert human_stage.read_text() == texts[k - 1], f"undo back to step {k - 1}"
    # The first entry, new-body from 'artbody new', is not undone into the file: the stage
    # would have no body, and an empty stage fails validation. Nothing is written.
    before = human_stage.read_bytes()
    r = run_cli("undo", human_stage)
    assert r.code == 1 and "not saved: the stage has no body" in r.err, r
    assert len(r.err.strip().splitlines()) == 1 and not r.out, r
    assert human_stage.read_bytes() == before == texts[0].encode()
    r = run_cli("redo", human_stage, "-n", str(len(EDITS)))
    assert r.code == 0 and f"({len(EDITS) + 1} to undo, 0 to redo)" in r.out, r
    assert human_stage.read_text() == texts[-1]
    r = run_cli("redo", human_stage)
    assert r.code == 1 and "nothing to redo" in r.err, r


def test_output_takes_the_journal_and_the_source_keeps_its_own(
    human_stage: Path, tmp_path: Path
) -> None:
    a, b, c = human_stage, tmp_path / "b.usda", tmp_path / "c.usda"
    a_index = (journal_folder(a) / INDEX).read_bytes()
    assert run_cli("pose", a, "l_elbow", "-45", "-o", b).code == 0
    assert (journal_folder(a) / INDEX).read_bytes() == a_index  # the source's is untouched
    r = run_cli("undo", b, "--list")
    assert r.out.split("\n")[:2] == [
        "   1  done    new-body",
        "   2  done    pose l_elbow -45",
    ], r
    r = run_cli("undo", b, "-o", c)
    assert r.code == 0 and "undid pose l_elbow -45 (1 to undo, 1 to redo)" in r.out, r
    assert c.read_text() == a.read_text()
    assert run_cli("redo", c).code == 0
    assert c.read_text() == b.read_text()
    index = json.loads((journal_folder(c) / INDEX).read_text())
    assert [e["line"] for e in index["undo"]] == ["new-body", "pose l_elbow -45"]
    assert index["stage"] == "c.usda"


def test_a_new_edit_drops_the_redo_side(human_stage: Path) -> None:
    folder = journal_folder(human_stage)
    for line in ("rename l_knee knee_l", "rename r_knee knee_r"):
        _cli_edit(human_stage, line)
    assert run_cli("undo", human_stage, "-n", "2").code == 0
    assert len(list(folder.glob("e*"))) == 3
    _cli_edit(human_stage, "pose l_elbow -10")
    index = json.loads((folder / INDEX).read_text())
    assert [e["line"] for e in index["undo"]] == ["new-body", "pose l_elbow -10"]
    assert index["redo"] == []
    assert sorted(p.name for p in folder.glob("e*")) == sorted(e["dir"] for e in index["undo"])


def test_a_stage_changed_behind_the_journal(human_stage: Path) -> None:
    _cli_edit(human_stage, "rename l_knee knee_l")
    human_stage.write_text(human_stage.read_text().replace("knee_l", "knee_x"))
    index = (journal_folder(human_stage) / INDEX).read_bytes()
    r = run_cli("undo", human_stage)
    assert r.code == 1, r
    assert f"{human_stage.name} changed since its undo journal was written" in r.err
    assert "make an edit (which starts a new journal)" in r.err
    assert len(r.err.strip().splitlines()) == 1
    assert "knee_x" in human_stage.read_text()
    assert (journal_folder(human_stage) / INDEX).read_bytes() == index  # refused: kept as is
    # An edit discards it, says so, and starts again from the stage as it is.
    r = run_cli("rename", human_stage, "knee_x", "knee_y", "--in-place", "--no-backup")
    assert r.code == 0 and "warning:" in r.err and "discarded" in r.err, r
    r = run_cli("undo", human_stage)
    assert r.code == 0 and "knee_x" in human_stage.read_text(), r
    assert run_cli("undo", human_stage).code == 1  # nothing before the discarded journal


def test_unreadable_journal_and_no_journal(human_stage: Path, tmp_path: Path) -> None:
    index = journal_folder(human_stage) / INDEX
    index.write_text("{not json")
    r = run_cli("undo", human_stage)
    assert r.code == 1 and "unreadable undo journal" in r.err, r
    r = run_cli("rename", human_stage, "l_knee", "k", "--in-place", "--no-journal")
    assert r.code == 0 and r.err == "", r
    assert not journal_folder(human_stage).exists()  # a stale journal is removed
    r = run_cli("undo", human_stage)
    assert r.code == 1 and "no undo journal beside it" in r.err, r
    out = tmp_path / "o.usda"
    assert run_cli("new", out, "--no-journal").code == 0
    assert not journal_folder(out).exists()


def test_failed_edits_leave_the_journal_alone(human_stage: Path, tmp_path: Path) -> None:
    folder = journal_folder(human_stage)
    before = {p.relative_to(folder): p.read_bytes() for p in folder.rglob("*") if p.is_file()}
    r = run_cli("rename", human_stage, "chest", "head", "--in-place")
    assert r.code == 1
    r = run_cli("delete", human_stage, "nosuch", "-o", tmp_path / "x.usda")
    assert r.code == 1 and not journal_folder(tmp_path / "x.usda").exists()
    after = {p.relative_to(folder): p.read_bytes() for p in folder.rglob("*") if p.is_file()}
    assert after == before
    r = run_cli("undo", human_stage, "-n", "5")
    assert r.code == 1 and "only 1 step(s) to undo" in r.err, r
    r = run_cli("undo", human_stage, "-n", "0")
    assert r.code == 1 and "--steps must be >= 1" in r.err, r


@pytest.mark.parametrize("ext", [".usdc", ".usda"])
def test_in_place_with_backup_and_binary_stages(tmp_path: Path, ext: str) -> None:
    stage = tmp_path / f"s{ext}"
    assert run_cli("new", stage).code == 0
    before = stage.read_bytes()
    r = run_cli("pose", stage, "l_elbow", "-30", "--in-place")
    assert r.code == 0, r
    assert Path(str(stage) + ".bak").read_bytes() == before
    r = run_cli("undo", stage)
    assert r.code == 0, r
    copy = tmp_path / f"before{ext}"
    copy.write_bytes(before)
    text = Sdf.Layer.OpenAsAnonymous(str(stage)).ExportToString()
    assert text == Sdf.Layer.OpenAsAnonymous(str(copy)).ExportToString()
