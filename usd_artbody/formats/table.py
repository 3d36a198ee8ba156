"""The one table of file formats: what each reads and writes, by extension.

Every command's accepted inputs, its ``--help`` text and the docs' format list
(``docs/formats.md``, :func:`markdown`) come from :data:`FORMATS`. A format's module (or
package) under :mod:`usd_artbody.formats` provides ``read_<role>(path, *, allow_outside=False)``
for each role it reads; :func:`load_geometry`, :func:`load_skeleton`, :func:`load_motion` and
:func:`load_weights` pick the format by extension and call it. Adding a format is one
:class:`Format` row and one module.

Roles read: ``geometry`` (a list of FaceSets), ``skeleton`` (a
:class:`~usd_artbody.model.skeleton_spec.SkeletonSpec`; None for a USD stage holding a body,
whose joints are copied as they are), ``motion`` (a :class:`~usd_artbody.formats.bvh.BvhFile`),
``weights`` (a skin with its joint weights). Roles written: ``mesh`` (the posed skin,
:mod:`usd_artbody.formats.mesh_export`), ``motion`` (:func:`usd_artbody.formats.bvh.write_bvh`),
``skeleton`` (UsdSkel, :func:`usd_artbody.stage.usdskel.export_usdskel`), ``stage``.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from usd_artbody.errors import InputError
from usd_artbody.formats import (
    bvh,
    gltf,
    inventor,
    makehuman,
    obj,
    off,
    ply,
    skeleton_json,
    stl,
    usd,
)
from usd_artbody.progress import report

_MODULES = {
    m.__name__.rsplit(".", 1)[1]: m
    for m in (inventor, obj, stl, ply, off, gltf, bvh, usd, skeleton_json, makehuman)
}
"""Each format's module (or package), by :attr:`Format.name`: it defines ``read_<role>``."""

ROLES = ("geometry", "skeleton", "motion", "weights")
"""What a format can give: the roles of :attr:`Format.reads`."""


class FormatError(InputError):
    """A file's extension is no format that gives the role asked for."""


@dataclass(frozen=True)
class Format:
    """One file format.

    Attributes
    ----------
    name
        Short name, also the module under :mod:`usd_artbody.formats` holding its readers (one
        module may serve two rows: MakeHuman's ``.mhskel`` and ``.mhw``).
    extensions
        Lower-case, with the dot; the first is the usual one.
    reads
        Subset of :data:`ROLES`.
    writes
        What the package writes in this format (``mesh``, ``motion``, ``skeleton``, ``stage``).
    states_units
        Whether the file states its up axis and unit (glTF, USD); for the others a command
        takes ``--up-axis`` / ``--meters-per-unit`` and says what it assumed.
    label
        The format's name for people (``"Open Inventor"``).
    """

    name: str
    extensions: tuple[str, ...]
    reads: frozenset[str]
    writes: frozenset[str]
    states_units: bool
    label: str

    def reader(self, role: str) -> Callable[..., Any]:
        """The function reading *role* from a file of this format."""
        if role not in self.reads:
            raise ValueError(f"{self.label} gives no {role}")
        return getattr(_MODULES[self.name], f"read_{role}")

    def describe(self) -> str:
        """``"Open Inventor (.iv, .wrl, .vrml)"``."""
        return f"{self.label} ({', '.join(self.extensions)})"


def _format(
    name: str,
    extensions: tuple[str, ...],
    reads: tuple[str, ...],
    writes: tuple[str, ...],
    states_units: bool,
    label: str,
) -> Format:
    return Format(name, extensions, frozenset(reads), frozenset(writes), states_units, label)


FORMATS: tuple[Format, ...] = (
    _format("inventor", (".iv", ".wrl", ".vrml"), ("geometry", "skeleton"), (), False,
            "Open Inventor / VRML 1.0"),
    _format("obj", (".obj",), ("geometry",), ("mesh",), False, "Wavefront OBJ"),
    _format("stl", (".stl",), ("geometry",), ("mesh",), False, "STL"),
    _format("ply", (".ply",), ("geometry",), ("mesh",), False, "PLY"),
    _format("off", (".off",), ("geometry",), ("mesh",), False, "OFF"),
    _format("gltf", (".gltf", ".glb"), ("geometry", "skeleton", "weights"), ("mesh",), True,
            "glTF 2.0"),
    _format("bvh", (".bvh",), ("skeleton", "motion"), ("motion",), False, "BVH"),
    _format("usd", (".usd", ".usda", ".usdc", ".usdz"), ("geometry", "skeleton"),
            ("stage", "skeleton"), True, "USD"),
    _format("skeleton_json", (".json",), ("skeleton",), (), True, "artbody skeleton JSON"),
    _format("makehuman", (".mhskel",), ("skeleton",), (), True,
            "MakeHuman skeleton"),
    _format("makehuman", (".mhw",), ("weights",), (), True,
            "MakeHuman weights"),
)  # fmt: skip
"""Every format, in the order the docs and ``--help`` list them."""


