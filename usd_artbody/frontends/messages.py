"""Messages as a user of a front end reads them: options named by their flags.

Library code may say ``allow_outside=True`` (what a Python caller passes); someone at the
command line, in a script or the shell typed ``--allow-outside``. :func:`user_text` rewrites
such keyword spellings of registry params into their flags, once, at the front end.
"""

from __future__ import annotations

import re
from functools import cache

from usd_artbody.commands import registry

_KEYWORD = re.compile(r"\b([a-z][a-z0-9_]*)=(True|False)\b")


@cache
def _flags() -> dict[str, str]:
    flags: dict[str, str] = {"allow_outside": "--allow-outside"}
    for cmd in registry.all_commands():
        for p in cmd.params:
            if not p.positional:
                flags.setdefault(p.name, p.flag)
    return flags


def user_text(message: str) -> str:
    """*message* with ``name=True`` of a known param as its flag (``--allow-outside``) and
    ``name=False`` as "without --flag"."""
    flags = _flags()

    def flag(m: re.Match[str]) -> str:
        name, value = m.group(1), m.group(2)
        if name not in flags:
            return m.group(0)
        return flags[name] if value == "True" else f"without {flags[name]}"

    return _KEYWORD.sub(flag, message)
