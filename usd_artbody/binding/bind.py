"""The binding pipeline (paper 3.3.5): preprocessing -> segmentation -> candidate table ->
overlapping -> grouping -> connection -> split -> binding. Pure numpy: FaceSets and a
skeleton array in, a :class:`BindResult` out (what goes under which joint, and why); writing
it to a stage is :mod:`usd_artbody.binding.stage_writer`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from usd_artbody.binding.candidate_table import CandidateTable
from usd_artbody.binding.connection import CASE_NAMES, connection_test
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
    (off: every overlap stays a candidate).
    """

    mode: str = "general"
    calibration: str = "axis"
    thickness: float = 0.25
    min_thickness: float = 0.02
    grouping: bool = True

    def check(self) -> None:
        if self.mode not in SPLIT_MODES:
            raise ModelError(f"unknown binding mode {self.mode!r} (general or paper)")
        if self.calibration not in CALIBRATION_MODES:
            raise ModelError(f"unknown calibration {self.calibration!r}")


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
    for i in empty:  # a faceset touching no element box: its nearest link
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
    for i in range(n_rows):
        elems = table.row_elements(i)
        nf = facesets[i].face_count
        if cases[i] != 3:
            pieces.append(Piece(i, int(elems[0]), np.arange(nf), int(cases[i])))
            continue
        centres = faces.face_centres[i]
        if opt.mode == "paper":
            flag = choose_bind_flag(skel, elems)
            which = split_paper(centres, skel, elems, flag)
            why = f"bind_flag {flag}: polygon centres tested along {'X' if flag < 20 else 'Y'}"
            if flag % 10:
                why += f", then again along {'Y' if flag < 20 else 'X'}"
        else:
            flag = 0
            which = split_general(centres, skel, elems)
            why = "nearest link to each polygon centre, joint boundaries respected"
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
    return BindResult(list(facesets), skel, cal, table, cases, pieces, details, splits, notes)
