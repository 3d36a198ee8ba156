"""usd-artbody's USD file format plugin: the compiled shim, its plugInfo.json and build record.

Installed, ``usd_artbody_fileformat.pth`` runs :mod:`._register` at interpreter start, which
adds this folder to ``PXR_PLUGINPATH_NAME`` before USD is first used (``RegisterPlugins``
after that is silently ignored), when the build matches the installed usd-core and Python.
"""

from __future__ import annotations

from usd_artbody_fileformat._register import PLUGIN_DIR, build_info, mismatch

__all__ = ["PLUGIN_DIR", "build_info", "mismatch"]
