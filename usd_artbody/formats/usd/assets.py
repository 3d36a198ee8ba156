"""USD inputs stay in their folder: every layer a stage would open is checked *before* it composes.

A USD file given as input (geometry, a skeleton source, a UsdSkel stage, a stage to edit) may
name other files: sublayers, references, payloads and value clips, in its own layer or in the
layers those bring in, inside variants too. :func:`open_input_stage` walks that tree layer by
layer with ``Sdf.Layer.FindOrOpen`` (which parses one file and composes nothing), resolves each
asset path as composition would (``Sdf.ComputeAssetPathRelativeToLayer``, then the resolver
under the stage's default context), and refuses, with an :class:`OutsideAssetError` naming the
layer, the prim and the arc, any that leads outside the input file's folder (its real path, so
symbolic links do not escape; subfolders are inside). Only then is the stage composed, from the
very layers that were checked; a last look at ``stage.GetUsedLayers()`` refuses anything that
still came from outside. So with the default ``allow_outside=False`` nothing outside the folder
is opened; ``allow_outside=True`` (the CLI's ``--allow-outside``) skips the walk and lets USD's
resolver go anywhere, as ``Usd.Stage.Open`` does.

What counts:

- ``subLayers`` of every layer; ``references`` and ``payload`` of every prim spec, variants
  included (internal references, without an asset path, stay in the layer and are fine);
- value clips (``clips`` metadata): ``assetPaths``, ``manifestAssetPath`` and the folder of
  ``templateAssetPath``. Clip layers are checked but not opened by the walk (USD opens them
  when it reads their values);
- inside a ``.usdz`` package, paths are package-relative and cannot leave the package: the
  package file itself is what must lie in the folder;
- an asset path with a URI scheme (``http:``, ``file:``...) is refused: a resolver plugin could
  fetch it from anywhere;
- an asset path written as a variable expression (```"${VAR}/x.usda"```) cannot be checked
  without composing, and is refused unless outside paths are allowed.

Asset-valued *attributes* (textures and the like) are not composition: this package never reads
them, so they are neither checked nor opened. A layer inside the folder that USD cannot parse is
an :class:`OutsideAssetError`'s sibling :class:`UsdLayerError`, naming the arc that brings it
in; a missing one is left to composition, which warns and carries on, as before.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from pxr import Ar, Sdf, Tf, Usd

from usd_artbody.errors import InputError
from usd_artbody.formats.opener import check_regular, not_regular
from usd_artbody.formats.resolver import AssetFolder
from usd_artbody.formats.usd.budget import check_budget, check_composed

_URI = re.compile(r"[A-Za-z][A-Za-z0-9+.-]+:")
"""A scheme (``http:``, ``file:``, ``s3:``...): resolver plugins may fetch such paths anywhere."""


class OutsideAssetError(InputError):
    """An input stage names a file outside its folder (and outside paths are not allowed)."""


class UsdLayerError(InputError):
    """A layer an input stage brings in (a sublayer, reference or payload) cannot be read."""


@dataclass(frozen=True)
class Arc:
    """One asset path authored in a layer: what kind of arc, on which prim (None: the layer)."""

    kind: str
    prim: str | None
    asset: str

    @property
    def opens_layer(self) -> bool:
        """Whether composition opens this asset as a layer now (clips open when read)."""
        return self.kind in ("sublayer", "reference", "payload")


def open_input_stage(
    path: str | os.PathLike[str],
    *,
    allow_outside: bool = False,
    load: Usd.Stage.InitialLoadSet = Usd.Stage.LoadAll,
    error: type[InputError] = InputError,
) -> Usd.Stage:
    """Open the USD file at *path* as a stage, its layers kept inside its folder.

    Parameters
    ----------
    path
        A ``.usd``, ``.usda``, ``.usdc`` or ``.usdz`` file.
    allow_outside
        Let sublayers, references, payloads and clips lead anywhere (no check).
    load
        Payloads loaded on opening (``Usd.Stage.LoadAll`` or ``LoadNone``).
    error
        The error class raised when the file itself is missing or not USD.

    Raises
    ------
    OutsideAssetError
        An arc of the file, or of a layer it brings in, leads outside the file's folder.
    UsdLayerError
        A layer inside the folder that an arc brings in cannot be read.
    CompositionBudgetError
        The stage would compose more prims or layers than the current budget
        (:mod:`usd_artbody.formats.usd.budget`).
    InputError (or *error*)
        The file does not exist or USD cannot read it.
    """
    source = os.fspath(path)
    if not Path(source).exists():
        raise error("no such file", source)
    check_regular(source, error)
    try:
        root = Sdf.Layer.FindOrOpen(source)
    except Tf.ErrorException as exc:
        raise error(f"USD cannot open it ({usd_error_text(exc)})", source) from None
    if root is None:
        raise error("USD cannot open it", source)
    layers = check_layers(root, allow_outside)
    check_budget(root, layers)  # a reference bomb is refused before it composes
    try:
        stage = Usd.Stage.Open(root, load)
    except Tf.ErrorException as exc:
        raise error(f"USD cannot open it ({usd_error_text(exc)})", source) from None
    if stage is None:
        raise error("USD cannot open it", source)
    check_composed(stage)
    if not allow_outside:
        _check_used(stage, folder_of(root), source)
    del layers  # the checked layers were held open so that the stage composed exactly them
    return stage


def check_layers(root: Sdf.Layer, allow_outside: bool = False) -> list[Sdf.Layer]:
    """Check the arcs of *root* and of every layer they bring in; return those layers.

    Raises :class:`OutsideAssetError` for the first arc that leads outside *root*'s folder
    (unless *allow_outside*) and :class:`UsdLayerError` for a layer that cannot be read or is
    no regular file (a FIFO, a device: refused even when outside files are allowed). The
    layers are returned (root first) so that a caller can hold them open while it composes
    the stage.
    """
    folder = folder_of(root)
    resolver = Ar.GetResolver()
    context = resolver.CreateDefaultContextForAsset(root.identifier)
    layers = [root]
    seen = {root.identifier}
    with Ar.ResolverContextBinder(context):
        queue = [root]
        while queue:
            layer = queue.pop()
            for arc in layer_arcs(layer):
                sub = _follow(layer, arc, AssetFolder(folder, allow_outside), resolver, root)
                if sub is not None and sub.identifier not in seen:
                    seen.add(sub.identifier)
                    layers.append(sub)
                    queue.append(sub)
    return layers


def layer_arcs(layer: Sdf.Layer) -> Iterator[Arc]:
    """Every external asset path authored in *layer*: sublayers, references, payloads, clips."""
    for asset in layer.subLayerPaths:
        yield Arc("sublayer", None, asset)
    prims: list[Sdf.Path] = []

    def visit(path: Sdf.Path) -> None:
        if path.IsPrimPath() or path.IsPrimVariantSelectionPath():
            prims.append(path)

    layer.Traverse(Sdf.Path.absoluteRootPath, visit)
    for path in prims:
        spec = layer.GetPrimAtPath(path)
        if spec is None:
            continue
        where = str(path)
        for kind, field, items in (
            ("reference", "references", lambda s: s.referenceList),
            ("payload", "payload", lambda s: s.payloadList),
        ):
            if spec.HasInfo(field):
                for item in items(spec).GetAddedOrExplicitItems():
                    if item.assetPath:
                        yield Arc(kind, where, item.assetPath)
        if spec.HasInfo("clips"):
            yield from _clip_arcs(spec.GetInfo("clips"), where)


def _clip_arcs(clips: object, where: str) -> Iterator[Arc]:
    if not isinstance(clips, dict):
        return
    for name, clip_set in sorted(clips.items()):
        if not isinstance(clip_set, dict):
            continue
        for asset in clip_set.get("assetPaths") or ():
            yield Arc(f"clip {name!r} asset", where, _asset_text(asset))
        manifest = _asset_text(clip_set.get("manifestAssetPath"))
        if manifest:
            yield Arc(f"clip {name!r} manifest", where, manifest)
        template = clip_set.get("templateAssetPath")
        if isinstance(template, str) and template:
            yield Arc(f"clip {name!r} template", where, template)


def _asset_text(value: object) -> str:
    if isinstance(value, Sdf.AssetPath):
        return value.path
    return value if isinstance(value, str) else ""


def _follow(
    layer: Sdf.Layer, arc: Arc, assets: AssetFolder, resolver: Ar.Resolver, root: Sdf.Layer
) -> Sdf.Layer | None:
    """Refuse *arc* if *assets* does not allow it; return the layer it opens (if any)."""
    where = layer_name(layer)
    via = "" if layer == root else f", in a layer of {layer_name(root)}"
    folder = assets.folder
    if assets.allow_outside and (
        Sdf.VariableExpression.IsExpression(arc.asset) or _URI.match(arc.asset)
    ):
        return None  # composition resolves these; outside files are allowed
    if Sdf.VariableExpression.IsExpression(arc.asset):
        raise OutsideAssetError(
            f"{arc.kind} @{arc.asset}@ is a variable expression, which cannot be checked "
            f"against {folder} before composing{via}; refused without --allow-outside",
            where,
            None,
            _prim(arc),
        )
    if _URI.match(arc.asset):
        raise OutsideAssetError(
            f"{arc.kind} @{arc.asset}@ is a URI, not a file in {folder}{via}; "
            "refused without --allow-outside",
            where,
            None,
            _prim(arc),
        )
    anchored = Sdf.ComputeAssetPathRelativeToLayer(layer, arc.asset)
    file_path, _args = Sdf.Layer.SplitIdentifier(anchored)
    if arc.kind.endswith("template"):
        file_path = str(Path(file_path.replace("#", "0")).parent / "template")
        resolved = ""
    else:
        resolved = str(resolver.Resolve(file_path))
    target = _on_disk(resolved or file_path, layer)
    if not assets.allows(target):
        raise OutsideAssetError(
            assets.refusal(f"{arc.kind} @{arc.asset}@", target, via), where, None, _prim(arc)
        )
    if not arc.opens_layer or not resolved:
        return None  # clips open when read; a missing layer is composition's to report
    kind = not_regular(target.stat().st_mode) if target.exists() else None
    if kind is not None:
        raise UsdLayerError(
            f"{arc.kind} @{arc.asset}@: cannot open: {kind}, not a regular file{via}",
            where,
            None,
            _prim(arc),
        )
    try:
        sub = Sdf.Layer.FindOrOpen(anchored)
    except Tf.ErrorException as exc:
        raise UsdLayerError(
            f"{arc.kind} @{arc.asset}@: USD cannot open it ({usd_error_text(exc)}){via}",
            where,
            None,
            _prim(arc),
        ) from None
    return sub


def _prim(arc: Arc) -> str | None:
    return f"<{arc.prim}>" if arc.prim else None


def _on_disk(path: str, anchor: Sdf.Layer) -> Path:
    """The real file a (resolved or anchored) layer path stands for: a package's own file."""
    if Ar.IsPackageRelativePath(path):
        path = Ar.SplitPackageRelativePathOuter(path)[0]
    p = Path(path)
    if not p.is_absolute():  # a search path that resolved nowhere: next to its layer
        p = folder_of(anchor) / p
    return Path(os.path.realpath(p))


