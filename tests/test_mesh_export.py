"""artbody export-mesh: the posed skin as glTF/OBJ/PLY/STL/OFF, written by trimesh and read back
by the project's own readers (an independent code path), against USD's world transforms."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from pxr import Usd, UsdGeom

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


@pytest.mark.parametrize("ext", [".glb", ".gltf", ".obj"])
def test_pieces_at_their_posed_world_places(posed: Path, tmp_path: Path, ext: str) -> None:
    out = tmp_path / f"posed{ext}"
    r = run_cli("export-mesh", posed, "-o", out, "--time", "5")
    assert r.code == 0, r
    want = _world_pieces(posed, 5)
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
    assert np.abs(rest["l_hand"] - want["l_hand"]).max() > 10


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
