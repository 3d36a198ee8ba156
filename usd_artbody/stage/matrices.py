"""The one pair of helpers between the package's matrices and USD's.

Inside the package a 4x4 transform takes column vectors: ``p' = M @ p`` with the translation
in the last column (as glTF, :mod:`usd_artbody.kinematics.rotations`, FK and IK have it).
``Gf.Matrix4d`` takes row vectors (``p' = p * M``, translation in the last row), so a matrix
crosses the USD boundary transposed, here and nowhere else.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from pxr import Gf, Vt


def to_gf(m: np.ndarray) -> Gf.Matrix4d:
    """The ``Gf.Matrix4d`` of the column-vector 4x4 matrix *m*."""
    return Gf.Matrix4d(np.asarray(m, dtype=np.float64).T.tolist())


def from_gf(gf: Gf.Matrix4d) -> np.ndarray:
    """The column-vector (4, 4) float64 matrix of a ``Gf.Matrix4d``."""
    return np.array(gf, dtype=np.float64).T


def to_gf_array(ms: np.ndarray) -> Vt.Matrix4dArray:
    """A ``Vt.Matrix4dArray`` of the column-vector matrices *ms* (shape (n, 4, 4))."""
    rows = np.ascontiguousarray(np.asarray(ms, dtype=np.float64).transpose(0, 2, 1))
    return Vt.Matrix4dArray.FromNumpy(rows)


def from_gf_array(gfs: Iterable[Gf.Matrix4d]) -> np.ndarray:
    """The column-vector (n, 4, 4) float64 matrices of ``Gf.Matrix4d`` values."""
    rows = np.array([np.array(g, dtype=np.float64) for g in gfs], dtype=np.float64)
    return rows.reshape(-1, 4, 4).transpose(0, 2, 1)
