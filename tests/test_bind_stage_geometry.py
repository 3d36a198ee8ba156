"""The paper's workflow on one stage: ``import`` the geometry, ``new-body`` over it, ``bind``
the stage's own meshes (no GEOMETRY), in every front end; the pieces replace the imported
meshes and still trace back to the source file. ``bind GEOMETRY`` of the file imported leaves
no copy either. ``bind-report`` is a dry run: no stage, no journal. Real stages on disk."""

from __future__ import annotations

import io
import json
import os
from pathlib import Path

import numpy as np
import pytest
from pxr import Sdf, Usd, UsdGeom, Vt

from tests import usdview_standin
from tests.helpers import run_cli, write_mannequin
from usd_artbody.commands import Editor
from usd_artbody.commands.journal_store import journal_folder
from usd_artbody.errors import ArtBodyError
from usd_artbody.frontends.shell import Shell
from usd_artbody.kinematics.rotations import matrix_to_quat, quat_mul
from usd_artbody.model import schema as S
from usd_artbody.model.body import Body
from usd_artbody.model.skeleton_spec import JointSpec, SkeletonSpec
from usd_artbody.stage.authoring import has_api
from usd_artbody.stage.validation import validate

LINES = ["import {geo}", "new-body --template human20", "bind --report-text {report}"]


def _mannequin(folder: Path, name: str = "mannequin.usda", **kw) -> Path:
    """A small mannequin (fewer faces than the demo's), centimetres, Y up."""
    return write_mannequin(folder, name, around=8, along=4, **kw)


def _gprims(stage: Usd.Stage) -> list[Usd.Prim]:
    return [p for p in stage.Traverse() if p.IsA(UsdGeom.Gprim)]


def _source_faces(stage: Usd.Stage) -> dict[tuple[str, str], list[int]]:
    """(source file, faceset) -> the source face indices of the pieces, all together."""
    out: dict[tuple[str, str], list[int]] = {}
    for prim in _gprims(stage):
        assert has_api(prim, S.SKIN_API), prim.GetPath()
        key = (
            prim.GetAttribute(S.SOURCE_FILE).Get(),
            prim.GetAttribute(S.SOURCE_FACESET).Get(),
        )
        out.setdefault(key, []).extend(prim.GetAttribute(S.SOURCE_FACE_INDICES).Get())
    return out


def _check_bound(stage: Usd.Stage, geo: Path, source: str) -> None:
    """Every gprim is a piece under a joint, none left under Geom, and together the pieces
    hold every face of every faceset of *geo* exactly once, named by *source*."""
    assert validate(stage) == []  # artbody:SkinTraceable among them
    body = Body.find(stage)
    assert not stage.GetPrimAtPath(body.path.AppendChild("Geom"))
    assert len(body.joints()) == 20
    for prim in _gprims(stage):
        assert has_api(prim.GetParent(), S.JOINT_API), prim.GetPath()
    faces = _source_faces(stage)
    src = Usd.Stage.Open(str(geo))
    for mesh in (UsdGeom.Mesh(p) for p in src.Traverse() if p.IsA(UsdGeom.Mesh)):
        count = len(mesh.GetFaceVertexCountsAttr().Get())
        got = faces.pop((source, mesh.GetPrim().GetName()))
        assert sorted(got) == list(range(count)), mesh.GetPath()
    assert not faces
    assert UsdGeom.GetStageMetersPerUnit(stage) == pytest.approx(0.01)


