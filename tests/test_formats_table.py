"""The one format table: every extension it lists loads a real file for every role it claims,
its errors name the file and what is accepted, and docs/formats.md is generated from it."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
import trimesh
from pxr import Usd, UsdGeom

from usd_artbody.formats import table
from usd_artbody.formats.table import FormatError

DATA = Path(__file__).resolve().parent / "data"
ROOT = Path(__file__).resolve().parents[1]

# One real file per (extension, role) the table claims.
FIXTURES = {
    (".iv", "geometry"): DATA / "formats" / "arm.iv",
    (".iv", "skeleton"): DATA / "formats" / "arm.iv",
    (".wrl", "geometry"): DATA / "formats" / "arm.wrl",
    (".wrl", "skeleton"): DATA / "formats" / "arm.wrl",
    (".vrml", "geometry"): DATA / "formats" / "arm.vrml",
    (".vrml", "skeleton"): DATA / "formats" / "arm.vrml",
    (".obj", "geometry"): DATA / "meshes" / "plain.obj",
    (".stl", "geometry"): DATA / "meshes" / "three.stl",
    (".ply", "geometry"): DATA / "meshes" / "tetra_le.ply",
    (".off", "geometry"): DATA / "meshes" / "tetra.off",
    (".gltf", "geometry"): DATA / "gltf" / "SimpleSkin.gltf",
    (".gltf", "skeleton"): DATA / "gltf" / "SimpleSkin.gltf",
    (".gltf", "weights"): DATA / "gltf" / "SimpleSkin.gltf",
    (".glb", "geometry"): DATA / "gltf" / "CesiumMan.glb",
    (".glb", "skeleton"): DATA / "gltf" / "CesiumMan.glb",
    (".glb", "weights"): DATA / "gltf" / "CesiumMan.glb",
    (".bvh", "skeleton"): DATA / "bvh" / "features.bvh",
    (".bvh", "motion"): DATA / "bvh" / "features.bvh",
    (".usd", "geometry"): DATA / "formats" / "lbs.usd",
    (".usd", "skeleton"): DATA / "formats" / "lbs.usd",
    (".usda", "geometry"): DATA / "usdskel" / "lbs.usda",
    (".usda", "skeleton"): DATA / "usdskel" / "lbs.usda",
    (".usdc", "geometry"): DATA / "formats" / "lbs.usdc",
    (".usdc", "skeleton"): DATA / "formats" / "lbs.usdc",
    (".usdz", "geometry"): DATA / "formats" / "lbs.usdz",
    (".usdz", "skeleton"): DATA / "formats" / "lbs.usdz",
    (".json", "skeleton"): DATA / "formats" / "skeleton.json",
    (".mhskel", "skeleton"): DATA / "makehuman" / "default.mhskel",
    (".mhw", "weights"): DATA / "makehuman" / "default_weights.mhw",
}

CLAIMED = [(e, r) for f in table.FORMATS for e in f.extensions for r in sorted(f.reads)]


def test_every_claim_has_a_fixture():
    assert sorted(CLAIMED) == sorted(FIXTURES)


def _mesh_triangles(path: Path) -> int:
    """Triangles in every mesh of *path*, counted by trimesh (the independent reader)."""
    loaded = trimesh.load(str(path), process=False, force="scene")
    return sum(len(g.faces) for g in loaded.geometry.values())


def _usd_mesh_prims(path: Path) -> int:
    """Mesh and implicit-shape prims of a USD stage, counted by pxr."""
    stage = Usd.Stage.Open(str(path))
    kinds = (UsdGeom.Mesh, UsdGeom.Cube, UsdGeom.Sphere, UsdGeom.Cylinder, UsdGeom.Cone)
    return sum(1 for p in stage.Traverse() if any(p.IsA(k) for k in kinds))


@pytest.mark.parametrize(("ext", "role"), CLAIMED)
def test_every_extension_loads_for_every_role(ext: str, role: str):
    path = FIXTURES[(ext, role)]
    assert path.suffix.lower() == ext
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        loaded = {
            "geometry": table.load_geometry,
            "skeleton": table.load_skeleton,
            "motion": table.load_motion,
            "weights": table.load_weights,
        }[role](path)
    fmt = table.for_path(path, role).name
    if role == "geometry":
        assert loaded and all(fs.face_count > 0 for fs in loaded)
        if fmt in ("obj", "stl", "ply", "off", "gltf"):
            assert sum(fs.triangle_count() for fs in loaded) == _mesh_triangles(path)
        elif fmt == "usd":
            assert len(loaded) == _usd_mesh_prims(path)
        else:  # the arm: a Cube (12 triangles) and a 16-sided Cylinder (64 triangles)
            assert [fs.triangle_count() for fs in loaded] == [12, 64]
    elif role == "skeleton":
        names = [j.name for j in loaded.joints]
        if fmt == "inventor":
            assert names == ["UpperArm", "ForeArm"] and loaded.name == "arm"
        elif fmt == "usd":
            assert len(names) == 3  # lbs.usda's Skeleton: joints A, A/B, A/B/C
        elif fmt == "bvh":
            assert names[:2] == ["mixamorig_Hips", "Spine"] and loaded.name == "features"
        else:
            assert len(names) > 1
    elif role == "motion":
        assert loaded.frame_count > 0 and loaded.motion.shape[0] == loaded.frame_count
    elif fmt == "makehuman":  # the base mesh's 19158 vertices, one column per weighted bone
        assert loaded.weights.shape == (19158, len(loaded.joint_names)) and loaded.weights.any()
    else:
        weights = np.concatenate([m.weights for m in loaded.meshes])
        np.testing.assert_allclose(weights.sum(axis=1), 1.0, atol=1e-5)


def test_body_names_keep_the_files_spelling():
    """``CesiumMan.glb`` gives ``/CesiumMan``, not ``/Cesiumman``."""
    assert table.load_skeleton(DATA / "gltf" / "CesiumMan.glb").name == "CesiumMan"


def test_unknown_extension_names_the_file_and_what_is_accepted(tmp_path: Path):
    path = tmp_path / "model.xyz"
    path.write_text("x")
    with pytest.raises(FormatError) as info:
        table.load_geometry(path)
    assert str(info.value).startswith(f"{path}: unknown geometry format .xyz; accepted: ")
    assert table.describe("geometry") in str(info.value)
    assert "\n" not in str(info.value)


def test_a_format_without_the_role_is_refused_by_name():
    with pytest.raises(FormatError, match=r"BVH gives no geometry; accepted: Open Inventor"):
        table.for_path(DATA / "bvh" / "features.bvh", "geometry")


def test_describe_lists_bvh_for_skeletons():
    text = table.describe("skeleton")
    assert "BVH (.bvh)" in text and "glTF 2.0 (.gltf, .glb)" in text
    assert "Wavefront OBJ" not in text
    assert table.describe("motion") == "BVH (.bvh)"


def test_usd_extensions_are_defined_once():
    assert table.USD_EXTENSIONS == (".usd", ".usda", ".usdc", ".usdz")
    assert table.extensions(writes="mesh") == (".obj", ".stl", ".ply", ".off", ".gltf", ".glb")


def test_docs_format_list_is_current():
    page = (ROOT / "docs" / "formats.md").read_text(encoding="utf-8")
    assert table.with_table(page) == page, "run table.write_docs('docs/formats.md')"
    assert "| BVH | `.bvh` | skeleton, motion | motion |" in page
