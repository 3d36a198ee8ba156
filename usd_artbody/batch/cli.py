"""``artbody batch RECIPE.toml -o OUTDIR``: the recipe over every input, on Dask.

Wired into ``artbody`` by :func:`add_parser` (called from ``frontends/cli.py``).
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

EXIT_FAILED = 1


def add_parser(sub: Any) -> argparse.ArgumentParser:
    """Add the ``batch`` subcommand to the ``artbody`` subparsers *sub*."""
    p = sub.add_parser(
        "batch",
        help="run a recipe of artbody steps over many inputs, on Dask (local or a cluster)",
        description="Run RECIPE (TOML: 'inputs', a list of globs relative to its folder; "
        "'steps', lines as 'artbody run' takes them, with {input}, {stem}, {name} and {out}) "
        "over every input, one Dask task each. OUTDIR gets one folder per input (its stage "
        "and exports, written atomically) and manifest.json, one row per input. Inputs whose "
        "outputs are newer than input and recipe are skipped (--force redoes them). A bad "
        "input is a failed row; a worker that dies is retried once. Needs the 'batch' extra "
        "(dask[distributed]); see docs/batch.md.",
    )
    p.add_argument("recipe", metavar="RECIPE.toml", help="the recipe")
    p.add_argument("-o", "--output", required=True, metavar="OUTDIR", help="the output folder")
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="an existing Dask scheduler (tcp://host:8786); default: a LocalCluster",
    )
    p.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="LocalCluster worker processes (default: the usable cores)",
    )
    p.add_argument("--force", action="store_true", help="redo inputs that are up to date")
    p.add_argument("--json", action="store_true", help="print the manifest's path as JSON")
    p.set_defaults(handler=cmd_batch)
    return p


def cmd_batch(args: argparse.Namespace) -> int:
    """Run the batch; exit 1 when an input failed."""
    from usd_artbody.batch.engine import print_dashboard, run_batch
    from usd_artbody.batch.manifest import summary
    from usd_artbody.batch.recipe import load_recipe
    from usd_artbody.errors import CommandError

    if args.workers is not None and args.workers < 1:
        raise CommandError(f"--workers must be >= 1, got {args.workers}")
    if args.workers is not None and args.scheduler:
        raise CommandError("--workers sizes the LocalCluster: not with --scheduler")
    recipe = load_recipe(args.recipe)
    result = run_batch(
        recipe,
        args.output,
        scheduler=args.scheduler,
        workers=args.workers,
        force=args.force,
        progress=sys.stderr if sys.stderr.isatty() else None,
        on_dashboard=print_dashboard,
    )
    if args.json:
        print(json.dumps({"manifest": str(result.manifest), "counts": result.counts}, indent=2))
    else:
        print(summary(result.rows, result.seconds))
        print(f"manifest: {result.manifest}")
    return EXIT_FAILED if result.counts.get("failed") else 0
