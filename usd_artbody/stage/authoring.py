"""Writing to USD at the edges: Sdf-level spec authoring, stage metadata and atomic saves.

Commands author through the Sdf API on one layer (the stage's edit target), inside
``Sdf.ChangeBlock`` where they write many specs, so the journal (:mod:`usd_artbody.commands.
journal`) sees exactly which specs a command touched. Reads go through the composed Usd API.
"""

from __future__ import annotations

import contextlib
import os
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from pxr import Sdf, Tf, Usd, UsdGeom, UsdUtils

from usd_artbody.errors import ArtBodyError, InputError
from usd_artbody.progress import report
from usd_artbody.stage.safe_output import PendingFile, WriteError, write_error

XFORM_OP_ORDER = "xformOpOrder"


def prim_spec(layer: Sdf.Layer, path: Sdf.Path | str, type_name: str | None = None) -> Sdf.PrimSpec:
    """The prim spec at *path* in *layer*, created (``def``) when missing."""
    path = Sdf.Path(path)
    spec = layer.GetPrimAtPath(path)
    if spec is None:
        spec = Sdf.CreatePrimInLayer(layer, path)
        spec.specifier = Sdf.SpecifierDef
        if type_name:
            spec.typeName = type_name
    elif type_name and not spec.typeName:
        spec.typeName = type_name
    return spec


def set_attr(
    layer: Sdf.Layer,
    prim_path: Sdf.Path | str,
    name: str,
    type_name: Sdf.ValueTypeName,
    value: Any,
    time: float | None = None,
    uniform: bool = False,
    custom: bool = False,
) -> Sdf.AttributeSpec:
    """Author an attribute value (default or a time sample) on *layer*, creating its spec."""
    spec = prim_spec(layer, prim_path)
    attr = spec.attributes.get(name)
    if attr is None:
        variability = Sdf.VariabilityUniform if uniform else Sdf.VariabilityVarying
        attr = Sdf.AttributeSpec(spec, name, type_name, variability, custom)
    if time is None:
        attr.default = value
    else:
        layer.SetTimeSample(attr.path, float(time), value)
    return attr


def clear_time_samples(layer: Sdf.Layer, attr_path: Sdf.Path | str) -> None:
    """Remove every time sample of an attribute spec (keeping its default)."""
    attr_path = Sdf.Path(attr_path)
    for t in layer.ListTimeSamplesForPath(attr_path):
        layer.EraseTimeSample(attr_path, t)


def prepend_api_schema(spec: Sdf.PrimSpec, schema: str) -> None:
    """Add *schema* to the prim spec's ``apiSchemas`` (prepended list op)."""
    op = spec.GetInfo("apiSchemas") if spec.HasInfo("apiSchemas") else Sdf.TokenListOp()
    items = list(op.prependedItems)
    if schema not in items and schema not in op.explicitItems:
        items.append(schema)
        op.prependedItems = items
        spec.SetInfo("apiSchemas", op)


def has_api(prim: Usd.Prim, schema: str) -> bool:
    """Whether *prim* has the applied API *schema*, with or without the schema plugin."""
    if schema in prim.GetAppliedSchemas():
        return True
    op = prim.GetMetadata("apiSchemas")
    return op is not None and schema in op.GetAddedOrExplicitItems()


def set_stage_metadata(
    stage: Usd.Stage,
    *,
    default_prim: str | None = None,
    up_axis: str | None = None,
    meters_per_unit: float | None = None,
    time_codes_per_second: float | None = None,
    start: float | None = None,
    end: float | None = None,
) -> None:
    """Set the stage metadata pipelines expect (only what is given)."""
    if default_prim is not None:
        stage.GetRootLayer().defaultPrim = default_prim
    if up_axis is not None:
        UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y if up_axis == "Y" else UsdGeom.Tokens.z)
    if meters_per_unit is not None:
        UsdGeom.SetStageMetersPerUnit(stage, float(meters_per_unit))
    if time_codes_per_second is not None:
        stage.SetTimeCodesPerSecond(float(time_codes_per_second))
        stage.SetFramesPerSecond(float(time_codes_per_second))
    if start is not None:
        stage.SetStartTimeCode(float(start))
    if end is not None:
        stage.SetEndTimeCode(float(end))


def _renamed_into_place(target: Path) -> None:
    """Called with every file :func:`atomic_output` has just renamed into place (nothing to do
    here; the test suite hooks it to validate every USD stage the tool writes)."""


