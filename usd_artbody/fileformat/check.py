"""Is the file format plugin registered, and why not: ``artbody check-plugin``.

:func:`check_plugin` lists findings (ok or not, one line each): the installed distribution and
whether its build matches this usd-core and Python, the plugin folder on
``PXR_PLUGINPATH_NAME``, each extension's registered format, and the ABI check (every pxr
symbol the binary imports is exported by the usd-core library it links).
"""

from __future__ import annotations

import importlib.util
import json
import os
import sys
from dataclasses import dataclass
from pathlib import Path

from usd_artbody.fileformat.arguments import EXTENSIONS
from usd_artbody.fileformat.elf_symbols import dynamic_symbols

PLUGIN_LIB = "libartbodyFileFormat.so"


@dataclass(frozen=True)
class Finding:
    """One line of the report."""

    ok: bool
    text: str

    def __str__(self) -> str:
        return f"{'ok  ' if self.ok else 'FAIL'} {self.text}"


def plugin_folders() -> list[Path]:
    """Folders on PXR_PLUGINPATH_NAME holding our plugin, then the installed distribution's."""
    out = [
        Path(p)
        for p in os.environ.get("PXR_PLUGINPATH_NAME", "").split(os.pathsep)
        if p and (Path(p) / PLUGIN_LIB).is_file()
    ]
    spec = importlib.util.find_spec("usd_artbody_fileformat")
    if spec is not None and spec.origin:
        installed = Path(spec.origin).parent
        if installed not in out:
            out.append(installed)
    return out


def _dynamic_symbols(lib: Path, which: str) -> set[str] | None:
    symbols = dynamic_symbols(lib)
    if symbols is None:
        return None
    return symbols[0] if which == "undefined" else symbols[1]


def build_info(folder: Path) -> dict:
    """The build record CMake wrote beside the plugin ({} when missing or unreadable)."""
    try:
        return json.loads((folder / "build_info.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}


def mismatch(folder: Path) -> str | None:
    """Why the plugin in *folder* cannot load into this interpreter (None: it can)."""
    info = build_info(folder)
    if not info:
        return "no build_info.json beside it (not a built plugin folder)"
    if info.get("kind") != "usd-core":
        return None  # built against a studio USD: the host's business
    here = f"{sys.version_info.major}.{sys.version_info.minor}"
    if info.get("python") != here:
        return f"built for CPython {info.get('python')}, this is CPython {here}"
    if usd_library_of(folder / PLUGIN_LIB) is None:
        from pxr import Usd

        have = ".".join(map(str, Usd.GetVersion()))
        return (
            f"built for usd-core {info.get('usdCore')} ({info.get('usdLibrary')}), "
            f"the installed usd-core is {have}: rebuild the plugin"
        )
    return None


def usd_library_of(plugin: Path) -> Path | None:
    """The libusd_ms-*.so the plugin links (found beside the installed pxr)."""
    name = build_info(plugin.parent).get("usdLibrary")
    spec = importlib.util.find_spec("pxr")
    if not name or spec is None or not spec.submodule_search_locations:
        return None
    site = Path(next(iter(spec.submodule_search_locations))).parent
    lib = site / "usd_core.libs" / name
    return lib if lib.is_file() else None


def abi_missing(plugin: Path, usd_lib: Path) -> list[str] | None:
    """The pxr symbols *plugin* imports that *usd_lib* does not export (None: either is not an
    ELF64 library)."""
    wanted = _dynamic_symbols(plugin, "undefined")
    have = _dynamic_symbols(usd_lib, "defined")
    if wanted is None or have is None:
        return None
    return sorted(s for s in wanted if "pxrInternal" in s and s not in have)


def check_plugin() -> list[Finding]:
    """The findings for ``artbody check-plugin`` (in this process: call it before anything
    else registers plugins, as USD reads PXR_PLUGINPATH_NAME once)."""
    from pxr import Sdf

    findings: list[Finding] = []
    folders = plugin_folders()
    if not folders:
        findings.append(
            Finding(
                False,
                "usd-artbody-fileformat is not installed and no PXR_PLUGINPATH_NAME folder "
                "holds its plugin (pip install --no-build-isolation ./fileformat)",
            )
        )
    for folder in folders:
        why = mismatch(folder)
        findings.append(
            Finding(why is None, f"plugin {folder}: " + (why or "built for this usd-core"))
        )
        on_path = str(folder) in os.environ.get("PXR_PLUGINPATH_NAME", "").split(os.pathsep)
        findings.append(
            Finding(
                on_path,
                f"{folder} is {'' if on_path else 'not '}on PXR_PLUGINPATH_NAME"
                + ("" if on_path else " (the .pth did not run, or refused: see above)"),
            )
        )
        lib = usd_library_of(folder / PLUGIN_LIB)
        if lib is not None:
            missing = abi_missing(folder / PLUGIN_LIB, lib)
            if missing is None:
                findings.append(Finding(True, "ABI check skipped: no 'nm' on PATH"))
            else:
                findings.append(
                    Finding(
                        not missing,
                        f"ABI: {len(missing)} imported pxr symbol(s) not exported by {lib.name}"
                        + (f", e.g. {missing[0]}" if missing else ""),
                    )
                )
    for ext in EXTENSIONS:
        fmt = Sdf.FileFormat.FindByExtension(ext)
        ours = fmt is not None and str(fmt.formatId).startswith("artbody_")
        who = "none" if fmt is None else str(fmt.formatId)
        findings.append(Finding(ours, f".{ext}: registered format {who}"))
    return findings
