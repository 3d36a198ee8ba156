"""usdview's ArtBody menu: the plugin container usdview loads through ``plugInfo.json``.

Supported: usdview of OpenUSD 25.05 to 25.x (its plugin API is the 24.x-25.x one; the package
needs ``pxr`` 25.05+), Python 3.10+, PySide6 or PySide2. Set up (``artbody usdview-plugin-path``
prints the folders; append them, keeping the plugins already there)::

    eval "$(artbody usdview-plugin-path --env)"   # appends to PXR_PLUGINPATH_NAME, PYTHONPATH
    usdview human.usda

usdview finds ``plugInfo.json`` here, imports this module (``usd_artbody`` and its dependencies,
numpy, trimesh, scipy and robust-laplacian, must be importable by usdview's Python, and
usd-core's ``pxr`` must not come before usdview's: ``artbody usdview-plugin-path --pythonpath``
prints a folder holding the package and no ``pxr``, to append to ``PYTHONPATH`` when usdview
runs another Python; docs/dcc.md says more), instantiates :class:`ArtBodyPluginContainer`,
calls ``registerPlugins`` (one command plugin per registry command, plus Undo, Redo, Save,
Save As and the exports) and ``configureView`` (the **ArtBody** menu with the submenus Joints,
Pose, Animation, Binding, Export, then Undo, Redo, Save, Save As).

**Edit target.** usdview edits its session layer; ArtBody commands edit the stage's **root
layer** (the asset itself), switching the edit target only while a command runs, so usdview's
own session-layer edits (visibility, activation) stay out of the asset. Edits are in memory
until **ArtBody ▸ Save**, which writes the root layer to its file atomically (temporary file,
then rename) with the undo journal beside it (``FILE.artbody-journal/``): ``artbody undo FILE``
then undoes usdview's edits, and usdview picks up the journal the CLI left. usdview's own "Save
Overrides As" still writes only the session layer. After File ▸ Reload, start a new usdview
session before undoing: the plugin's journal does not follow a reload.

What each command does is :mod:`.actions`; how it asks for parameters is :mod:`.prompt`.

This module only works inside usdview: importing it elsewhere raises ImportError.
"""

from __future__ import annotations

try:
    from pxr import Tf
    from pxr.Usdviewq.plugin import PluginContainer
except ImportError as _exc:
    raise ImportError(
        "usd_artbody.frontends.usdview is the ArtBody plugin for usdview and imports only "
        f"inside usdview (it needs pxr.Usdviewq: {_exc}); usd-core ships no usdview. Outside "
        "usdview use the artbody CLI ('artbody shell', 'artbody run') or usd_artbody.commands."
    ) from None

from usd_artbody.frontends.usdview.actions import ArtBodyPlugin


class ArtBodyPluginContainer(PluginContainer):
    """The container usdview instantiates: one :class:`~.actions.ArtBodyPlugin` per usdview."""

    def __init__(self) -> None:
        super().__init__()
        self.plugin = ArtBodyPlugin()

    def registerPlugins(self, plugRegistry, usdviewApi) -> None:
        """Register one command plugin per command (names ``ArtBody.<command>``)."""
        self.plugin.register(plugRegistry)

    def configureView(self, plugRegistry, plugUIBuilder) -> None:
        """Build the ArtBody menu."""
        self.plugin.build_menu(plugUIBuilder)


Tf.Type.Define(ArtBodyPluginContainer)

__all__ = ["ArtBodyPluginContainer"]
