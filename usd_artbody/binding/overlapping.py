"""Overlapping test (paper 3.3.1, eq. 4), vectorised over every faceset-element pair:

T(i, j) = 0  if  F_i.max < S_j.min  or  F_i.min > S_j.max  on x, y or z;  else 1.
"""

from __future__ import annotations

import numpy as np


def overlapping_test(
    f_min: np.ndarray, f_max: np.ndarray, s_min: np.ndarray, s_max: np.ndarray
) -> np.ndarray:
    """(F, S) uint8 table of box overlaps between faceset boxes and element boxes."""
    apart = (f_max[:, None, :] < s_min[None, :, :]) | (f_min[:, None, :] > s_max[None, :, :])
    return np.asarray(~apart.any(axis=2), dtype=np.uint8)