def test_one_stage_in_every_front_end(tmp_path: Path, monkeypatch) -> None:
    """import, new-body, bind: the same file through Python, the CLI, a script, the shell and
    usdview, and what binding the file onto a new stage gives."""
    monkeypatch.chdir(tmp_path)  # relative paths, as a user types them
    geo = _mannequin(tmp_path)
    lines = [ln.format(geo="mannequin.usda", report="report.txt") for ln in LINES]
    # Python
    ed = Editor(Usd.Stage.CreateNew("api.usda"))
    ed.run("import", geometry="mannequin.usda")
    r = ed.run("new-body", template="human20")
    assert r.message == "created 20 joints in body /Mannequin (scaled by 100 into the stage's " + (
        "0.01 m/unit)"
    )
    r = ed.run("bind", report_text="report.txt")
    assert r.message.startswith("bound 18 facesets under /Mannequin/Geom to 20 joints")
    assert len(r.data["replaced"]) == 18
    ed.stage.Save()
    # The CLI, one run per step, on one stage
    assert run_cli("import", "mannequin.usda", "-o", "cli.usda").code == 0
    r = run_cli("new-body", "cli.usda", "--template", "human20", "--in-place")
    assert r.code == 0, r
    r = run_cli("bind", "cli.usda", "--report-text", "report.txt", "--in-place", "--no-backup")
    assert r.code == 0 and "in their place" in r.out, r
    r = run_cli("undo", "cli.usda", "--list")
    assert [ln.split(None, 2)[2] for ln in r.out.splitlines()] == lines
    # A script from a stage that does not exist yet
    (tmp_path / "s.artbody").write_text("\n".join(lines) + "\n")
    assert run_cli("run", "script.usda", "s.artbody", "--in-place").code == 0
    # The shell
    out, err = io.StringIO(), io.StringIO()
    typed = io.StringIO("\n".join([*lines, "save"]) + "\n")
    assert Shell("shell.usda", stdin=typed, stdout=out, stderr=err).run() == 0, err.getvalue()
    # usdview, through the ArtBody menu of the stand-in host
    Sdf.Layer.CreateNew(str(tmp_path / "usdview.usda")).Save()
    host = usdview_standin.host()(tmp_path / "usdview.usda")
    from usd_artbody.frontends.usdview import prompt

    try:
        for item, values in (
            (("Binding", "Import Geometry..."), {"geometry": "mannequin.usda"}),
            (("Joints", "New Body..."), {"template": "human20"}),
            (("Binding", "Bind Geometry..."), {"report_text": "report.txt"}),
            (("Save",), {}),
        ):
            seen = []

            def answer(title, fields, values=values, seen=seen):
                seen.append(fields)
                return values

            prompt.set_prompt(answer)
            host.trigger("ArtBody", *item)
            assert "error" not in host.api.status[-1], (item, host.api.status[-1])
            if item[-1] == "Bind Geometry...":
                (fields,) = seen
                assert not next(f for f in fields if f.name == "geometry").required
    finally:
        prompt.set_prompt(None)
    text = Path("api.usda").read_text()
    for name in ("cli", "script", "shell", "usdview"):
        assert Path(f"{name}.usda").read_text() == text, name
    _check_bound(Usd.Stage.Open("api.usda"), geo, "mannequin.usda")
    assert "== overlapping test ==" in Path("report.txt").read_text()
    # The same pieces, at the same places, as binding the file onto a new stage.
    r = run_cli("bind", "mannequin.usda", "--skeleton", "human20", "-o", "file.usda")
    assert r.code == 0, r
    a, b = Usd.Stage.Open("api.usda"), Usd.Stage.Open("file.usda")
    cache_a, cache_b = UsdGeom.XformCache(), UsdGeom.XformCache()
    pieces_b = {str(p.GetPath()).split("/", 2)[2]: p for p in _gprims(b)}
    assert len(pieces_b) == len(_gprims(a)) == 22
    for prim in _gprims(a):
        other = pieces_b[str(prim.GetPath()).split("/", 2)[2]]
        pa = np.array(UsdGeom.Mesh(prim).GetPointsAttr().Get())
        pb = np.array(UsdGeom.Mesh(other).GetPointsAttr().Get())
        wa = pa @ np.array(cache_a.GetLocalToWorldTransform(prim))[:3, :3]
        wb = pb @ np.array(cache_b.GetLocalToWorldTransform(other))[:3, :3]
        wa += np.array(cache_a.GetLocalToWorldTransform(prim))[3, :3]
        wb += np.array(cache_b.GetLocalToWorldTransform(other))[3, :3]
        np.testing.assert_allclose(wa, wb, atol=1e-3)
        for attr in (S.SOURCE_FACESET, S.SOURCE_FACE_INDICES):
            assert list(np.atleast_1d(prim.GetAttribute(attr).Get())) == list(
                np.atleast_1d(other.GetAttribute(attr).Get())
            )


