"""Find the installed usd-core wheel and headers to build the file format shim against.

Run by CMakeLists.txt with the Python the plugin is built for::

    python usd_core_info.py OUT.cmake

writes ``set()`` commands: the monolithic ``libusd_ms-<hash>.so`` of the installed usd-core,
its version and internal namespace, the Python version, and an include folder. usd-core ships
no headers: they come from PyPI's per-library ``pxr-*-dev`` packages (downloaded once with pip,
``--no-deps``, only their ``include/`` kept) with the namespace macros of their ``pxr.h`` files
set to the installed library's (``ARTBODY_PXR_HEADERS_VERSION``, default 26.8, picks the
release; ``ARTBODY_PXR_INCLUDE`` names a ready include folder instead; the cache is
``$ARTBODY_CACHE_DIR/pxr-headers`` or ``~/.cache/usd-artbody/pxr-headers``).
"""

from __future__ import annotations

import glob
import importlib.metadata
import importlib.util
import mmap
import os
import re
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

LIBS = ("arch", "tf", "gf", "js", "trace", "ts", "vt", "work", "ar", "plug", "sdf")
HEADERS_VERSION = os.environ.get("ARTBODY_PXR_HEADERS_VERSION", "26.8")


def fail(message: str) -> None:
    """Stop with one line CMake shows."""
    sys.exit(f"usd-artbody-fileformat: {message}")


def usd_core() -> tuple[Path, str, str]:
    """The monolithic library, the version and the internal namespace of the usd-core wheel."""
    spec = importlib.util.find_spec("pxr")
    if spec is None or not spec.submodule_search_locations:
        fail(f"usd-core is not installed for {sys.executable}")
    site = Path(next(iter(spec.submodule_search_locations))).parent
    libs = sorted(glob.glob(str(site / "usd_core.libs" / "libusd_ms-*.so")))
    if not libs:
        fail(f"no usd_core.libs/libusd_ms-*.so beside {site / 'pxr'} (is pxr from usd-core?)")
    version = importlib.metadata.version("usd-core")
    major, minor, *_ = (int(x) for x in re.findall(r"\d+", version))
    namespace = f"pxrInternal_v0_{major}_{minor}__pxrReserved__"
    with open(libs[0], "rb") as f, mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as m:
        if m.find(namespace.encode()) < 0:
            fail(f"{libs[0]} does not hold the namespace {namespace} of usd-core {version}")
    return Path(libs[0]), version, namespace


def cache_dir() -> Path:
    base = os.environ.get("ARTBODY_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "usd-artbody"
    )
    return Path(base) / "pxr-headers"


def headers(namespace: str, version: str) -> Path:
    """An include folder for *namespace*: fetched and patched once, then cached."""
    given = os.environ.get("ARTBODY_PXR_INCLUDE")
    if given:
        return Path(given)
    major, minor, *_ = (int(x) for x in re.findall(r"\d+", version))
    out = cache_dir() / f"{HEADERS_VERSION}-for-{major}.{minor}" / "include"
    if (out / "pxr" / "sdf" / "fileFormat.h").is_file():
        return out
    with tempfile.TemporaryDirectory() as tmp:
        pkgs = [f"pxr-{lib}-dev=={HEADERS_VERSION}" for lib in LIBS]
        cmd = [sys.executable, "-m", "pip", "download", "-q", "--no-deps", "-d", tmp, *pkgs]
        if subprocess.run(cmd, check=False).returncode != 0:
            fail(f"pip could not download the USD headers ({' '.join(pkgs[:1])} ...)")
        staging = Path(tmp) / "include"
        for wheel in Path(tmp).glob("*.whl"):
            with zipfile.ZipFile(wheel) as z:
                for name in z.namelist():
                    parts = name.split("/")
                    if len(parts) > 2 and parts[1] == "include" and not name.endswith("/"):
                        dest = staging.joinpath(*parts[2:])
                        dest.parent.mkdir(parents=True, exist_ok=True)
                        dest.write_bytes(z.read(name))
        old = re.compile(r"pxrInternal_v0_\d+_\d+__pxrReserved__")
        for pxr_h in staging.glob("pxr/*/pxr.h"):
            text = old.sub(namespace, pxr_h.read_text())
            text = re.sub(r"(_MINOR_VERSION) \d+", rf"\g<1> {minor}", text)
            pxr_h.write_text(text)
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp_out = out.parent / f"include.{os.getpid()}"
        staging.rename(tmp_out)
        try:
            tmp_out.rename(out)
        except OSError:  # another build got there first
            pass
    return out


def main() -> None:
    if len(sys.argv) != 2:
        fail("usage: usd_core_info.py OUT.cmake")
    lib, version, namespace = usd_core()
    include = headers(namespace, version)
    py = f"{sys.version_info.major}.{sys.version_info.minor}"
    lines = [
        f'set(ARTBODY_USD_LIB "{lib}")',
        f'set(ARTBODY_USD_VERSION "{version}")',
        f'set(ARTBODY_USD_NAMESPACE "{namespace}")',
        f'set(ARTBODY_PYTHON_VERSION "{py}")',
        f'set(ARTBODY_PXR_INCLUDE "{include}")',
    ]
    Path(sys.argv[1]).write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
