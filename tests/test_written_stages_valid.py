"""Every stage the tool writes passes ``artbody check`` (UsdValidation) with zero errors (issue 8):
the cases a review found failing, on real stages on disk, and the suite-wide stage guard
(``tests/conftest.py``) that validates every stage the tool's writer renames into place."""

from __future__ import annotations

import io
from pathlib import Path

import pytest
from pxr import Sdf, Usd, UsdGeom

from tests.conftest import OPT_OUT, _check_written, validate_written
from tests.helpers import run_cli
from usd_artbody.stage import authoring
from usd_artbody.stage.authoring import reanchored_for, save_layer


def _checked(path: Path, *extra: str) -> None:
    r = run_cli("check", path, *extra)
    assert r.code == 0 and r.out.strip().endswith("0 error(s)"), r


def _arcs(layer: Sdf.Layer, path: str, field: str) -> list[str]:
    return [a.assetPath for a in layer.GetPrimAtPath(path).GetInfo(field).GetAddedOrExplicitItems()]


def _stage_in_a_subfolder(tmp_path: Path, human_stage: Path) -> Path:
    """``in/skel.usda``: the human body as a sublayer ``@../human.usda@``, a reference to a
    file beside it, a payload to one above it, an asset-valued attribute."""
    (tmp_path / "in").mkdir()
    (tmp_path / "in" / "prop.usda").write_text('#usda 1.0\ndef Xform "Prop" {}\n')
    (tmp_path / "payload.usda").write_text('#usda 1.0\ndef Xform "Load" {}\n')
    (tmp_path / "in" / "notes.txt").write_text("notes\n")
    skel = tmp_path / "in" / "skel.usda"
    skel.write_text(
        '#usda 1.0\n(\n    defaultPrim = "Human"\n    metersPerUnit = 1\n    upAxis = "Y"\n'
        f"    subLayers = [@../{human_stage.name}@]\n)\n"
        'over "Human" {\n'
        '    def Xform "Prop" (references = @./prop.usda@</Prop>) {}\n'
        '    def Xform "Load" (payload = @../payload.usda@</Load>) {}\n'
        "    custom asset artbody:notes = @notes.txt@\n"
        "}\n"
    )
    return skel


@pytest.mark.parametrize("where", [".", "deep/er"])
def test_an_output_in_another_folder_keeps_leading_to_the_same_files(
    tmp_path: Path, human_stage: Path, where: str
) -> None:
    skel = _stage_in_a_subfolder(tmp_path, human_stage)
    (tmp_path / where).mkdir(parents=True, exist_ok=True)
    out = tmp_path / where / "p.usda"
    r = run_cli("pose", skel, "l_elbow", "-30", "--allow-outside", "-o", out)
    assert r.code == 0, r
    _checked(out, "--allow-outside")
    layer = Sdf.Layer.OpenAsAnonymous(str(out))
    written = Sdf.Layer.FindOrOpen(str(out))
    for asset, file in (
        (written.subLayerPaths[0], human_stage),
        (
            _arcs(written, "/Human/Prop", "references")[0],
            tmp_path / "in" / "prop.usda",
        ),
        (
            _arcs(written, "/Human/Load", "payload")[0],
            tmp_path / "payload.usda",
        ),
        (
            written.GetAttributeAtPath("/Human.artbody:notes").default.path,
            tmp_path / "in" / "notes.txt",
        ),
    ):
        assert Path(written.ComputeAbsolutePath(asset)).resolve() == file.resolve(), asset
    assert layer.defaultPrim == "Human"
    stage = Usd.Stage.Open(str(out))
    assert stage.GetPrimAtPath("/Human/pelvis")  # from the sublayer
    assert stage.GetPrimAtPath("/Human/Prop") and stage.GetPrimAtPath("/Human/Load")
    # The source stays as it was, in memory and on disk.
    source = Sdf.Layer.FindOrOpen(str(skel))
    assert source.subLayerPaths[0] == f"../{human_stage.name}"
    assert f"@../{human_stage.name}@" in skel.read_text()


def test_an_output_beside_its_source_is_written_as_it_is(tmp_path: Path, human_stage: Path):
    skel = _stage_in_a_subfolder(tmp_path, human_stage)
    layer = Sdf.Layer.FindOrOpen(str(skel))
    assert reanchored_for(layer, tmp_path / "in" / "other.usda") is layer
    copy = reanchored_for(layer, tmp_path / "x.usda")
    assert copy is not layer and copy.subLayerPaths[0] == f"./{human_stage.name}"
    out = tmp_path / "in" / "beside.usda"
    r = run_cli("pose", skel, "l_elbow", "-30", "--allow-outside", "-o", out)
    assert r.code == 0, r
    assert f"@../{human_stage.name}@" in out.read_text() and "@./prop.usda@" in out.read_text()


