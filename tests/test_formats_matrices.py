"""The USD boundary's matrix helpers: column vectors inside, Gf's row vectors outside."""

from __future__ import annotations

import numpy as np
from pxr import Gf

from usd_artbody.stage.matrices import from_gf, from_gf_array, to_gf, to_gf_array


def _column_matrix() -> np.ndarray:
    """A turn of 90 degrees about Z then a move by (1, 2, 3), for column vectors."""
    return np.array([[0.0, -1, 0, 1], [1, 0, 0, 2], [0, 0, 1, 3], [0, 0, 0, 1]])


def test_to_gf_transforms_points_as_gf_does():
    m = _column_matrix()
    gf = to_gf(m)
    p = np.array([1.0, 0.0, 0.0, 1.0])
    moved = gf.Transform(Gf.Vec3d(1, 0, 0))  # Gf: row vector times matrix
    np.testing.assert_allclose(list(moved), (m @ p)[:3])
    np.testing.assert_allclose(list(gf.ExtractTranslation()), [1, 2, 3])


def test_round_trips():
    m = _column_matrix()
    np.testing.assert_array_equal(from_gf(to_gf(m)), m)
    batch = np.stack([m, np.eye(4), m @ m])
    arr = to_gf_array(batch)
    assert len(arr) == 3 and arr[0] == to_gf(m)
    np.testing.assert_array_equal(from_gf_array(arr), batch)


_IV_CUBE = """#Inventor V2.1 ascii
Separator {
  Transform { translation 1 2 3  rotation 0 0 1 0.5  scaleFactor 1 2 1 }
  MatrixTransform { matrix 1 0 0 0  0 1 0 0  0 0 1 0  -4 5 6 1 }
  Cube { width 2 height 4 depth 6 }
}
"""


def test_inventor_primitive_matrix_is_column_vector_and_written_through_to_gf(tmp_path):
    """The reader's primitive matrix takes column vectors (its last column is where the cube's
    centre lands); authored as an implicit prim through ``to_gf``, USD's own bounding box of
    that prim is the box of our tessellated points."""
    from pxr import Sdf, Usd, UsdGeom

    from usd_artbody.formats.inventor.reader import load_inventor
    from usd_artbody.stage.mesh_authoring import author_facesets

    path = tmp_path / "cube.iv"
    path.write_text(_IV_CUBE)
    (cube,) = load_inventor(path)
    m = cube.primitive["matrix"]
    np.testing.assert_allclose(m[3], [0, 0, 0, 1])
    # The cube's centre: the file's SbMatrix moves by (-4, 5, 6) first (rows: translation in
    # the last row), then the Transform scales by (1, 2, 1), turns 0.5 rad about Z, moves.
    c, s = np.cos(0.5), np.sin(0.5)
    centre = np.array([c * -4 - s * 10 + 1, s * -4 + c * 10 + 2, 6 + 3])
    np.testing.assert_allclose(m[:3, 3], centre, atol=1e-12)
    np.testing.assert_allclose(cube.points.mean(axis=0), centre, atol=1e-9)

    stage = Usd.Stage.CreateInMemory()
    (prim_path,) = author_facesets(stage, Sdf.Path("/Shapes"), [cube], keep_primitives=True)
    prim = stage.GetPrimAtPath(prim_path)
    assert prim.IsA(UsdGeom.Cube)
    cache = UsdGeom.BBoxCache(Usd.TimeCode.Default(), [UsdGeom.Tokens.default_])
    box = cache.ComputeWorldBound(prim).ComputeAlignedRange()
    lo, hi = cube.bounds()
    np.testing.assert_allclose(list(box.GetMin()), lo, atol=1e-5)
    np.testing.assert_allclose(list(box.GetMax()), hi, atol=1e-5)
