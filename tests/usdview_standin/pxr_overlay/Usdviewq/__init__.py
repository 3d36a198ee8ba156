"""Stand-in for ``pxr.Usdviewq`` (usdview's Python package) in tests: only the plugin host.

usd-core ships no usdview; :mod:`tests.usdview_standin` puts this folder on ``pxr.__path__``
so that ``import pxr.Usdviewq.plugin`` finds the stand-in. There is no ``pxr.Usdviewq.qt``:
plugins see a usdview without Qt.
"""
