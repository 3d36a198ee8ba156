"""Wavefront OBJ files to FaceSets, in the file's own order (the rules all plain mesh
readers share: :mod:`usd_artbody.formats.mesh_file`).

**OBJ** (:func:`load_obj`): one FaceSet per group, a group being the pair (last ``o`` name,
last ``g`` name); ``o`` resets the group, ``g`` without a name is ``default``, a ``g`` with
several names is one group named by them all; the same group appearing again later adds its
faces to the same FaceSet, in file order. Names: the ``g`` name, else the ``o`` name, else the
file's stem; ``node_path`` is ``o NAME/g NAME`` (either part left out when absent, ``g
default`` when both are), ``group_path`` the ``o`` name of a group. Points: the file's
vertices used by the group's faces, in file order (for a single-group file, usually all of
them). Polygons are kept as polygons; negative (relative) indices are resolved; ``v x y z
r g b`` vertex colours give per-vertex ``colors``; ``Kd`` of the ``usemtl`` material (from the
``mtllib`` files beside the OBJ) gives ``color``, or per-face ``colors`` when the group's
faces differ (faces without a ``Kd`` then take MTL's grey 0.8); normals (``f v//vn``) are
kept, face-varying, when every face of the group has them. ``l``, ``p``, free-form and
unknown statements are skipped with a :class:`MeshWarning`; texture coordinates are not
read; ``v x y z w`` ignores ``w``.
"""

from __future__ import annotations

import os
import warnings
from array import array
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from usd_artbody.formats.mesh_file import (
    MeshFileError,
    MeshWarning,
    decode_text,
    read_mesh_file,
    stem_name,
    text_lines,
    uniform_or_constant,
)
from usd_artbody.formats.names import unique_names
from usd_artbody.formats.numbers import plain_float, plain_int
from usd_artbody.formats.opener import read_input
from usd_artbody.formats.resolver import AssetFolder, OutsideFolder
from usd_artbody.model.faceset import FaceSet, face_corners

_MTL_DEFAULT_KD = (0.8, 0.8, 0.8)
_NO_COLOR = (0.0, 0.0, 0.0)


_OBJ_SKIPPED = frozenset({"l", "p", "curv", "curv2", "surf", "cstype", "deg", "bmat", "step"})
_OBJ_IGNORED = frozenset(
    {
        "vt", "vp", "s", "mg", "maplib", "usemap", "lod", "bevel", "c_interp", "d_interp",
        "shadow_obj", "trace_obj", "parm", "trim", "hole", "scrv", "sp", "end", "con", "call",
        "csh",
    }
)  # fmt: skip


def _doubles() -> array[float]:
    return array("d")


def _ints() -> array[int]:
    return array("q")


@dataclass
class _ObjData:
    """What the parse collects, in flat typed arrays (8 bytes a number, not a Python object
    each: a list of lists of floats per vertex took ~30 bytes of memory per byte of OBJ)."""

    vertices: array[float] = field(default_factory=_doubles)  # x y z, flat
    vertex_colors: array[float] = field(default_factory=_doubles)  # r g b, flat (0 if none)
    vertex_has_color: bytearray = field(default_factory=bytearray)
    vertex_lines: array[int] = field(default_factory=_ints)
    normals: array[float] = field(default_factory=_doubles)  # flat
    corner_v: array[int] = field(default_factory=_ints)
    corner_vn: array[int] = field(default_factory=_ints)
    face_counts: array[int] = field(default_factory=_ints)
    face_lines: array[int] = field(default_factory=_ints)
    face_group: array[int] = field(default_factory=_ints)
    face_material: array[int] = field(default_factory=_ints)
    groups: dict[tuple[str | None, str | None], int] = field(default_factory=dict)
    materials: dict[str, int] = field(default_factory=dict)
    mtllibs: list[tuple[str, int]] = field(default_factory=list)
    skipped: dict[str, int] = field(default_factory=dict)
    unknown: dict[str, int] = field(default_factory=dict)


