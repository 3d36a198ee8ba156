"""Does the skeleton fit the skin? Binding a skeleton to geometry it does not fit (a human
template on a dog, a skeleton beside the mesh, a T-pose over an A-pose) still produces weights,
so the binding measures the fit and says so.

Two measures, both 0..1 (1 is a perfect fit):

- **links inside**: the share of the links' length inside the skin (9 samples per link, each
  inside when the nearest skin vertex's outward normal faces away from it), weighted by length;
- **skin near a link**: the share of the skin's vertices within ``NEAR`` x the skin's size of
  some link (a skeleton beside the mesh, or a limb with no bone in it, leaves skin far from
  every link). A scale from the skin's median distance to its links was tried and dropped:
  a rig with bones at the skin (MakeHuman's face) makes that median tiny.

A fit below ``MIN_INSIDE`` / ``MIN_NEAR`` is a :class:`FitWarning` (``warnings.warn``, one line
with the figures), or with ``strict`` an :class:`~usd_artbody.errors.ModelError`.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from usd_artbody.errors import ModelError

MIN_INSIDE = 0.75
"""Below this share of link length inside the skin, the skeleton does not fit (measured: 0.90
MakeHuman, 0.93 CesiumMan, 1.0 RiggedSimple and SimpleSkin; CesiumMan's arms turned 30 degrees
off its T-pose 0.64, its skeleton moved 0.3 m sideways 0.12)."""

MIN_NEAR = 0.9
"""Below this share of skin vertices near a link, the skeleton does not fit."""

NEAR = 0.25
"""Near a link: within this x the skin's bounding-box diagonal."""


SAMPLE = 8_000
"""At most about this many skin vertices are measured for "skin near a link"."""


class FitWarning(UserWarning):
    """The skeleton does not fit the skin it is bound to."""


@dataclass(frozen=True)
class FitScore:
    inside: float | None  # share of link length inside the skin (None: not measured)
    near: float  # share of skin vertices near a link

    @property
    def ok(self) -> bool:
        return (self.inside is None or self.inside >= MIN_INSIDE) and self.near >= MIN_NEAR

    def __str__(self) -> str:
        near = f"{100 * self.near:.0f}% of the skin near a link (want >= {100 * MIN_NEAR:.0f}%)"
        if self.inside is None:
            return near
        return (
            f"{100 * self.inside:.0f}% of the links inside the skin (want >= "
            f"{100 * MIN_INSIDE:.0f}%), {near}"
        )


def fit_score(
    points: np.ndarray, normals: np.ndarray | None, origins: np.ndarray, ends: np.ndarray
) -> FitScore:
    """The fit of links (origins -> ends) in a skin (welded points and outward normals; without
    normals only "skin near a link" is measured)."""
    from usd_artbody.binding.bone_heat import segment_closest_nearest
    from usd_artbody.binding.deforming import signed_depth

    if len(points) == 0 or len(origins) == 0:
        return FitScore(0.0, 0.0)
    size = float(np.linalg.norm(points.max(axis=0) - points.min(axis=0))) or 1.0
    stride = max(1, len(points) // SAMPLE)  # a figure, not a per-vertex answer: sample
    _, dist = segment_closest_nearest(points[::stride], origins, ends)
    near = float(np.mean(dist <= NEAR * size))
    if normals is None:
        return FitScore(None, near)
    s = np.linspace(0.0, 1.0, 9)
    samples = origins[:, None, :] + s[None, :, None] * (ends - origins)[:, None, :]
    depth = signed_depth(samples.reshape(-1, 3), points, normals).reshape(len(origins), 9)
    length = np.linalg.norm(ends - origins, axis=1)
    w = np.where(length > 0, length, size * 1e-3)
    inside = float((w * (depth > 0).mean(axis=1)).sum() / w.sum())
    return FitScore(inside, near)


def check_fit(fit: FitScore, strict: bool = False, where: str = "binding") -> None:
    """Warn (or with *strict* raise) when the fit is poor."""
    if fit.ok:
        return
    msg = f"{where}: the skeleton does not fit the skin: {fit}"
    if strict:
        raise ModelError(msg + " (--strict)")
    warnings.warn(msg, FitWarning, stacklevel=3)
