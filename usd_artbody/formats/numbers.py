"""Numbers as the text formats write them: plain ASCII, nothing Python adds.

Python's ``float`` and ``int`` (and numpy's string parser) also take ``1_0`` (as 10),
non-ASCII digits (``"\u0661"`` as 1) and integers of any size; no mesh or motion format allows
them, so the readers parse their numbers through these and refuse the rest in one line.
"""

from __future__ import annotations

MAX_COORDINATE = 1e12
"""The largest magnitude of a BVH offset or channel value: beyond it sums and rotations
overflow (``1e308`` would), and no capture is measured in such units."""

MAX_DEPTH = 200
"""The deepest joint nesting a skeleton file may have (a human chain is ~10 deep; 1,000 would
exhaust Python's recursion in the tree walks)."""

INDEX_LIMIT = 2**31 - 1
"""The largest count or index a reader accepts (USD's arrays hold 32-bit ints)."""


def plain_float(token: str) -> float:
    """*token* as a float when it is a plain ASCII number (``1``, ``-2.5e3``, ``inf``, ``nan``).

    Python's ``float`` also takes ``1_0`` (as 10) and non-ASCII digits (``"\u0661"``); no mesh
    format allows them, so they raise ``ValueError`` like any other bad number.
    """
    if not token.isascii() or "_" in token:
        raise ValueError(f"not a plain number: {token!r}")
    return float(token)


def plain_int(token: str, limit: int = INDEX_LIMIT) -> int:
    """*token* as an int when it is plain ASCII digits (an optional sign) of magnitude at most
    *limit*; else ``ValueError`` (``1_0``, ``\u0661``, ``10**30`` are refused)."""
    digits = token[1:] if token[:1] in "+-" else token
    if not (digits.isascii() and digits.isdigit()):
        raise ValueError("not an integer")
    if len(digits) > 20 or int(digits) > limit:
        raise ValueError(f"out of range (at most {limit})")
    return int(token)