def test_undo_brings_the_imported_meshes_back(tmp_path: Path) -> None:
    geo = _mannequin(tmp_path)
    stage = tmp_path / "s.usda"
    assert run_cli("import", geo, "-o", stage).code == 0
    assert run_cli("new-body", stage, "--template", "human20", "--in-place").code == 0
    before = stage.read_text()
    r = run_cli("bind", stage, "-o", tmp_path / "bound.usda")
    assert r.code == 0, r
    r = run_cli("undo", tmp_path / "bound.usda")
    assert r.code == 0 and "undid bind" in r.out, r
    assert (tmp_path / "bound.usda").read_text() == before


def test_pieces_trace_through_the_imported_meshes_to_the_source(tmp_path: Path) -> None:
    """The imported mesh's own artbody:sourceFaceIndices are composed with the binding's:
    a Geom mesh whose faces are the source's in another order gives pieces that name the
    source's faces, not the mesh's."""
    geo = _mannequin(tmp_path)
    stage_path = tmp_path / "s.usda"
    assert run_cli("import", geo, "-o", stage_path).code == 0
    stage = Usd.Stage.Open(str(stage_path))
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/Mannequin/Geom/l_thigh"))
    counts = np.array(mesh.GetFaceVertexCountsAttr().Get())
    indices = np.array(mesh.GetFaceVertexIndicesAttr().Get())
    starts = np.concatenate(([0], np.cumsum(counts)[:-1]))
    order = np.arange(len(counts))[::-1]  # the mesh holds the source's faces reversed
    mesh.GetFaceVertexCountsAttr().Set(Vt.IntArray(counts[order].tolist()))
    flipped = np.concatenate([indices[starts[f] : starts[f] + counts[f]] for f in order])
    mesh.GetFaceVertexIndicesAttr().Set(Vt.IntArray(flipped.tolist()))
    mesh.GetPrim().GetAttribute(S.SOURCE_FACE_INDICES).Set(Vt.IntArray(order.tolist()))
    # ... and a mesh drawn by hand, with no provenance: its own source.
    hand = UsdGeom.Mesh.Define(stage, "/Mannequin/Geom/Patch")
    hand.CreatePointsAttr([(-5, 100, 8), (5, 100, 8), (0, 110, 8)])
    hand.CreateFaceVertexCountsAttr([3])
    hand.CreateFaceVertexIndicesAttr([0, 1, 2])
    stage.GetRootLayer().Save()
    ed = Editor(stage)
    ed.run("new-body", template="human20")
    ed.run("bind")
    thigh = [p for p in _gprims(stage) if p.GetAttribute(S.SOURCE_FACESET).Get() == "l_thigh"]
    source_stage = Usd.Stage.Open(str(geo))
    src = source_stage.GetPrimAtPath("/Mannequin/l_thigh")
    src_counts = np.array(UsdGeom.Mesh(src).GetFaceVertexCountsAttr().Get())
    src_idx = np.array(UsdGeom.Mesh(src).GetFaceVertexIndicesAttr().Get())
    src_starts = np.concatenate(([0], np.cumsum(src_counts)[:-1]))
    src_points = np.array(UsdGeom.Mesh(src).GetPointsAttr().Get())
    cache = UsdGeom.XformCache()
    seen = []
    for prim in thigh:
        m = np.array(cache.GetLocalToWorldTransform(prim))
        pts = np.array(UsdGeom.Mesh(prim).GetPointsAttr().Get()) @ m[:3, :3] + m[3, :3]
        c = np.array(UsdGeom.Mesh(prim).GetFaceVertexCountsAttr().Get())
        ix = np.array(UsdGeom.Mesh(prim).GetFaceVertexIndicesAttr().Get())
        st = np.concatenate(([0], np.cumsum(c)[:-1]))
        for k, f in enumerate(prim.GetAttribute(S.SOURCE_FACE_INDICES).Get()):
            here = pts[ix[st[k] : st[k] + c[k]]].mean(axis=0)
            there = src_points[src_idx[src_starts[f] : src_starts[f] + src_counts[f]]].mean(0)
            np.testing.assert_allclose(here, there, atol=1e-3)  # source face f, no other
            seen.append(int(f))
    assert sorted(seen) == list(range(len(src_counts)))
    (patch,) = [p for p in _gprims(stage) if p.GetAttribute(S.SOURCE_FACESET).Get() == "Patch"]
    assert patch.GetAttribute(S.SOURCE_FILE).Get() == str(stage_path)
    assert list(patch.GetAttribute(S.SOURCE_FACE_INDICES).Get()) == [0]
    assert validate(stage) == []


