"""Generate ``docs/cli.md``, the CLI reference, from the parsers' own ``--help`` text.

    python -m usd_artbody.frontends.cli_reference > docs/cli.md

A test regenerates it and fails when the checked-in file is stale.
"""

from __future__ import annotations

import argparse
import os


def render() -> str:
    """The Markdown CLI reference: ``artbody --help`` and every subcommand's ``--help``."""
    from usd_artbody.frontends.cli import build_parser

    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = "100"
    try:
        parser = build_parser()
        parts = [
            "# `artbody` command reference\n",
            "Generated from the parsers' `--help` by "
            "`python -m usd_artbody.frontends.cli_reference`; do not edit by hand.\n",
            "```text\n" + parser.format_help() + "```\n",
        ]
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        for name, p in sub.choices.items():
            parts.append(f"## artbody {name}\n")
            parts.append("```text\n" + p.format_help() + "```\n")
        return "\n".join(parts)
    finally:
        if old is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = old


if __name__ == "__main__":
    print(render(), end="")
