"""Segmentation (paper 3.3): bounding boxes, and calibration of the skeleton onto the skin.

**Boxes.** A faceset's box is the axis-aligned box of its points. A skeleton element's box is
the axis-aligned box of its link segment grown by a *thickness* ``r`` on every side:
``r = max(thickness * link_length, min_thickness * skeleton_size)`` with defaults 0.25 and
0.02 — a bone is a capsule of radius a quarter of its length (a bone with no length still gets
2 % of the skeleton's diagonal), which is about the girth of a limb around its bone.

**Calibration (eq. 3).** Skeleton and geometry come from different tools, in different units
and places. Per axis: ``scl = (Geom.max - Geom.min) / (Skel.max - Skel.min)`` and
``x' = (x - Skel.min) * scl + Geom.min``. ``mode="axis"`` is the paper's; ``"uniform"`` uses
one scale (the mean of the axis scales of the axes where the skeleton has extent) and aligns
box centres, keeping the skeleton's proportions; ``"none"`` leaves the skeleton where it is
(already aligned).

One refinement of eq. 3: bones lie *inside* the skin, so on an axis where the skeleton is
nearly flat (extent below ``flat`` = 25 % of its largest extent — a standing human's depth)
the ratio of extents is meaningless (a skeleton 2 cm deep in a body 40 cm deep would be
stretched 20-fold), and so is aligning box corners. Such axes (and every axis in uniform
mode) take the mean scale of the other axes and align centroids instead: the mean of the
skeleton's joint and link-end positions onto the area-weighted centroid of the surface.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from usd_artbody.binding.preprocessing import FacesetArray, SkeletonArray
from usd_artbody.errors import ModelError

CALIBRATION_MODES = ("axis", "uniform", "none")


@dataclass(frozen=True)
class Calibration:
    """``x' = (x - skel_min) * scale + geom_min`` per axis (eq. 3)."""

    mode: str
    scale: np.ndarray
    skel_min: np.ndarray
    geom_min: np.ndarray

    def apply(self, points: np.ndarray) -> np.ndarray:
        return (np.asarray(points) - self.skel_min) * self.scale + self.geom_min

    def to_json(self) -> dict:
        return {
            "mode": self.mode,
            "scale": self.scale.tolist(),
            "skelMin": self.skel_min.tolist(),
            "geomMin": self.geom_min.tolist(),
        }

    @property
    def is_identity(self) -> bool:
        return bool(np.allclose(self.scale, 1) and np.allclose(self.skel_min, self.geom_min))


def calibrate(
    skel: SkeletonArray, faces: FacesetArray, mode: str = "axis", flat: float = 0.25
) -> Calibration:
    """Eq. 3: the map placing the skeleton's box onto the geometry's box."""
    if mode not in CALIBRATION_MODES:
        raise ModelError(f"unknown calibration {mode!r} (axis, uniform or none)")
    s_lo, s_hi = skel.bounds()
    g_lo, g_hi = faces.bounds()
    if mode == "none":
        return Calibration(mode, np.ones(3), np.zeros(3), np.zeros(3))
    s_ext, g_ext = s_hi - s_lo, g_hi - g_lo
    if s_ext.max() <= 0:
        raise ModelError("binding: the skeleton has no extent (all joints at one point)")
    is_flat = s_ext < flat * s_ext.max()
    ratio = g_ext / np.where(is_flat, 1.0, s_ext)
    mean = float(ratio[~is_flat].mean())
    scale = np.where(is_flat, mean, ratio)
    if mode == "uniform":
        scale = np.full(3, mean)
    # Flat axes (and every axis in uniform mode) align centroids.
    skel_min = s_lo.copy()
    centre_axes = is_flat | (mode == "uniform")
    s_c = skel.points.mean(axis=0)
    w = np.concatenate(faces.face_areas)
    g_c = (np.concatenate(faces.face_centres) * w[:, None]).sum(axis=0) / max(w.sum(), 1e-300)
    geom_min = np.where(centre_axes, g_c - (s_c - s_lo) * scale, g_lo)
    return Calibration(mode, scale, skel_min, geom_min)


def calibrated(skel: SkeletonArray, cal: Calibration) -> SkeletonArray:
    """The skeleton array moved by a calibration."""
    return SkeletonArray(
        skel.names, skel.ids, skel.parents, cal.apply(skel.origins), cal.apply(skel.ends)
    )


def element_boxes(
    skel: SkeletonArray, thickness: float = 0.25, min_thickness: float = 0.02
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Boxes (mins, maxs) of the skeleton elements and their thickness radii."""
    radius = np.maximum(thickness * skel.lengths, min_thickness * skel.size)
    lo = np.minimum(skel.origins, skel.ends) - radius[:, None]
    hi = np.maximum(skel.origins, skel.ends) + radius[:, None]
    return lo, hi, radius