def test_bind_geometry_replaces_the_copy_imported_from_that_file(tmp_path: Path) -> None:
    """Decided: bind GEOMETRY reads the file, and the meshes 'import' read from that same file
    go (the pieces replace them); meshes imported from another file stay under Geom."""
    geo = _mannequin(tmp_path)
    other = tmp_path / "tetra.off"
    other.write_text("OFF\n4 4 0\n0 0 300\n10 0 300\n0 10 300\n0 0 310\n"
                     "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n")  # fmt: skip
    script = tmp_path / "s.artbody"
    script.write_text(f"import {geo}\nimport {other}\nnew-body --template human20\n")
    stage_path = tmp_path / "s.usda"
    assert run_cli("run", stage_path, script, "--in-place").code == 0
    r = run_cli("bind", stage_path, Path(os.path.relpath(geo)), "-o", tmp_path / "out.usda")
    assert r.code == 0, r
    assert "they replace the 18 mesh(es) imported from it under /Mannequin/Geom" in r.out
    stage = Usd.Stage.Open(str(tmp_path / "out.usda"))
    geom = stage.GetPrimAtPath("/Mannequin/Geom")
    assert [c.GetName() for c in geom.GetChildren()] == ["tetra"]  # the other file's mesh stays
    pieces = [p for p in _gprims(stage) if has_api(p.GetParent(), S.JOINT_API)]
    assert len(pieces) == 22
    assert validate(stage) == []


def test_errors_without_geometry(tmp_path: Path) -> None:
    with pytest.raises(ArtBodyError, match="no articulated body"):
        Editor(Usd.Stage.CreateInMemory()).run("bind")
    human = tmp_path / "h.usda"
    assert run_cli("new", human).code == 0
    for cmd in ("bind", "bind-report"):
        extra = ["--in-place"] if cmd == "bind" else []
        r = run_cli(cmd, human, *extra)
        assert r.code == 1, r
        assert f"{cmd}: no GEOMETRY given and no geometry under /Human/Geom to bind" in r.err
    assert run_cli("bind", human).code == 1  # neither -o nor --in-place
    r = run_cli("bind", human, human, "--skeleton", "human20", "-o", tmp_path / "x.usda")
    assert r.code == 1 and "give one GEOMETRY, no STAGE" in r.err, r
    r = run_cli("bind", tmp_path / "g.usda", "--skeleton", "human20", "--in-place")
    assert r.code == 1 and "give -o OUT" in r.err, r
    assert not list(tmp_path.glob("x.usda*"))


def test_bind_report_is_a_dry_run_in_every_front_end(tmp_path: Path) -> None:
    geo = _mannequin(tmp_path)
    stage_path = tmp_path / "s.usda"
    assert run_cli("import", geo, "-o", stage_path).code == 0
    assert run_cli("new-body", stage_path, "--template", "human20", "--in-place").code == 0
    stage_path.with_name("s.usda.bak").unlink()
    journal = journal_folder(stage_path)
    index = (journal / "index.json").read_text()
    before, mtime = stage_path.read_bytes(), stage_path.stat().st_mtime_ns
    files = set(tmp_path.iterdir())
    report = tmp_path / "r.json"
    text = tmp_path / "r.txt"
    # The CLI: STAGE only read; the report printed and written where asked; no -o.
    r = run_cli("bind-report", stage_path, "--report", report, "--report-text", text)
    assert r.code == 0, r
    assert r.out.startswith("Skin-skeleton binding report") and "== overlapping test ==" in r.out
    assert r.out == text.read_text() + "\n"
    assert json.loads(report.read_text())["cases"]
    assert stage_path.read_bytes() == before and stage_path.stat().st_mtime_ns == mtime
    assert (journal / "index.json").read_text() == index
    assert set(tmp_path.iterdir()) == files | {report, text}
    r = run_cli("bind-report", stage_path, geo)  # a GEOMETRY file, the same way
    assert r.code == 0 and "18 facesets" in r.out, r
    assert run_cli("bind-report", stage_path, "-o", tmp_path / "o.usda").code == 2
    assert run_cli("bind-report", stage_path, "--in-place").code == 2
    assert stage_path.read_bytes() == before and not (tmp_path / "o.usda").exists()
    # A script line: changes nothing, adds no edit to the journal.
    script = tmp_path / "s.artbody"
    script.write_text("bind-report\n")
    out = tmp_path / "out.usda"
    r = run_cli("run", stage_path, script, "-o", out)
    assert r.code == 0 and "s.artbody:line 1: Skin-skeleton binding report" in r.out, r
    assert out.read_bytes() == before
    r = run_cli("undo", out, "--list")
    assert [ln.split(None, 2)[2] for ln in r.out.splitlines()] == [
        f"import {geo}",
        "new-body --template human20",
    ]
    # The shell: the report printed, nothing to save.
    sh_out, sh_err = io.StringIO(), io.StringIO()
    shell = Shell(stage_path, stdin=io.StringIO("bind-report\n"), stdout=sh_out, stderr=sh_err)
    assert shell.run() == 0, sh_err.getvalue()
    assert "== overlapping test ==" in sh_out.getvalue() and not shell.session.dirty
    assert sh_err.getvalue() == ""  # no 'unsaved edits' warning
    # usdview: Binding Report... leaves the session clean.
    host = usdview_standin.host()(stage_path)
    from usd_artbody.frontends.usdview import prompt

    prompt.set_prompt(lambda title, fields: {})
    try:
        host.trigger("ArtBody", "Binding", "Binding Report...")
    finally:
        prompt.set_prompt(None)
    assert host.api.status[-1].startswith("ArtBody: Skin-skeleton binding report")
    assert host.stage.GetRootLayer().dirty is False
    assert stage_path.read_bytes() == before


