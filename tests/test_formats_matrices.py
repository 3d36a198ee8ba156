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
