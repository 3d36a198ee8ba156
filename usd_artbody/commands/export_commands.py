"""Export commands: the stage's body written to other files, the stage itself unchanged.

``export-skel`` (UsdSkel), ``export-mesh`` (plain meshes), ``export-skeleton`` (artbody-skeleton
JSON), ``export-bvh`` (joints and motion) and ``render`` (a PNG or GIF). Registered with
``edits=False``: no journal entry, no undo, no save of the stage. Every output is written
atomically (a temporary file beside it, then a rename) by the writers they call.
"""

from __future__ import annotations

from pathlib import Path

from usd_artbody.commands.registry import Param, Result, command
from usd_artbody.errors import CommandError

PICTURES_NEED = 'pictures need matplotlib: pip install "usd-artbody[render]"'
_TIME = Param("time", "float", "time code (default: the default time)", metavar="T")


def _output(metavar: str, help: str = "the file to write") -> Param:
    return Param("output", "path", help, required=True, short="-o", metavar=metavar)


def _written(out: Path | str, what: str, **data) -> Result:
    return Result(f"exported {what} to {out}", {"output": str(out), **data})


@command(
    "export-skel",
    "write the body as UsdSkel (SkelRoot, Skeleton, SkelAnimation, skinned meshes)",
    [
        _output("OUT.usda|.usdc|.usdz"),
        Param(
            "smooth",
            "bool",
            "smooth weights (up to 4 influences per point, from the links) instead of one "
            "rigid influence",
        ),
    ],
    group="Export",
    description="write the body as UsdSkel (SkelRoot, Skeleton, SkelAnimation, and the bound "
    "skin as meshes with per-vertex influences) to its own file",
    edits=False,
)
def export_skel(ctx, output: str, smooth: bool) -> Result:
    from usd_artbody.stage.usdskel import export_usdskel

    out = export_usdskel(ctx.stage, output, smooth=bool(smooth))
    return _written(out, "the UsdSkel form" + (" (smooth weights)" if smooth else ""))


@command(
    "export-mesh",
    "write the posed skin as plain meshes (glTF/GLB, OBJ, PLY, STL, OFF)",
    [_output("OUT.glb|.gltf|.obj|.ply|.stl|.off"), _TIME],
    group="Export",
    description="write every visible mesh and implicit prim of the stage at one time code, "
    "in world space, as a mesh file for tools that do not read USD: one named mesh per "
    "piece (glTF nodes, OBJ objects; PLY, STL and OFF hold one mesh), display colours kept, "
    "polygons triangulated; no skeleton or animation (use export-skel or export-gltf for a "
    "rig); glTF/GLB converted to glTF's Y up and metres, OBJ/PLY/STL/OFF (which state no "
    "units) keep the stage's up axis and unit",
    edits=False,
)
def export_mesh(ctx, output: str, time: float | None) -> Result:
    from usd_artbody.formats.mesh_export import export_meshes

    n = export_meshes(ctx.stage, output, time=time)
    when = "default time" if time is None else f"time {time:g}"
    return _written(
        output,
        f"{n['meshes']} meshes, {n['triangles']} triangles at {when} ({n['units']})",
        meshes=int(n["meshes"]),
        triangles=int(n["triangles"]),
        time=time,
    )


@command(
    "export-skeleton",
    "write the body's skeleton as an artbody-skeleton JSON file",
    [_output("OUT.json")],
    group="Export",
    description="write the body's skeleton (at rest) as an artbody-skeleton JSON file",
    edits=False,
)
def export_skeleton(ctx, output: str) -> Result:
    from usd_artbody.model.body_build import spec_from_body
    from usd_artbody.stage.authoring import atomic_output

    spec = spec_from_body(ctx.body)
    with atomic_output(output) as tmp:
        tmp.write_text(spec.dumps(), encoding="utf-8")
    return _written(output, f"{len(spec.joints)} joints", joints=len(spec.joints))


@command(
    "export-bvh",
    "write the body's joints and motion as a BVH file",
    [_output("OUT.bvh")],
    group="Export",
    description="write the body's joints (rest offsets) and its keyed or sampled motion, "
    "every time code from the stage's start to end, as a BVH file",
    edits=False,
)
def export_bvh(ctx, output: str) -> Result:
    from usd_artbody.animation.bvh_motion import bvh_from_body
    from usd_artbody.formats.bvh import write_bvh

    bvh = bvh_from_body(ctx.body)
    out = write_bvh(bvh, output)
    return _written(
        out,
        f"{len(bvh.joints)} joints, {bvh.frame_count} frame(s)",
        joints=len(bvh.joints),
        frames=int(bvh.frame_count),
    )


def frame_range(text: str) -> tuple[int, int]:
    """``A:B`` as two frame numbers (a CommandError naming ``--frames`` otherwise)."""
    try:
        a, b = (int(x) for x in text.split(":"))
    except ValueError:
        raise CommandError(f"--frames {text!r} is not A:B") from None
    return a, b


def missing_matplotlib(exc: ModuleNotFoundError) -> bool:
    """Whether *exc* is matplotlib (the ``render`` extra) not being installed."""
    return (exc.name or "").split(".")[0] == "matplotlib"


@command(
    "render",
    "draw the stage to a PNG (or an animated GIF of a frame range)",
    [
        _output("OUT.png|OUT.gif"),
        _TIME,
        Param("frames", "str", "frame range for an animated GIF (not with --time)", metavar="A:B"),
        Param(
            "color_by",
            "choice",
            "colour faces by joint, faceset or display colour, or paint one joint's smooth-skin "
            "weights as a heat map (weights, with --joint)",
            default="joint",
            choices=("joint", "faceset", "display", "weights"),
        ),
        Param(
            "joint",
            "joint",
            "with --color-by weights: the joint whose weights are painted (blue 0 .. red 1)",
            metavar="JOINT",
        ),
        Param("skeleton", "bool", "draw joints and links over the geometry", default=True),
        Param(
            "view",
            "choice",
            "camera direction",
            default="front",
            choices=("front", "side", "back", "top", "three-quarter"),
        ),
        Param("size", "int", "picture size in pixels", default=640),
    ],
    group="Export",
    description="draw the stage headless: shaded faces coloured by their joint (or faceset, "
    "or display colour), the skeleton drawn over. Needs the render extra (matplotlib)",
    edits=False,
)
def render(
    ctx,
    output: str,
    time: float | None,
    frames: str | None,
    color_by: str,
    skeleton: bool,
    view: str,
    size: int,
    joint: str | None = None,
) -> Result:
    from usd_artbody.stage.render import render as draw

    if frames is not None and time is not None:
        raise CommandError("render: give --time or --frames, not both")
    if color_by == "weights" and not joint:
        raise CommandError("render: --color-by weights needs --joint JOINT (whose weights)")
    if joint and color_by != "weights":
        raise CommandError("render: --joint goes with --color-by weights")
    joint_name = ctx.body.joint(joint).name if joint else None
    span = frame_range(frames) if frames is not None else None
    try:
        out = draw(
            ctx.stage,
            output,
            time=time,
            frames=span,
            view=view or "front",
            color_by=color_by or "joint",
            skeleton=True if skeleton is None else bool(skeleton),
            size=640 if size is None else int(size),
            joint=joint_name,
        )
    except ModuleNotFoundError as exc:
        if missing_matplotlib(exc):
            raise CommandError(f"render: {PICTURES_NEED}") from None
        raise
    what = f"frames {span[0]}..{span[1]}" if span else "one picture"
    return Result(f"rendered {what} to {out}", {"output": str(out), "frames": span})