def test_new_body_goes_into_the_imported_body_in_its_units(tmp_path: Path) -> None:
    """A Z-up centimetre stage: the Y-up metre template is scaled by 100 and stood up on Z,
    its front (+Z) turned to -Y."""
    obj = tmp_path / "block.obj"
    obj.write_text("v 0 0 0\nv 30 0 0\nv 0 30 0\nv 0 0 170\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n")
    stage_path = tmp_path / "z.usda"
    r = run_cli("import", obj, "-o", stage_path, "--up-axis", "Z", "--meters-per-unit", "0.01")
    assert r.code == 0, r
    r = run_cli("new-body", stage_path, "--template", "human20", "--in-place")
    assert r.code == 0, r
    assert "scaled by 100 into the stage's 0.01 m/unit; turned Z up" in r.out
    stage = Usd.Stage.Open(str(stage_path))
    assert UsdGeom.GetStageUpAxis(stage) == "Z" and UsdGeom.GetStageMetersPerUnit(stage) == 0.01
    body = Body.find(stage)
    assert body.name == "block" and stage.GetPrimAtPath("/block/Geom/block")
    r = run_cli("fk", stage_path, "--json")
    at = {j["name"]: np.array(j["origin"]) for j in json.loads(r.out)}
    np.testing.assert_allclose(at["pelvis"], [0, 0, 100], atol=1e-6)  # (0, 1, 0) m, Y up
    assert at["head"][2] > 140 and abs(at["head"][1]) < 20
    assert at["l_toe"][1] < at["l_ankle"][1]  # the toes point forward: -Y
    assert validate(stage) == []
    # --name cannot rename the body the skeleton goes into.
    fresh = tmp_path / "f.usda"
    assert run_cli("import", obj, "-o", fresh).code == 0
    r = run_cli("new-body", fresh, "--name", "Other", "--in-place")
    assert r.code == 1 and "--name Other cannot rename it" in r.err, r


