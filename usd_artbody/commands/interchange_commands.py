"""Rigs in and out as DCCs hold them: ``import-rig`` (a rigged glTF as it is: skeleton, the
artist's smooth skin, animation clips as keys) and ``export-gltf`` (the body as a glTF skin
with its motion, metres and Y up).

Clips on the timeline: ``--clip NAME`` puts that clip's time 0 at the stage's start time code
(0 on a new stage) and its seconds at ``timeCodesPerSecond``; without it every clip is
imported, one after another one second apart, and the root layer's ``customLayerData``
``artbody:clips`` names each clip's range of time codes (``{"Walk": (0, 24)}``).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, Vt

from usd_artbody.commands.registry import Param, Result, command
from usd_artbody.errors import CommandError, InputError
from usd_artbody.formats import names
from usd_artbody.formats.gltf.reader import GltfWarning

CLIPS_KEY = "artbody:clips"
"""customLayerData key: clip name -> (first, last) time code."""

DEFAULT_TCPS = 24.0


@command(
    "import-rig",
    "bring a rigged glTF/GLB (or a MakeHuman OBJ + .mhskel + .mhw) in as it is: skeleton, "
    "skinned meshes with the artist's weights (a smooth skin, no re-binding) and its animation "
    "clips as keys",
    [
        Param(
            "rig",
            "path",
            "the glTF/GLB file, or a MakeHuman OBJ (base.obj's vertex order) with --skeleton "
            "and --weights",
            positional=True,
            required=True,
            metavar="RIG",
        ),
        Param(
            "skeleton", "path", "with an OBJ: the MakeHuman skeleton (.mhskel)", metavar="X.mhskel"
        ),
        Param("weights", "path", "with an OBJ: the MakeHuman weights (.mhw)", metavar="X.mhw"),
        Param(
            "influences",
            "int",
            "with an OBJ: keep each vertex's N heaviest weights, renormalised (default: all the "
            ".mhw gives; 4 fits glTF's JOINTS_0 alone)",
            metavar="N",
        ),
        Param("clip", "str", "import only this animation, its time 0 at the stage's start"),
        Param("name", "name", "body prim name (default: the file name)"),
        Param(
            "time_codes_per_second",
            "float",
            f"the stage's timeCodesPerSecond for the clips' seconds (default {DEFAULT_TCPS:g})",
        ),
        Param("allow_outside", "bool", "let the file's buffer URIs reach outside its folder"),
    ],
    group="Binding",
    description="bring a rigged glTF/GLB in as it is, in glTF's Y-up metres: every skin's "
    "joints (non-joint nodes such as an Armature folded in, a uniform armature scale kept as "
    "the body's transform), the skinned meshes with their JOINTS_0/WEIGHTS_0 as the body's "
    "smooth skin, and the animations as keys at their key times (--clip NAME: that clip at "
    "the stage's start; else all, one after another, their ranges in customLayerData "
    f"'{CLIPS_KEY}'). A MakeHuman OBJ (base.obj's vertex order) with --skeleton X.mhskel "
    "--weights X.mhw: the body from the .mhskel's bones (joints on the OBJ's vertices, real "
    "tails), the OBJ's mesh as the smooth skin with the .mhw's weights per vertex (every "
    "influence the file gives, renormalised to sum 1; --influences N keeps the N heaviest, "
    "4 as glTF's JOINTS_0 and most engines carry them), in MakeHuman's decimetres, Y up",
)
def import_rig(
    ctx,
    rig,
    skeleton,
    weights,
    influences,
    clip,
    name,
    time_codes_per_second,
    allow_outside,
) -> Result:
    from usd_artbody.formats.gltf.rig import SIZE_LIMITS, read_rig, write_usdskel
    from usd_artbody.model import schema as S
    from usd_artbody.stage.authoring import set_stage_metadata
    from usd_artbody.stage.usdskel import import_usdskel, write_smooth_skin

    suffix = Path(rig).suffix.lower()
    if suffix not in (".gltf", ".glb", ".obj"):
        raise CommandError(
            f"import-rig reads glTF (.gltf, .glb) or a MakeHuman OBJ (.obj), not {rig}"
        )
    if not Path(rig).is_file():
        raise CommandError(f"{rig}: no such file")
    if suffix == ".obj":
        if not skeleton or not weights:
            raise CommandError(
                f"{rig}: an OBJ is a MakeHuman rig only with --skeleton X.mhskel and "
                "--weights X.mhw"
            )
    elif skeleton or weights or influences is not None:
        raise CommandError(
            f"{rig}: --skeleton, --weights and --influences are for a MakeHuman OBJ; a glTF "
            "carries its own"
        )
    if any(True for _ in ctx.stage.Traverse()):
        raise CommandError("import-rig makes a new stage: the stage is not empty")
    if suffix == ".obj":
        if clip or time_codes_per_second:
            raise CommandError(
                f"{rig}: a MakeHuman OBJ has no clips (--clip, --time-codes-per-second)"
            )
        return _import_makehuman(ctx, rig, skeleton, weights, influences, name)
    data = read_rig(rig, clip, bool(allow_outside))
    lo, hi = SIZE_LIMITS
    if not lo <= data.size <= hi:
        warnings.warn(
            f"{rig}: the model is {data.size:.3g} m across; glTF is in metres "
            "(was it written in other units?)",
            GltfWarning,
            stacklevel=2,
        )
    tcps = float(time_codes_per_second or DEFAULT_TCPS)
    if tcps <= 0:
        raise CommandError("--time-codes-per-second must be positive")
    start = 0.0  # a new stage: its start time code
    src = Usd.Stage.CreateInMemory()
    write_usdskel(data, src, start=start, time_codes_per_second=tcps)
    body_name = name or names.body_name(rig)
    ctx.touch(Sdf.Path.absoluteRootPath)
    ctx.touch(Sdf.Path.absoluteRootPath.AppendChild(body_name), deep=True)
    imported = import_usdskel(src, ctx.stage, body_name)
    set_stage_metadata(  # the clips' time 0 is the stage's start
        ctx.stage, up_axis="Y", meters_per_unit=1.0, time_codes_per_second=tcps, start=start
    )
    ctx.stage.SetFramesPerSecond(tcps)
    paths = write_smooth_skin(ctx.stage, imported)
    colors = {m.name: m.color for m in data.meshes}
    for p in paths:
        prim = ctx.stage.GetPrimAtPath(p)
        src_name = prim.GetAttribute(S.SOURCE_FACESET).Get()
        color = colors.get(src_name)
        if color is not None:
            UsdGeom.Gprim(prim).CreateDisplayColorAttr(Vt.Vec3fArray([Gf.Vec3f(*color)]))
    if data.ranges:
        layer = ctx.stage.GetRootLayer()
        custom = dict(layer.customLayerData)
        custom[CLIPS_KEY] = {k: Gf.Vec2d(*v) for k, v in data.ranges.items()}
        layer.customLayerData = custom
    n_points = sum(len(m.points) for m in imported.meshes)
    clips = ", ".join(f"{k} {a:g}..{b:g}" for k, (a, b) in data.ranges.items()) or "none"
    return Result(
        f"imported rig {imported.body.path}: {len(data.names)} joints, {len(paths)} skinned "
        f"meshes ({n_points} points, the file's weights), clips: {clips} "
        f"(glTF: Y up, metres; {tcps:g} time codes per second)",
        {
            "body": str(imported.body.path),
            "joints": len(data.names),
            "meshes": [str(p) for p in paths],
            "clips": {k: list(v) for k, v in data.ranges.items()},
            "time_codes_per_second": tcps,
        },
    )


def _import_makehuman(ctx, obj, skeleton, weights, influences, name) -> Result:
    """import-rig's MakeHuman door: the .mhskel's body and the OBJ as its smooth skin with the
    .mhw's weights (see :mod:`usd_artbody.formats.makehuman`)."""
    from usd_artbody.formats import makehuman as mh
    from usd_artbody.kinematics.rig import Rig
    from usd_artbody.model.body_build import build_body
    from usd_artbody.stage.authoring import set_stage_metadata
    from usd_artbody.stage.usdskel import ImportedSkel, SkinnedMesh, write_smooth_skin

    for path, ext in ((skeleton, ".mhskel"), (weights, ".mhw")):
        if Path(path).suffix.lower() != ext:
            raise CommandError(f"{path}: expected a MakeHuman {ext} file")
        if not Path(path).is_file():
            raise CommandError(f"{path}: no such file")
    if influences is not None and int(influences) < 1:
        raise CommandError("--influences must be at least 1")
    vertices = mh.obj_vertices(obj)
    counts, corners = mh.obj_faces(obj)
    if len(counts) == 0:
        raise CommandError(f"{obj}: the OBJ has no faces")
    body_name = name or names.body_name(obj)
    where = f"{obj} ({len(vertices)} vertices)"
    try:
        spec = mh.read_mhskel(skeleton, vertices, body_name)
    except InputError as exc:
        raise CommandError(f"{where}: {exc}") from None
    spec_names = [j.name for j in spec.joints]
    try:
        dense = mh.read_mhw(weights, spec_names, len(vertices))
    except InputError as exc:
        raise CommandError(f"{where}: {exc}") from None
    used = np.unique(corners)
    unweighted = used[dense[used].sum(axis=1) <= 0]
    if len(unweighted):
        raise CommandError(
            f"{weights}: {len(unweighted)} of {obj}'s {len(used)} used vertices (first "
            f"{int(unweighted[0])}) have no weight; the OBJ has {len(vertices)} vertices: is "
            "it MakeHuman's base mesh in its vertex order?"
        )
    stage = ctx.stage  # every input checked: author
    ctx.touch(Sdf.Path.absoluteRootPath)
    ctx.touch(Sdf.Path.absoluteRootPath.AppendChild(body_name), deep=True)
    body = build_body(stage, spec)
    rig = Rig.from_body(body)
    columns = [spec_names.index(n) for n in rig.names]  # rig (depth-first) order
    ji, jw = mh.top_influences(
        dense[used][:, columns], None if influences is None else int(influences)
    )
    bind = rig.fk(rig.rest_dofs(), space="body")  # the rest pose is the bind pose
    mesh = SkinnedMesh(
        names.body_name(obj, "Skin"),
        vertices[used],
        counts,
        np.searchsorted(used, corners),
        ji,
        jw,
    )
    set_stage_metadata(
        stage,
        default_prim=body_name,
        up_axis=spec.up_axis,
        meters_per_unit=spec.meters_per_unit,
    )
    (path,) = write_smooth_skin(stage, ImportedSkel(body, bind, [mesh], []))
    return Result(
        f"imported MakeHuman rig {body.path}: {rig.count} joints from {Path(skeleton).name}, "
        f"the skin {path} ({len(used)} points, up to {ji.shape[1]} of {Path(weights).name}'s "
        f"weights each) (MakeHuman: Y up, decimetres)",
        {
            "body": str(body.path),
            "joints": rig.count,
            "meshes": [str(path)],
            "influences": int(ji.shape[1]),
            "clips": {},
        },
    )