def load_obj(path: str | os.PathLike[str], allow_outside: bool = False) -> list[FaceSet]:
    """Read a Wavefront OBJ file: one FaceSet per group, polygons and order kept.

    Parameters
    ----------
    path
        The ``.obj`` file; ``mtllib`` files are looked up beside it.

    Returns
    -------
    list of FaceSet
        In order of each group's first face, with unique names.

    Raises
    ------
    MeshFileError
        Naming the file and ``line N`` for a malformed statement or a bad index.

    Warns
    -----
    MeshWarning
        For skipped statements (lines, points, free-form geometry) and missing materials.
    """
    data, source = read_mesh_file(path)
    text = decode_text(data, source, "OBJ")
    del data  # the text is all the parse needs
    obj = _parse_obj(text, source)
    del text
    if not obj.face_counts:
        raise MeshFileError("no faces", source)
    materials = _load_mtllibs(obj, source, AssetFolder.of(source, allow_outside))
    facesets = _obj_facesets(obj, materials, source)
    for key, line in sorted(obj.skipped.items(), key=lambda kv: kv[1]):
        warnings.warn(
            f"{source}:line {line}: skipped {key!r} statements (no faces)",
            MeshWarning,
            stacklevel=2,
        )
    if obj.unknown:
        first = sorted(obj.unknown.items(), key=lambda kv: kv[1])
        listed = ", ".join(f"{k!r} (line {line})" for k, line in first[:5])
        warnings.warn(f"{source}: ignored unknown statements {listed}", MeshWarning, stacklevel=2)
    return facesets


def _obj_lines(text: str) -> Iterator[tuple[int, list[str]]]:
    """(line number, tokens) of each non-empty statement; continuations and comments done."""
    lines = text_lines(text)
    number = 0
    for line in lines:
        number += 1
        first = number
        while line.endswith("\\"):
            more = next(lines, None)
            if more is None:
                break
            number += 1
            line = line[:-1] + " " + more
        hash_at = line.find("#")
        if hash_at >= 0:
            line = line[:hash_at]
        tokens = line.split()
        if tokens:
            yield first, tokens


def _parse_obj(text: str, source: str) -> _ObjData:
    obj = _ObjData()
    obj_name: str | None = None
    group: str | None = None
    material = -1
    group_id = -1

    def fail(message: str, line: int, in_group: bool = True) -> MeshFileError:
        node = _obj_path(obj_name, group) if in_group else None
        return MeshFileError(message, source, f"line {line}", node)

    def numbers(tokens: list[str], line: int) -> list[float]:
        try:
            return [plain_float(t) for t in tokens[1:]]
        except ValueError:
            statement = " ".join(tokens)
            raise fail(f"bad number in {statement!r}", line, in_group=False) from None

    for line, tokens in _obj_lines(text):
        key = tokens[0]
        if key == "v":
            values = numbers(tokens, line)
            if len(values) not in (3, 4, 6):
                raise fail(f"'v' needs 3, 4 or 6 numbers, got {len(values)}", line, False)
            obj.vertices.extend(values[:3])
            colored = len(values) == 6
            obj.vertex_colors.extend(values[3:6] if colored else _NO_COLOR)
            obj.vertex_has_color.append(colored)
            obj.vertex_lines.append(line)
        elif key == "vn":
            values = numbers(tokens, line)
            if len(values) != 3:
                raise fail(f"'vn' needs 3 numbers, got {len(values)}", line, False)
            obj.normals.extend(values)
        elif key == "f" or key == "fo":
            if len(tokens) < 4:
                raise fail(f"a face needs at least 3 vertices, got {len(tokens) - 1}", line)
            if group_id < 0:
                group_id = obj.groups.setdefault((obj_name, group), len(obj.groups))
            n_v, n_vn = len(obj.vertices) // 3, len(obj.normals) // 3
            for corner in tokens[1:]:
                parts = corner.split("/")
                try:
                    v = plain_int(parts[0])
                    vn = plain_int(parts[2]) if len(parts) > 2 and parts[2] else None
                except ValueError as exc:
                    raise fail(f"bad face vertex {corner[:40]!r}: {exc}", line) from None
                if v == 0 or vn == 0:
                    raise fail(f"index 0 in face vertex {corner!r} (OBJ counts from 1)", line)
                v = v - 1 if v > 0 else n_v + v
                if v < 0:
                    raise fail(f"relative index in {corner!r} reaches before the first 'v'", line)
                obj.corner_v.append(v)
                if vn is None:
                    obj.corner_vn.append(-1)
                else:
                    vn = vn - 1 if vn > 0 else n_vn + vn
                    if not 0 <= vn < n_vn:
                        raise fail(f"normal index in {corner!r} is out of range", line)
                    obj.corner_vn.append(vn)
            obj.face_counts.append(len(tokens) - 1)
            obj.face_lines.append(line)
            obj.face_group.append(group_id)
            obj.face_material.append(material)
        elif key == "g":
            group = " ".join(tokens[1:]) or "default"
            group_id = -1
        elif key == "o":
            obj_name = " ".join(tokens[1:]) or None
            group = None
            group_id = -1
        elif key == "usemtl":
            name = " ".join(tokens[1:])
            material = obj.materials.setdefault(name, len(obj.materials))
        elif key == "mtllib":
            obj.mtllibs.append((" ".join(tokens[1:]), line))
        elif key in _OBJ_SKIPPED:
            obj.skipped.setdefault(key, line)
        elif key not in _OBJ_IGNORED:
            obj.unknown.setdefault(key, line)
    return obj


