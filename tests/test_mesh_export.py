"""artbody export-mesh: the posed skin as glTF/OBJ/PLY/STL/OFF, written by trimesh and read back
by the project's own readers (an independent code path), against USD's world transforms."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh
from pxr import Sdf, Usd, UsdGeom

from tests.helpers import run_cli, write_mannequin
from usd_artbody.commands import Editor
from usd_artbody.formats.table import load_geometry
from usd_artbody.model import schema as S
from usd_artbody.stage.authoring import has_api


@pytest.fixture(scope="module")
def posed(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("mesh_export")
    geo = write_mannequin(folder)
    path = folder / "posed.usda"
    ed = Editor(Usd.Stage.CreateNew(str(path)))
    ed.run("new-body", template="human20")
    ed.run("bind", geometry=str(geo))
    ed.stage.GetRootLayer().Export(str(folder / "rest.usda"))
    ed.run("pose", joint="l_elbow", values=[-90], time=5)
    ed.run("pose", joint="r_knee", values=[60], time=5)
    ed.stage.Save()
    return path


def _world_pieces(path: Path, time: float | None) -> dict[str, np.ndarray]:
    """Each bound piece's points in world space at *time* (None: the default, the rest pose),
    from USD's XformCache."""
    stage = Usd.Stage.Open(str(path))
    cache = UsdGeom.XformCache(Usd.TimeCode.Default() if time is None else Usd.TimeCode(time))
    out = {}
    for prim in stage.Traverse():
        if prim.IsA(UsdGeom.Mesh) and has_api(prim, S.SKIN_API):
            m = np.array(cache.GetLocalToWorldTransform(prim))
            pts = np.array(UsdGeom.Mesh(prim).GetPointsAttr().Get(), dtype=np.float64)
            out[prim.GetName()] = pts @ m[:3, :3] + m[3, :3]
    return out


def _in_gltf_convention(path: Path, pts: np.ndarray) -> np.ndarray:
    """*pts* (stage space of *path*) in glTF's metres and Y up, written out by hand: a Z-up
    point (x, y, z) is (x, z, -y) in Y up."""
    stage = Usd.Stage.Open(str(path))
    out = pts * UsdGeom.GetStageMetersPerUnit(stage)
    if UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z:
        out = np.stack([out[:, 0], out[:, 2], -out[:, 1]], axis=1)
    return out


@pytest.mark.parametrize("ext", [".glb", ".gltf", ".obj"])
def test_pieces_at_their_posed_world_places(posed: Path, tmp_path: Path, ext: str) -> None:
    out = tmp_path / f"posed{ext}"
    r = run_cli("export-mesh", posed, "-o", out, "--time", "5")
    assert r.code == 0, r
    want = _world_pieces(posed, 5)
    if ext != ".obj":  # glTF is metres, Y up; OBJ keeps the stage's units (and says so)
        want = {k: _in_gltf_convention(posed, v) for k, v in want.items()}
        assert "to glTF's Y up, metres" in r.out, r
    else:
        assert "(.obj states no units)" in r.out, r
    assert f"{len(want)} meshes" in r.out
    got = {fs.name: fs for fs in load_geometry(out)}
    assert set(got) == set(want)
    for name, pts in want.items():
        fs = got[name]
        used = np.unique(fs.face_vertex_indices)
        # Every point of the piece is there (a piece's points are all used by its faces).
        np.testing.assert_allclose(
            np.sort(fs.points[used], axis=0), np.sort(pts, axis=0), atol=1e-5
        )
    # The bent elbow moved the hand: at rest it is elsewhere, by more than a forearm's width
    # (the mannequin is in centimetres).
    rest = _world_pieces(posed.parent / "rest.usda", None)
    moved = np.abs(rest["l_hand"] - _world_pieces(posed, 5)["l_hand"]).max()
    assert moved > 10


