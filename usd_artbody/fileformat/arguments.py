"""The file format arguments a plugin layer understands (``FILE:SDF_FORMAT_ARGS:k=v&k=v``).

One table, :data:`ARGUMENTS`, is the reference for the parser, ``artbody --help`` and
``docs/fileformat.md``. Values are text (USD passes strings); bad values raise
:class:`~usd_artbody.errors.InputError` with one line naming the argument.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from usd_artbody.errors import InputError
from usd_artbody.formats import table
from usd_artbody.model.skeleton_spec import TEMPLATES

#: Extensions the plugin serves, from the one format table: every geometry format that is not
#: USD's own, and BVH (a skeleton with its motion). ``fileformat/CMakeLists.txt`` registers
#: the same list (a test holds them equal).
GEOMETRY_EXTENSIONS: tuple[str, ...] = tuple(
    e.lstrip(".") for e in table.extensions("geometry") if e not in table.USD_EXTENSIONS
)
EXTENSIONS: tuple[str, ...] = (*GEOMETRY_EXTENSIONS, "bvh")

#: name -> help, in the order the docs list them.
ARGUMENTS: dict[str, str] = {
    "skeleton": "a body from a skeleton: a template (" + ", ".join(TEMPLATES) + "), a skeleton "
    "file (artbody-skeleton JSON, a body or UsdSkel stage, an Inventor model, a glTF/GLB "
    "skin, a BVH file; relative to the asset's folder), or 'self' (the asset's own skeleton, "
    "as 'artbody new --from FILE'). Default for .bvh: self; for geometry: none (geometry only)",
    "bind": "1: bind the asset's geometry to the skeleton (as 'artbody bind FILE --skeleton "
    "SKELETON'); 0 (default): the skeleton goes into the imported body unbound",
    "mode": "binding mode of bind=1 (as 'artbody bind --mode')",
    "motion": "a BVH file put on the body as a clip (as 'artbody motion'), relative to the "
    "asset's folder",
    "upAxis": "Y or Z: the stage up axis for formats that state none (as 'import --up-axis')",
    "metersPerUnit": "the stage's metersPerUnit for formats that state none "
    "(as 'import --meters-per-unit')",
    "keepPrimitives": "1: keep Inventor Cube/Sphere/Cylinder/Cone as implicit USD prims",
    "name": "body prim name (default: the file name, or the skeleton's)",
    "rig": "1 (glTF/GLB only): the layer holds the rig as it is, as 'artbody import-rig': "
    "skeleton, the file's smooth skin, its animation clips as keys; 0 (default): geometry only",
    "clip": "(glTF/GLB, implies rig=1) import only this animation, its time 0 at the stage's "
    "start (as 'artbody import-rig --clip NAME')",
}


@dataclass(frozen=True)
class LayerArgs:
    """Parsed format arguments (see :data:`ARGUMENTS`)."""

    skeleton: str | None = None
    bind: bool = False
    mode: str | None = None
    motion: str | None = None
    up_axis: str | None = None
    meters_per_unit: float | None = None
    keep_primitives: bool = False
    name: str | None = None
    rig: bool = False
    clip: str | None = None

    def canonical(self) -> str:
        """The arguments in one stable text (part of the cache key)."""
        return repr(sorted(vars(self).items()))


def _flag(asset: Path, name: str, value: str) -> bool:
    if value in ("1", "true", "yes", "on"):
        return True
    if value in ("0", "false", "no", "off", ""):
        return False
    raise InputError(f"format argument {name}={value!r}: expected 1 or 0", str(asset))


def _beside(asset: Path, value: str) -> str:
    """A file named by an argument: relative to the asset's folder, as USD anchors paths."""
    p = Path(os.path.expanduser(value))
    return str(p if p.is_absolute() else asset.parent / p)


def parse_args(asset: str | os.PathLike[str], args: dict[str, str]) -> LayerArgs:
    """Check and convert the format arguments of the layer of *asset*."""
    asset = Path(asset)
    unknown = sorted(set(args) - set(ARGUMENTS))
    if unknown:
        raise InputError(
            f"unknown format argument(s) {', '.join(unknown)} (known: {', '.join(ARGUMENTS)})",
            str(asset),
        )
    ext = asset.suffix.lower().lstrip(".")
    skeleton = args.get("skeleton") or ("self" if ext == "bvh" else None)
    if skeleton not in (None, "self", *TEMPLATES):
        skeleton = _beside(asset, skeleton)
    up = args.get("upAxis")
    if up not in (None, "Y", "Z"):
        raise InputError(f"format argument upAxis={up!r}: expected Y or Z", str(asset))
    mpu = None
    if args.get("metersPerUnit") is not None:
        try:
            mpu = float(args["metersPerUnit"])
        except ValueError:
            mpu = -1.0
        if not mpu > 0 or mpu == float("inf"):
            raise InputError(
                f"format argument metersPerUnit={args['metersPerUnit']!r}: expected a "
                "positive number",
                str(asset),
            )
    out = LayerArgs(
        skeleton=skeleton,
        bind=_flag(asset, "bind", args.get("bind", "0")),
        mode=args.get("mode"),
        motion=_beside(asset, args["motion"]) if args.get("motion") else None,
        up_axis=up,
        meters_per_unit=mpu,
        keep_primitives=_flag(asset, "keepPrimitives", args.get("keepPrimitives", "0")),
        name=args.get("name"),
        rig=_flag(asset, "rig", args.get("rig", "0")) or bool(args.get("clip")),
        clip=args.get("clip") or None,
    )
    if out.rig:
        gltf = tuple(e.lstrip(".") for e in table.named("gltf").extensions)
        if ext not in gltf:
            raise InputError(
                f"format arguments rig and clip read glTF ({', '.join(gltf)}), not .{ext}",
                str(asset),
            )
        given = [k for k in ARGUMENTS if k not in ("rig", "clip", "name") and args.get(k)]
        if given:
            raise InputError(
                f"format argument rig=1 (or clip) takes the rig as it is: {', '.join(given)} "
                "cannot go with it (glTF states Y up and metres)",
                str(asset),
            )
    if ext == "bvh" and (out.bind or up or mpu is not None or out.keep_primitives):
        raise InputError(
            "format arguments bind, upAxis, metersPerUnit, keepPrimitives need geometry; "
            "a .bvh layer holds its skeleton and motion",
            str(asset),
        )
    if out.bind and out.skeleton is None:
        raise InputError("format argument bind=1 needs skeleton=...", str(asset))
    if out.bind and (up or mpu is not None):
        raise InputError(
            "format arguments upAxis and metersPerUnit apply to the geometry import, not to "
            "bind=1 (the body takes the skeleton's units)",
            str(asset),
        )
    if out.mode is not None and not out.bind:
        raise InputError("format argument mode needs bind=1", str(asset))
    return out


def split_args(text: str) -> dict[str, str]:
    """``k=v&k=v`` (as the plugin passes them, and as in SDF_FORMAT_ARGS) as a dict."""
    out: dict[str, str] = {}
    for part in filter(None, text.split("&")):
        key, _, value = part.partition("=")
        out[key] = value
    return out