def _obj_path(obj_name: str | None, group: str | None) -> str:
    parts = [f"o {obj_name}"] if obj_name else []
    if group:
        parts.append(f"g {group}")
    return "/".join(parts) or "g default"


def _load_mtllibs(
    obj: _ObjData, source: str, assets: AssetFolder
) -> dict[str, tuple[float, float, float] | None]:
    """Kd of every material defined in the OBJ's mtllib files (None without a Kd); a file
    outside the OBJ's folder is skipped with a warning unless *assets* allows it."""
    folder = Path(source).parent
    kd: dict[str, tuple[float, float, float] | None] = {}
    for names, line in obj.mtllibs:
        candidates = [names, *names.split()] if " " in names else [names]
        for name in candidates:
            try:
                target = assets.resolve(name, folder, f"mtllib {name!r}")
            except OutsideFolder as exc:
                warnings.warn(
                    f"{source}:line {line}: {exc}; not read",
                    MeshWarning,
                    stacklevel=4,
                )
                continue
            if target.is_file():
                kd.update(_parse_mtl(target))
                break
        else:
            warnings.warn(
                f"{source}:line {line}: mtllib {names!r} not found; no material colours",
                MeshWarning,
                stacklevel=4,
            )
    missing = [m for m in obj.materials if m not in kd]
    if missing:
        names = ", ".join(map(repr, missing))
        warnings.warn(f"{source}: material(s) {names} not defined", MeshWarning, stacklevel=4)
    return kd


def _parse_mtl(path: Path) -> dict[str, tuple[float, float, float] | None]:
    kd: dict[str, tuple[float, float, float] | None] = {}
    current = None
    text = decode_text(read_input(path, MeshFileError), str(path), "MTL")
    for _line, tokens in _obj_lines(text):
        if tokens[0] == "newmtl":
            current = " ".join(tokens[1:])
            kd[current] = None
        elif tokens[0] == "Kd" and current is not None:
            try:
                values = [plain_float(t) for t in tokens[1:]]
            except ValueError:
                continue  # "Kd spectral file" / "Kd xyz ..." are not RGB
            if len(values) == 1:
                values = values * 3
            if len(values) == 3:
                kd[current] = (values[0], values[1], values[2])
    return kd


