"""A stand-in for usdview's plugin host, for tests (usd-core has no ``pxr.Usdviewq``).

:func:`install` puts ``pxr_overlay/`` on ``pxr.__path__`` so ``pxr.Usdviewq``,
``pxr.Usdviewq.plugin`` (the plugin contract) and ``pxr.Usdviewq.usdviewApi`` import as in
usdview, and registers plugin folders with ``Plug.Registry().RegisterPlugins``;
``pxr.Usdviewq.qt`` is usdview's Qt module (PySide6, when installed).
:class:`UsdviewHost` opens a stage the way usdview does (edit target: the session layer) and
loads the plugins the way usdview does (``loadPlugins``). Menus are walked by title. The
selection and the current frame behave as usdview's (``pxr_overlay/Usdviewq/usdviewApi.py``):
the focus prim is the first selected, the selection is never empty, the frame is never
``Usd.TimeCode.Default()``.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

OVERLAY = Path(__file__).resolve().parent / "pxr_overlay"


def host() -> type[UsdviewHost]:
    """Install the stand-in with the ArtBody plugin registered from the folders
    ``artbody usdview-plugin-path`` prints; returns :class:`UsdviewHost`.

    Installed for the rest of the test process (Tf types cannot be undefined).
    """
    from tests.helpers import run_cli

    r = run_cli("usdview-plugin-path")
    assert r.code == 0, r
    install(r.out.strip().split(os.pathsep))
    return UsdviewHost


def install(plugin_paths: list[str | os.PathLike[str]] = ()) -> None:
    """Make ``pxr.Usdviewq`` importable and register *plugin_paths* (idempotent)."""
    import pxr
    from pxr import Plug

    if str(OVERLAY) not in list(pxr.__path__):
        pxr.__path__.append(str(OVERLAY))
    import pxr.Usdviewq.plugin  # defines the container Tf type

    if plugin_paths:
        Plug.Registry().RegisterPlugins([str(p) for p in plugin_paths])


class UsdviewHost:
    """usdview with a stage open and its plugins loaded.

    The menus are stand-ins (plain objects); *qMainWindow*, a real Qt main window, is what
    ``usdviewApi.qMainWindow`` gives plugins (their dialogs' parent), else the stand-in window.
    """

    def __init__(self, stage_path: str | os.PathLike[str], qMainWindow: Any = None) -> None:
        from pxr import Usd
        from pxr.Usdviewq.plugin import MainWindow, loadPlugins
        from pxr.Usdviewq.usdviewApi import DataModel, UsdviewApi

        self.stage = Usd.Stage.Open(str(stage_path))
        self.stage.SetEditTarget(self.stage.GetSessionLayer())  # as usdview does
        self.dataModel = DataModel(self.stage)
        self.mainWindow = MainWindow()
        window = self.mainWindow if qMainWindow is None else qMainWindow
        self.api = UsdviewApi(self.dataModel, window)
        self.registry = loadPlugins(self.api, self.mainWindow)

    # -- menus ----------------------------------------------------------------------------------
    def menu(self, *titles: str):
        """The (stand-in Qt) menu at *titles* from the menu bar."""
        menu = self.mainWindow.menuBar()
        for title in titles:
            found = [m for kind, m in menu.entries if kind == "menu" and m.title() == title]
            if not found:
                raise KeyError(f"no menu {' > '.join(titles)}")
            menu = found[0]
        return menu

    def items(self, *titles: str) -> list[str]:
        """Texts of a menu's entries ('---' for separators, 'NAME >' for submenus)."""
        out = []
        for kind, e in self.menu(*titles).entries:
            if kind == "separator":
                out.append("---")
            else:
                out.append(e.title() + " >" if kind == "menu" else e.text())
        return out

    def trigger(self, *path: str) -> None:
        """Click the menu item at *path* (menus..., item text)."""
        *titles, text = path
        for kind, e in self.menu(*titles).entries:
            if kind == "action" and e.text() == text:
                e.trigger()
                return
        raise KeyError(f"no item {' > '.join(path)}")

    def actions(self, *titles: str) -> list[tuple[tuple[str, ...], Any]]:
        """Every action below a menu, with its path."""
        out = []
        for kind, e in self.menu(*titles).entries:
            if kind == "action":
                out.append(((*titles, e.text()), e))
            elif kind == "menu":
                out += self.actions(*titles, e.title())
        return out

    # -- selection and time ---------------------------------------------------------------------
    def select(self, *paths: str) -> None:
        """Select prims as a click on the first then ctrl-clicks on the others do: in order, the
        first is the focus prim (``usdviewApi.prim``). No paths: usdview's empty selection,
        the pseudo-root ``/``."""
        sel = self.dataModel.selection
        with sel.batchPrimChanges:
            sel.clearPrims()
            for p in paths:
                prim = self.stage.GetPrimAtPath(p)
                assert prim, p
                sel.addPrim(prim)

    def set_frame(self, frame: float) -> None:
        """Move usdview's frame slider to *frame*: only a stage that had a time range when it
        was opened has frames to move to (usdview disables the slider on a static stage, whose
        frame stays ``Usd.TimeCode(0.0)``)."""
        from pxr import Usd

        time_range = self.dataModel.timeRange
        assert time_range is not None, "usdview has no frames to move to on a static stage"
        first, last = time_range
        assert first <= frame <= last, (frame, time_range)
        self.dataModel.currentFrame = Usd.TimeCode(frame)
