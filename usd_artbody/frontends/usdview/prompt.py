"""Asking the usdview user for a command's parameters.

:func:`ask` shows one form per command. Where it goes:

1. a function set with :func:`set_prompt` (tests, scripted sessions; it wins when set);
2. else a Qt dialog, when usdview's Qt is there (``from pxr.Usdviewq.qt import QtWidgets``,
   with a ``QApplication`` running): a modal dialog parented to usdview's main window, a line
   edit per value, a check box per flag, a combo box per choice, each named (``objectName``)
   after its field, OK and Cancel;
3. else :class:`~usd_artbody.errors.CommandError` (nothing can ask).

A prompt function is ``fn(title, fields) -> dict | None``: it gets the :class:`Field` s with their
defaults as text and returns ``{field name: value}`` (text as typed in the dialog, or a Python
value: a number, a list, a bool) for the fields it sets; fields it leaves out keep their
default; ``None`` cancels. The answers are turned into the command's words and parsed by the
registry's parser, so a dialog reads exactly like a script line.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from usd_artbody.errors import CommandError


@dataclass(frozen=True)
class Field:
    """One value a command asks for.

    ``kind`` is the registry param kind (``joint``, ``float``, ``floats``, ``limits``,
    ``choice``, ``bool``, ``path``...); ``default`` is the text the form starts with ("" for
    none; for a bool: "1" or "").
    """

    name: str
    label: str
    kind: str
    help: str
    default: str = ""
    choices: tuple[str, ...] = ()
    required: bool = False


PromptFunction = Callable[[str, list[Field]], "dict[str, Any] | None"]

_prompt: PromptFunction | None = None


def set_prompt(fn: PromptFunction | None) -> PromptFunction | None:
    """Use *fn* to ask for parameters (None: back to Qt); returns the previous function."""
    global _prompt
    previous, _prompt = _prompt, fn
    return previous


def qt_widgets():
    """usdview's ``QtWidgets`` module, or None outside a usdview with Qt.

    None too when no ``QApplication`` runs (``pxr.Usdviewq`` imported by a script): Qt aborts
    the whole process when a widget is made without one.
    """
    try:
        from pxr.Usdviewq.qt import QtWidgets
    except ImportError:
        return None
    if QtWidgets.QApplication.instance() is None:
        return None
    return QtWidgets


def ask(title: str, fields: list[Field], parent: Any = None) -> dict[str, Any] | None:
    """Ask for *fields*; the answers by field name, or None when the user cancelled."""
    if not fields:
        return {}
    if _prompt is not None:
        return _prompt(title, list(fields))
    qt = qt_widgets()
    if qt is None:
        raise CommandError(
            "cannot ask for parameters: usdview's Qt (pxr.Usdviewq.qt, with a QApplication) is "
            "not there and no prompt function is set "
            "(usd_artbody.frontends.usdview.prompt.set_prompt)"
        )
    return _qt_dialog(qt, title, fields, parent)


def tell(title: str, message: str, parent: Any = None, error: bool = False) -> None:
    """Show a message box with Qt (only when no prompt function is set and Qt is there)."""
    qt = None if _prompt is not None else qt_widgets()
    if qt is None:
        return
    box = qt.QMessageBox.warning if error else qt.QMessageBox.information
    box(parent, title, message)


def _qt_dialog(qt, title: str, fields: list[Field], parent: Any) -> dict[str, Any] | None:
    dialog = qt.QDialog(parent)
    dialog.setWindowTitle(title)
    form = qt.QFormLayout(dialog)
    readers: dict[str, Callable[[], Any]] = {}
    for f in fields:
        if f.kind == "bool":
            w = qt.QCheckBox(dialog)
            w.setChecked(bool(f.default))
            readers[f.name] = w.isChecked
        elif f.kind == "choice":
            w = qt.QComboBox(dialog)
            items = list(f.choices) if f.required or f.default else ["", *f.choices]
            w.addItems(items)
            if f.default in items:
                w.setCurrentIndex(items.index(f.default))
            readers[f.name] = w.currentText
        else:
            w = qt.QLineEdit(dialog)
            w.setText(f.default)
            w.setPlaceholderText(f.help)
            readers[f.name] = w.text
        w.setObjectName(f.name)
        w.setToolTip(f.help)
        form.addRow(f.label + (" *" if f.required else ""), w)
    buttons = qt.QDialogButtonBox(dialog)
    standard = getattr(qt.QDialogButtonBox, "StandardButton", qt.QDialogButtonBox)  # PySide6/2
    buttons.addButton(standard.Ok)
    buttons.addButton(standard.Cancel)
    buttons.accepted.connect(dialog.accept)
    buttons.rejected.connect(dialog.reject)
    form.addRow(buttons)
    run = getattr(dialog, "exec", None) or dialog.exec_
    if not run():
        return None
    return {name: read() for name, read in readers.items()}
