"""The one way names are made unique and made into USD identifiers, keeping the source's case.

Every reader (Inventor, OBJ, STL, PLY, OFF, glTF, USD), the skeleton importers, the stage
writers and the mesh exporters name their pieces through :func:`unique_names`; prim names come
from :func:`identifier`. Neither changes the spelling of a name that is already valid:
``RiggedFigure`` stays ``RiggedFigure``.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterable
from pathlib import Path

from pxr import Tf

_ENDS = re.compile(r"^[^\w]+|[^\w]+$")
_INNER = re.compile(r"[^\w]+")


def identifier(name: str, default: str = "unnamed") -> str:
    """A valid USD identifier for *name*, its case kept: runs of other characters become one
    ``_`` and are dropped at the ends (``"Arm (upper)"`` -> ``Arm_upper``), a leading digit
    gets a ``_`` (``"2nd"`` -> ``_2nd``); *default* when nothing is left."""
    core = _INNER.sub("_", _ENDS.sub("", name))
    if not core:
        return default
    return Tf.MakeValidIdentifier(f"_{core}" if core[0].isdigit() else core)


def body_name(path: str | os.PathLike[str], default: str = "Body") -> str:
    """The body prim name a file gets, spelt as in the source: a USD file's default prim
    (``mannequin.usda`` holding ``/Mannequin`` -> ``Mannequin``), else the file's stem as an
    identifier (``RiggedFigure.glb`` -> ``RiggedFigure``, ``robotcop.iv`` -> ``robotcop``)."""
    from usd_artbody.formats.table import USD_EXTENSIONS

    if Path(path).suffix.lower() in USD_EXTENSIONS:
        from pxr import Sdf

        layer = Sdf.Layer.FindOrOpen(os.fspath(path))
        if layer is not None and layer.defaultPrim:
            return identifier(layer.defaultPrim, default)
    return identifier(Path(path).stem, default)


def prim_names(names: Iterable[str], taken: Iterable[str] = (), default: str = "mesh") -> list[str]:
    """Unique USD identifiers for *names* (:func:`identifier`, then :func:`unique_names`),
    none of them in *taken*; an empty name becomes *default*."""
    return unique_names([identifier(n, default) for n in names], taken)


def unique_names(names: Iterable[str], taken: Iterable[str] = ()) -> list[str]:
    """Make *names* unique with ``_1``, ``_2``... suffixes.

    The first occurrence of a name keeps it (unless it is in *taken*); a later one gets the
    smallest suffix that is neither in *taken*, nor given already, nor one of *names* itself
    (so ``["a", "a", "a_1"]`` gives ``["a", "a_2", "a_1"]``).

    Parameters
    ----------
    names
        Names in order.
    taken
        Names already in use (e.g. sibling prims), never given out.

    Returns
    -------
    list of str
        Same length and order.
    """
    raw = list(names)
    reserved = set(taken)
    wanted = set(raw)
    used: set[str] = set()
    next_suffix: dict[str, int] = {}
    result = []
    for name in raw:
        if name not in used and name not in reserved:
            used.add(name)
            result.append(name)
            continue
        k = next_suffix.get(name, 1)
        while (candidate := f"{name}_{k}") in wanted or candidate in used or candidate in reserved:
            k += 1
        next_suffix[name] = k + 1
        used.add(candidate)
        result.append(candidate)
    return result
