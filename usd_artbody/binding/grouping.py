"""Grouping test (paper 3.3.2). The paper's heuristic is lost with its figure 10; this is ours.

After the overlapping test a faceset is a candidate of every element whose box touches its
box: the paper's upper body touches seven elements, its right-shoulder element four facesets.
Boxes overlap much more than skin and bone belong together, so for every remaining pair
(faceset i, element j) we measure how well they fit, from both sides:

- **bone in skin** ``c_ij``: the fraction of element j's link segment that lies inside the
  *core* of faceset i's box: the box shrunk on each side by ``margin`` = 15 % of the faceset's
  thickness (its smallest extent, or 5 % of its largest if it is flat) — as much as a
  neighbouring limb pokes into it at a joint, and no more, so a long limb or a whole body is not
  trimmed of its ends. A bone that only touches the faceset's edge scores low;
- **skin on bone** ``a_ij``: the fraction of faceset i's surface area whose nearest element is
  j, among the candidates whose bone lies (partly) inside i's core — a bone outside the skin
  does not compete for it (distance to the segment, joint boundaries respected; at most
  ``sample`` faces are measured, evenly strided).

A bone's fair share of skin grows with its length, so the share is compared with the bone's
share of the length of the competing bones: ``a'_ij = a_ij / (l_j / sum l)``, and the fit is
``f_ij = c_ij * min(1, a'_ij)``: 1 for a bone wholly inside skin that is mostly its own,
near 0 for a bone that crosses the box of a faceset without any skin of its own there (a leg
bone passing through the box of a faceset holding the arms). A joint without a link (a root
placed on its first child) neither competes for skin nor fits any, unless no element has a
link. Two rules, rows first, then columns:

1. **rows**: a faceset keeps the elements with ``f_ij >= keep * max_j f_ij`` (``keep`` = 0.25).
   A faceset that contains no bone at all (all ``f_ij = 0``: an eye, a shoulder cap) keeps its
   single element with the largest ``a_ij``: the bone its surface is nearest to.
2. **columns** (the grouping proper): an element kept by several facesets stays with those
   that fit it at least ``share`` = 0.7 times as well as the best of them; a worse-fitting
   faceset gives it up, unless it is that faceset's only element. So a bone goes with the skin
   modelled for it (the collar for the clavicles, the hips for the pelvis), while several
   facesets that are each wholly on one element (head, eyes, lips on the head) all stay.

The data's characteristics decide first: a faceset whose box holds most of the skeleton
(``whole_skin`` = 60 % of all bones lie mostly inside it) is a *whole skin*, one mesh around
the body as a glTF character is, not a part of a modelled figure. Its candidates are simply
the bones lying (even partly) inside its box; the split assigns its faces. The rules below are for
parts.

On the paper's example (see tests and docs/binding.md): the upper body contains the two spine
elements wholly, and most of its surface is nearest to them; the clavicles' and shoulders'
bones poke into its box but own little of its surface, the neck/head and hip bones only touch
its edges: only the two spine elements stay. The right-shoulder element's box touches the upper
body, the shoulder cap, the upper arm and the neck; its bone lies in none of their cores but the
cap's, which has no other bone: only the shoulder faceset keeps it.
"""

from __future__ import annotations

import numpy as np

from usd_artbody.binding.nearest_bone import guards, nearest_element
from usd_artbody.binding.preprocessing import FacesetArray, SkeletonArray


