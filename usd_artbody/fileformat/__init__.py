"""USD file format plugin support: what a ``robotcop.iv`` layer holds when USD opens it.

The compiled part is the separate distribution ``usd-artbody-fileformat`` (``fileformat/`` in
this repository): a thin ``SdfFileFormat`` per extension that calls
:func:`usd_artbody.fileformat.layer_content.read_for_plugin`. This package builds the content
with the registry commands (the same code path as ``artbody import`` / ``new`` / ``bind``),
caches it, and reports on the plugin's registration (:mod:`.check`).
"""

from __future__ import annotations

from usd_artbody.fileformat.arguments import ARGUMENTS, EXTENSIONS, LayerArgs, parse_args
from usd_artbody.fileformat.layer_content import build_layer, content_for

__all__ = ["ARGUMENTS", "EXTENSIONS", "LayerArgs", "build_layer", "content_for", "parse_args"]
