"""The one policy for assets an input file names: they stay inside the input's folder.

A glTF buffer or image URI, an Inventor ``File`` / ``Texture2`` name and a USD sublayer,
reference, payload or clip may name any path; read as given, a downloaded model could make the
tool read ``~/.ssh`` or ``/dev/zero``. So a referenced asset must lie inside the real folder of
the input file (the folder the user pointed at), compared as real paths: a symlink inside the
folder that leads outside it is outside. ``allow_outside=True`` (the CLI's
``--allow-outside``) lifts the rule. The readers raise their own error type with the place in
the file; the wording of the refusal is :meth:`AssetFolder.refusal`'s.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path


class OutsideFolder(ValueError):
    """A referenced asset leads outside the input's folder; ``str()`` is the reason."""


def real_folder(path: str | os.PathLike[str]) -> Path:
    """The real folder holding the file *path* (symlinks resolved)."""
    return Path(os.path.realpath(os.fspath(path))).parent


@dataclass(frozen=True)
class AssetFolder:
    """Where the assets of one input may come from.

    Attributes
    ----------
    folder
        The real folder of the input file.
    allow_outside
        Let assets come from anywhere.
    """

    folder: Path
    allow_outside: bool = False

    @classmethod
    def of(cls, source: str | os.PathLike[str], allow_outside: bool = False) -> AssetFolder:
        """The policy for the input file *source* (its real folder)."""
        return cls(real_folder(source), allow_outside)

    def inside(self, target: str | os.PathLike[str]) -> bool:
        """Whether *target*, as a real path, lies inside the folder."""
        return Path(os.path.realpath(os.fspath(target))).is_relative_to(self.folder)

    def allows(self, target: str | os.PathLike[str]) -> bool:
        """Whether the policy lets *target* be read."""
        return self.allow_outside or self.inside(target)

    def refusal(self, subject: str, target: str | os.PathLike[str], via: str = "") -> str:
        """The one line refusing *subject* (``"buffer URI '../a.bin'"``, ``"sublayer @x@"``)
        that leads to *target*; *via* adds where it was found (``", in a layer of ..."``)."""
        real = os.path.realpath(os.fspath(target))
        return (
            f"{subject} leads outside {self.folder} (to {real}){via}; refused without "
            "--allow-outside (allow_outside=True)"
        )

    def resolve(self, name: str, anchor: str | os.PathLike[str], subject: str) -> Path:
        """The real path of *name* relative to the folder *anchor*, checked.

        Raises
        ------
        OutsideFolder
            When the path leads outside the folder and outside files are not allowed; its
            text is :meth:`refusal` of *subject*.
        """
        target = Path(os.path.realpath(Path(anchor) / name))
        if not self.allows(target):
            raise OutsideFolder(self.refusal(subject, target))
        return target
