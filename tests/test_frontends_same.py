"""One sequence of edits through the five front ends gives the same root layer, byte for byte.

Python API (``Editor``), CLI (one ``artbody`` run per edit, undo/redo across runs through the
journal on disk), a script (``artbody run``), the shell (driven through its input stream) and
usdview (the stand-in host, through the ArtBody menu with a prompt function)."""

from __future__ import annotations

import io
import json
import shlex
from pathlib import Path

import pytest

from tests import usdview_standin
from tests.helpers import REPO, run_cli, write_empty_layer
from usd_artbody.commands import Editor, registry

CLIP = REPO / "examples" / "bvh" / "clip.bvh"  # a BVH walk with its joint-name map
NAMES = REPO / "examples" / "bvh" / "names.json"

# The sequence as script lines (the shell and the script read these; the CLI adds the stage).
LINES = [
    "new-body --template human20",
    "add-joint --parent l_wrist --name l_finger --type revolute --axis Y --limits -10:90",
    "rename #2 spine2",
    "set l_finger --limits -20:80 --link-length 0.05",
    "pose #3 15 0 0 --time 4",
    "key l_finger 30 --time 8",
    "pose l_elbow -45",
    "reparent l_finger l_elbow",
    f"motion {CLIP} --map {NAMES} --start 20",
    "ik --effector r_wrist --target 0.45 1.25 0.35 --time 6 --key",
    "delete #12",
    "undo",
    "undo",
    "redo",
]


def _python_api(tmp: Path) -> str:
    from pxr import Usd

    from usd_artbody.stage.authoring import save_layer

    path = write_empty_layer(tmp / "api.usda")
    ed = Editor(Usd.Stage.Open(str(path)))
    ed.run("new-body", template="human20")
    ed.add_joint(parent="l_wrist", name="l_finger", type="revolute", axis="Y", limits=[(-10, 90)])
    ed.run("rename", joint="#2", new_name="spine2")
    ed.run("set", joint="l_finger", limits=[(-20, 80)], link_length=0.05)
    ed.run("pose", joint="#3", values=[15, 0, 0], time=4)
    ed.run("key", joint="l_finger", values=[30], time=8)
    ed.run("pose", joint="l_elbow", values=[-45])
    ed.run("reparent", joint="l_finger", parent="l_elbow")
    ed.run("motion", bvh=str(CLIP), map=str(NAMES), start=20)
    ed.run("ik", effector="r_wrist", target=[0.45, 1.25, 0.35], time=6, key=True)
    ed.run("delete", joint="#12")
    ed.undo()
    ed.undo()
    ed.redo()
    save_layer(ed.stage.GetRootLayer(), path)
    return path.read_text()


def _cli(tmp: Path) -> str:
    path = tmp / "cli.usda"
    r = run_cli("new", path, "--template", "human20")
    assert r.code == 0, r
    for line in LINES[1:]:
        name, *rest = shlex.split(line)
        if name in ("undo", "redo"):
            r = run_cli(name, path)
        else:
            r = run_cli(name, path, *rest, "--in-place", "--no-backup")
        assert r.code == 0, (line, r)
    return path.read_text()


def _script(tmp: Path) -> str:
    src = write_empty_layer(tmp / "script_in.usda")
    script = tmp / "edits.artbody"
    script.write_text("# the sequence\n" + "\n".join(LINES) + "\n")
    out = tmp / "script.usda"
    r = run_cli("run", src, script, "-o", out)
    assert r.code == 0, r
    return out.read_text()


def _shell(tmp: Path) -> str:
    from usd_artbody.frontends.shell import Shell

    path = tmp / "shell.usda"  # does not exist yet: the shell's save creates it
    stdin = io.StringIO("\n".join([*LINES, "save", "quit"]) + "\n")
    out, err = io.StringIO(), io.StringIO()
    assert Shell(path, stdin=stdin, stdout=out, stderr=err).run() == 0, err.getvalue()
    assert err.getvalue() == ""
    return path.read_text()


def _usdview(tmp: Path, host_cls) -> str:
    from usd_artbody.frontends.usdview import prompt

    path = write_empty_layer(tmp / "usdview.usda")
    host = host_cls(path)

    # The stage opens static: usdview's frame stays 0 and cannot move, so times are typed.
    def run(item: tuple[str, str], answers: dict, select=()) -> None:
        host.select(*select)
        prompt.set_prompt(lambda title, fields: answers)
        try:
            host.trigger("ArtBody", *item)
        finally:
            prompt.set_prompt(None)
        last = host.api.status[-1]
        assert not last.startswith(("ArtBody: error", "ArtBody: internal error")), last
        assert "cancelled" not in last, last

    run(("Joints", "New Body..."), {"template": "human20"})
    run(
        ("Joints", "Add Joint..."),
        {"name": "l_finger", "type": "revolute", "axis": "Y", "limits": "-10:90"},
        select=["/Human/pelvis/spine/chest/l_clavicle/l_shoulder/l_elbow/l_wrist"],
    )
    run(("Joints", "Rename Joint..."), {"new_name": "spine2"}, select=["/Human/pelvis/spine"])
    elbow = "/Human/pelvis/spine2/chest/l_clavicle/l_shoulder/l_elbow"
    finger = elbow + "/l_wrist/l_finger"
    run(
        ("Joints", "Set Joint Properties..."),
        {"limits": [(-20, 80)], "link_length": 0.05},
        select=[finger],
    )
    run(("Pose", "Pose Joint..."), {"values": "15 0 0", "time": 4}, ["/Human/pelvis/spine2/chest"])
    run(("Animation", "Set Key..."), {"values": [30], "time": 8}, select=[finger])
    # The keys gave the stage a time range: the time starts as usdview's frame (0), cleared.
    run(("Pose", "Pose Joint..."), {"values": "-45", "time": ""}, select=[elbow])
    run(("Joints", "Reparent Joint..."), {}, select=[finger, elbow])
    run(("Animation", "Apply BVH Motion..."), {"bvh": str(CLIP), "map": str(NAMES), "start": 20})
    run(
        ("Pose", "Solve IK..."),
        {"target": "0.45 1.25 0.35", "key": True, "time": 6},
        select=["/Human/pelvis/spine2/chest/r_clavicle/r_shoulder/r_elbow/r_wrist"],
    )
    run(("Joints", "Delete Joint..."), {"joint": "#12"})
    for item in ("Undo", "Undo", "Redo"):
        host.trigger("ArtBody", item)
    host.trigger("ArtBody", "Save")
    assert host.stage.GetSessionLayer().ExportToString() == "#usda 1.0\n\n"
    return path.read_text()