def test_z_up_millimetre_stage_comes_out_upright_in_metres(posed: Path, tmp_path: Path) -> None:
    """The robotcop case (millimetres, Z up): the .glb is a figure of the stage's height in
    metres, standing along glTF's +Y, head up; the OBJ keeps the stage's numbers."""
    layer = Sdf.Layer.FindOrOpen(str(posed))
    zup = tmp_path / "zup_mm.usda"
    layer.Export(str(zup))
    stage = Usd.Stage.Open(str(zup))
    # The same numbers read as Z-up millimetres: the mannequin's Y extent becomes its height
    # only after a turn, so turn the points too (a real Z-up asset stands along Z).
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(stage, 0.001)
    root = stage.GetPrimAtPath("/" + stage.GetDefaultPrim().GetName())
    UsdGeom.Xformable(root).AddRotateXOp(opSuffix="zup").Set(90.0)
    stage.Save()
    pieces = _world_pieces(zup, None)
    pts = np.concatenate(list(pieces.values()))
    height_mm = np.ptp(pts[:, 2])
    assert np.ptp(pts[:, 2]) > 2 * np.ptp(pts[:, 1])  # it stands along the stage's Z
    glb = tmp_path / "zup.glb"
    r = run_cli("export-mesh", zup, "-o", glb)
    assert r.code == 0 and "from the stage's Z up, 0.001 m/unit" in r.out, r
    scene = trimesh.load(str(glb), force="scene")
    got = scene.to_geometry() if hasattr(scene, "to_geometry") else scene.dump(concatenate=True)
    ext = np.ptp(got.vertices, axis=0)
    assert ext[1] == pytest.approx(height_mm * 0.001, rel=1e-5)  # metres, along +Y
    stage_ext = np.ptp(pts, axis=0) * 0.001
    np.testing.assert_allclose(ext, stage_ext[[0, 2, 1]], rtol=1e-5)
    # The top piece in the stage (its head) is the top piece of the file: face up.
    top = max(pieces, key=lambda k: pieces[k][:, 2].max())
    nodes = {name: scene.graph.get(name)[1] for name in scene.graph.nodes_geometry}
    top_y = scene.geometry[nodes[top]].vertices[:, 1].max()
    assert top_y == pytest.approx(got.vertices[:, 1].max(), abs=1e-6)
    assert top_y == pytest.approx(pts[:, 2].max() * 0.001, abs=1e-6)
    obj = tmp_path / "zup.obj"
    r = run_cli("export-mesh", zup, "-o", obj)
    assert r.code == 0 and "in the stage's Z up, 0.001 m/unit (.obj states no units)" in r.out
    facesets = load_geometry(obj)
    hi = np.max([fs.bounds()[1] for fs in facesets], axis=0)
    np.testing.assert_allclose(hi, pts.max(axis=0), atol=1e-3)


@pytest.mark.parametrize("ext", [".stl", ".ply", ".off"])
def test_single_mesh_formats_hold_every_triangle(posed: Path, tmp_path: Path, ext: str) -> None:
    out = tmp_path / f"posed{ext}"
    r = run_cli("export-mesh", posed, "-o", out, "--time", "5")
    assert r.code == 0, r
    triangles = int(r.out.split(" meshes, ")[1].split()[0])
    stage = Usd.Stage.Open(str(posed))
    expected = sum(
        int(np.sum(np.asarray(UsdGeom.Mesh(p).GetFaceVertexCountsAttr().Get()) - 2))
        for p in stage.Traverse()
        if p.IsA(UsdGeom.Mesh)
    )
    assert triangles == expected
    facesets = load_geometry(out)
    assert sum(fs.triangle_count() for fs in facesets) == expected
    lo = np.min([fs.bounds()[0] for fs in facesets], axis=0)
    hi = np.max([fs.bounds()[1] for fs in facesets], axis=0)
    pts = np.concatenate(list(_world_pieces(posed, 5).values()))
    np.testing.assert_allclose(lo, pts.min(axis=0), atol=1e-4)
    np.testing.assert_allclose(hi, pts.max(axis=0), atol=1e-4)


def test_bad_format_and_empty_stage(posed: Path, tmp_path: Path) -> None:
    r = run_cli("export-mesh", posed, "-o", tmp_path / "x.fbx")
    assert r.code == 1 and "export-mesh writes .obj, .stl, .ply, .off, .gltf, .glb" in r.err, r
    assert not (tmp_path / "x.fbx").exists()
    empty = tmp_path / "empty.usda"
    assert run_cli("new", empty).code == 0
    r = run_cli("export-mesh", empty, "-o", tmp_path / "e.glb")
    assert r.code == 1 and "no geometry to export" in r.err, r
    assert not list(tmp_path.glob("*.glb")) and not list(tmp_path.glob(".e*"))
