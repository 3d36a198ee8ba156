"""artbody import: facesets become Mesh prims under /<Body>/Geom, with colour, material and
provenance; checked against the readers' own facesets and USD's bounding boxes."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from pxr import Usd, UsdGeom, UsdShade

from tests.helpers import run_cli
from usd_artbody.formats.mesh_file import MeshWarning
from usd_artbody.formats.table import load_geometry
from usd_artbody.stage.validation import validate

MODELS = Path("/usr/share/inventor/data/models")


@pytest.fixture(scope="module")
def models() -> Path:
    if not (MODELS / "robots" / "cubeMan.iv").is_file():
        pytest.fail("inventor-data is not installed (apt-get install inventor-data)")
    return MODELS


def _world_bbox(stage: Usd.Stage, path: str) -> tuple[np.ndarray, np.ndarray]:
    cache = UsdGeom.BBoxCache(Usd.TimeCode.Default(), [UsdGeom.Tokens.default_])
    box = cache.ComputeWorldBound(stage.GetPrimAtPath(path)).ComputeAlignedRange()
    return np.array(box.GetMin()), np.array(box.GetMax())


@pytest.mark.parametrize("keep", [False, True])
def test_import_cubeman(models: Path, tmp_path: Path, keep: bool) -> None:
    src = models / "robots" / "cubeMan.iv"
    out = tmp_path / "cm.usda"
    args = ["import", src, "-o", out] + (["--keep-primitives"] if keep else [])
    r = run_cli(*args)
    assert r.code == 0, r
    assert "19 facesets (228 triangles)" in r.out
    stage = Usd.Stage.Open(str(out))
    assert validate(stage) == []
    body = stage.GetDefaultPrim()
    assert body.GetName() == "cubeMan" and "ArtBodyRootAPI" in body.GetAppliedSchemas()
    geom = body.GetChild("Geom").GetChildren()
    assert len(geom) == 19
    assert {p.GetTypeName() for p in geom} == ({"Cube"} if keep else {"Mesh"})
    # World bounds equal SGI's (from the issue) and the reader's own.
    lo, hi = _world_bbox(stage, "/cubeMan/Geom")
    np.testing.assert_allclose(lo, [-0.250, -0.972, -0.094], atol=6e-4)
    np.testing.assert_allclose(hi, [0.250, 0.780, 0.277], atol=6e-4)
    facesets = load_geometry(src)
    for prim, fs in zip(geom, facesets, strict=True):
        assert prim.GetAttribute("artbody:sourceFaceset").Get() == fs.name
        assert prim.GetAttribute("artbody:sourceNode").Get() == fs.node_path
        assert list(prim.GetAttribute("artbody:sourceFaceIndices").Get()) == list(
            range(fs.face_count)
        )
        mat, _ = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()
        assert mat, prim.GetPath()
        shader = UsdShade.Shader(mat.GetSurfaceOutput().GetConnectedSources()[0][0].source)
        np.testing.assert_allclose(shader.GetInput("diffuseColor").Get(), fs.color, atol=1e-6)
        flo, fhi = _world_bbox(stage, str(prim.GetPath()))
        rlo, rhi = fs.bounds()
        np.testing.assert_allclose(flo, rlo, atol=1e-5)
        np.testing.assert_allclose(fhi, rhi, atol=1e-5)
        if not keep:
            mesh = UsdGeom.Mesh(prim)
            np.testing.assert_allclose(np.array(mesh.GetPointsAttr().Get()), fs.points, atol=1e-6)
            assert list(mesh.GetFaceVertexIndicesAttr().Get()) == fs.face_vertex_indices.tolist()
            assert mesh.GetOrientationAttr().Get() == fs.orientation


def test_import_robotcop_counts(models: Path, tmp_path: Path) -> None:
    out = tmp_path / "rc.usda"
    r = run_cli(
        "import", models / "robots" / "robotcop.iv", "-o", out, "--meters-per-unit", "0.001"
    )
    assert r.code == 0, r
    assert "90 facesets (11222 triangles)" in r.out
    stage = Usd.Stage.Open(str(out))
    assert UsdGeom.GetStageMetersPerUnit(stage) == pytest.approx(0.001)
    assert validate(stage) == []
    lo, hi = _world_bbox(stage, "/robotcop/Geom")
    np.testing.assert_allclose(lo, [-305.5, -644.8, -481.8], atol=0.06)
    np.testing.assert_allclose(hi, [263.0, 222.6, 818.2], atol=0.06)
    prims = stage.GetPrimAtPath("/robotcop/Geom").GetChildren()
    assert len({p.GetName() for p in prims}) == 90
    # Normals and colours as the reader gave them (robotcop's facesets all carry normals).
    facesets = load_geometry(models / "robots" / "robotcop.iv")
    for prim, fs in zip(prims, facesets, strict=True):
        mesh = UsdGeom.Mesh(prim)
        assert fs.normals is not None
        assert mesh.GetNormalsInterpolation() == fs.normals_interpolation
        np.testing.assert_allclose(np.array(mesh.GetNormalsAttr().Get()), fs.normals, atol=1e-6)
        if fs.color is not None:
            np.testing.assert_allclose(mesh.GetDisplayColorAttr().Get()[0], fs.color, atol=1e-6)


@pytest.mark.parametrize(
    "content,suffix,needle",
    [
        (
            b"#Inventor V2.1 ascii\nSeparator { Coordinate3 { point [ 0 0 0, 1 0 0 ] }\n",
            ".iv",
            "bad.iv",
        ),
        (b"hello", ".xyz", "unknown geometry format"),
    ],
)
def test_import_bad_input(tmp_path: Path, content: bytes, suffix: str, needle: str) -> None:
    src = tmp_path / f"bad{suffix}"
    src.write_bytes(content)
    out = tmp_path / "out.usda"
    r = run_cli("import", src, "-o", out)
    assert r.code == 1, r
    assert needle in r.err and str(src) in r.err
    assert len(r.err.strip().splitlines()) == 1
    assert not out.exists() and src.read_bytes() == content


def test_keep_primitives_as_implicit_prims(tmp_path: Path) -> None:
    """Sphere, Cylinder, Cone (closed) and Cube stay implicit; an open cone stays a mesh; the
    implicit prims' world boxes hold the reader's tessellation (which is inscribed)."""
    src = Path(__file__).resolve().parent / "data" / "inventor_prims" / "shapes.iv"
    out = tmp_path / "prims.usda"
    r = run_cli("import", src, "-o", out, "--keep-primitives")
    assert r.code == 0, r
    stage = Usd.Stage.Open(str(out))
    assert validate(stage) == []
    geom = stage.GetDefaultPrim().GetChild("Geom").GetChildren()
    assert [p.GetTypeName() for p in geom] == ["Sphere", "Cylinder", "Cone", "Mesh", "Cube"]
    for prim, fs in zip(geom, load_geometry(src), strict=True):
        lo, hi = _world_bbox(stage, str(prim.GetPath()))
        flo, fhi = fs.bounds()
        assert np.all(lo <= flo + 1e-6) and np.all(hi >= fhi - 1e-6), prim.GetPath()
        np.testing.assert_allclose(lo, flo, atol=0.05)
        np.testing.assert_allclose(hi, fhi, atol=0.05)
    cone = UsdGeom.Cone(geom[2])
    assert cone.GetRadiusAttr().Get() == pytest.approx(0.4)
    assert cone.GetHeightAttr().Get() == pytest.approx(1.2)


def test_import_obj_and_gltf(tmp_path: Path) -> None:
    data = Path(__file__).resolve().parent / "data"
    for src, n in ((data / "meshes" / "groups.obj", None), (data / "gltf" / "CesiumMan.glb", 1)):
        out = tmp_path / f"{src.stem}.usda"
        if src.suffix == ".obj":  # the CLI says the file's polyline is skipped
            r = run_cli("import", src, "-o", out)  # the warning as one line on stderr
            assert r.err.startswith("artbody: warning: ") and r.err.count("\n") == 1, r
            assert re.search(r"groups.obj:line 32: skipped 'l' statements", r.err), r
        else:
            r = run_cli("import", src, "-o", out)
        assert r.code == 0, r
        stage = Usd.Stage.Open(str(out))
        assert validate(stage) == []
        prims = stage.GetDefaultPrim().GetChild("Geom").GetChildren()
        if src.suffix == ".obj":  # the file's polyline is said to be skipped, not dropped silently
            with pytest.warns(MeshWarning, match=r"groups.obj:line 32: skipped 'l' statements"):
                facesets = load_geometry(src)
        else:
            facesets = load_geometry(src)
        assert len(prims) == len(facesets) == (n or len(facesets))
        for prim, fs in zip(prims, facesets, strict=True):
            mesh = UsdGeom.Mesh(prim)
            assert list(mesh.GetFaceVertexCountsAttr().Get()) == fs.face_vertex_counts.tolist()
            np.testing.assert_allclose(np.array(mesh.GetPointsAttr().Get()), fs.points, atol=1e-6)
