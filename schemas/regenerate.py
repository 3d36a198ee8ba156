"""Regenerate the codeless schema plugin from ``schemas/schema.usda``.

Runs the ``usdGenSchema`` that ships in usd-core (needs jinja2), then turns its plugInfo.json
into a resource-only plugin (no ``LibraryPath``; ``ResourcePath`` and ``Root`` point at the
folder holding the two files), so ``Plug.Registry().RegisterPlugins`` can load it from
package data.

Usage::

    python schemas/regenerate.py [OUTDIR]     # default: usd_artbody/schema_plugin
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
DEFAULT_OUT = HERE.parent / "usd_artbody" / "schema_plugin"


def regenerate(out_dir: Path) -> None:
    """Write ``generatedSchema.usda`` and ``plugInfo.json`` for the schema into *out_dir*."""
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run(
            [sys.executable, "-m", "pxr.Usd.usdGenSchema", str(HERE / "schema.usda"), tmp],
            check=True,
            capture_output=True,
            text=True,
        )
        text = (Path(tmp) / "plugInfo.json").read_text()
        body = "\n".join(line for line in text.splitlines() if not line.lstrip().startswith("#"))
        info = json.loads(body)
        for plugin in info["Plugins"]:
            plugin.pop("LibraryPath", None)
            plugin["ResourcePath"] = "."
            plugin["Root"] = "."
        (out_dir / "plugInfo.json").write_text(json.dumps(info, indent=4, sort_keys=True) + "\n")
        shutil.copyfile(Path(tmp) / "generatedSchema.usda", out_dir / "generatedSchema.usda")


if __name__ == "__main__":
    regenerate(Path(sys.argv[1]) if len(sys.argv) > 1 else DEFAULT_OUT)
