"""Error types raised on purpose by usd_artbody.

Every error a user can provoke with bad input or a bad request is an :class:`ArtBodyError`;
front ends print its message as one line and exit non-zero. Anything else escaping is a bug.
"""

from __future__ import annotations


class ArtBodyError(Exception):
    """Base of every error the package raises on purpose."""


class InputError(ArtBodyError):
    """A file could not be read: names the file, the location in it and the node or prim.

    Parameters
    ----------
    message
        What is wrong, in words.
    path
        The file (or layer identifier) being read.
    location
        Where in the file, e.g. ``"line 3:14"`` or ``"byte 1234"``; None when unknown.
    node
        The node path, prim path or record being read; None when not applicable.
    """

    def __init__(
        self,
        message: str,
        path: str | None = None,
        location: str | None = None,
        node: str | None = None,
    ) -> None:
        self.message = message
        self.path = path
        self.location = location
        self.node = node
        super().__init__(self._format())

    def _format(self) -> str:
        where = ":".join(str(p) for p in (self.path, self.location) if p)
        parts = [p for p in (where, self.node) if p]
        return ": ".join([*parts, self.message])


class StageError(ArtBodyError):
    """The stage does not hold what a command needs (no body, malformed joint...)."""


class JointNotFound(ArtBodyError):
    """A joint reference (name, prim path or ``#id``) matches no joint, or several."""


class CommandError(ArtBodyError):
    """A command was asked for something it refuses (a cycle, min > max, a bad type...)."""


class LimitError(CommandError):
    """A pose value lies outside its joint's limits and the caller asked to be told."""