def folder_of(layer: Sdf.Layer) -> Path:
    """The real folder of the file holding *layer* (the package's folder for a ``.usdz``)."""
    path = layer.realPath or layer.identifier
    if Ar.IsPackageRelativePath(path):
        path = Ar.SplitPackageRelativePathOuter(path)[0]
    return Path(os.path.realpath(path)).parent


def layer_name(layer: Sdf.Layer) -> str:
    """How an error names a layer: its file (``pkg.usdz[inner.usda]`` inside a package)."""
    return layer.realPath or layer.identifier


def _check_used(stage: Usd.Stage, folder: Path, source: str) -> None:
    """Refuse a composed stage that used a layer from outside *folder* (a second line of
    defence: the walk of :func:`check_layers` should have refused it already)."""
    for layer in stage.GetUsedLayers():
        if layer.anonymous:
            continue
        target = _on_disk(layer.realPath or layer.identifier, stage.GetRootLayer())
        if not target.is_relative_to(folder):
            raise OutsideAssetError(
                f"the stage composed {target}, outside {folder}; refused without --allow-outside",
                source,
            )


def usd_error_text(exc: BaseException) -> str:
    """The human part of a pxr error ("... at line N in file F : 'what'") on one line."""
    try:
        text = str(exc)
    except UnicodeDecodeError:  # USD quotes the file's bytes, which need not be UTF-8
        text = "the file is not valid UTF-8 text"
    lines = [ln.strip() for ln in text.strip().splitlines() if ln.strip()]
    for ln in lines:
        if " : " in ln:
            return ln.rsplit(" : ", 1)[1].strip().strip("'")
    return lines[0] if lines else "unknown error"


def open_stage(path: str | os.PathLike[str], *, allow_outside: bool = False) -> Usd.Stage:
    """Open a stage for editing, with a clear error naming the file when it cannot be read.

    Its sublayers, references, payloads and clips must stay inside its folder unless
    *allow_outside*, and it must compose within the composition budget
    (:mod:`usd_artbody.formats.usd.budget`).
    """
    return open_input_stage(path, allow_outside=allow_outside)
