"""Smooth binding of one skin: which bones deform (:mod:`.deforming`), their bone-heat weights
(:mod:`.bone_heat`) and the rigid faces from the same field (argmax of summed corner weights),
with the fit check (:mod:`.fit`) on the way."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from usd_artbody.binding.bone_heat import HeatWeights, SkinMesh, bone_heat, skin_mesh
from usd_artbody.binding.deforming import Deforming, deforming_bones
from usd_artbody.binding.fit import FitScore, check_fit, fit_score


@dataclass
class SmoothBind:
    """What :func:`smooth_bind` decided."""

    heat: HeatWeights
    deforming: Deforming
    fit: FitScore
    skin: SkinMesh


def smooth_bind(
    points: np.ndarray,
    triangles: np.ndarray,
    origins: np.ndarray,
    ends: np.ndarray,
    parents: np.ndarray,
    names: list[str],
    exclude: tuple[str, ...] = (),
    include: tuple[str, ...] = (),
    detect: bool = True,
    influences: int = 4,
    strict: bool = False,
    where: str = "binding",
    check: bool = True,
    method: str = "heat",
) -> SmoothBind:
    """Bone-heat weights of a skin for the bones that deform it.

    *exclude* / *include*: ``fnmatch`` patterns on joint names (see :mod:`.deforming`);
    *strict*: a poor fit is an error instead of a warning (:func:`.fit.check_fit`); *check*:
    run the fit check (off when the caller checked the whole geometry); *method*: ``"heat"``,
    or ``"distance"`` for :func:`.skinning.smooth_weights`' inverse-distance weights over the
    same deforming bones.
    """
    o = np.asarray(origins, dtype=np.float64)
    e = np.asarray(ends, dtype=np.float64)
    skin = skin_mesh(points, triangles, o, e)
    fit = fit_score(skin.points, skin.normals, o, e)
    if check:
        check_fit(fit, strict, where)
    deform = deforming_bones(
        skin.points, skin.normals, o, e, np.asarray(parents), names, exclude, include, detect
    )
    if method == "distance":
        from usd_artbody.binding.skinning import smooth_weights

        bones = np.nonzero(deform.mask)[0]
        idx, w = smooth_weights(points, o[bones], e[bones], influences, method="distance")
        heat = HeatWeights(
            bones[idx].astype(np.int32), w, 0, 0, 0, np.zeros(len(names), dtype=np.int64)
        )
    else:
        heat = bone_heat(
            points, triangles, o, e, deform.mask, influences, skin=skin, parents=np.asarray(parents)
        )
    return SmoothBind(heat, deform, fit, skin)