def output_target(path: str | os.PathLike[str]) -> Path:
    """*path* as an output: refused when it holds a NUL or its folder does not exist."""
    if "\0" in os.fspath(path):
        raise InputError(f"{os.fspath(path)!r}: a file name cannot hold a NUL character")
    target = Path(path)
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise InputError("the output folder does not exist", str(target))
    return target


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside *path*; on success rename it over *path*.

    The temporary file (a :class:`~usd_artbody.stage.safe_output.PendingFile`) keeps *path*'s
    extension, so USD picks the same file format, and *path*'s permission bits. On any error
    the temporary file is removed and *path* is left as it was; an ``OSError`` (a full disk, a
    read-only folder) becomes one :class:`~usd_artbody.stage.safe_output.WriteError` naming
    *path*.
    """
    target = output_target(path)
    pending = PendingFile(target)
    try:
        yield pending.path
        pending.commit()
    except OSError as exc:
        pending.discard()
        raise write_error(target, exc) from None
    except BaseException:
        pending.discard()
        raise
    _renamed_into_place(target)


def _usd_write_error(target: Path, exc: Exception) -> WriteError:
    """One line for a failed ``Sdf.Layer.Export`` (USD reports the OS's reason in its text)."""
    text = str(exc)
    found = re.search(r"Error occurred writing file: ([^'\n]+)", text)
    if found is None:
        found = re.search(r": '([^'\n]+)'", text)
    reason = found.group(1).strip() if found else "USD could not write the layer"
    return WriteError(f"cannot write {target}: {reason}")


def export_pending(
    layer: Sdf.Layer, path: str | os.PathLike[str], *, temp_name: str | None = None
) -> PendingFile:
    """Export *layer* (re-anchored for *path*, see :func:`reanchored_for`) to a flushed
    temporary file beside *path*; the caller commits it with :func:`commit_pending` or
    discards it. *temp_name*: a fixed temporary name (for writers holding the stage lock)."""
    target = output_target(path)
    if target.suffix.lower() not in (".usda", ".usdc", ".usd"):
        raise ArtBodyError(f"{target}: output must be .usda, .usdc or .usd")
    layer = reanchored_for(layer, target)
    pending = PendingFile(target, name=temp_name)
    try:
        if not layer.Export(str(pending.path)):
            raise WriteError(f"cannot write {target}: USD could not write the layer")
    except Tf.ErrorException as exc:
        pending.discard()
        raise _usd_write_error(target, exc) from None
    except OSError as exc:
        pending.discard()
        raise write_error(target, exc) from None
    except BaseException:
        pending.discard()
        raise
    pending.flush()
    return pending


def commit_pending(pending: PendingFile) -> Path:
    """Rename a flushed temporary stage over its target (see :func:`export_pending`)."""
    pending.commit()
    _renamed_into_place(pending.target)
    return pending.target


_URI = re.compile(r"^[A-Za-z][A-Za-z0-9+.-]*:")


def reanchored_for(layer: Sdf.Layer, target: str | os.PathLike[str]) -> Sdf.Layer:
    """*layer* as it must be written to *target*: itself when it is anonymous or *target* is
    in its own folder; else a copy whose relative asset paths (sublayers, references,
    payloads, clips, asset-valued attributes: every one ``UsdUtils.ModifyAssetPaths`` visits)
    are re-anchored at *target*'s folder, so they still lead to the same files.

    A path is re-anchored when it is anchored to the layer (``./``, ``../``, or a search path
    found beside the layer: ``Sdf.ComputeAssetPathRelativeToLayer`` makes it absolute); an
    absolute path, a URI, a variable expression and a search path that is not found beside
    the layer are left as they are. *layer* itself is never changed.
    """
    if layer.anonymous or not layer.realPath:
        return layer
    here = os.path.dirname(os.path.abspath(layer.realPath))
    there = os.path.dirname(os.path.abspath(os.fspath(target)))
    if os.path.realpath(here) == os.path.realpath(there):
        return layer

    def moved(asset: str) -> str:
        if not asset or os.path.isabs(asset) or _URI.match(asset) or asset.startswith("`"):
            return asset
        anchored = Sdf.ComputeAssetPathRelativeToLayer(layer, asset)
        if anchored == asset or not os.path.isabs(anchored):
            return asset  # a search path not found beside the layer: resolved as before
        rel = os.path.relpath(anchored, there).replace(os.sep, "/")
        return rel if rel.startswith("../") else "./" + rel

    copy = Sdf.Layer.CreateAnonymous(Path(layer.realPath).suffix or ".usda")
    copy.TransferContent(layer)
    UsdUtils.ModifyAssetPaths(copy, moved)
    return copy


def save_layer(layer: Sdf.Layer, path: str | os.PathLike[str]) -> Path:
    """Export *layer* to *path* atomically (temporary file in the same folder, then rename).

    Written to another folder than its own, its relative asset paths are re-anchored there
    (:func:`reanchored_for`): the output leads to the same files the layer did.
    """
    target = commit_pending(export_pending(layer, path))
    report(f"saved {target}")
    return target
