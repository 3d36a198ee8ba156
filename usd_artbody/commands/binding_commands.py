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

from usd_artbody.binding.bind import RIGID_PATHS, BindOptions, bind_facesets
from usd_artbody.binding.preprocessing import skeleton_array
from usd_artbody.binding.report import dumps, report_json
from usd_artbody.binding.report import report_text as render_report
from usd_artbody.binding.skinning import SMOOTH_METHODS
from usd_artbody.binding.stage_writer import write_binding
from usd_artbody.commands.geometry_commands import GEOM
from usd_artbody.commands.registry import Param, Result, command
from usd_artbody.errors import ArtBodyError, CommandError, ModelError
from usd_artbody.formats.table import load_geometry
from usd_artbody.kinematics.rig import Rig
from usd_artbody.model import schema as S
from usd_artbody.stage.authoring import atomic_output
from usd_artbody.stage.mesh_authoring import read_facesets

_COMMON = [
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
    Param(
        "rigid",
        "choice",
        "how a faceset spanning several joints is split: auto (bone heat for a whole skin, the "
        "paper's pipeline for parts), heat (bone heat for every such faceset) or pipeline",
        default="auto",
        choices=RIGID_PATHS,
    ),
    Param(
        "smooth_method",
        "choice",
        "the weight field of the bone-heat path: heat (bone heat) or distance (inverse distance "
        "to the deforming links)",
        default="heat",
        choices=SMOOTH_METHODS,
    ),
    Param(
        "exclude",
        "strs",
        "joints that do not deform the skin (fnmatch pattern, repeatable: --exclude 'eye*' "
        "--exclude jaw)",
        metavar="PATTERN",
    ),
    Param(
        "include",
        "strs",
        "joints that deform the skin even when detected or excluded (fnmatch pattern, repeatable)",
        metavar="PATTERN",
    ),
    Param(
        "detect",
        "bool",
        "detect bones that do not deform the skin (eyes, jaw, face bones) and leave them out "
        "of the weights (--no-detect: every candidate bone deforms)",
        default=True,
    ),
    Param(
        "strict",
        "bool",
        "a skeleton that does not fit the skin is an error, not a warning",
    ),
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
# bind only: how the result is written.
_WRITE = [
    Param("keep_primitives", "bool", "keep whole Inventor primitives as implicit USD prims"),
    Param(
        "smooth_skin",
        "bool",
        "write the facesets bound by bone heat whole under the body's SmoothSkin with their "
        "weights (render poses them, export-skel exports them) instead of as rigid pieces",
    ),
]


def _patterns(value) -> tuple[str, ...]:
    """A repeatable pattern option as a tuple (None: none; one string: one pattern)."""
    if value is None:
        return ()
    return (value,) if isinstance(value, str) else tuple(str(v) for v in value)


def bind_options(
    what: str,
    mode=None,
    calibrate=None,
    no_calibrate=False,
    thickness=None,
    rigid=None,
    smooth_method=None,
    exclude=None,
    include=None,
    detect=True,
    strict=False,
) -> BindOptions:
    """The :class:`BindOptions` of the commands' params (None: the default), checked."""
    options = BindOptions(
        mode=mode or "general",
        calibration="none" if no_calibrate else (calibrate or "axis"),
        thickness=0.25 if thickness is None else float(thickness),
        rigid=rigid or "auto",
        exclude=_patterns(exclude),
        include=_patterns(include),
        detect=True if detect is None else bool(detect),
        strict=bool(strict),
        smooth_method=smooth_method or "heat",
    )
    if not options.thickness > 0:
        raise CommandError(f"{what}: --thickness must be > 0")
    for flag, patterns in (("--exclude", options.exclude), ("--include", options.include)):
        if any(not p.strip() for p in patterns):
            raise CommandError(f"{what}: {flag} needs a joint name pattern, got an empty one")
    try:
        options.check()
    except ModelError as exc:
        raise CommandError(f"{what}: {exc}") from None
    return options


def _run(
    ctx,
    what,
    geometry,
    options: BindOptions,
    report,
    report_text_path,
    report_picture=None,
    allow_outside=False,
):
    """Bind (without writing): the body, the result and the Geom prims the pieces replace."""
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
    try:
        result = bind_facesets(facesets, skeleton_array(rig), options)
    except ModelError as exc:
        if options.strict and "(--strict)" in str(exc):
            raise CommandError(f"{what}: {exc}") from None
        raise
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
    return body, result, replaced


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


_OPTION_NAMES = (
    "mode",
    "calibrate",
    "no_calibrate",
    "thickness",
    "rigid",
    "smooth_method",
    "exclude",
    "include",
    "detect",
    "strict",
)


def _split(params: dict) -> tuple[dict, dict]:
    """The params that make the BindOptions, and the rest."""
    opts = {k: params.pop(k) for k in _OPTION_NAMES if k in params}
    return opts, params


@command(
    "bind",
    "bind geometry to the body's skeleton (the paper's skin-skeleton binding)",
    [*_COMMON[:11], *_WRITE, *_COMMON[11:]],
    group="Binding",
)
def bind(
    ctx,
    geometry=None,
    keep_primitives=False,
    smooth_skin=False,
    report=None,
    report_text=None,
    report_picture=None,
    allow_outside=False,
    **params,
) -> Result:
    opts, rest = _split(params)
    if rest:
        raise CommandError(f"bind: unknown parameter(s) {', '.join(sorted(rest))}")
    options = bind_options("bind", **opts)
    body, result, replaced = _run(
        ctx, "bind", geometry, options, report, report_text, report_picture, allow_outside
    )
    ctx.touch(body.path, deep=True)
    paths = write_binding(
        ctx.stage,
        body,
        result,
        keep_primitives=bool(keep_primitives),
        smooth_skin=bool(smooth_skin),
    )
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
    _COMMON,
    group="Binding",
    edits=False,
)
def bind_report(
    ctx,
    geometry=None,
    report=None,
    report_text=None,
    report_picture=None,
    allow_outside=False,
    **params,
) -> Result:
    opts, rest = _split(params)
    if rest:
        raise CommandError(f"bind-report: unknown parameter(s) {', '.join(sorted(rest))}")
    options = bind_options("bind-report", **opts)
    _, result, _ = _run(
        ctx, "bind-report", geometry, options, report, report_text, report_picture, allow_outside
    )
    return Result(render_report(result, options), report_json(result, options))