def named(name: str) -> Format:
    """The format called *name* (``"usd"``)."""
    return next(f for f in FORMATS if f.name == name)


USD_EXTENSIONS = named("usd").extensions
"""The extensions of USD files (the one definition; commands that treat USD inputs apart
use it)."""


def formats(role: str | None = None, *, writes: str | None = None) -> list[Format]:
    """The formats that read *role* (or write *writes*; all when both are None)."""
    return [
        f
        for f in FORMATS
        if (role is None or role in f.reads) and (writes is None or writes in f.writes)
    ]


def extensions(role: str | None = None, *, writes: str | None = None) -> tuple[str, ...]:
    """Every extension read for *role* (or written for *writes*), in table order."""
    return tuple(e for f in formats(role, writes=writes) for e in f.extensions)


def describe(role: str | None = None, *, writes: str | None = None) -> str:
    """The formats of *role* for ``--help`` text: ``"Open Inventor / VRML 1.0 (.iv, .wrl,
    .vrml), Wavefront OBJ (.obj), ..."``."""
    return ", ".join(f.describe() for f in formats(role, writes=writes))


def by_extension(extension: str) -> Format | None:
    """The format of *extension* (``".obj"``, case ignored), or None."""
    ext = extension.lower()
    return next((f for f in FORMATS if ext in f.extensions), None)


def for_path(path: str | os.PathLike[str], role: str) -> Format:
    """The format reading *role* from *path*, chosen by its extension.

    Raises
    ------
    FormatError
        One line naming the file and listing what is accepted for *role*.
    """
    if role not in ROLES:
        raise ValueError(f"role must be one of {', '.join(ROLES)}, not {role!r}")
    source = os.fspath(path)
    ext = Path(source).suffix.lower()
    fmt = by_extension(ext)
    if fmt is None:
        raise FormatError(
            f"unknown {role} format {ext or '(no extension)'}; accepted: {describe(role)}", source
        )
    if role not in fmt.reads:
        raise FormatError(f"{fmt.label} gives no {role}; accepted: {describe(role)}", source)
    return fmt


def load(path: str | os.PathLike[str], role: str, **opts: Any) -> Any:
    """Read *role* from *path* with its format's reader (*opts*: ``allow_outside``)."""
    fmt = for_path(path, role)
    source = os.fspath(path)
    if not Path(source).exists():
        raise InputError("no such file", source)
    return fmt.reader(role)(source, **opts)


def load_geometry(path: str | os.PathLike[str], **opts: Any) -> list:
    """The FaceSets of a geometry file of any format that gives geometry."""
    facesets = load(path, "geometry", **opts)
    tris = sum(fs.triangle_count() for fs in facesets)
    report(f"read {len(facesets)} facesets ({tris:,} triangles) from {Path(path).name}")
    return facesets


def load_skeleton(path: str | os.PathLike[str], **opts: Any) -> Any:
    """The SkeletonSpec of a skeleton file (None for a USD stage holding a body)."""
    return load(path, "skeleton", **opts)


def load_motion(path: str | os.PathLike[str], **opts: Any) -> Any:
    """The motion of a motion file (a :class:`~usd_artbody.formats.bvh.BvhFile`)."""
    return load(path, "motion", **opts)


def load_weights(path: str | os.PathLike[str], **opts: Any) -> Any:
    """The skin, with its joint weights, of a file that gives weights."""
    return load(path, "weights", **opts)


def markdown() -> str:
    """The format list of ``docs/formats.md``, generated from :data:`FORMATS`."""
    rows = [
        "| Format | Extensions | Reads | Writes | States up axis and unit |",
        "|---|---|---|---|---|",
    ]
    for f in FORMATS:
        reads = ", ".join(r for r in ROLES if r in f.reads) or "-"
        writes = ", ".join(sorted(f.writes)) or "-"
        exts = " ".join(f"`{e}`" for e in f.extensions)
        units = "yes" if f.states_units else "no (`--up-axis`, `--meters-per-unit`)"
        rows.append(f"| {f.label} | {exts} | {reads} | {writes} | {units} |")
    return "\n".join(rows) + "\n"


BEGIN = "<!-- BEGIN formats table: generated by usd_artbody.formats.table.markdown() -->"
END = "<!-- END formats table -->"


def with_table(text: str) -> str:
    """*text* (a docs page) with the part between :data:`BEGIN` and :data:`END` regenerated."""
    head, sep, rest = text.partition(BEGIN)
    _, sep2, tail = rest.partition(END)
    if not sep or not sep2:
        raise ValueError("the page has no formats table markers")
    return f"{head}{BEGIN}\n{markdown()}{END}{tail}"


def write_docs(path: str | os.PathLike[str]) -> None:
    """Regenerate the format list of the docs page *path* in place."""
    p = Path(path)
    p.write_text(with_table(p.read_text(encoding="utf-8")), encoding="utf-8")
