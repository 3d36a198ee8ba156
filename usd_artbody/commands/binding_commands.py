"""The binding commands: ``bind`` (undoable: it rewrites the body) and ``bind-report`` (a
dry run that only reports)."""

from __future__ import annotations

from pathlib import Path

from usd_artbody.authoring import atomic_output
from usd_artbody.binding.bind import BindOptions, bind_facesets
from usd_artbody.binding.preprocessing import skeleton_array
from usd_artbody.binding.report import dumps
from usd_artbody.binding.report import report_text as render_report
from usd_artbody.binding.stage_writer import write_binding
from usd_artbody.commands.registry import Param, Result, command
from usd_artbody.errors import ArtBodyError
from usd_artbody.readers.geometry import load_geometry
from usd_artbody.rig import Rig

_PARAMS = [
    Param(
        "geometry",
        "path",
        "the geometry to bind (any format 'import' reads)",
        positional=True,
        required=True,
        metavar="GEOMETRY",
    ),
    Param(
        "mode",
        "choice",
        "how case-3 facesets are split",
        default="general",
        choices=("general", "paper"),
    ),
    Param(
        "calibrate",
        "choice",
        "calibration of the skeleton onto the geometry (eq. 3)",
        default="axis",
        choices=("axis", "uniform", "none"),
    ),
    Param("no_calibrate", "bool", "skeleton and geometry are already aligned (= --calibrate none)"),
    Param(
        "thickness", "float", "element box radius as a fraction of its link length", default=0.25
    ),
    Param("keep_primitives", "bool", "keep whole Inventor primitives as implicit USD prims"),
    Param("report", "path", "write the binding report as JSON here", metavar="REPORT.json"),
    Param("report_text", "path", "write the binding report as text here", metavar="REPORT.txt"),
    Param(
        "report_picture",
        "path",
        "draw the candidate table after each pass to this PNG",
        metavar="TABLE.png",
    ),
    Param(
        "allow_outside",
        "bool",
        "let the geometry's (and bind's --skeleton file's) USD arcs and Inventor File nodes "
        "reach outside their folder",
    ),
]


def _run(
    ctx,
    geometry,
    mode,
    calibrate,
    no_calibrate,
    thickness,
    report,
    report_text_path,
    report_picture=None,
    allow_outside=False,
):
    options = BindOptions(
        mode=mode or "general",
        calibration="none" if no_calibrate else (calibrate or "axis"),
        thickness=0.25 if thickness is None else float(thickness),
    )
    if options.thickness <= 0:
        raise ArtBodyError("bind: --thickness must be > 0")
    facesets = load_geometry(geometry, allow_outside=bool(allow_outside))
    body = ctx.body
    rig = Rig.from_body(body)
    result = bind_facesets(facesets, skeleton_array(rig), options)
    for path, text in (
        (report, lambda: dumps(result, options)),
        (report_text_path, lambda: render_report(result, options)),
    ):
        if path:
            with atomic_output(path) as tmp:
                Path(tmp).write_text(text(), encoding="utf-8")
    if report_picture:
        from usd_artbody.render import render_candidate_table

        render_candidate_table(result.table, report_picture)
    return body, result, options


def _adopt_units(ctx, geometry, result) -> None:
    """A skeleton calibrated onto a USD geometry stage now lives in that stage's units: take
    its metersPerUnit (other formats carry no units). Read from the root layer's metadata,
    where stage metadata lives, so the geometry is not composed a second time."""
    from pxr import Sdf, UsdGeom

    if result.calibration.mode == "none" or Path(geometry).suffix.lower() not in (
        ".usd",
        ".usda",
        ".usdc",
        ".usdz",
    ):
        return
    layer = Sdf.Layer.FindOrOpen(str(geometry))
    if layer is None or not layer.pseudoRoot.HasInfo("metersPerUnit"):
        return
    ctx.touch(Sdf.Path.absoluteRootPath)
    UsdGeom.SetStageMetersPerUnit(ctx.stage, float(layer.pseudoRoot.GetInfo("metersPerUnit")))


def _summary(result, geometry) -> str:
    c = result.case_counts()
    return (
        f"bound {len(result.facesets)} facesets from {geometry} to {result.skeleton.count} "
        f"joints: {len(result.pieces)} pieces (case 1: {c['one-to-one']}, case 2: "
        f"{c['many-to-one']}, case 3 split: {c['split']})"
    )


@command(
    "bind",
    "bind geometry to the body's skeleton (the paper's skin-skeleton binding)",
    [*_PARAMS[:5], *_PARAMS[5:]],
    group="Binding",
)
def bind(
    ctx,
    geometry,
    mode,
    calibrate,
    no_calibrate,
    thickness,
    keep_primitives,
    report,
    report_text,
    report_picture,
    allow_outside=False,
) -> Result:
    body, result, _ = _run(
        ctx,
        geometry,
        mode,
        calibrate,
        no_calibrate,
        thickness,
        report,
        report_text,
        report_picture,
        allow_outside,
    )
    ctx.touch(body.path, deep=True)
    paths = write_binding(ctx.stage, body, result, keep_primitives=bool(keep_primitives))
    _adopt_units(ctx, geometry, result)
    return Result(
        _summary(result, geometry),
        {
            "calibration": result.calibration.to_json(),
            "pieces": len(paths),
            "cases": result.case_counts(),
            "splits": result.splits,
            "paths": [str(p) for p in paths],
        },
    )


@command(
    "bind-report",
    "run the binding without changing the stage and report it",
    [*_PARAMS[:5], *_PARAMS[6:]],
    group="Binding",
)
def bind_report(
    ctx,
    geometry,
    mode,
    calibrate,
    no_calibrate,
    thickness,
    report,
    report_text,
    report_picture,
    allow_outside=False,
) -> Result:
    _, result, options = _run(
        ctx,
        geometry,
        mode,
        calibrate,
        no_calibrate,
        thickness,
        report,
        report_text,
        report_picture,
        allow_outside,
    )
    return Result(render_report(result, options), {"cases": result.case_counts()})