def bone_in_box(
    origins: np.ndarray, ends: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> np.ndarray:
    """Fraction of each segment inside a box (slab clipping), vectorised over segments."""
    d = ends - origins
    with np.errstate(divide="ignore", invalid="ignore"):
        t0 = (lo - origins) / d
        t1 = (hi - origins) / d
    tmin = np.where(
        d != 0, np.minimum(t0, t1), np.where((origins >= lo) & (origins <= hi), -np.inf, np.inf)
    )
    tmax = np.where(
        d != 0, np.maximum(t0, t1), np.where((origins >= lo) & (origins <= hi), np.inf, -np.inf)
    )
    enter = np.clip(tmin.max(axis=1), 0.0, 1.0)
    leave = np.clip(tmax.min(axis=1), 0.0, 1.0)
    frac = np.maximum(leave - enter, 0.0)
    zero = np.all(d == 0, axis=1)
    inside = np.all((origins >= lo) & (origins <= hi), axis=1)
    return np.where(zero, inside.astype(float), frac)


def grouping_test(
    table: np.ndarray,
    skel: SkeletonArray,
    faces: FacesetArray,
    margin: float = 0.15,
    keep: float = 0.25,
    share: float = 0.7,
    whole_skin: float = 0.6,
    sample: int = 20_000,
) -> tuple[np.ndarray, list[dict]]:
    """Apply the grouping heuristic to an overlap table; returns the new table and, per row,
    the measures behind the decision (for the report)."""
    out = np.zeros_like(table)
    fits = np.zeros(table.shape)
    details = []
    for i in range(faces.count):
        cand = np.nonzero(table[i])[0]
        info: dict = {"candidates": cand.tolist()}
        if len(cand) <= 1:
            out[i, cand] = 1
            info.update(kept=cand.tolist(), rule="single candidate")
            details.append(info)
            continue
        whole = bone_in_box(skel.origins, skel.ends, faces.mins[i], faces.maxs[i])
        if np.mean(whole >= 0.5) >= whole_skin:
            # A whole skin (one mesh around most of the skeleton), not a part: every bone
            # lying mostly inside it is its own; the split decides which faces go where.
            chosen = cand[whole[cand] > 0]
            if len(chosen) == 0:
                chosen = cand
            out[i, chosen] = 1
            fits[i, cand] = whole[cand]
            info.update(
                kept=chosen.tolist(), rule="whole skin", boneInBox=np.round(whole[cand], 4).tolist()
            )
            details.append(info)
            continue
        ext = faces.maxs[i] - faces.mins[i]
        trim = margin * np.minimum(ext, max(float(ext.min()), 0.05 * float(ext.max())))
        core_lo = faces.mins[i] + trim
        core_hi = faces.maxs[i] - trim
        c = bone_in_box(skel.origins[cand], skel.ends[cand], core_lo, core_hi)
        centres = faces.face_centres[i]
        areas = faces.face_areas[i]
        step = max(1, len(centres) // sample)
        length = np.linalg.norm(skel.ends[cand] - skel.origins[cand], axis=1)
        # Joints without a link (a root placed on its first child) do not compete with bones.
        inside = np.nonzero((c > 0) & ((length > 0) | (length.max() == 0)))[0]
        competing = inside if len(inside) else np.arange(len(cand))
        sub = cand[competing]
        gs, ge = guards(skel.parents, sub)
        near = nearest_element(centres[::step], skel.origins[sub], skel.ends[sub], gs, ge)
        w = areas[::step]
        a = np.zeros(len(cand))
        a[competing] = np.bincount(near, weights=w, minlength=len(sub)) / max(
            float(w.sum()), 1e-300
        )
        fair = length / max(float(length[competing].sum()), 1e-300)
        with np.errstate(divide="ignore", invalid="ignore"):
            rel = np.where(fair > 0, a / fair, np.where((a > 0) & (length.max() == 0), 1.0, 0.0))
        fit = c * np.minimum(1.0, rel)
        if fit.max() > 0:
            chosen = cand[fit >= keep * fit.max()]
            rule = "fit"
        else:
            chosen = cand[[int(np.argmax(a))]]
            rule = "nearest (no bone inside)"
        out[i, chosen] = 1
        fits[i, cand] = fit
        info.update(
            kept=chosen.tolist(),
            rule=rule,
            boneInSkin=np.round(c, 4).tolist(),
            skinOnBone=np.round(a, 4).tolist(),
            fit=np.round(fit, 4).tolist(),
        )
        details.append(info)
    # Columns: an element goes with the facesets that fit it best.
    for j in np.nonzero(out.sum(axis=0) > 1)[0]:
        rows = np.nonzero(out[:, j])[0]
        best = fits[rows, j].max()
        if best <= 0:
            continue
        for r in rows:
            if fits[r, j] < share * best and out[r].sum() > 1:
                out[r, j] = 0
                details[i].setdefault("gaveUp", []).append(int(j))
                details[i]["kept"] = np.nonzero(out[i])[0].tolist()
    return out, details
