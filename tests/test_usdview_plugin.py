"""The usdview plugin in a stand-in of usdview's plugin host (tests/usdview_standin/).

The plugin is registered from the folders ``artbody usdview-plugin-path`` prints, found through
``Plug.Registry`` and loaded as usdview does; every ArtBody menu item runs on a real stage on
disk. usdview's edit target is the session layer: the plugin edits the root layer and saves it.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from pxr import Plug, Sdf, Tf, Usd

from tests import usdview_standin
from tests.helpers import DATA, REPO, run_cli, write_empty_layer, write_facesets
from usd_artbody.commands import all_commands, registry
from usd_artbody.commands.journal_store import journal_folder
from usd_artbody.model.body import Body

HUMAN_MAP = {"Hips": "pelvis", "Chest": "chest", "Head": "head", "LeftUpArm": "l_shoulder"}
ARM = "/Human/pelvis/spine/chest/l_clavicle/l_shoulder"


@pytest.fixture(scope="module")
def host_cls():
    return usdview_standin.host()


@pytest.fixture
def answer():
    """``answer(dict)`` makes the plugin's prompt return that dict; reset after the test."""
    from usd_artbody.frontends.usdview import prompt

    seen: list[tuple[str, list]] = []

    def set_answers(values: dict | None) -> list[tuple[str, list]]:
        def fn(title, fields):
            seen.append((title, fields))
            return values

        prompt.set_prompt(fn)
        return seen

    yield set_answers
    prompt.set_prompt(None)


def test_plugin_info_and_loading_through_plug(host_cls, tmp_path: Path) -> None:
    folder = REPO / "usd_artbody" / "frontends" / "usdview"
    info = json.loads((folder / "plugInfo.json").read_text())
    (plugin,) = info["Plugins"]
    assert plugin["Type"] == "python" and plugin["Name"] == "usd_artbody.frontends.usdview"
    (type_name,) = plugin["Info"]["Types"]
    assert plugin["Info"]["Types"][type_name]["bases"] == ["pxr.Usdviewq.plugin.PluginContainer"]
    base = Tf.Type.FindByName("pxr.Usdviewq.plugin.PluginContainer")
    derived = Plug.Registry.GetAllDerivedTypes(base)
    assert Tf.Type.FindByName(type_name) in derived
    plug = Plug.Registry().GetPluginForType(Tf.Type.FindByName(type_name))
    assert plug.name == "usd_artbody.frontends.usdview" and plug.isPythonModule
    host = host_cls(write_empty_layer(tmp_path / "s.usda"))
    assert plug.isLoaded
    cls = Tf.Type.FindByName(type_name).pythonClass
    assert cls.__name__ == "ArtBodyPluginContainer" and type_name.endswith(cls.__name__)
    # The menus: ArtBody beside usdview's own, with its submenus, Undo, Redo, Save.
    assert host.items() == ["File >", "Edit >", "Window >", "ArtBody >"]
    assert host.items("ArtBody") == [
        "Joints >",
        "Pose >",
        "Animation >",
        "Binding >",
        "Inspect >",
        "Export >",
        "---",
        "Undo",
        "Redo",
        "---",
        "Save",
        "Save As...",
    ]
    inspect = ["Joint Tree...", "World Positions...", "Validate..."]
    assert host.items("ArtBody", "Inspect") == inspect
    assert host.items("ArtBody", "Export") == [
        "UsdSkel...",
        "Meshes...",
        "Skeleton JSON...",
        "BVH...",
        "Picture...",
        "glTF...",
        "Physics...",
    ]
    for cmd in all_commands():  # one command plugin per registry command
        plugin = host.registry.getCommandPlugin(f"ArtBody.{cmd.name}")
        assert plugin is not None and plugin.description == cmd.help
    for name in ("undo", "redo", "save", "save-as", "export-skel", "export-skeleton"):
        assert host.registry.getCommandPlugin(f"ArtBody.{name}") is not None


def test_a_second_registration_is_a_duplicate(host_cls, tmp_path: Path) -> None:
    from pxr.Usdviewq.plugin import DuplicateCommandPlugin, PluginRegistry

    host = host_cls(write_empty_layer(tmp_path / "s.usda"))
    cls = Tf.Type.FindByName("usd_artbody.frontends.usdview.ArtBodyPluginContainer").pythonClass
    reg = PluginRegistry(host.api)
    cls().registerPlugins(reg, host.api)
    with pytest.raises(DuplicateCommandPlugin):
        cls().registerPlugins(reg, host.api)
    # usdview's deferredImport: the module is imported at the first call, a missing one then.
    actions = cls().deferredImport("usd_artbody.frontends.usdview.actions")
    assert actions.display_name(registry.get("ik")) == "Solve IK..."
    with pytest.raises(ImportError, match="Failed deferred import"):
        cls().deferredImport("usd_artbody.no_such_module").anything()


