"""Stand-in for ``pxr.Usdviewq`` (usdview's Python package) in tests: only the plugin host.

usd-core ships no usdview; :mod:`tests.usdview_standin` puts this folder on ``pxr.__path__``
so that ``import pxr.Usdviewq.plugin`` finds the stand-in. ``pxr.Usdviewq.qt`` is usdview's
Qt binding module (PySide6 here; an ImportError without it); the plugin host's menus are plain
objects standing for Qt's.
"""
