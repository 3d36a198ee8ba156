"""The content of a plugin layer: the stage the registry commands make from the asset.

``Usd.Stage.Open("robotcop.iv")`` reaches :func:`read_for_plugin` through the compiled
``SdfFileFormat`` shim. The content is made exactly as the CLI makes it: an
:class:`~usd_artbody.commands.journal_store.EditSession` on a new stage runs the registry
commands (``import``; ``new-body``; ``bind``; ``motion``; ``import-rig``) that the file format
arguments ask
for (:mod:`.arguments`), with the parameters ``artbody import`` / ``new --from`` /
``bind --skeleton`` / ``motion`` pass.

Big assets never go through usda text: the layer is written once as a ``.usdc`` in a cache
folder (``ARTBODY_CACHE_DIR``, else ``$XDG_CACHE_HOME/usd-artbody/layers``), named by a key of
the asset's path, size, mtime, the arguments, the files they name and the package and USD
versions; the shim reads that crate file into the layer with USD's usdc format. Assets smaller
than ``ARTBODY_FILEFORMAT_TEXT_MAX`` bytes (default 256 KiB) are handed over as usda text and
not cached. Nothing is written beside the user's files.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
import threading
from pathlib import Path
from typing import Any

from pxr import Sdf, Usd

from usd_artbody.errors import ArtBodyError, InputError
from usd_artbody.fileformat.arguments import LayerArgs, parse_args, split_args

TEXT_MAX_DEFAULT = 256 * 1024


def cache_folder() -> Path:
    """Where cached ``.usdc`` layers go (created on demand)."""
    base = os.environ.get("ARTBODY_CACHE_DIR")
    if base:
        return Path(base) / "layers"
    xdg = os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache")
    return Path(xdg) / "usd-artbody" / "layers"


def _text_max() -> int:
    try:
        return int(os.environ.get("ARTBODY_FILEFORMAT_TEXT_MAX", TEXT_MAX_DEFAULT))
    except ValueError:
        return TEXT_MAX_DEFAULT


def plan(asset: str, largs: LayerArgs) -> list[tuple[str, dict[str, Any]]]:
    """The registry commands (name, params) that make the layer of *asset*, in order.

    Each matches a CLI path: geometry only is ``artbody import``; ``skeleton`` without
    ``bind`` is ``import`` then ``new-body`` (the skeleton goes into the imported body);
    ``bind=1`` is ``artbody bind FILE --skeleton SKELETON``; a ``.bvh`` is
    ``artbody new --from FILE.bvh``; ``motion`` adds ``artbody motion``; a glTF with ``rig=1``
    (or ``clip=NAME``) is ``artbody import-rig FILE [--clip NAME]``.
    """
    from usd_artbody.commands import registry

    if largs.rig:
        params = {p.name: p.default for p in registry.get("import-rig").params}
        params.update(rig=asset, clip=largs.clip, name=largs.name, allow_outside=False)
        return [("import-rig", params)]

    steps: list[tuple[str, dict[str, Any]]] = []
    is_bvh = asset.lower().endswith(".bvh")
    source: dict[str, Any] = {}
    if largs.skeleton in ("self", None):
        source = {"from_file": asset}
    else:
        from usd_artbody.model.skeleton_spec import TEMPLATES

        key = "template" if largs.skeleton in TEMPLATES else "from_file"
        source = {key: largs.skeleton}
    if is_bvh:
        steps.append(("new-body", {**source, "name": largs.name, "allow_outside": False}))
    elif largs.bind:
        steps.append(("new-body", {**source, "allow_outside": False}))
        params = {p.name: p.default for p in registry.get("bind").params}
        params["geometry"] = asset
        if largs.mode is not None:
            params["mode"] = largs.mode
        same = source.get("from_file") and Path(source["from_file"]).resolve() == Path(asset)
        if same and params.get("calibrate") == "axis" and not params.get("no_calibrate"):
            params["no_calibrate"] = True  # as bind --skeleton with the geometry's own file
        steps.append(("bind", params))
    else:
        steps.append(
            (
                "import",
                {
                    "geometry": asset,
                    "name": largs.name,
                    "meters_per_unit": largs.meters_per_unit,
                    "up_axis": largs.up_axis,
                    "keep_primitives": largs.keep_primitives,
                    "allow_outside": False,
                },
            )
        )
        if largs.skeleton is not None:
            steps.append(("new-body", {**source, "name": None, "allow_outside": False}))
    if largs.motion is not None:
        steps.append(("motion", {"bvh": largs.motion, "map": None, "start": 0.0, "scale": None}))
    return steps


def build_layer(asset: str | os.PathLike[str], args: dict[str, str] | None = None) -> Sdf.Layer:
    """An anonymous layer holding what the plugin layer of *asset* holds (asset paths anchored
    at the asset's folder, as the plugin layer's identifier anchors them)."""
    from usd_artbody.commands.journal_store import EditSession
    from usd_artbody.stage.authoring import reanchored_for

    path = str(Path(asset).resolve())
    largs = parse_args(path, dict(args or {}))
    session = EditSession.new(journal=False)
    for name, params in plan(path, largs):
        session.run(name, params)
    return reanchored_for(session.stage.GetRootLayer(), path)


def _stat_key(path: str) -> str:
    try:
        st = os.stat(path)
    except OSError:
        return f"{path}:missing"
    return f"{path}:{st.st_size}:{st.st_mtime_ns}"


def cache_key(asset: str, largs: LayerArgs) -> str:
    """The cache key: the asset and every file the arguments name (path, size, mtime), the
    arguments, and the versions of this package and of USD."""
    import usd_artbody

    files = [asset] + [f for f in (largs.skeleton, largs.motion) if f and os.path.isfile(f)]
    parts = [
        *(_stat_key(f) for f in files),
        largs.canonical(),
        usd_artbody.__version__,
        repr(Usd.GetVersion()),
    ]
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:40]


def content_for(asset: str | os.PathLike[str], args: dict[str, str] | None = None) -> str:
    """The layer content of *asset*: the path of a cached ``.usdc`` (big assets), or usda
    text (assets under the text limit). Raises :class:`ArtBodyError` for bad input."""
    path = str(Path(asset).resolve())
    if not os.path.isfile(path):
        raise InputError("no such file", path)
    largs = parse_args(path, dict(args or {}))
    if os.path.getsize(path) < _text_max():
        return build_layer(path, args).ExportToString()
    folder = cache_folder()
    cached = folder / f"{cache_key(path, largs)}.usdc"
    if cached.is_file():
        return str(cached)
    layer = build_layer(path, args)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(suffix=".usdc", dir=folder, prefix=".tmp-")
        os.close(fd)
    except OSError as exc:
        raise ArtBodyError(f"cache folder {folder} is not writable ({exc.strerror})") from None
    try:
        if not layer.Export(tmp):
            raise ArtBodyError(f"{cached}: USD could not write the cached layer")
        os.replace(tmp, cached)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return str(cached)


def _on_own_thread(fn, *args: Any) -> Any:
    """``fn(*args)`` on a new thread: USD calls the reader inside its own change blocks (a
    ``Reload`` holds one open on the calling thread), and the commands' stage would not see
    its own edits there. Change blocks are per thread."""
    out: dict[str, Any] = {}

    def run() -> None:
        try:
            out["value"] = fn(*args)
        except BaseException as exc:  # handed to the caller's thread
            out["error"] = exc

    worker = threading.Thread(target=run, name="artbody-layer-reader")
    worker.start()
    worker.join()
    if "error" in out:
        raise out["error"]
    return out["value"]


def read_for_plugin(path: str, args: str) -> str:
    """The shim's one call: ``"usdc\\n<file>"``, ``"usda\\n<text>"`` or ``"error\\n<line>"``.

    Never raises: any failure becomes one line the shim posts as a USD error (USD then reports
    "Failed to open layer" naming the file).
    """
    try:
        content = _on_own_thread(content_for, path, split_args(args))
    except ArtBodyError as exc:
        line = str(exc)
        return "error\n" + (line if path in line else f"{path}: {line}")
    except Exception as exc:  # a reader bug must not take the host application down
        return f"error\n{path}: usd-artbody could not read it ({type(exc).__name__}: {exc})"
    if content.startswith("#usda"):
        return "usda\n" + content
    return "usdc\n" + content
