"""The binding commands: ``bind`` (undoable: it rewrites the body) and ``bind-report`` (a
dry run that only reports).

The geometry bound is a GEOMETRY file, or with none the meshes ``import`` put under the body's
``Geom`` scope (the paper's workflow on one stage: load the geometry, define the joints over
it, bind). The meshes bound from ``Geom`` are replaced by the bound pieces; so are the meshes
there that ``import`` read from the GEOMETRY file given (their ``artbody:sourceFile`` is that
file), so an imported copy never stays beside the pieces. Meshes under ``Geom`` from other
files stay.
"""

from __future__ import annotations

import os
from pathlib import Path

from pxr import Sdf, Usd, UsdGeom

from usd_artbody.binding.bind import BindOptions, bind_facesets
from usd_artbody.binding.preprocessing import skeleton_array
from usd_artbody.binding.report import dumps, report_json
from usd_artbody.binding.report import report_text as render_report
from usd_artbody.binding.stage_writer import write_binding
from usd_artbody.commands.geometry_commands import GEOM
from usd_artbody.commands.registry import Param, Result, command
from usd_artbody.errors import ArtBodyError
from usd_artbody.formats.table import load_geometry
from usd_artbody.kinematics.rig import Rig
from usd_artbody.model import schema as S
from usd_artbody.stage.authoring import atomic_output
from usd_artbody.stage.mesh_authoring import read_facesets

_PARAMS = [
    Param(
        "geometry",
        "path",
        "the geometry file to bind (any format 'import' reads); omitted: the meshes 'import' "
        "put under the body's Geom",
        positional=True,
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
        "let the input files' USD arcs (sublayers, references, payloads, clips) and Inventor "
        "File nodes reach outside their folder",
    ),
]


def _run(
    ctx,
    what,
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
    """Bind (without writing): the body, the result, the options and the Geom prims the
    pieces replace."""
    options = BindOptions(
        mode=mode or "general",
        calibration="none" if no_calibrate else (calibrate or "axis"),
        thickness=0.25 if thickness is None else float(thickness),
    )
    if options.thickness <= 0:
        raise ArtBodyError(f"{what}: --thickness must be > 0")
    facesets = load_geometry(geometry, allow_outside=bool(allow_outside)) if geometry else None
    body = ctx.body
    geom = body.path.AppendChild(GEOM)
    if facesets is not None:
        replaced = imported_from(ctx.stage, geom, geometry)
    else:
        found = read_facesets(ctx.stage, geom)
        if not found:
            raise ArtBodyError(
                f"{what}: no GEOMETRY given and no geometry under {geom} to bind (put it there "
                "with 'import GEOMETRY', or give GEOMETRY)"
            )
        replaced = [path for path, _ in found]
        facesets = [fs for _, fs in found]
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
        from usd_artbody.stage.render import render_candidate_table

        render_candidate_table(result.table, report_picture)
    return body, result, options, replaced


def imported_from(stage, geom: Sdf.Path, geometry: str) -> list[Sdf.Path]:
    """The gprims under *geom* that ``import`` read from the file *geometry* (their
    ``artbody:sourceFile`` is the same file)."""
    root = stage.GetPrimAtPath(geom)
    if not root:
        return []
    out = []
    for prim in Usd.PrimRange(root):
        attr = prim.GetAttribute(S.SOURCE_FILE) if prim.IsA(UsdGeom.Gprim) else None
        source = attr.Get() if attr and attr.HasAuthoredValue() else None
        if source and _same_file(source, geometry):
            out.append(prim.GetPath())
    return out


def _same_file(a: str, b: str) -> bool:
    try:
        return os.path.samefile(a, b)
    except (OSError, ValueError):
        return False


def _remove(ctx, paths: list[Sdf.Path], geom: Sdf.Path) -> None:
    """Remove the replaced prims from the edit layer (a prim other layers still define is
    deactivated there instead), then the scopes under and at *geom* left empty."""
    layer, stage = ctx.layer, ctx.stage
    for path in paths:
        parent = layer.GetPrimAtPath(path.GetParentPath())
        if parent is not None and path.name in parent.nameChildren:
            del parent.nameChildren[path.name]
        prim = stage.GetPrimAtPath(path)
        if prim:
            prim.SetActive(False)
    for start in sorted({p.GetParentPath() for p in paths}, key=lambda p: -p.pathElementCount):
        path = start
        while path.HasPrefix(geom):
            spec = layer.GetPrimAtPath(path)
            prim = stage.GetPrimAtPath(path)
            if spec is None or spec.nameChildren or spec.properties:
                break
            if prim and prim.GetAllChildren():
                break
            del layer.GetPrimAtPath(path.GetParentPath()).nameChildren[path.name]
            path = path.GetParentPath()


def _adopt_units(ctx, geometry, result) -> None:
    """A skeleton calibrated onto a USD geometry stage now lives in that stage's units: take
    its metersPerUnit (other formats carry no units). Read from the root layer's metadata,
    where stage metadata lives, so the geometry is not composed a second time."""
    from usd_artbody.formats.table import USD_EXTENSIONS

    if result.calibration.mode == "none" or Path(geometry).suffix.lower() not in USD_EXTENSIONS:
        return
    layer = Sdf.Layer.FindOrOpen(str(geometry))
    if layer is None or not layer.pseudoRoot.HasInfo("metersPerUnit"):
        return
    ctx.touch(Sdf.Path.absoluteRootPath)
    UsdGeom.SetStageMetersPerUnit(ctx.stage, float(layer.pseudoRoot.GetInfo("metersPerUnit")))


def _summary(result, geometry, replaced) -> str:
    c = result.case_counts()
    if geometry:
        source = f"from {geometry}"
        tail = (
            f"; they replace the {len(replaced)} mesh(es) imported from it under "
            f"{replaced[0].GetParentPath()}"
            if replaced
            else ""
        )
    else:
        source, tail = f"under {replaced[0].GetParentPath()}", " in their place"
    return (
        f"bound {len(result.facesets)} facesets {source} to {result.skeleton.count} joints: "
        f"{len(result.pieces)} pieces (case 1: {c['one-to-one']}, case 2: {c['many-to-one']}, "
        f"case 3 split: {c['split']}){tail}"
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
    body, result, options, replaced = _run(
        ctx,
        "bind",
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
    geom = body.path.AppendChild(GEOM)
    _remove(ctx, replaced, geom)
    if geometry:
        _adopt_units(ctx, geometry, result)
    return Result(
        _summary(result, geometry, replaced),
        {
            "calibration": result.calibration.to_json(),
            "pieces": len(paths),
            "cases": result.case_counts(),
            "splits": result.splits,
            "paths": [str(p) for p in paths],
            "replaced": [str(p) for p in replaced],
            "report": report_json(result, options),
        },
    )


@command(
    "bind-report",
    "run the binding without changing the stage and report it",
    [*_PARAMS[:5], *_PARAMS[6:]],
    group="Binding",
    edits=False,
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
    _, result, options, _ = _run(
        ctx,
        "bind-report",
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
    return Result(render_report(result, options), report_json(result, options))