def test_converted_scales_translation_limits_not_rotations() -> None:
    spec = SkeletonSpec(
        "Arm",
        [
            JointSpec("base", None, (0, 1, 0), "prismatic", "Y", limits=[(-0.5, 0.5)]),
            JointSpec("elbow", "base", (0.3, 1, 0), "cylindrical", limits=[(-90, 90), (0, 0.1)]),
            JointSpec("hand", "elbow", (0.5, 1, 0.2), "ball", tail=(0.6, 1, 0.2), link_length=0.1),
        ],
    )
    out = spec.converted("Z", 0.001)
    assert out.up_axis == "Z" and out.meters_per_unit == 0.001
    assert out.joints[0].limits == [(-500.0, 500.0)]
    assert out.joints[1].limits == [(-90, 90), (0.0, 100.0)]
    np.testing.assert_allclose(out.joints[2].position, [500, -200, 1000])
    np.testing.assert_allclose(out.joints[2].tail, [600, -200, 1000])
    assert out.joints[2].link_length == pytest.approx(100)
    np.testing.assert_allclose(out.forward, [0, -1, 0], atol=1e-12)
    # Turned back, it is the same skeleton.
    back = out.converted("Y", 1.0)
    for a, b in zip(back.joints, spec.joints, strict=True):
        np.testing.assert_allclose(a.position, b.position, atol=1e-12)
    # Its frames turn with it: rest frames of the turned spec are the turned rest frames.
    _, q0, l0 = spec.rest_frames()
    _, q1, l1 = out.rest_frames()
    np.testing.assert_allclose(l1, l0 * 1000)
    turn = matrix_to_quat(np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]]))
    for a, b in zip(q1, q0, strict=True):
        want = quat_mul(turn, b)
        assert np.allclose(a, want, atol=1e-9) or np.allclose(a, -want, atol=1e-9)


def test_import_into_a_body_converts_a_usd_files_units(tmp_path: Path) -> None:
    """A Z-up centimetre USD file imported into the metre, Y-up human: points scaled by 0.01
    and turned (+Z up to +Y up, front -Y to +Z), normals turned, a kept Cube's world box too."""
    src = tmp_path / "cm_z.usda"
    stage = Usd.Stage.CreateNew(str(src))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(stage, 0.01)
    mesh = UsdGeom.Mesh.Define(stage, "/Geo/tri")
    pts = [(0, 0, 0), (30, 0, 0), (0, -20, 170)]
    mesh.CreatePointsAttr(Vt.Vec3fArray(pts))
    mesh.CreateFaceVertexCountsAttr([3])
    mesh.CreateFaceVertexIndicesAttr([0, 1, 2])
    mesh.CreateNormalsAttr(Vt.Vec3fArray([(0, 0, 1)] * 3))
    mesh.SetNormalsInterpolation(UsdGeom.Tokens.vertex)
    cube = UsdGeom.Cube.Define(stage, "/Geo/box")
    cube.CreateSizeAttr(10.0)
    cube.AddTranslateOp().Set((0, 0, 50))
    stage.GetRootLayer().Save()
    before = src.read_bytes()

    human = tmp_path / "human.usda"
    assert run_cli("new", human).code == 0
    script = tmp_path / "s.artbody"  # the CLI's import makes a new stage: a script line
    script.write_text(f"import {src} --keep-primitives\n")
    r = run_cli("run", human, script, "--in-place")
    assert r.code == 0, r
    assert src.read_bytes() == before
    out = Usd.Stage.Open(str(human))
    assert UsdGeom.GetStageUpAxis(out) == "Y" and UsdGeom.GetStageMetersPerUnit(out) == 1.0
    body = Body.find(out)
    tri = UsdGeom.Mesh(out.GetPrimAtPath(body.path.AppendPath("Geom/tri")))
    xf = np.array(UsdGeom.XformCache().GetLocalToWorldTransform(tri.GetPrim()))
    world = np.array(tri.GetPointsAttr().Get(), dtype=float) @ xf[:3, :3] + xf[3, :3]
    # Z up -> Y up: (x, y, z) -> (x, z, -y), then centimetres -> metres.
    expected = np.array([(x, z, -y) for x, y, z in pts]) * 0.01
    np.testing.assert_allclose(world, expected, atol=1e-6)
    normals = np.array(tri.GetNormalsAttr().Get()) @ xf[:3, :3]
    np.testing.assert_allclose(normals, [(0, 1, 0)] * 3, atol=1e-6)
    box_prim = next(p for p in out.Traverse() if p.GetName() == "box")
    box = (
        UsdGeom.BBoxCache(Usd.TimeCode.Default(), ["default"])
        .ComputeWorldBound(box_prim)
        .ComputeAlignedRange()
    )
    lo, hi = np.array(box.GetMin()), np.array(box.GetMax())
    np.testing.assert_allclose(lo, [-0.05, 0.45, -0.05], atol=1e-6)
    np.testing.assert_allclose(hi, [0.05, 0.55, 0.05], atol=1e-6)
    assert validate(out) == []
