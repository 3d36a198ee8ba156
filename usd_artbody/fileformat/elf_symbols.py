"""The dynamic symbols of an ELF shared library, read in Python (for the plugin's ABI check).

The check compares the pxr symbols the plugin imports with those usd-core's library exports.
``nm -D`` would do it, but the package runs no programs (a guarantee of docs/reliability.md),
and reading ``.dynsym`` is a few struct unpacks: ELF64 little-endian only, which is every
platform usd-core's Linux wheels ship for.
"""

from __future__ import annotations

import struct
from pathlib import Path

_SHT_DYNSYM = 11
_SHN_UNDEF = 0


def dynamic_symbols(lib: Path) -> tuple[set[str], set[str]] | None:
    """``(undefined, defined)`` names in *lib*'s dynamic symbol table; None when *lib* is not
    a little-endian ELF64 file."""
    data = Path(lib).read_bytes()
    if data[:4] != b"\x7fELF" or data[4] != 2 or data[5] != 1:
        return None
    shoff = struct.unpack_from("<Q", data, 0x28)[0]
    shentsize, shnum = struct.unpack_from("<HH", data, 0x3A)
    sections = [
        struct.unpack_from("<IIQQQQIIQQ", data, shoff + i * shentsize) for i in range(shnum)
    ]
    undefined: set[str] = set()
    defined: set[str] = set()
    for _name, kind, _flags, _addr, offset, size, link, _info, _align, entsize in sections:
        if kind != _SHT_DYNSYM or not entsize:
            continue
        strtab = sections[link]
        str_off = strtab[4]
        for k in range(size // entsize):
            st_name, _st_info, _other, st_shndx, _value, _size = struct.unpack_from(
                "<IBBHQQ", data, offset + k * entsize
            )
            if not st_name:
                continue
            end = data.index(b"\0", str_off + st_name)
            name = data[str_off + st_name : end].decode("ascii", "replace")
            (undefined if st_shndx == _SHN_UNDEF else defined).add(name)
    return undefined, defined