def test_five_front_ends_give_the_same_root_layer(
    tmp_path: Path, usdview_host, monkeypatch: pytest.MonkeyPatch
) -> None:
    # The clip lives in the user's folder, beside the stages: scripts, the shell and usdview
    # read only inside the stage's and the script's folders (without --allow-outside).
    import shutil
    import sys

    here = sys.modules[__name__]
    clip, names = tmp_path / CLIP.name, tmp_path / NAMES.name
    shutil.copy(CLIP, clip)
    shutil.copy(NAMES, names)
    monkeypatch.setattr(here, "CLIP", clip)
    monkeypatch.setattr(here, "NAMES", names)
    monkeypatch.setattr(
        here,
        "LINES",
        [f"motion {clip} --map {names} --start 20" if "motion" in x else x for x in LINES],
    )
    texts = {
        "python": _python_api(tmp_path),
        "cli": _cli(tmp_path),
        "script": _script(tmp_path),
        "shell": _shell(tmp_path),
        "usdview": _usdview(tmp_path, usdview_host),
    }
    reference = texts["python"]
    assert "l_finger" in reference and "spine2" in reference and "r_wrist" in reference
    assert "artbody:keys:times" in reference  # the clip and the keyed IK reach are there
    for name, text in texts.items():
        assert text == reference, f"{name} differs from the Python API"


@pytest.fixture(scope="module")
def usdview_host():
    return usdview_standin.host()


# -- read-only and export commands: one Result, the same JSON in every front end ---------------
READ_ONLY = [
    ("info", ["--time", "3"]),
    ("fk", ["--time", "3"]),
    ("check", ["--warnings"]),
    ("export-skeleton", ["-o", "{tmp}/s.json"]),
    ("export-bvh", ["-o", "{tmp}/m.bvh"]),
]


def _docs(text: str) -> list:
    """The JSON documents printed one after another in *text* (other lines skipped)."""
    decoder, docs, i = json.JSONDecoder(), [], 0
    while i < len(text):
        if text[i] in "[{":
            doc, i = decoder.raw_decode(text, i)
            docs.append(doc)
        else:
            i = text.find("\n", i) + 1 or len(text)
    return docs


@pytest.mark.parametrize("name,words", READ_ONLY, ids=[n for n, _ in READ_ONLY])
def test_read_only_results_same_json_everywhere(tmp_path: Path, name: str, words: list) -> None:
    from pxr import Usd

    from usd_artbody.frontends.shell import Shell

    stage = tmp_path / "h.usda"
    assert run_cli("new", stage).code == 0
    assert run_cli("key", stage, "l_elbow", "--time", "3", "-30", "--in-place").code == 0
    words = [w.format(tmp=tmp_path) for w in words]
    before = stage.read_text()
    params = registry.parse_words(registry.get(name), words)
    api = Editor(Usd.Stage.Open(str(stage))).run(name, **params).to_json()
    r = run_cli(name, stage, *words, "--json")
    assert r.code == 0, r
    cli = json.loads(r.out)
    script = tmp_path / "read.artbody"
    script.write_text(shlex.join([name, *words, "--json"]) + "\n")
    r = run_cli("run", stage, script)
    assert r.code == 0 and "not changed" in r.out, r
    (from_script,) = _docs(r.out)
    out = io.StringIO()
    line = shlex.join([name, *words, "--json"])
    Shell(stage, stdin=io.StringIO(line + "\nquit\n"), stdout=out, stderr=io.StringIO()).run()
    (from_shell,) = _docs(out.getvalue())
    assert api == cli == from_script == from_shell
    assert stage.read_text() == before  # read-only: the stage is not written
    # One value against an independent reference each.
    if name == "info":
        elbow = next(j for j in api["joints"] if j["name"] == "l_elbow")
        assert len(api["joints"]) == 20 and elbow["dofs"][0]["value"] == pytest.approx(-30)
    elif name == "fk":
        from pxr import UsdGeom

        opened = Usd.Stage.Open(str(stage))  # kept: a prim of a dropped stage is invalid
        cache = UsdGeom.XformCache(3)
        for row in api:
            world = cache.GetLocalToWorldTransform(opened.GetPrimAtPath(row["path"]))
            assert row["origin"] == pytest.approx(list(world.ExtractTranslation()), abs=1e-6)
    elif name == "check":
        assert api == {"errors": 0, "warnings": len(api["issues"]), "issues": api["issues"]}
    elif name == "export-skeleton":
        written = json.loads((tmp_path / "s.json").read_text())
        assert api["joints"] == len(written["joints"]) == 20
    else:
        assert (tmp_path / "m.bvh").read_text().count("JOINT") + 1 == api["joints"] == 20