def _geometry(path: Path) -> Path:
    from usd_artbody.templates.sample_data import procedural_human

    fs = procedural_human(around=8, along=4, merge={"l_arm": ["l_upper_arm", "l_forearm"]})
    return write_facesets(path, fs)


def test_every_menu_item_on_a_stage_on_disk(host_cls, answer, tmp_path: Path) -> None:
    stage_file = write_empty_layer(tmp_path / "edit.usda")
    host = host_cls(stage_file)
    api = host.api
    done: set[tuple[str, ...]] = set()
    names = tmp_path / "names.json"
    names.write_text(json.dumps(HUMAN_MAP))
    geometry = _geometry(tmp_path / "mannequin.usda")

    def run(path: tuple[str, ...], values: dict, select=(), frame=None, expect="") -> str:
        if select:
            host.select(*select)
        if frame is not None:
            host.set_frame(frame)
        answer(values)
        host.trigger("ArtBody", *path)
        done.add(("ArtBody", *path))
        status = api.status[-1]
        assert not status.startswith("ArtBody: error") and expect in status, (path, status)
        return status

    joints = ("Joints",)
    run((*joints, "New Body..."), {"template": "human20"}, expect="created body /Human")
    run(
        (*joints, "Add Joint..."),
        {"name": "l_finger", "type": "revolute", "axis": "Y", "limits": "-10:90"},
        select=[f"{ARM}/l_elbow/l_wrist"],
        expect="added joint #21",
    )
    # The new joint alone is selected (setPrim: clearing then adding would leave '/' first).
    assert [str(p) for p in api.selectedPaths] == [f"{ARM}/l_elbow/l_wrist/l_finger"]
    assert api.prim.GetName() == "l_finger"
    run((*joints, "Rename Joint..."), {"new_name": "finger"}, expect="renamed #21")
    run((*joints, "Set Joint Properties..."), {"link_length": "0.05"}, expect="link length")
    run((*joints, "Set Root Transform..."), {"translate": "0 1 0"}, expect="root transform")
    run(
        (*joints, "Reparent Joint..."),
        {},
        select=[f"{ARM}/l_elbow/l_wrist/finger", f"{ARM}/l_elbow"],
        expect="moved #21",
    )
    run(
        (*joints, "Move Joint..."),
        {"offset": "0.02 0 0"},
        select=[f"{ARM}/l_elbow/finger"],
        expect="in its parent's frame",
    )
    # A static stage: usdview's frame is 0, the time field empty; a typed time keys.
    run(("Pose", "Pose Joint..."), {"values": -45, "time": 4}, [f"{ARM}/l_elbow"], expect="time 4")
    run(
        ("Pose", "Solve IK..."),
        {"target": [0.3, 2.3, 0.3], "root": f"{ARM}"},
        select=[f"{ARM}/l_elbow/l_wrist"],
        expect="ik l_wrist",
    )
    knee = "/Human/pelvis/l_hip/l_knee"
    run(("Animation", "Set Key..."), {"values": "40", "time": 8}, [knee], expect="at 8")
    run(("Animation", "Remove Key..."), {"time": 8}, [knee], expect="removed the key")
    run(("Animation", "Time Range..."), {"start": 0, "end": 48, "fps": 30}, expect="0..48")
    # Files the menu reads are the user's, beside the stage: usdview's commands read only in
    # the stage's folder.
    bvh, tetra = tmp_path / "clip.bvh", tmp_path / "tetra.off"
    shutil.copy(DATA / "bvh" / "bvhio_example.bvh", bvh)
    shutil.copy(DATA / "meshes" / "tetra.off", tetra)
    run(
        ("Animation", "Apply BVH Motion..."),
        {"bvh": str(bvh), "map": str(names)},
        expect="frame(s)",
    )
    run(("Binding", "Import Geometry..."), {"geometry": str(tetra)}, expect="imported 1 facesets")
    report = tmp_path / "report.json"
    run(
        ("Binding", "Binding Report..."),
        {"geometry": str(geometry), "report": str(report)},
        expect="",
    )
    assert json.loads(report.read_text())
    run(("Binding", "Bind Geometry..."), {"geometry": str(geometry)}, expect="bound ")
    run(
        (*joints, "Delete Joint..."),
        {},
        select=["/Human/pelvis/spine/chest/r_clavicle/r_shoulder/r_elbow/r_wrist"],
        expect="deleted",
    )
    # usdview drops the deleted joint on the resync: nothing selected is the pseudo-root.
    assert [str(p) for p in api.selectedPaths] == ["/"] and api.prim.IsPseudoRoot()
    # Nothing reached the session layer or the file yet.
    assert host.stage.GetSessionLayer().ExportToString() == "#usda 1.0\n\n"
    assert Sdf.Layer.OpenAsAnonymous(str(stage_file)).ExportToString() == "#usda 1.0\n\n"
    # Exports of the live stage (unsaved edits included).
    for item, name in (("UsdSkel...", "skel.usda"), ("Skeleton JSON...", "s.json")):
        run(("Export", item), {"output": str(tmp_path / name)}, expect="exported")
    run(("Export", "BVH..."), {"output": str(tmp_path / "m.bvh")}, expect="frame(s)")
    assert Usd.Stage.Open(str(tmp_path / "skel.usda")).GetPrimAtPath("/Human/Skel")
    assert len(json.loads((tmp_path / "s.json").read_text())["joints"]) == 20
    assert (tmp_path / "m.bvh").read_text().startswith("HIERARCHY")
    glb = tmp_path / "m.glb"
    run(("Export", "Meshes..."), {"output": str(glb)}, expect="triangles")
    run(("Export", "glTF..."), {"output": str(tmp_path / "rig.glb")}, expect="exported")
    assert (tmp_path / "rig.glb").read_bytes()[:4] == b"glTF"
    import trimesh

    assert len(trimesh.load(str(glb), force="scene").geometry) > 0
    run(("Export", "Picture..."), {"output": str(tmp_path / "p.png")}, expect="rendered")
    assert (tmp_path / "p.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    run(("Export", "Physics..."), {"output": str(tmp_path / "ph.usda")}, expect="rigid bodies")
    assert Usd.Stage.Open(str(tmp_path / "ph.usda")).GetPrimAtPath("/Human")
    # The read-only commands: results in the status bar, the stage and its journal untouched.
    before = host.stage.GetRootLayer().ExportToString()
    run(("Inspect", "Joint Tree..."), {}, expect="/Human  body, 20 joints")
    run(("Inspect", "World Positions..."), {}, expect="#1    pelvis")
    run(("Inspect", "Validate..."), {}, expect="error(s)")
    assert host.stage.GetRootLayer().ExportToString() == before
    # Undo, Redo, Save, Save As.
    text = host.stage.GetRootLayer().ExportToString()
    run(("Undo",), {}, expect="undid delete")
    assert host.stage.GetPrimAtPath("/Human/pelvis/spine/chest/r_clavicle/r_shoulder/r_elbow")
    run(("Redo",), {}, expect="redid delete")
    assert host.stage.GetRootLayer().ExportToString() == text
    run(("Save",), {}, expect=f"saved {stage_file}")
    assert stage_file.read_text() == text
    copy = tmp_path / "copy.usda"
    run(("Save As...",), {"output": str(copy)}, expect=f"saved {copy}")
    assert copy.read_text() == text and journal_folder(copy).is_dir()
    # Import Rig needs an empty stage: a second usdview on one, the rig beside it.
    shutil.copy(DATA / "gltf" / "CesiumMan.glb", tmp_path / "CesiumMan.glb")
    other = host_cls(write_empty_layer(tmp_path / "rig.usda"))
    answer({"rig": str(tmp_path / "CesiumMan.glb")})
    other.trigger("ArtBody", "Binding", "Import Rig (glTF)...")
    assert "CesiumMan" in other.api.status[-1], other.api.status[-1]
    assert other.api.stage.GetPrimAtPath("/CesiumMan")
    done.add(("ArtBody", "Binding", "Import Rig (glTF)..."))
    # Every item of the ArtBody menu ran.
    assert {path for path, _ in host.actions("ArtBody")} == done
    # The saved journal serves the CLI: undo the usdview session's last edit.
    r = run_cli("undo", stage_file)
    assert r.code == 0 and "undid delete #" in r.out, r


def test_defaults_from_selection_and_frame(host_cls, answer, human_stage: Path) -> None:
    def form(host, item: tuple[str, str], *select: str, frame=None) -> dict:
        """The fields the item's prompt gets (the prompt cancels)."""
        host.select(*select)
        if frame is not None:
            host.set_frame(frame)
        seen = answer(None)
        host.trigger("ArtBody", *item)
        assert host.api.status[-1].endswith("cancelled")
        return {f.name: f for f in seen[-1][1]}

    # A static stage: usdview shows frame 0 (never the default time code).
    host = host_cls(human_stage)
    assert host.api.frame == Usd.TimeCode(0.0) and not host.api.frame.IsDefault()
    with pytest.raises(AssertionError, match="static stage"):
        host.set_frame(12)  # usdview's frame slider is disabled
    fields = form(host, ("Pose", "Pose Joint..."), f"{ARM}/l_elbow")
    assert fields["joint"].default == "#7" and fields["time"].default == ""  # OK: default pose
    assert fields["values"].default == "" and fields["strict"].default == ""
    assert fields["joint"].required and fields["joint"].kind == "joint"
    assert form(host, ("Pose", "Solve IK..."), f"{ARM}/l_elbow")["time"].default == ""
    fields = form(host, ("Animation", "Set Key..."), f"{ARM}/l_elbow")
    assert fields["time"].default == "0"  # a key needs a time: usdview's frame
    fields = form(host, ("Joints", "Add Joint..."), f"{ARM}/l_elbow")
    assert fields["parent"].default == "#7" and fields["type"].default == "ball"
    assert fields["link_length"].default == "0" and fields["axis"].choices == ("X", "Y", "Z")
    # Two joints, in selection order: the first clicked is usdview's focus prim (the joint),
    # the ctrl-clicked one the new parent.
    fields = form(host, ("Joints", "Reparent Joint..."), f"{ARM}/l_elbow", "/Human/pelvis")
    assert str(host.api.prim.GetPath()) == f"{ARM}/l_elbow"
    assert (fields["joint"].default, fields["parent"].default) == ("#7", "#1")
    fields = form(host, ("Joints", "Delete Joint..."), "/Human/pelvis", f"{ARM}/l_elbow")
    assert fields["joint"].default == "#1"  # one joint: the focus prim, the first selected
    fields = form(host, ("Joints", "Delete Joint..."), "/Human", f"{ARM}/l_elbow")
    assert fields["joint"].default == "#7"  # the focus prim is no joint: the first joint
    fields = form(host, ("Joints", "Delete Joint..."))  # nothing selected: '/', no joint
    assert [str(p) for p in host.api.selectedPaths] == ["/"]
    assert fields["joint"].default == ""
    # What the prompt leaves out keeps its default: the pose goes to the default time.
    host.select(f"{ARM}/l_elbow")
    seen = answer({"values": "-30"})
    host.trigger("ArtBody", "Pose", "Pose Joint...")
    assert seen[0][0] == "ArtBody: Pose Joint"
    assert host.api.status[-1] == "ArtBody: posed #7 l_elbow: rotY=-30"
    orient = host.stage.GetPrimAtPath(f"{ARM}/l_elbow").GetAttribute("xformOp:orient")
    assert orient.GetNumTimeSamples() == 0  # no key on a static asset
    # A stage with a time range: usdview starts at its first frame; the frame is the time.
    assert run_cli("time-range", human_stage, "10", "48", "--in-place").code == 0
    host = host_cls(human_stage)
    assert host.api.frame == Usd.TimeCode(10.0)
    fields = form(host, ("Pose", "Pose Joint..."), f"{ARM}/l_elbow", frame=12)
    assert fields["time"].default == "12"
    assert form(host, ("Inspect", "World Positions..."), f"{ARM}/l_elbow")["time"].default == "12"
    seen = answer({"values": "-20"})
    host.trigger("ArtBody", "Pose", "Pose Joint...")
    assert host.api.status[-1] == "ArtBody: posed #7 l_elbow: rotY=-20 at time 12"


def test_cancel_errors_and_no_way_to_ask(
    host_cls, answer, human_stage: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    shutil.rmtree(journal_folder(human_stage))  # no history: undo has nothing
    host = host_cls(human_stage)
    root = host.stage.GetRootLayer()
    text = root.ExportToString()
    host.select(f"{ARM}/l_elbow")
    answer(None)
    host.trigger("ArtBody", "Joints", "Rename Joint...")
    assert host.api.status[-1] == "ArtBody: rename cancelled"
    answer({"new_name": "head"})
    host.trigger("ArtBody", "Joints", "Rename Joint...")
    status = host.api.status[-1]
    assert status.startswith("ArtBody: error: ") and "already exists" in status
    answer({"values": "1 2 3"})
    host.trigger("ArtBody", "Pose", "Pose Joint...")
    assert "takes 1 value(s)" in host.api.status[-1]
    assert root.ExportToString() == text
    host.trigger("ArtBody", "Undo")
    assert host.api.status[-1] == "ArtBody: undo: nothing to undo"
    from usd_artbody.frontends.usdview import prompt

    prompt.set_prompt(None)  # no prompt function and no Qt (importing pxr.Usdviewq.qt fails)
    monkeypatch.setitem(sys.modules, "pxr.Usdviewq.qt", None)
    host.trigger("ArtBody", "Joints", "Delete Joint...")
    assert "cannot ask for parameters" in host.api.status[-1]
    assert host.stage.GetPrimAtPath(f"{ARM}/l_elbow")


def test_usdview_picks_up_the_cli_journal(host_cls, human_stage: Path) -> None:
    assert run_cli("rename", human_stage, "l_knee", "knee_l", "--in-place").code == 0
    host = host_cls(human_stage)
    host.trigger("ArtBody", "Undo")
    assert host.api.status[-1] == "ArtBody: undid rename l_knee knee_l"
    assert host.stage.GetPrimAtPath("/Human/pelvis/l_hip/l_knee")
    host.trigger("ArtBody", "Save")
    r = run_cli("redo", human_stage)
    assert r.code == 0 and "redid rename l_knee knee_l" in r.out, r
    assert Body.find(Usd.Stage.Open(str(human_stage))).joint("knee_l")


@pytest.mark.slow
def test_import_outside_usdview_is_a_clear_import_error() -> None:
    code = "import usd_artbody.frontends.usdview\nprint('imported')\n"
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    r = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120
    )
    assert r.returncode == 1
    last = r.stderr.strip().splitlines()[-1]
    assert last.startswith("ImportError: usd_artbody.frontends.usdview is the ArtBody plugin")
    assert "usd-core ships no usdview" in last
    # Nothing else in the package imports it: every other module imports here.
    importer = (
        "import importlib, pathlib, sys\n"
        "root = pathlib.Path('usd_artbody')\n"
        "for f in sorted(root.rglob('*.py')):\n"
        "    if 'usdview' in f.parts:\n"
        "        continue\n"
        "    importlib.import_module('.'.join(f.with_suffix('').parts).replace('.__init__', ''))\n"
        "assert 'usd_artbody.frontends.usdview' not in sys.modules\n"
        "print(len(sys.modules))\n"
    )
    r = subprocess.run(
        [sys.executable, "-c", importer],
        capture_output=True,
        text=True,
        env=env,
        cwd=REPO,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr


def test_usdview_plugin_path() -> None:
    r = run_cli("usdview-plugin-path")
    assert r.code == 0
    folders = r.out.strip().split(os.pathsep)
    assert [Path(f).name for f in folders] == ["usdview", "schema_plugin"]
    assert all((Path(f) / "plugInfo.json").is_file() for f in folders)
    r = run_cli("usdview-plugin-path", "--pythonpath")
    python = Path(r.out.strip())
    assert (python / "usd_artbody" / "__init__.py").is_file()
    assert not (Path(r.out.strip()) / "pxr").exists()  # usdview's pxr stays the one found
    r = run_cli("usdview-plugin-path", "--env")
    lines = r.out.splitlines()
    assert lines[0].startswith("export PXR_PLUGINPATH_NAME=") and folders[0] in lines[0]
    assert lines[1].startswith("export PYTHONPATH=")
    # Appended to what is set (usdview's own plugins and pxr first), set when nothing is.
    for before, want in (
        ("/usdview/plugins", f"/usdview/plugins{os.pathsep}"),
        ("", ""),
    ):
        env = {"PATH": os.environ["PATH"], "PXR_PLUGINPATH_NAME": before, "PYTHONPATH": before}
        shown = subprocess.run(
            ["sh", "-c", r.out + 'printf "%s\\n" "$PXR_PLUGINPATH_NAME" "$PYTHONPATH"'],
            capture_output=True,
            text=True,
            env=env,
            timeout=60,
        ).stdout.splitlines()
        assert shown == [want + os.pathsep.join(folders), want + str(python)], shown


def test_a_flag_on_by_default_can_be_turned_off(host_cls) -> None:  # host: pxr.Usdviewq
    from usd_artbody.frontends.usdview import prompt
    from usd_artbody.frontends.usdview.actions import _words

    cmd = registry.get("render")
    fields = [prompt.Field(p.name, p.name, p.kind, p.help) for p in cmd.params]
    for answer, want in (("", False), ("1", True)):
        words = _words(cmd, fields, {"output": "p.png", "skeleton": answer})
        assert registry.parse_words(cmd, words)["skeleton"] is want, words


def test_the_stand_in_selection_is_usdviews(host_cls, human_stage: Path) -> None:
    """What OpenUSD's selectionDataModel.py and appController.py do, which the plugin relies on
    (read from usdviewq 24.x-25.x): focus first, never empty, setPrim batched, pruning."""
    host = host_cls(human_stage)
    api, sel = host.api, host.dataModel.selection
    elbow, pelvis = (
        host.stage.GetPrimAtPath(f"{ARM}/l_elbow"),
        host.stage.GetPrimAtPath("/Human/pelvis"),
    )
    assert [str(p) for p in api.selectedPaths] == ["/"] and api.prim.IsPseudoRoot()
    api.ClearPrimSelection()  # unbatched: '/' comes straight back, then the new prim follows it
    api.AddPrimToSelection(elbow)
    assert [str(p) for p in api.selectedPaths] == ["/", str(elbow.GetPath())]
    assert api.prim.IsPseudoRoot()  # the focus prim is the first path, not the last added
    sel.setPrim(elbow)
    assert api.selectedPrims == [elbow] and api.prim == elbow
    sel.addPrim(pelvis)
    sel.addPrim(elbow)  # already selected: keeps its place
    assert api.selectedPrims == [elbow, pelvis] and api.prim == elbow
    with sel.batchPrimChanges, pytest.raises(RuntimeError, match="while batching"):
        sel.getPrimPaths()
    sel.removePrim(elbow)
    sel.removePrim(pelvis)
    assert [str(p) for p in api.selectedPaths] == ["/"]
    # A prim removed from the stage leaves the selection on the resync (Usd.Notice).
    sel.setPrim(elbow)
    sel.addPrim(pelvis)
    host.stage.SetEditTarget(host.stage.GetRootLayer())
    host.stage.RemovePrim(f"{ARM}/l_elbow")
    assert api.selectedPaths == [Sdf.Path("/Human/pelvis")] and api.prim == pelvis
    # The frame: never Usd.TimeCode.Default().
    assert api.frame == Usd.TimeCode(0.0)


def test_usdview_python_folder_never_holds_pxr(tmp_path: Path) -> None:
    from usd_artbody.frontends.cli import usdview_python_folder

    checkout = tmp_path / "checkout" / "usd_artbody"
    checkout.mkdir(parents=True)
    assert usdview_python_folder(checkout, tmp_path / "cache") == checkout.parent
    # A site-packages beside usd-core: a folder of its own with a link to the package only.
    site = tmp_path / "site-packages"
    package = site / "usd_artbody"
    (site / "pxr" / "Usd").mkdir(parents=True)
    package.mkdir()
    (package / "__init__.py").write_text("MARK = 7\n")
    folder = usdview_python_folder(package, tmp_path / "cache")
    assert folder.parent == tmp_path / "cache" / "usd-artbody" and folder != site
    assert sorted(p.name for p in folder.iterdir()) == ["usd_artbody"]
    assert (folder / "usd_artbody").resolve() == package.resolve()
    assert usdview_python_folder(package, tmp_path / "cache") == folder  # again: the same
    code = "import usd_artbody, importlib.util as u; print(usd_artbody.MARK, u.find_spec('pxr'))"
    r = subprocess.run(
        [sys.executable, "-I", "-c", f"import sys; sys.path.insert(0, {str(folder)!r}); {code}"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.stdout.split()[0] == "7", r  # imports the package through the link
    other = tmp_path / "other" / "site-packages" / "usd_artbody"  # another environment
    (other.parent / "pxr").mkdir(parents=True)
    other.mkdir()
    assert usdview_python_folder(other, tmp_path / "cache") != folder
