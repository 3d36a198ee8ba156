"""Registration at interpreter start (imported by ``usd_artbody_fileformat.pth``).

Cheap on purpose (no pxr import): it reads ``build_info.json`` and checks that the usd-core
library and the Python the plugin was built for are the ones here. If they are, it adds this
folder to ``PXR_PLUGINPATH_NAME``; if not, it registers nothing (loading the binary into
another usd-core would fail or crash) and says why in one line on stderr.
"""

from __future__ import annotations

import json
import os
import sys

PLUGIN_DIR = os.path.dirname(os.path.abspath(__file__))
_VAR = "PXR_PLUGINPATH_NAME"


def build_info(folder: str = PLUGIN_DIR) -> dict:
    """The build record CMake wrote beside the plugin ({} when missing or unreadable)."""
    try:
        with open(os.path.join(folder, "build_info.json"), encoding="utf-8") as f:
            return json.load(f)
    except (OSError, ValueError):
        return {}


def _site_dirs(folder: str) -> list[str]:
    """Where usd-core may be installed: beside us, the site folders (a venv's base ones too,
    which are not on sys.path yet while .pth files run), sys.path."""
    import site

    dirs = [os.path.dirname(folder), *sys.path]
    try:
        dirs += [*site.getsitepackages(), site.getusersitepackages()]
    except AttributeError:  # an embedded interpreter's trimmed site module
        pass
    return [d for d in dict.fromkeys(dirs) if d]


def mismatch(folder: str = PLUGIN_DIR) -> str | None:
    """Why the plugin in *folder* cannot load into this interpreter (None: it can)."""
    info = build_info(folder)
    if not info:
        return f"{folder}: no build_info.json (not a built plugin folder)"
    if not os.path.isfile(os.path.join(folder, "libartbodyFileFormat.so")):
        return f"{folder}: libartbodyFileFormat.so is missing"
    if info.get("kind") != "usd-core":
        return None  # built against a studio USD: the host's business
    here = f"{sys.version_info.major}.{sys.version_info.minor}"
    if info.get("python") != here:
        return f"built for CPython {info.get('python')}, this is CPython {here}"
    lib = info.get("usdLibrary", "")
    found = [p for p in _site_dirs(folder) if os.path.isfile(os.path.join(p, "usd_core.libs", lib))]
    if not found:
        return (
            f"built for usd-core {info.get('usdCore')} ({lib}), which is not the usd-core "
            "installed here"
        )
    return None


def register(folder: str | None = None) -> None:
    """Add the plugin folder to PXR_PLUGINPATH_NAME (once), or say in one line why not."""
    folder = folder or PLUGIN_DIR
    why = mismatch(folder)
    if why is not None:
        os.environ["ARTBODY_FILEFORMAT_UNREGISTERED"] = why
        print(
            f"usd-artbody-fileformat: not registered: {why}; rebuild it: "
            "pip install --no-build-isolation --force-reinstall ./fileformat",
            file=sys.stderr,
        )
        return
    paths = [p for p in os.environ.get(_VAR, "").split(os.pathsep) if p]
    if folder not in paths:
        os.environ[_VAR] = os.pathsep.join([*paths, folder])


register()
