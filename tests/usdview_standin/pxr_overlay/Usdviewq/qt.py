"""Stand-in for usdview's ``pxr/usdImaging/usdviewq/qt.py``: the Qt binding usdview uses.

usdview's module finds out which binding its uic-generated UI modules were built with
(``GetPySideModule``: ``'PySide'``, ``'PySide2'`` or ``'PySide6'``), imports ``QtCore``,
``QtGui``, ``QtWidgets`` and ``QtOpenGL`` from it, evens out the differences between bindings
(``QtActionWidgets``: where ``QAction`` lives, ``QtGui`` in Qt 6; ``QGLWidget`` and
``QGLFormat``: ``QOpenGLWidget`` and ``QSurfaceFormat`` in Qt 6, with the few methods usdview
calls on them added) and raises ImportError for any other binding. Plugins import from here
(``from pxr.Usdviewq.qt import QtWidgets``), never from a binding directly.

The stand-in has no generated UI modules, so it takes PySide6 when it is installed; without
it there is no binding, and importing this module raises ImportError as usdview's does for a
binding it does not know. Only the PySide6 branch is followed (usdview 24+ is built with it).
"""

from __future__ import annotations

import importlib.util


def GetPySideModule() -> str | None:
    """The name of the PySide module usdview uses (here: PySide6 when installed, else None)."""
    return "PySide6" if importlib.util.find_spec("PySide6") is not None else None


PySideModule = GetPySideModule()

if PySideModule == "PySide6":
    from PySide6 import QtCore, QtGui, QtOpenGL, QtWidgets
    from PySide6 import QtGui as QtActionWidgets
    from PySide6.QtGui import QSurfaceFormat as QGLFormat
    from PySide6.QtOpenGLWidgets import QOpenGLWidget as QGLWidget

    # The QGLWidget API usdview's viewport uses, on Qt 6's QOpenGLWidget.
    QGLWidget.isContextInitialised = lambda self: True
    QGLWidget.updateGL = QGLWidget.update

    def _bind_texture(self, qimage):
        texture = QtOpenGL.QOpenGLTexture(qimage)
        texture.bind()
        return texture

    def _release_texture(self, texture):
        texture.release()
        texture.destroy()

    def _init_gl_widget(self, glFormat, parent):
        QGLWidget.__init__(self)
        self.setFormat(glFormat)

    QGLWidget.BindTexture = _bind_texture
    QGLWidget.ReleaseTexture = _release_texture
    QGLWidget.InitQGLWidget = _init_gl_widget
    if not hasattr(QGLFormat, "setSampleBuffers"):
        QGLFormat.setSampleBuffers = lambda self, _: None
else:
    raise ImportError(f'Unrecognized PySide module "{PySideModule}"')

__all__ = [
    "PySideModule",
    "QGLFormat",
    "QGLWidget",
    "QtActionWidgets",
    "QtCore",
    "QtGui",
    "QtOpenGL",
    "QtWidgets",
]
