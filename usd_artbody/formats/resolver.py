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

    def refusal(self, what: str, name: str, target: str | os.PathLike[str]) -> str:
        """The one line that refuses *what* (``"buffer URI"``) naming *name* at *target*."""
        real = os.path.realpath(os.fspath(target))
        return (
            f"{what} {name!r} leads outside {self.folder} (to {real}); "
            "refused unless outside files are allowed (--allow-outside)"
        )

    def resolve(self, name: str, anchor: str | os.PathLike[str], what: str = "asset") -> Path:
        """The real path of *name* relative to the folder *anchor*, checked.

        Raises
        ------
        OutsideFolder
            When the path leads outside the folder and outside files are not allowed.
        """
        target = Path(os.path.realpath(Path(anchor) / name))
        if not self.allows(target):
            raise OutsideFolder(self.refusal(what, name, target))
        return target
