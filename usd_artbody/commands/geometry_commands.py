"""Commands that bring geometry onto the stage (step 1 of the paper's experiment)."""

from __future__ import annotations

from pathlib import Path

from pxr import Sdf, Usd, UsdGeom

from usd_artbody.commands.registry import Param, Result, command
from usd_artbody.errors import ArtBodyError, StageError
from usd_artbody.formats import names
from usd_artbody.formats.table import load_geometry
from usd_artbody.kinematics.rotations import up_axis_turn
from usd_artbody.model.body import Body
from usd_artbody.model.faceset import FaceSet
from usd_artbody.stage.authoring import set_stage_metadata
from usd_artbody.stage.mesh_authoring import LOOKS, author_facesets

GEOM = "Geom"


@command(
    "import",
    "read geometry (Inventor, OBJ/STL/PLY/OFF/glTF, USD) into the body, one Mesh per faceset",
    [
        Param(
            "geometry",
            "path",
            "the geometry file",
            positional=True,
            required=True,
            metavar="GEOMETRY",
        ),
        Param("name", "name", "body prim name when the stage has no body (default: file name)"),
        Param(
            "meters_per_unit",
            "float",
            "stage metersPerUnit when creating the body: the unit of a file that states none "
            "(OBJ, STL, PLY, OFF, Inventor; default 1, metres); a USD or glTF file's own by "
            "default",
        ),
        Param(
            "up_axis",
            "choice",
            "stage up axis when creating the body: the up axis of a file that states none "
            "(default Y, as Inventor); a USD or glTF file's own by default",
            choices=("Y", "Z"),
        ),
        Param(
            "keep_primitives",
            "bool",
            "keep Inventor Cube/Sphere/Cylinder/Cone as implicit USD prims instead of meshes",
        ),
        Param(
            "allow_outside",
            "bool",
            "let the geometry's Inventor File nodes and USD arcs (sublayers, references, "
            "payloads, clips) reach outside its folder",
        ),
    ],
    group="Binding",
)
def import_geometry(
    ctx, geometry, name, meters_per_unit, up_axis, keep_primitives, allow_outside
) -> Result:
    facesets = load_geometry(geometry, allow_outside=bool(allow_outside))
    if not facesets:
        raise ArtBodyError(f"{geometry}: no geometry found")
    try:
        body = ctx.body
        created = False
    except StageError:
        body = None
        created = True
    if body is None:
        body_name = name or names.body_name(geometry)
        ctx.touch(Sdf.Path.absoluteRootPath)
        ctx.touch(Sdf.Path.absoluteRootPath.AppendChild(body_name), deep=True)
        own_up, own_mpu = _usd_units(geometry)
        up, mpu = up_axis or own_up or "Y", meters_per_unit or own_mpu or 1.0
        body = Body.create(ctx.stage, body_name, up_axis=up, meters_per_unit=mpu)
        assumed = _assumed(geometry, up_axis, meters_per_unit, up, mpu)
    else:
        assumed = ""
        ctx.touch(body.path)
        ctx.touch(body.path.AppendChild(GEOM), deep=True)
        ctx.touch(body.path.AppendChild(LOOKS), deep=True)
        if meters_per_unit or up_axis:
            ctx.touch(Sdf.Path.absoluteRootPath)
            set_stage_metadata(ctx.stage, up_axis=up_axis, meters_per_unit=meters_per_unit)
        facesets, converted = _into_stage_units(ctx.stage, geometry, facesets)
    paths = author_facesets(
        ctx.stage,
        body.path.AppendChild(GEOM),
        facesets,
        looks=body.path.AppendChild(LOOKS),
        keep_primitives=bool(keep_primitives),
    )
    tris = sum(fs.triangle_count() for fs in facesets)
    what = "created body " + str(body.path) + ", " if created else ""
    note = assumed if created else (f" ({converted})" if converted else "")
    note += _size_warning(geometry, facesets, ctx.stage)
    return Result(
        f"{what}imported {len(paths)} facesets ({tris} triangles) from {geometry}{note}",
        {"facesets": len(paths), "triangles": tris, "paths": [str(p) for p in paths]},
    )


