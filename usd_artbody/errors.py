"""Error types raised on purpose by usd_artbody: one type per layer.

Every error a user can provoke with bad input or a bad request is an :class:`ArtBodyError`;
front ends print its message as one line and exit non-zero. Anything else escaping is a bug.

Layers point down, and each raises its own type::

    ArtBodyError
    ├── InputError      formats/: a file could not be read (names file, location, node)
    ├── ModelError      model/, kinematics/, animation/, binding maths: a bad request
    │   ├── JointNotFound   a joint reference matches no joint, or several
    │   └── LimitError      a pose value outside its joint's limits (asked to be told)
    ├── StageError      stage/, the USD boundary: the stage lacks what is needed
    └── CommandError    commands/ and front ends: a command refuses its parameters

A command lets a :class:`ModelError` through unchanged (it is an :class:`ArtBodyError`, so
every front end prints it as one line, and ``JointNotFound``/``LimitError`` keep their types
for scripts); where a command must add its own name to the model's message it raises a
:class:`CommandError` *from* the model error. :class:`CommandError` is not a
:class:`ModelError`: a command's refusal (two options that exclude each other, say) is not a
statement about the body.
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


class ModelError(ArtBodyError):
    """The model refuses a request: an unknown joint type, min > max, a cycle, a name clash,
    an IK target it cannot use... Raised by the body, joint types, kinematics, animation and
    the binding maths; never by USD I/O or argument parsing."""


class JointNotFound(ModelError):
    """A joint reference (name, prim path or ``#id``) matches no joint, or several."""


class LimitError(ModelError):
    """A pose value lies outside its joint's limits and the caller asked to be told."""


class StageError(ArtBodyError):
    """The stage does not hold what a command needs (no body, malformed joint...)."""


class CommandError(ArtBodyError):
    """A command was asked for something it refuses (conflicting options, a missing
    parameter, an unknown command...)."""
