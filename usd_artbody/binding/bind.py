"""The binding pipeline (paper 3.3.5): preprocessing -> segmentation -> candidate table ->
overlapping -> grouping -> connection -> split -> binding. Pure numpy: FaceSets and a
skeleton array in, a :class:`BindResult` out (what goes under which joint, and why); writing
it to a stage is :mod:`usd_artbody.binding.stage_writer`.

Two paths for the split, chosen per faceset and recorded in :attr:`BindResult.paths`:

- **bone heat** (``rigid="auto"`` for a *whole skin*, one mesh around most of the skeleton as
  the grouping test finds it; ``rigid="heat"`` for every faceset spanning several elements):
  smooth weights by bone heat over the faceset's candidate bones that deform it
  (:mod:`.smooth`), each face to the argmax of its corners' summed weights, so the rigid
  pieces and the smooth skin agree; the weights are kept in :attr:`BindResult.smooth`;
- **the paper's faceset pipeline** (multi-part models, ``rigid="pipeline"``): the split of
  3.3.4 (bind_flag, or nearest link with joint boundaries).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from usd_artbody.binding.bone_heat import face_joints
from usd_artbody.binding.candidate_table import CandidateTable
from usd_artbody.binding.connection import CASE_NAMES, connection_test
from usd_artbody.binding.fit import check_fit, fit_score
from usd_artbody.binding.grouping import grouping_test
from usd_artbody.binding.nearest_bone import _segment_terms
from usd_artbody.binding.overlapping import overlapping_test
from usd_artbody.binding.preprocessing import FacesetArray, SkeletonArray, faceset_array
from usd_artbody.binding.segmentation import (
    CALIBRATION_MODES,
    Calibration,
    calibrate,
    calibrated,
    element_boxes,
)
from usd_artbody.binding.skinning import SMOOTH_METHODS
from usd_artbody.binding.smooth import SmoothBind, smooth_bind
from usd_artbody.binding.split import SPLIT_MODES, choose_bind_flag, split_general, split_paper
from usd_artbody.errors import ModelError
from usd_artbody.model.faceset import FaceSet
from usd_artbody.progress import report


@dataclass(frozen=True)
class BindOptions:
    """Options of the binding.

    mode: ``"general"`` (nearest link, any orientation) or ``"paper"`` (bind_flag 10/11/20/21)
    for splitting; calibration: ``"axis"`` (eq. 3), ``"uniform"`` or ``"none"``; thickness and
    min_thickness: element box size (see :mod:`.segmentation`); grouping: run the grouping test
    (off: every overlap stays a candidate); rigid: ``"auto"`` (bone heat for whole skins, the
    pipeline for parts), ``"heat"`` or ``"pipeline"``; exclude / include: ``fnmatch``
    patterns of joints that do not / do deform (:mod:`.deforming`); detect: detect
    non-deforming bones; strict: a skeleton that does not fit the skin is an error, not a
    warning (:mod:`.fit`); smooth_method: the field of the bone-heat path, ``"heat"`` (bone
    heat) or ``"distance"`` (inverse distance to the deforming links, the old method).
    """

    mode: str = "general"
    calibration: str = "axis"
    thickness: float = 0.25
    min_thickness: float = 0.02
    grouping: bool = True
    rigid: str = "auto"
    exclude: tuple[str, ...] = ()
    include: tuple[str, ...] = ()
    detect: bool = True
    strict: bool = False
    smooth_method: str = "heat"

    def check(self) -> None:
        if self.mode not in SPLIT_MODES:
            raise ModelError(f"unknown binding mode {self.mode!r} (general or paper)")
        if self.calibration not in CALIBRATION_MODES:
            raise ModelError(f"unknown calibration {self.calibration!r}")
        if self.smooth_method not in SMOOTH_METHODS:
            raise ModelError(
                f"unknown smooth-weights method {self.smooth_method!r} (heat or distance)"
            )
        if self.rigid not in RIGID_PATHS:
            raise ModelError(f"unknown rigid path {self.rigid!r} (auto, heat or pipeline)")


RIGID_PATHS = ("auto", "heat", "pipeline")


@dataclass
class Piece:
    """Part of a faceset bound to one skeleton element."""

    faceset: int
    element: int
    faces: np.ndarray
    case: int
    bind_flag: int = 0

    @property
    def case_name(self) -> str:
        return CASE_NAMES[self.case]


@dataclass
class BindResult:
    """Everything the binding decided, for writing and for the report."""

    facesets: list[FaceSet]
    skeleton: SkeletonArray  # calibrated
    calibration: Calibration
    table: CandidateTable
    cases: np.ndarray  # per input faceset
    pieces: list[Piece]
    grouping: list[dict] = field(default_factory=list)
    splits: list[dict] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    paths: list[dict] = field(default_factory=list)  # per input faceset: path and why
    smooth: dict[int, SmoothBind] = field(default_factory=dict)  # faceset -> heat weights
    fit: dict = field(default_factory=dict)  # the fit check's figures

    def face_elements(self, faceset: int) -> np.ndarray:
        """The element of every face of one input faceset."""
        out = np.full(self.facesets[faceset].face_count, -1, dtype=np.int64)
        for p in self.pieces:
            if p.faceset == faceset:
                out[p.faces] = p.element
        return out

    def case_counts(self) -> dict[str, int]:
        return {CASE_NAMES[c]: int(np.sum(self.cases == c)) for c in (1, 2, 3)}


def bind_facesets(
    facesets: list[FaceSet], skeleton: SkeletonArray, options: BindOptions | None = None
) -> BindResult:
    """Run the whole binding on facesets and a skeleton array (world space, at rest)."""
    opt = options or BindOptions()
    opt.check()
    if skeleton.count == 0:
        raise ModelError("binding: the skeleton has no joints")
    # 3.2 preprocessing
    faces: FacesetArray = faceset_array(facesets)
    # 3.3 segmentation: calibration (eq. 3) and boxes
    cal = calibrate(skeleton, faces, opt.calibration)
    skel = calibrated(skeleton, cal)
    s_lo, s_hi, _ = element_boxes(skel, opt.thickness, opt.min_thickness)
    table = CandidateTable.empty(faces.names, skel.names)
    # 3.3.1 overlapping test (eq. 4)
    table.table = overlapping_test(faces.mins, faces.maxs, s_lo, s_hi)
    notes = []
    if not table.table.any():
        g_lo, g_hi = faces.bounds()
        k_lo, k_hi = skel.bounds()
        raise ModelError(
            "binding: skeleton and geometry do not overlap at all (geometry box "
            f"{np.round(g_lo, 4).tolist()}..{np.round(g_hi, 4).tolist()}, skeleton box "
            f"{np.round(k_lo, 4).tolist()}..{np.round(k_hi, 4).tolist()}); calibrate, or "
            "place the skeleton over the geometry"
        )
    empty = np.nonzero(table.table.sum(axis=1) == 0)[0]
    for i in empty.tolist():  # a faceset touching no element box: its nearest link
        _, dist = _segment_terms(
            faces.centres[i][None, None],
            skel.origins[None],
            (skel.ends - skel.origins)[None],
            np.einsum("kj,kj->k", skel.ends - skel.origins, skel.ends - skel.origins)[None],
        )
        j = int(np.argmin(dist[0]))
        table.table[i, j] = 1
        notes.append(
            f"{faces.names[i]}: touches no element box; bound to the nearest, {skel.names[j]}"
        )
    fit = _fit(facesets, skel, opt)
    table.snapshot("overlapping test", "eq. 4 on faceset and element boxes")
    report(
        f"binding: overlapping test (eq. 4), {faces.count} facesets x {skel.count} elements, "
        f"{int(table.table.sum())} candidates"
    )
    # 3.3.2 grouping test
    details: list[dict] = []
    if opt.grouping:
        table.table, details = grouping_test(table.table, skel, faces)
        table.snapshot("grouping test", "bone in skin x skin on bone, see docs/binding.md")
        report(f"binding: grouping test, {int(table.table.sum())} candidates left")
    # 3.3.3 connection test
    cases = connection_test(table.table)
    table.snapshot(
        "connection test",
        ", ".join(f"case {c} ({CASE_NAMES[c]}): {int(np.sum(cases == c))}" for c in (1, 2, 3)),
    )
    report(
        "binding: connection test, "
        + ", ".join(f"case {c}: {int(np.sum(cases == c))}" for c in (1, 2, 3))
    )
    # 3.3.4 faceset split and 3.3.5 binding
    pieces: list[Piece] = []
    splits: list[dict] = []
    n_rows = faces.count
    whole = {i for i, d in enumerate(details) if d.get("rule") == "whole skin"}
    paths: list[dict] = []
    smooth: dict[int, SmoothBind] = {}
    for i in range(n_rows):
        elems = table.row_elements(i)
        nf = facesets[i].face_count
        if cases[i] != 3:
            pieces.append(Piece(i, int(elems[0]), np.arange(nf), int(cases[i])))
            paths.append(
                {"faceset": faces.names[i], "path": "pipeline", "why": CASE_NAMES[cases[i]]}
            )
            continue
        centres = faces.face_centres[i]
        heat = opt.rigid == "heat" or (
            opt.rigid == "auto" and (i in whole or (opt.grouping is False and n_rows == 1))
        )
        if heat:
            flag = 0
            fs = facesets[i]
            sb = smooth_bind(
                fs.points,
                fs.triangulated(),
                skel.origins[elems],
                skel.ends[elems],
                _local_parents(skel.parents, elems),
                [skel.names[j] for j in elems],
                opt.exclude,
                opt.include,
                opt.detect,
                strict=opt.strict,
                where=f"binding {fs.name!r}",
                method=opt.smooth_method,
            )
            smooth[i] = sb
            sb.heat.indices[:] = elems[sb.heat.indices]  # to skeleton element indices
            rigid = face_joints(
                fs.face_vertex_counts, fs.face_vertex_indices, sb.heat.indices, sb.heat.weights
            )
            which = np.searchsorted(elems, rigid)  # elems are sorted (table row order)
            excluded = sb.deforming.excluded()
            why = "bone heat: each face to the argmax of its corners' summed smooth weights" + (
                f"; {len(excluded)} non-deforming bone(s) left out" if excluded else ""
            )
            paths.append(
                {
                    "faceset": faces.names[i],
                    "path": "bone heat" if opt.smooth_method == "heat" else "inverse distance",
                    "why": "whole skin (one mesh around most of the skeleton)"
                    if i in whole
                    else "rigid path 'heat' requested",
                    "nonDeforming": sb.deforming.reasons,
                    "fit": {
                        "linksInside": round(float(sb.fit.inside or 0), 4),
                        "skinNearLink": round(sb.fit.near, 4),
                    },
                    "welded": sb.heat.welded,
                    "fallbackPieces": sb.heat.fallback_pieces,
                }
            )
        elif opt.mode == "paper":
            flag = choose_bind_flag(skel, elems)
            which = split_paper(centres, skel, elems, flag)
            why = f"bind_flag {flag}: polygon centres tested along {'X' if flag < 20 else 'Y'}"
            if flag % 10:
                why += f", then again along {'Y' if flag < 20 else 'X'}"
        else:
            flag = 0
            which = split_general(centres, skel, elems)
            why = "nearest link to each polygon centre, joint boundaries respected"
        if not heat:
            paths.append(
                {
                    "faceset": faces.names[i],
                    "path": "pipeline",
                    "why": f"a part spanning several elements ({opt.mode} split)",
                }
            )
        table.reset_row(i)
        made = []
        for k, j in enumerate(elems):
            sel = np.nonzero(which == k)[0]
            if len(sel) == 0:
                continue
            pieces.append(Piece(i, int(j), sel, 3, flag))
            table.add_row(f"{faces.names[i]}:{skel.names[j]}", int(j))
            made.append({"element": skel.names[j], "faces": len(sel)})
        splits.append(
            {
                "faceset": faces.names[i],
                "elements": [skel.names[j] for j in elems],
                "bindFlag": flag,
                "why": why,
                "pieces": made,
            }
        )
    table.snapshot("faceset split", f"{len(splits)} faceset(s) split ({opt.mode} mode)")
    report(f"binding: faceset split, {len(splits)} split, {len(pieces)} pieces")
    result = BindResult(list(facesets), skel, cal, table, cases, pieces, details, splits, notes)
    result.paths, result.smooth, result.fit = paths, smooth, fit
    return result


def _local_parents(parents: np.ndarray, elems: np.ndarray) -> np.ndarray:
    """Parents of a subset of elements as indices into the subset (-1: not in it)."""
    pos = {int(j): k for k, j in enumerate(elems)}
    return np.array([pos.get(int(parents[j]), -1) for j in elems], dtype=np.int64)


def _fit(facesets: list[FaceSet], skel: SkeletonArray, opt: BindOptions) -> dict:
    """The fit check's "skin near a link" on all the geometry at once (see :mod:`.fit`); the
    "links inside" half is checked per whole skin, where inside has a meaning (the links of a
    multi-part model cross the gaps between its parts)."""
    pts = np.concatenate([f.points for f in facesets])
    score = fit_score(pts, None, skel.origins, skel.ends)
    check_fit(score, opt.strict)
    return {"skinNearLink": round(score.near, 4), "ok": score.ok}