def _into_stage_units(
    stage: Usd.Stage, geometry: str, facesets: list[FaceSet]
) -> tuple[list[FaceSet], str]:
    """Geometry from a USD file that states its units, imported into a body that exists: its
    points scaled into the stage's metersPerUnit and turned to the stage's up axis (other
    formats state no units: their points are taken as they are). Returns the facesets and a
    note of what was done ("" for nothing)."""
    own_up, own_mpu = _usd_units(geometry)
    up = "Z" if UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z else "Y"
    mpu = float(UsdGeom.GetStageMetersPerUnit(stage))
    k = own_mpu / mpu if own_mpu else 1.0
    turned = own_up is not None and own_up != up
    if abs(k - 1.0) < 1e-12 and not turned:
        return facesets, ""
    linear = up_axis_turn(own_up or up, up) * k
    notes = []
    if abs(k - 1.0) >= 1e-12:
        notes.append(f"scaled by {k:g} from {own_mpu:g} to the stage's {mpu:g} m/unit")
    if turned:
        notes.append(f"turned from {own_up} up to {up} up")
    return [fs.transformed(linear) for fs in facesets], "; ".join(notes)


def _assumed(
    geometry: str, up_axis: str | None, meters_per_unit: float | None, up: str, mpu: float
) -> str:
    """The message's note on the units a file that states none was read in (what the
    options said, or the defaults assumed); "" for a file that states its own."""
    from usd_artbody.formats.table import by_extension

    fmt = by_extension(Path(geometry).suffix)
    if fmt is None or fmt.states_units:
        return ""
    how = "read as" if up_axis and meters_per_unit else "assumed"
    return f" ({fmt.label} states no units: {up} up, {mpu:g} m/unit {how})"


SIZE_LIMITS = (0.01, 50.0)
"""Geometry smaller or larger than this (metres) gets a warning naming the file."""


def _size_warning(geometry: str, facesets: list[FaceSet], stage: Usd.Stage) -> str:
    """A warning (also a :class:`UserWarning`) when the imported geometry is absurdly small or
    large in metres, in the stage's metersPerUnit: a unit the file was not written in."""
    import warnings

    import numpy as np

    lo = np.min([fs.bounds()[0] for fs in facesets], axis=0)
    hi = np.max([fs.bounds()[1] for fs in facesets], axis=0)
    size = float(np.max(hi - lo)) * float(UsdGeom.GetStageMetersPerUnit(stage))
    if size <= 0 or SIZE_LIMITS[0] <= size <= SIZE_LIMITS[1]:
        return ""
    msg = f"{geometry}: the geometry is {size:.3g} m across (its unit is not the one assumed?)"
    warnings.warn(msg, UserWarning, stacklevel=3)
    return f"; warning: {msg}"


def _usd_units(geometry: str) -> tuple[str | None, float | None]:
    """The up axis and metersPerUnit a geometry file states: a USD file's root layer (None
    for what it does not state), glTF's Y up and metres by the specification; None, None for
    the formats that carry no units."""
    from usd_artbody.formats.table import USD_EXTENSIONS as USD
    from usd_artbody.formats.table import named

    ext = Path(geometry).suffix.lower()
    if ext in named("gltf").extensions:
        return "Y", 1.0
    if ext not in USD:
        return None, None
    layer = Sdf.Layer.FindOrOpen(str(geometry))
    if layer is None:
        return None, None
    root = layer.pseudoRoot
    up = str(root.GetInfo("upAxis")) if root.HasInfo("upAxis") else None
    mpu = float(root.GetInfo("metersPerUnit")) if root.HasInfo("metersPerUnit") else None
    return (up if up in ("Y", "Z") else None), (mpu if mpu and mpu > 0 else None)
