"""``OUTDIR/manifest.json``: one row per input, rewritten atomically as the batch goes, and
the summary printed at the end.

``{"recipe": ..., "outdir": ..., "rows": [ROW, ...], "counts": {...}}``, rows in input order.
A row: ``input`` (absolute path), ``name`` (its output folder below OUTDIR), ``status``
(``ok``, ``failed``, ``skipped`` = up to date from an earlier run, ``interrupted`` = the batch
stopped first), ``error`` (the one-line error, or null), ``seconds`` (the whole input),
``outputs`` (paths relative to OUTDIR), ``steps`` (``step``, ``line``, ``seconds``,
``message`` each), ``binding`` (the bind report's counts: ``pieces``, ``cases``...),
``check`` (each ``check`` step's findings: ``errors``, ``warnings``, ``issues``),
``warnings``, ``attempts`` (2 when a worker died and it was retried), ``worker``.
"""

from __future__ import annotations

import json
import os
from collections import Counter
from pathlib import Path
from typing import Any

from usd_artbody.stage.safe_output import write_file_atomic

MANIFEST = "manifest.json"
STATUSES = ("ok", "failed", "skipped", "interrupted")


def counts(rows: list[dict[str, Any]]) -> dict[str, int]:
    """How many rows have each status."""
    c = Counter(r["status"] for r in rows)
    return {s: c.get(s, 0) for s in STATUSES}


def write_manifest(outdir: str | os.PathLike[str], recipe: str, rows: list[dict[str, Any]]) -> Path:
    """Write ``OUTDIR/manifest.json`` atomically; return its path."""
    path = Path(outdir) / MANIFEST
    doc = {"recipe": recipe, "outdir": str(outdir), "counts": counts(rows), "rows": rows}
    write_file_atomic(path, (json.dumps(doc, indent=1) + "\n").encode("utf-8"))
    return path


def read_manifest(outdir: str | os.PathLike[str]) -> dict[str, Any]:
    """The manifest in *outdir* (empty rows when there is none yet)."""
    try:
        return json.loads((Path(outdir) / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {"rows": []}


def summary(rows: list[dict[str, Any]], seconds: float, slowest: int = 5) -> str:
    """The end-of-batch text: counts, the slowest inputs run, a table of failures."""
    c = counts(rows)
    ran = [r for r in rows if r["status"] in ("ok", "failed")]
    lines = [
        f"{len(rows)} input(s) in {seconds:.1f} s: "
        + ", ".join(f"{n} {s}" for s, n in c.items() if n or s in ("ok", "failed"))
    ]
    if ran:
        lines.append("slowest:")
        for r in sorted(ran, key=lambda r: -r["seconds"])[:slowest]:
            lines.append(f"  {r['seconds']:8.2f} s  {r['name']}")
    failed = [r for r in rows if r["status"] == "failed"]
    if failed:
        width = max(len(r["name"]) for r in failed)
        lines.append("failures:")
        for r in failed:
            lines.append(f"  {r['name']:<{width}}  {r['error']}")
    return "\n".join(lines)