@command(
    "export-gltf",
    "write the body as a rigged glTF (joints, skin, weights, its motion), metres and Y up",
    [
        Param("output", "path", "the file to write", required=True, short="-o", metavar="OUT.glb"),
        Param(
            "smooth",
            "bool",
            "rigid pieces get smooth weights from the links (as export-skel --smooth)",
        ),
    ],
    group="Export",
    description="write the body as a rigged glTF 2.0 (.glb, or .gltf with the buffer "
    "embedded): one node per joint, a skin with inverse bind matrices, JOINTS_0/WEIGHTS_0 "
    "from the rigid binding or the imported smooth skin, the keyed motion as one LINEAR "
    "animation, display colours as materials; converted to glTF's metres and Y up whatever "
    "the stage's units and up axis",
    edits=False,
)
def export_gltf(ctx, output: str, smooth: bool) -> Result:
    from usd_artbody.formats.gltf.writer import write_gltf
    from usd_artbody.stage.usdskel import build_usdskel

    if Path(output).suffix.lower() not in (".glb", ".gltf"):
        raise CommandError(f"export-gltf writes .glb or .gltf, not {output}")
    skel_stage = Usd.Stage.CreateInMemory()
    build_usdskel(ctx.stage, skel_stage, smooth=bool(smooth))
    counts = write_gltf(skel_stage, output)
    mpu = float(UsdGeom.GetStageMetersPerUnit(ctx.stage))
    up = "Z" if UsdGeom.GetStageUpAxis(ctx.stage) == UsdGeom.Tokens.z else "Y"
    return Result(
        f"exported {counts['joints']} joints, {counts['meshes']} skinned meshes and "
        f"{counts['keys']} keys to {output} (from the stage's {up} up, {mpu:g} m/unit to glTF's "
        "Y up, metres)",
        {"output": str(output), **counts},
    )
