"""``artbody shell``: driven through its input stream (stdin not a tty), prompt, completion,
help, time, undo/redo into the journal on disk, history as a script, save."""

from __future__ import annotations

import io
from pathlib import Path

from tests.helpers import run_cli
from usd_artbody.commands.journal_store import journal_folder
from usd_artbody.frontends.shell import Shell


def _shell(path: Path, text: str, **kw) -> tuple[Shell, int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    sh = Shell(path, stdin=io.StringIO(text), stdout=out, stderr=err, **kw)
    code = sh.run()
    return sh, code, out.getvalue(), err.getvalue()


def test_a_session_through_the_input_stream(human_stage: Path) -> None:
    before = human_stage.read_text()
    text = "\n".join(
        [
            "rename #2 spine2",
            "time 4",
            "pose l_elbow -45          # at the current time",
            "pose l_elbow -10 --time 8",
            "undo",
            "bogus",
            "rename chest head",
            "history",
            "save",
        ]
    )
    sh, code, out, err = _shell(human_stage, text + "\n")
    lines = out.splitlines()
    assert lines[0] == "renamed #2 /Human/pelvis/spine -> /Human/pelvis/spine2"
    assert lines[1] == "time 4"
    assert lines[2] == "posed #7 l_elbow: rotY=-45 at time 4"
    assert lines[4] == "undid pose l_elbow -10 --time 8"
    assert lines[5:8] == [
        "   1  rename #2 spine2",
        "   2  pose l_elbow -45 --time 4",
        "   3  pose l_elbow -10 --time 8",
    ]
    assert lines[9] == f"saved {human_stage}"
    assert err.splitlines()[0].startswith("error: unknown command 'bogus'")
    assert "a joint named 'head' already exists" in err.splitlines()[1]
    assert code == 1  # a line failed and stdin was not a terminal
    assert human_stage.read_text() != before and "spine2" in human_stage.read_text()
    assert sh.prompt == ""  # no prompts when not interactive
    assert sh.prompt_text == "human.usda @4> "
    # The journal was saved with the stage: the CLI undoes the shell's last edit.
    r = run_cli("undo", human_stage)
    assert r.code == 0 and "undid pose l_elbow -45 --time 4" in r.out, r


def test_history_replays_as_a_script(human_stage: Path, tmp_path: Path) -> None:
    text = "time 2\nkey l_knee 40\nset l_knee --limits 0:90\nreparent l_toe l_knee\nundo\nredo\n"
    sh, code, _, err = _shell(human_stage, text + "save " + str(tmp_path / "a.usda") + "\n")
    assert code == 0, err
    script = tmp_path / "history.artbody"
    script.write_text("\n".join(sh.lines) + "\n")
    assert sh.lines[0] == "key l_knee 40 --time 2"
    r = run_cli("run", human_stage, script, "-o", tmp_path / "b.usda")
    assert r.code == 0, r
    assert (tmp_path / "a.usda").read_text() == (tmp_path / "b.usda").read_text()


def test_prompt_unsaved_edits_and_quit(human_stage: Path, tmp_path: Path) -> None:
    other = tmp_path / "other.usda"
    text = f"time 3.5\npose l_elbow -20\nquit\ntime default\nsave {other}\nquit\n"
    sh, code, out, err = _shell(human_stage, text, interactive=True)
    assert code == 0
    assert "human.usda @default> " in out
    assert "human.usda @3.5> " in out and "human.usda* @3.5> " in out  # '*': unsaved edits
    assert "unsaved edits: 'save' keeps them" in err  # the first quit asks
    assert f"saved {other}" in out and "other.usda @default> " in out  # save as: new name
    assert other.exists() and journal_folder(other).is_dir()
    assert not sh.session.dirty
    # Not interactive: the end of input leaves, saying the edits are lost.
    _, code, _, err = _shell(human_stage, "pose l_elbow -20\n")
    assert code == 0 and "warning: unsaved edits discarded" in err


def test_completion(human_stage: Path) -> None:
    sh = Shell(human_stage, stdin=io.StringIO(""), stdout=io.StringIO())
    assert sh.completions("re") == ["redo", "rename", "render", "reparent"]
    assert "add-joint" in sh.completions("") and "history" in sh.completions("")
    assert sh.completions("pose l_e") == ["l_elbow"]
    assert sh.completions("pose #2") == ["#2", "#20"]
    chest = "/Human/pelvis/spine/chest"
    assert sh.completions(f"delete {chest}/h") == [f"{chest}/head"]
    assert sh.completions("reparent l_toe l_kn") == ["l_knee"]  # the second positional
    assert sh.completions("pose l_elbow ") == []  # values: nothing to offer
    assert sh.completions("add-joint --ty") == ["--type"]
    assert sh.completions("add-joint --type u") == ["universal"]
    assert sh.completions("add-joint --at 0 1 2 --parent r_wr") == ["r_wrist"]
    assert sh.completions("key l_knee 10 --interpolation ") == ["linear", "held", "cubic"]
    assert sh.completions("help rena") == ["rename"]
    assert sh.completions("bogus x") == []


def test_help_info_and_errors(human_stage: Path) -> None:
    _, code, out, err = _shell(human_stage, "help\nhelp pose\nhelp save\ninfo\ntime x\n")
    assert "Joints" in out and "add-joint" in out and "undo [N]" in out
    assert "usage: pose [--time T] [--strict] JOINT VALUE [VALUE ...]" in out
    assert "save [PATH]: write the stage" in out
    assert "#14 l_knee" in out and "revolute Y" in out
    assert err == "error: time: 'x' is not a time code\n" and code == 1


def test_a_new_stage_and_the_cli_entry(tmp_path: Path, monkeypatch) -> None:
    path = tmp_path / "new.usda"
    monkeypatch.setattr("sys.stdin", io.StringIO("new-body --template quadruped\nsave\n"))
    r = run_cli("shell", path)
    assert r.code == 0, r
    assert "created body /Quadruped" in r.out and f"saved {path}" in r.out
    r = run_cli("info", path)
    assert r.out.startswith("/Quadruped  body, 23 joints")
    # Undo in a later shell reaches back into the journal the first one saved.
    # Undoing it leaves no body: 'save' refuses (an empty stage fails validation), on one
    # line, and writes nothing; the shell exits 1 for the failed line.
    before = path.read_bytes()
    monkeypatch.setattr("sys.stdin", io.StringIO("undo\nsave\n"))
    r = run_cli("shell", path)
    assert r.code == 1 and "undid new-body --template quadruped" in r.out, r
    assert f"{path}: not saved: the stage has no body" in r.err, r
    assert path.read_bytes() == before