def test_absolute_uri_and_search_paths_are_left_as_they_are(tmp_path: Path) -> None:
    (tmp_path / "in").mkdir()
    src = tmp_path / "in" / "a.usda"
    src.write_text(
        "#usda 1.0\n"
        'def Xform "A" (references = [@/abs/x.usda@</X>, @http://example.invalid/y.usda@</Y>,'
        " @nowhere_to_be_found.usda@</Z>]) {}\n"
    )
    copy = reanchored_for(Sdf.Layer.FindOrOpen(str(src)), tmp_path / "out.usda")
    refs = _arcs(copy, "/A", "references")
    assert refs == ["/abs/x.usda", "http://example.invalid/y.usda", "nowhere_to_be_found.usda"]


def test_new_from_a_stage_stating_no_units_or_up_axis(tmp_path: Path, human_stage: Path):
    bare = tmp_path / "bare.usda"
    layer = Sdf.Layer.FindOrOpen(str(human_stage))
    copy = Sdf.Layer.CreateNew(str(bare))
    copy.TransferContent(layer)
    for key in ("upAxis", "metersPerUnit"):
        copy.pseudoRoot.ClearInfo(key)
    copy.Save()
    out = tmp_path / "new.usda"
    r = run_cli("new", out, "--from", bare)
    assert r.code == 0, r
    assert "bare.usda states no upAxis or metersPerUnit: upAxis Y, metersPerUnit 1 assumed" in r.out
    _checked(out)
    stage = Usd.Stage.Open(str(out))
    assert UsdGeom.GetStageUpAxis(stage) == "Y" and UsdGeom.GetStageMetersPerUnit(stage) == 1.0
    assert stage.GetRootLayer().defaultPrim == "Human"
    # A source stating them: nothing assumed, nothing said.
    r = run_cli("new", tmp_path / "again.usda", "--from", human_stage)
    assert r.code == 0 and "assumed" not in r.out, r


def test_a_stage_with_no_body_is_not_saved(tmp_path: Path, human_stage: Path, monkeypatch):
    before = human_stage.read_bytes()
    # The shell: undo new-body, then save (as and in place): refused, one line each.
    out = tmp_path / "empty.usda"
    monkeypatch.setattr("sys.stdin", io.StringIO(f"undo\nsave {out}\nsave\n"))
    r = run_cli("shell", human_stage)
    assert r.code == 1 and "undid new-body" in r.out, r
    lines = [x for x in r.err.splitlines() if "not saved" in x]
    assert len(lines) == 2 and all("the stage has no body" in x for x in lines), r
    assert not out.exists() and human_stage.read_bytes() == before
    # A new stage saved before anything made a body.
    monkeypatch.setattr("sys.stdin", io.StringIO("save\n"))
    r = run_cli("shell", tmp_path / "fresh.usda")
    assert r.code == 1 and "not saved: the stage has no body" in r.err, r
    assert not (tmp_path / "fresh.usda").exists()
    # artbody run with a script that undoes the body's creation; artbody undo.
    script = tmp_path / "undo.artbody"
    script.write_text("undo\n")
    r = run_cli("run", human_stage, script, "-o", out)
    assert r.code == 1 and "not saved: the stage has no body" in r.err, r
    assert len(r.err.strip().splitlines()) == 1 and not out.exists()
    for args in (("undo", human_stage, "-o", out), ("undo", human_stage)):
        r = run_cli(*args)
        assert r.code == 1 and "not saved: the stage has no body" in r.err, r
        assert len(r.err.strip().splitlines()) == 1 and not out.exists()
    assert human_stage.read_bytes() == before
    _checked(human_stage)


def test_the_stage_guard_is_installed_and_catches_an_invalid_stage(tmp_path: Path) -> None:
    assert authoring._renamed_into_place is _check_written
    bad = tmp_path / "bad.usda"
    bad.write_text("#usda 1.0\n")  # written by the test itself, not through the tool's writer
    issues = validate_written(bad)
    assert any("MissingDefaultPrim" in i for i in issues), issues
    assert all(str(bad) in i for i in issues), issues
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.usda"]  # its copy is gone


@pytest.mark.writes_invalid_stage
def test_the_stage_guard_lets_a_marked_test_write_an_invalid_stage(tmp_path: Path) -> None:
    assert OPT_OUT == "writes_invalid_stage"
    out = save_layer(Sdf.Layer.CreateAnonymous(".usda"), tmp_path / "empty.usda")
    assert out.is_file() and validate_written(out)
