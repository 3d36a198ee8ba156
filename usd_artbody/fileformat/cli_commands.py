"""``artbody cat FILE`` and ``artbody check-plugin``: plain functions plus their argparse wiring.

The CLI adds them with :func:`add_parsers` (``sub`` is its subparsers object) and dispatches
to the ``handler`` default each parser sets. Errors are :class:`ArtBodyError` (one line).
"""

from __future__ import annotations

import argparse
import sys

from usd_artbody.errors import ArtBodyError
from usd_artbody.fileformat.arguments import ARGUMENTS, EXTENSIONS

FORMAT_ARGS_HELP = (
    "Through usd-artbody's USD file format plugin (usd-artbody-fileformat) USD opens "
    + ", ".join("." + e for e in EXTENSIONS)
    + " files as stages: Usd.Stage.Open('robotcop.iv'), or a reference to it. File format "
    "arguments choose what the layer holds, e.g. "
    "'robotcop.iv:SDF_FORMAT_ARGS:skeleton=self&bind=1': "
    + "; ".join(f"{k}: {v}" for k, v in ARGUMENTS.items())
    + ". See docs/fileformat.md."
)


def cat(path: str, flatten: bool = False) -> str:
    """The usda text of *path* opened through USD (the plugin for our formats)."""
    from pxr import Sdf, Tf, Usd

    ext = path.split(":SDF_FORMAT_ARGS:")[0].rsplit(".", 1)[-1].lower()
    fmt = Sdf.FileFormat.FindByExtension(ext) if ext in EXTENSIONS else True
    if fmt is None:
        raise ArtBodyError(
            f"{path}: no USD file format is registered for .{ext} (see 'artbody check-plugin')"
        )
    try:
        if flatten:
            return Usd.Stage.Open(path).ExportToString(addSourceFileComment=False)
        layer = Sdf.Layer.FindOrOpen(path)
    except Tf.ErrorException as exc:
        lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
        first = next((ln for ln in lines if "Read" in ln), lines[0] if lines else "")
        reason = first.rsplit(" : ", 1)[-1].strip("'")
        raise ArtBodyError(f"{path}: USD could not open it: {reason}") from None
    if layer is None:
        raise ArtBodyError(f"{path}: USD could not open it")
    return layer.ExportToString()


def cmd_cat(args: argparse.Namespace) -> int:
    """Print FILE as usda."""
    sys.stdout.write(cat(args.file, flatten=args.flatten))
    return 0


def cmd_check_plugin(args: argparse.Namespace) -> int:
    """Print the plugin findings; exit 1 when any failed."""
    from usd_artbody.fileformat.check import check_plugin

    findings = check_plugin()
    for f in findings:
        print(f)
    return 0 if all(f.ok for f in findings) else 1


def add_parsers(sub) -> None:
    """Add ``cat`` and ``check-plugin`` to the CLI's subparsers (sets ``handler``)."""
    p = sub.add_parser(
        "cat",
        help="print any file USD can open (ours through the file format plugin) as usda",
        description="Open FILE through USD (for " + ", ".join("." + e for e in EXTENSIONS) + ": "
        "usd-artbody's file format plugin) and print its layer as usda. " + FORMAT_ARGS_HELP,
    )
    p.add_argument("file", metavar="FILE", help="a file, optionally FILE:SDF_FORMAT_ARGS:k=v&k=v")
    p.add_argument("--flatten", action="store_true", help="print the flattened stage instead")
    p.set_defaults(handler=cmd_cat)
    p = sub.add_parser(
        "check-plugin",
        help="say whether USD has usd-artbody's file formats registered, and why not",
        description="Check the usd-artbody-fileformat plugin: installed, built for this "
        "usd-core and Python, on PXR_PLUGINPATH_NAME, its pxr symbols exported by usd-core, "
        "each extension registered. Exit status 1 when something is wrong.",
    )
    p.set_defaults(handler=cmd_check_plugin)