def _obj_facesets(
    obj: _ObjData, kd: dict[str, tuple[float, float, float] | None], source: str
) -> list[FaceSet]:
    vertices = np.frombuffer(obj.vertices, dtype=np.float64).reshape(-1, 3)
    corner_v = np.frombuffer(obj.corner_v, dtype=np.int64)
    counts = np.frombuffer(obj.face_counts, dtype=np.int64)
    starts = np.cumsum(counts) - counts
    face_lines = np.frombuffer(obj.face_lines, dtype=np.int64)
    bad = corner_v >= len(vertices)
    if bad.any():
        corner = int(np.argmax(bad))
        face = int(np.searchsorted(starts, corner, side="right") - 1)
        raise MeshFileError(
            f"vertex index {corner_v[corner] + 1} is out of range ({len(vertices)} vertices)",
            source,
            f"line {face_lines[face]}",
        )
    finite = np.isfinite(vertices).all(axis=1)
    if not finite.all():
        line = obj.vertex_lines[int(np.argmin(finite))]
        raise MeshFileError("vertex is not finite", source, f"line {line}")
    vertex_colors = None
    with_color = np.frombuffer(obj.vertex_has_color, dtype=np.uint8)
    if len(with_color) and with_color.all():
        vertex_colors = np.frombuffer(obj.vertex_colors, dtype=np.float64).reshape(-1, 3)
    elif with_color.any():
        warnings.warn(
            f"{source}: only some vertices have colours; vertex colours ignored",
            MeshWarning,
            stacklevel=3,
        )
    normals = np.frombuffer(obj.normals, dtype=np.float64).reshape(-1, 3)
    corner_vn = np.frombuffer(obj.corner_vn, dtype=np.int64)
    material_kd = np.full((len(obj.materials), 3), np.nan)
    for name, m in obj.materials.items():
        if kd.get(name) is not None:
            material_kd[m] = kd[name]
    face_group = np.frombuffer(obj.face_group, dtype=np.int64)
    face_material = np.frombuffer(obj.face_material, dtype=np.int64)

    # the faces of every group at once (a stable sort), not one scan of all faces per group
    by_group = np.argsort(face_group, kind="stable")
    bounds = np.searchsorted(face_group[by_group], np.arange(len(obj.groups) + 1))
    facesets = []
    for (obj_name, group), g in obj.groups.items():
        faces = by_group[bounds[g] : bounds[g + 1]]
        corners = face_corners(starts[faces], counts[faces])
        indices = corner_v[corners]
        used = np.unique(indices)
        fs_normals = None
        if len(normals) and np.all(corner_vn[corners] >= 0):
            fs_normals = normals[corner_vn[corners]]
        color, colors, interpolation = None, None, None
        mats = face_material[faces]
        if len(material_kd) and np.any(mats >= 0):
            per_face = np.where((mats >= 0)[:, None], material_kd[np.maximum(mats, 0)], np.nan)
            if not np.all(np.isnan(per_face)):
                per_face[np.isnan(per_face).any(axis=1)] = _MTL_DEFAULT_KD
                color, colors = uniform_or_constant(per_face)
                interpolation = "uniform" if colors is not None else None
        if vertex_colors is not None:
            colors, interpolation = vertex_colors[used], "vertex"
            if color is None:
                color = (float(colors[0, 0]), float(colors[0, 1]), float(colors[0, 2]))
        facesets.append(
            FaceSet(
                name=group or obj_name or stem_name(source),
                points=vertices[used],
                face_vertex_counts=counts[faces],
                face_vertex_indices=np.searchsorted(used, indices),
                color=color,
                normals=fs_normals,
                normals_interpolation="faceVarying" if fs_normals is not None else None,
                source_file=source,
                node_path=_obj_path(obj_name, group),
                group_path=(obj_name,) if obj_name and group else (),
                colors=colors,
                colors_interpolation=interpolation,
            )
        )
    for fs, name in zip(facesets, unique_names([fs.name for fs in facesets]), strict=True):
        fs.name = name
    return facesets


def read_geometry(path: str | os.PathLike[str], *, allow_outside: bool = False) -> list[FaceSet]:
    """The table's geometry reader: :func:`load_obj` (``mtllib`` files stay in the folder)."""
    return load_obj(path, allow_outside)
