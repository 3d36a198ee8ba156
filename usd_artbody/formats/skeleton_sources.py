"""Where a skeleton can come from, for ``artbody bind --skeleton`` and ``artbody new --from``:
a template name (``human20``, ``quadruped``) or a file of any format the table
(:mod:`usd_artbody.formats.table`) lists as giving a skeleton: an ``artbody-skeleton`` JSON
file, a USD stage holding a body (its joints are copied) or a UsdSkel Skeleton, an Inventor
model whose hierarchy is a skeleton, a glTF/GLB skin, a BVH file (:func:`body_on_stage` builds
the body *with* the file's motion, one key per frame).
"""

from __future__ import annotations

from pathlib import Path

from pxr import Sdf, Usd

from usd_artbody.errors import InputError
from usd_artbody.formats import table
from usd_artbody.model.body import Body
from usd_artbody.model.body_build import build_body
from usd_artbody.model.skeleton_spec import TEMPLATES, SkeletonSpec
from usd_artbody.model.skeleton_spec import load_template as _template

USD_EXT = table.USD_EXTENSIONS


def skeleton_spec_of(ref: str, allow_outside: bool = False) -> SkeletonSpec | None:
    """The SkeletonSpec a reference names, or None when it is a body stage.

    *ref* is a template name or a file of any format that gives a skeleton
    (:func:`usd_artbody.formats.table.load_skeleton`). *allow_outside* lets the file name
    assets outside its folder (refused by default).
    """
    if ref in TEMPLATES:
        return _template(ref)
    if not Path(ref).exists():
        raise InputError(
            f"no such skeleton (not a file, nor a template: {', '.join(TEMPLATES)})", ref
        )
    return table.load_skeleton(ref, allow_outside=allow_outside)


def body_on_stage(
    stage: Usd.Stage, ref: str, name: str | None = None, allow_outside: bool = False
) -> Body:
    """Put the skeleton *ref* names on *stage* (its edit layer) and return the body.

    A BVH file brings its motion too (and sets the stage's frame rate and time range).
    *name* renames the body prim of a skeleton (not of a copied body stage). *allow_outside*
    as for :func:`skeleton_spec_of`.
    """
    if Path(ref).suffix.lower() == ".bvh" and Path(ref).is_file():
        from usd_artbody.animation.bvh_motion import body_from_bvh

        return body_from_bvh(stage, ref, name)
    if Path(ref).suffix.lower() in USD_EXT and Path(ref).is_file():
        spec = None
    else:
        spec = skeleton_spec_of(ref, allow_outside)
    if spec is not None:
        return build_body(stage, spec, name)
    from usd_artbody.formats.usd.assets import open_stage
    from usd_artbody.model.schema import BODY_ROOT_API
    from usd_artbody.stage.authoring import has_api

    src = open_stage(ref, allow_outside=allow_outside)
    if not any(has_api(prim, BODY_ROOT_API) for prim in src.Traverse()):
        # A UsdSkel stage: its skeleton, its animation as keys, its smooth skins.
        from usd_artbody.stage.usdskel import import_usdskel, write_smooth_skin

        imported = import_usdskel(src, stage)
        write_smooth_skin(stage, imported)
        return imported.body
    body = Body.find(src)
    layer = stage.GetEditTarget().GetLayer()
    src_layer = src.GetRootLayer()
    for key in ("upAxis", "metersPerUnit", "timeCodesPerSecond", "framesPerSecond"):
        if src_layer.pseudoRoot.HasInfo(key):
            layer.pseudoRoot.SetInfo(key, src_layer.pseudoRoot.GetInfo(key))
    for key, value in unstated_metadata(src).items():  # every stage we write states them
        layer.pseudoRoot.SetInfo(key, value)
    if not copy_body_specs(src, body.path, layer):
        raise InputError(f"cannot copy the body {body.path}", ref)
    layer.defaultPrim = body.path.name
    return Body.find(stage, body.path)


DEFAULT_METADATA = {"upAxis": "Y", "metersPerUnit": 1.0}


def unstated_metadata(src: Usd.Stage) -> dict[str, object]:
    """The stage metadata every written stage must state (``upAxis``, ``metersPerUnit``)
    that *src*'s root layer leaves out, with the values USD assumes for it (Y, 1.0)."""
    info = src.GetRootLayer().pseudoRoot
    return {k: v for k, v in DEFAULT_METADATA.items() if not info.HasInfo(k)}


def _single_layer(src: Usd.Stage, path: Sdf.Path) -> Sdf.Layer | None:
    """The one layer that holds every spec of the prims at and below *path* at their own
    paths (no other layer, no reference or sublayer opinion mixed in), or None."""
    found: Sdf.Layer | None = None
    for prim in Usd.PrimRange(src.GetPrimAtPath(path), Usd.PrimAllPrimsPredicate):
        stack = prim.GetPrimStack()
        if len(stack) != 1 or stack[0].path != prim.GetPath():
            return None
        layer = stack[0].layer
        if found is None:
            found = layer
        elif layer != found:
            return None
    return found


def copy_body_specs(src: Usd.Stage, path: Sdf.Path, layer: Sdf.Layer) -> bool:
    """Copy the body at *path* on *src*, with everything below it, to *layer* at *path*.

    The copy is faithful: attributes keep their variability (``uniform``), list ops stay list
    ops (``prepend apiSchemas``). When one layer holds the whole body (every stage this package
    writes), its specs are copied as they are (``Sdf.CopySpec``). A body composed from several
    layers or arcs is flattened first; a flattened layer states ``apiSchemas`` as explicit
    lists and gives attributes the variability of their schema's definition, so those are put
    back from the composed stage: each prim's applied schemas as a prepended list, each
    attribute's variability as its strongest opinion has it.
    """
    single = _single_layer(src, path)
    if single is not None:
        return bool(Sdf.CopySpec(single, path, layer, path))
    variability: dict[Sdf.Path, object] = {}
    schemas: dict[Sdf.Path, Sdf.TokenListOp] = {}
    for prim in Usd.PrimRange(src.GetPrimAtPath(path), Usd.PrimAllPrimsPredicate):
        applied = prim.GetMetadata("apiSchemas")
        if applied is not None:
            items = applied.ApplyOperations([])
            schemas[prim.GetPath()] = Sdf.TokenListOp.Create(prependedItems=items)
        for attr in prim.GetAuthoredAttributes():
            stack = attr.GetPropertyStack()
            if stack:
                variability[attr.GetPath()] = stack[0].variability

    def value(_type, field, _sl, src_path, _in_src, _dl, _dp, _in_dst):
        if field == "variability" and src_path in variability:
            return True, variability[src_path]
        if field == "apiSchemas" and src_path in schemas:
            return True, schemas[src_path]
        return True

    def children(*_args):
        return True

    return bool(Sdf.CopySpec(src.Flatten(), path, layer, path, value, children))
