"""The paper's workflow on one stage: ``import`` the geometry, ``new-body`` over it, ``bind``
the stage's own meshes (no GEOMETRY), in every front end; the pieces replace the imported
meshes and still trace back to the source file. ``bind GEOMETRY`` of the file imported leaves
no copy either. ``bind-report`` is a dry run: no stage, no journal. Real stages on disk."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from pxr import Sdf, Usd, UsdGeom

from tests.conftest import run_cli
from usd_artbody import schema as S
from usd_artbody.authoring import has_api, save_layer
from usd_artbody.body import Body
from usd_artbody.mesh_authoring import author_facesets
from usd_artbody.rotations import matrix_to_quat, quat_mul
from usd_artbody.sample_data import procedural_human
from usd_artbody.skeleton_spec import JointSpec, SkeletonSpec
from usd_artbody.validation import validate

LINES = ["import {geo}", "new-body --template human20", "bind --report-text {report}"]


def _mannequin(folder: Path, name: str = "mannequin.usda", **kw) -> Path:
    """A small mannequin (fewer faces than the demo's), centimetres, Y up."""
    layer = Sdf.Layer.CreateAnonymous(".usda")
    stage = Usd.Stage.Open(layer)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 0.01)
    fs = procedural_human(around=8, along=4, **kw)
    author_facesets(stage, Sdf.Path("/Mannequin"), fs)
    stage.SetDefaultPrim(stage.GetPrimAtPath("/Mannequin"))
    return save_layer(layer, folder / name)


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
    assert body.name == "Block" and stage.GetPrimAtPath("/Block/Geom/block")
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
