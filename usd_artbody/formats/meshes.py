"""Polygon mesh files (OBJ, STL, PLY, OFF, glTF/GLB) to FaceSets, in the file's own order.

:func:`load_mesh_file` dispatches on the extension through :data:`mesh_loaders`, a small dict
of loaders as in trimesh's ``exchange`` modules. Every loader keeps the file's own vertex and
face order: nothing is merged, triangulated, reordered or dropped, so face ``i`` of a FaceSet is
face ``i`` of its source group, solid or primitive and provenance indices point back into the
file.

Why not trimesh's loaders
-------------------------
trimesh (5.2, ``process=False, maintain_order=True``) was checked against that rule and fails
it: its OBJ loader triangulates quads (and splits ``g`` groups only with ``split_groups``,
which still merges an object's ungrouped faces into its last group); its PLY and OFF loaders
triangulate polygons and put the triangles of a mixed file *before* the quads; its binary PLY
loader cannot read faces of differing sizes; its ASCII STL loader merges the vertices of a
multi-solid file; garbage or truncated STL loads as an empty scene without an error. So
OBJ, STL, PLY and OFF are parsed here with numpy, and glTF/GLB by
:mod:`usd_artbody.formats.gltf`; the tests use trimesh as the independent reference (same
vertex positions, same triangle counts, same triangles where a file has only triangles).

Per format
----------
- **OBJ** (:func:`load_obj`): one FaceSet per group, a group being the pair (last ``o`` name,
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
- **STL** (:func:`load_stl`): binary (size must be 84 + 50 n) or ASCII; one FaceSet per ASCII
  ``solid`` (``node_path`` ``solid[k]``, named by the solid), one for a binary file (named by
  the file's stem); the points of each facet as stored (three; an ASCII loop of more
  vertices is kept as a polygon). Facet normals and colour attributes are not read.
- **PLY** (:func:`load_ply`): ASCII and binary, either byte order; ``vertex`` (x, y, z,
  optional nx ny nz and red green blue) and ``face`` (``vertex_indices`` or ``vertex_index``,
  optional red green blue) elements; other elements are ignored. One FaceSet, ``node_path``
  ``element face``.
- **OFF** (:func:`load_off`): ``OFF``, ``COFF``, ``NOFF``, ``CNOFF``, ``STOFF`` and friends
  (ASCII); vertex colours, vertex normals and per-face RGB colours (0..1 or 0..255).

Every format is right-handed (counter-clockwise front faces). Bad input (an empty, truncated or
garbage file, an index out of range, a face of fewer than 3 vertices, an unknown extension)
raises :class:`MeshFileError` naming the file and, where it can, the line (OBJ, STL, OFF), the
byte (binary STL/PLY) or the element row (PLY).
"""

from __future__ import annotations

import math
import os
import re
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from usd_artbody.errors import InputError
from usd_artbody.formats.names import unique_names
from usd_artbody.formats.opener import read_input
from usd_artbody.model.faceset import FaceSet

_MTL_DEFAULT_KD = (0.8, 0.8, 0.8)


class MeshFileError(InputError):
    """A mesh file could not be read; names the file, the place in it and the group."""


class MeshWarning(UserWarning):
    """Something in a mesh file was skipped while reading it."""


def load_mesh_file(path: str | os.PathLike[str]) -> list[FaceSet]:
    """Read a mesh file into FaceSets, choosing the loader by extension.

    Parameters
    ----------
    path
        An ``.obj``, ``.stl``, ``.ply``, ``.off``, ``.gltf`` or ``.glb`` file (case ignored).

    Returns
    -------
    list of FaceSet
        In file order, with unique names (see the module docstring per format).

    Raises
    ------
    InputError
        :class:`MeshFileError` for an unknown extension or a bad mesh file,
        :class:`~usd_artbody.formats.gltf.GltfError` for a bad glTF file.
    """
    source = os.fspath(path)
    extension = Path(source).suffix.lower().lstrip(".")
    loader = mesh_loaders.get(extension)
    if loader is None:
        known = ", ".join(f".{k}" for k in mesh_loaders)
        raise MeshFileError(f"unknown mesh file extension {extension!r} (known: {known})", source)
    return loader(source)


# -- reading helpers ------------------------------------------------------------------------------


def _read(path: str | os.PathLike[str]) -> tuple[bytes, str]:
    source = os.fspath(path)
    data = read_input(source, MeshFileError)
    if not data.strip():
        raise MeshFileError("empty file", source)
    return data, source


def _text(data: bytes, source: str, what: str) -> str:
    if b"\x00" in data:
        raise MeshFileError(f"not a text {what} file (it has NUL bytes)", source)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        return data.decode("latin-1")


def _stem(source: str) -> str:
    return Path(source).stem or "mesh"


def face_corners(starts: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """Positions of the corners of some faces in a flat face-vertex array.

    Parameters
    ----------
    starts
        (k,) position of each chosen face's first corner (the cumulative sum of the counts
        before it).
    counts
        (k,) vertex count of each chosen face.

    Returns
    -------
    numpy.ndarray
        (sum of counts,) int64 positions, face after face, e.g. to gather
        ``face_vertex_indices`` or face-varying primvars of a subset of faces.
    """
    counts = counts.astype(np.int64)
    total = int(counts.sum())
    return np.repeat(starts.astype(np.int64) - (np.cumsum(counts) - counts), counts) + np.arange(
        total
    )


def _uniform_or_constant(
    colors: np.ndarray,
) -> tuple[tuple[float, float, float] | None, np.ndarray | None]:
    """(color, colors): one colour when all rows are equal, else the rows and the first."""
    if len(colors) == 0:
        return None, None
    first = (float(colors[0, 0]), float(colors[0, 1]), float(colors[0, 2]))
    if np.all(colors == colors[0]):
        return first, None
    return first, colors


def _byte_colors(values: np.ndarray, integer: bool) -> np.ndarray:
    values = np.asarray(values, dtype=np.float64)
    return values / 255.0 if integer else values


# -- OBJ ----------------------------------------------------------------------------------------

_OBJ_SKIPPED = frozenset({"l", "p", "curv", "curv2", "surf", "cstype", "deg", "bmat", "step"})
_OBJ_IGNORED = frozenset(
    {
        "vt", "vp", "s", "mg", "maplib", "usemap", "lod", "bevel", "c_interp", "d_interp",
        "shadow_obj", "trace_obj", "parm", "trim", "hole", "scrv", "sp", "end", "con", "call",
        "csh",
    }
)  # fmt: skip


@dataclass
class _ObjData:
    vertices: list[list[float]] = field(default_factory=list)
    vertex_colors: list[list[float] | None] = field(default_factory=list)
    vertex_lines: list[int] = field(default_factory=list)
    normals: list[list[float]] = field(default_factory=list)
    corner_v: list[int] = field(default_factory=list)
    corner_vn: list[int] = field(default_factory=list)
    face_counts: list[int] = field(default_factory=list)
    face_lines: list[int] = field(default_factory=list)
    face_group: list[int] = field(default_factory=list)
    face_material: list[int] = field(default_factory=list)
    groups: dict[tuple[str | None, str | None], int] = field(default_factory=dict)
    materials: dict[str, int] = field(default_factory=dict)
    mtllibs: list[tuple[str, int]] = field(default_factory=list)
    skipped: dict[str, int] = field(default_factory=dict)
    unknown: dict[str, int] = field(default_factory=dict)


def load_obj(path: str | os.PathLike[str]) -> list[FaceSet]:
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
    data, source = _read(path)
    text = _text(data, source, "OBJ")
    obj = _parse_obj(text, source)
    if not obj.face_counts:
        raise MeshFileError("no faces", source)
    materials = _load_mtllibs(obj, source)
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


def _obj_lines(text: str) -> list[tuple[int, list[str]]]:
    """(line number, tokens) of each non-empty statement; continuations and comments done."""
    out = []
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        number = i + 1
        line = lines[i]
        i += 1
        while line.endswith("\\") and i < len(lines):
            line = line[:-1] + " " + lines[i]
            i += 1
        hash_at = line.find("#")
        if hash_at >= 0:
            line = line[:hash_at]
        tokens = line.split()
        if tokens:
            out.append((number, tokens))
    return out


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
            return [float(t) for t in tokens[1:]]
        except ValueError:
            statement = " ".join(tokens)
            raise fail(f"bad number in {statement!r}", line, in_group=False) from None

    for line, tokens in _obj_lines(text):
        key = tokens[0]
        if key == "v":
            values = numbers(tokens, line)
            if len(values) not in (3, 4, 6):
                raise fail(f"'v' needs 3, 4 or 6 numbers, got {len(values)}", line, False)
            obj.vertices.append(values[:3])
            obj.vertex_colors.append(values[3:6] if len(values) == 6 else None)
            obj.vertex_lines.append(line)
        elif key == "vn":
            values = numbers(tokens, line)
            if len(values) != 3:
                raise fail(f"'vn' needs 3 numbers, got {len(values)}", line, False)
            obj.normals.append(values)
        elif key == "f" or key == "fo":
            if len(tokens) < 4:
                raise fail(f"a face needs at least 3 vertices, got {len(tokens) - 1}", line)
            if group_id < 0:
                group_id = obj.groups.setdefault((obj_name, group), len(obj.groups))
            n_v, n_vn = len(obj.vertices), len(obj.normals)
            for corner in tokens[1:]:
                parts = corner.split("/")
                try:
                    v = int(parts[0])
                    vn = int(parts[2]) if len(parts) > 2 and parts[2] else None
                except ValueError:
                    raise fail(f"bad face vertex {corner!r}", line) from None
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


def _load_mtllibs(obj: _ObjData, source: str) -> dict[str, tuple[float, float, float] | None]:
    """Kd of every material defined in the OBJ's mtllib files (None without a Kd)."""
    folder = Path(source).resolve().parent
    kd: dict[str, tuple[float, float, float] | None] = {}
    for names, line in obj.mtllibs:
        candidates = [names, *names.split()] if " " in names else [names]
        for name in candidates:
            target = (folder / name).resolve()
            if not target.is_relative_to(folder):
                warnings.warn(
                    f"{source}:line {line}: mtllib {name!r} is outside the folder; not read",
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
    text = _text(path.read_bytes(), str(path), "MTL")
    for _line, tokens in _obj_lines(text):
        if tokens[0] == "newmtl":
            current = " ".join(tokens[1:])
            kd[current] = None
        elif tokens[0] == "Kd" and current is not None:
            try:
                values = [float(t) for t in tokens[1:]]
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
    vertices = np.array(obj.vertices, dtype=np.float64).reshape(-1, 3)
    corner_v = np.array(obj.corner_v, dtype=np.int64)
    counts = np.array(obj.face_counts, dtype=np.int64)
    starts = np.cumsum(counts) - counts
    face_lines = np.array(obj.face_lines, dtype=np.int64)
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
    with_color = [c is not None for c in obj.vertex_colors]
    if with_color and all(with_color):
        vertex_colors = np.array(obj.vertex_colors, dtype=np.float64)
    elif any(with_color):
        warnings.warn(
            f"{source}: only some vertices have colours; vertex colours ignored",
            MeshWarning,
            stacklevel=3,
        )
    normals = np.array(obj.normals, dtype=np.float64).reshape(-1, 3)
    corner_vn = np.array(obj.corner_vn, dtype=np.int64)
    material_kd = np.full((len(obj.materials), 3), np.nan)
    for name, m in obj.materials.items():
        if kd.get(name) is not None:
            material_kd[m] = kd[name]
    face_group = np.array(obj.face_group, dtype=np.int64)
    face_material = np.array(obj.face_material, dtype=np.int64)

    facesets = []
    for (obj_name, group), g in obj.groups.items():
        faces = np.flatnonzero(face_group == g)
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
                color, colors = _uniform_or_constant(per_face)
                interpolation = "uniform" if colors is not None else None
        if vertex_colors is not None:
            colors, interpolation = vertex_colors[used], "vertex"
            if color is None:
                color = (float(colors[0, 0]), float(colors[0, 1]), float(colors[0, 2]))
        facesets.append(
            FaceSet(
                name=group or obj_name or _stem(source),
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


# -- STL ----------------------------------------------------------------------------------------

_STL_RECORD = np.dtype([("normal", "<f4", (3,)), ("vertices", "<f4", (3, 3)), ("attr", "<u2")])


def load_stl(path: str | os.PathLike[str]) -> list[FaceSet]:
    """Read a binary or ASCII STL file: three points per facet, in file order.

    Parameters
    ----------
    path
        The ``.stl`` file.

    Returns
    -------
    list of FaceSet
        One per ASCII ``solid`` (one for a binary file).

    Raises
    ------
    MeshFileError
        For a truncated binary file (``byte N``) or a malformed ASCII one (``line N``).
    """
    data, source = _read(path)
    count = -1
    if len(data) >= 84:
        count = int(np.frombuffer(data, dtype="<u4", count=1, offset=80)[0])
        if 84 + 50 * count == len(data):
            return [_binary_stl(data, count, source)]
    if data.lstrip()[:5].lower() == b"solid" and b"\x00" not in data:
        return _ascii_stl(_text(data, source, "STL"), source)
    if count < 0:
        raise MeshFileError("not an STL file (too short for a binary header)", source)
    raise MeshFileError(
        f"binary STL header says {count} triangles ({84 + 50 * count} bytes), "
        f"the file has {len(data)} bytes (truncated or not STL)",
        source,
        "byte 80",
    )


def _binary_stl(data: bytes, count: int, source: str) -> FaceSet:
    if count == 0:
        raise MeshFileError("no faces", source, "byte 80")
    records = np.frombuffer(data, dtype=_STL_RECORD, count=count, offset=84)
    points = records["vertices"].reshape(-1, 3).astype(np.float64)
    finite = np.isfinite(points).all(axis=1)
    if not finite.all():
        facet = int(np.argmin(finite)) // 3
        raise MeshFileError("vertex is not finite", source, f"byte {84 + 50 * facet}")
    return FaceSet(
        name=_stem(source),
        points=points,
        face_vertex_counts=np.full(count, 3),
        face_vertex_indices=np.arange(3 * count),
        source_file=source,
    )


def _ascii_stl(text: str, source: str) -> list[FaceSet]:
    solids: list[tuple[str, list[list[float]], list[int]]] = []
    points: list[list[float]] = []
    counts: list[int] = []
    loop: int | None = None  # vertices in the open loop
    name: str | None = None
    state = "outside"  # outside, solid, facet, loop, endloop
    line = 0

    def fail(message: str) -> MeshFileError:
        node = f"solid[{len(solids)}]" if name is not None else None
        return MeshFileError(message, source, f"line {line}", node)

    for number, raw in enumerate(text.splitlines(), start=1):
        line = number
        tokens = raw.split()
        if not tokens:
            continue
        key = tokens[0].lower()
        if key == "solid" and state == "outside":
            name, points, counts, state = " ".join(tokens[1:]), [], [], "solid"
        elif key == "facet" and state == "solid":
            state = "facet"
        elif key == "outer" and state == "facet":
            state, loop = "loop", 0
        elif key == "vertex" and state == "loop":
            try:
                xyz = [float(t) for t in tokens[1:]]
            except ValueError:
                raise fail(f"bad number in {raw.strip()!r}") from None
            if len(xyz) != 3 or not all(math.isfinite(v) for v in xyz):
                raise fail("'vertex' needs 3 finite numbers")
            points.append(xyz)
            loop = (loop or 0) + 1
        elif key == "endloop" and state == "loop":
            if (loop or 0) < 3:
                raise fail(f"a facet needs at least 3 vertices, got {loop}")
            counts.append(loop or 0)
            state = "endloop"
        elif key == "endfacet" and state == "endloop":
            state = "solid"
        elif key == "endsolid" and state == "solid":
            solids.append((name or "", points, counts))
            name, state = None, "outside"
        else:
            raise fail(f"unexpected {tokens[0]!r} (truncated or not STL?)")
    if state != "outside":
        raise MeshFileError("file ends inside a solid (truncated?)", source, f"line {line}")
    facesets = []
    for k, (solid_name, solid_points, solid_counts) in enumerate(solids):
        if not solid_counts:
            raise MeshFileError("solid has no facets", source, None, f"solid[{k}]")
        facesets.append(
            FaceSet(
                name=solid_name or _stem(source),
                points=np.array(solid_points, dtype=np.float64),
                face_vertex_counts=solid_counts,
                face_vertex_indices=np.arange(len(solid_points)),
                source_file=source,
                node_path=f"solid[{k}]",
            )
        )
    if not facesets:
        raise MeshFileError("no solids", source)
    for fs, unique in zip(facesets, unique_names([fs.name for fs in facesets]), strict=True):
        fs.name = unique
    return facesets


# -- PLY ----------------------------------------------------------------------------------------

_PLY_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}  # fmt: skip
_PLY_FORMATS = {"ascii": None, "binary_little_endian": "<", "binary_big_endian": ">"}
_PLY_END = re.compile(rb"end_header[ \t]*\r?\n")


@dataclass
class _PlyProperty:
    name: str
    dtype: np.dtype
    count_dtype: np.dtype | None = None  # set for list properties


@dataclass
class _PlyElement:
    name: str
    count: int
    properties: list[_PlyProperty] = field(default_factory=list)


def load_ply(path: str | os.PathLike[str]) -> list[FaceSet]:
    """Read an ASCII or binary PLY file: vertices and polygon faces in file order.

    Parameters
    ----------
    path
        The ``.ply`` file.

    Returns
    -------
    list of FaceSet
        One FaceSet.

    Raises
    ------
    MeshFileError
        For a bad header (``line N``), truncated data (``byte N`` or the element row) or bad
        indices.
    """
    data, source = _read(path)
    fmt, elements, body = _ply_header(data, source)
    if fmt is None:
        values = _ply_ascii(data[body:], elements, source)
    else:
        values = _ply_binary(data, body, fmt, elements, source)
    return [_ply_faceset(values, elements, source)]


def _ply_header(data: bytes, source: str) -> tuple[str | None, list[_PlyElement], int]:
    if not data.startswith(b"ply"):
        raise MeshFileError("not a PLY file (no 'ply' magic)", source, "line 1")
    end = _PLY_END.search(data, 0, 1 << 20)
    if end is None:
        raise MeshFileError("no end_header (truncated or not PLY)", source)
    lines = data[: end.start()].decode("latin-1").splitlines()
    fmt: str | bool | None = False
    elements: list[_PlyElement] = []
    for number, raw in enumerate(lines[1:], start=2):
        tokens = raw.split()

        def fail(message: str, number: int = number) -> MeshFileError:
            return MeshFileError(message, source, f"line {number}")

        if not tokens or tokens[0] in ("comment", "obj_info"):
            continue
        if tokens[0] == "format":
            if len(tokens) != 3 or tokens[1] not in _PLY_FORMATS:
                raise fail(f"unknown PLY format {' '.join(tokens[1:])!r}")
            fmt = _PLY_FORMATS[tokens[1]]
        elif tokens[0] == "element":
            if len(tokens) != 3 or not tokens[2].isdigit():
                raise fail(f"bad element line {raw!r}")
            elements.append(_PlyElement(tokens[1], int(tokens[2])))
        elif tokens[0] == "property":
            if not elements:
                raise fail("property before any element")
            if len(tokens) == 5 and tokens[1] == "list":
                if tokens[2] not in _PLY_TYPES or tokens[3] not in _PLY_TYPES:
                    raise fail(f"unknown property type in {raw!r}")
                prop = _PlyProperty(
                    tokens[4], np.dtype(_PLY_TYPES[tokens[3]]), np.dtype(_PLY_TYPES[tokens[2]])
                )
            elif len(tokens) == 3 and tokens[1] in _PLY_TYPES:
                prop = _PlyProperty(tokens[2], np.dtype(_PLY_TYPES[tokens[1]]))
            else:
                raise fail(f"bad property line {raw!r}")
            elements[-1].properties.append(prop)
        else:
            raise fail(f"unknown header keyword {tokens[0]!r}")
    if fmt is False:
        raise MeshFileError("no format line", source, "line 2")
    return fmt, elements, end.end()  # type: ignore[return-value]


def _ply_ascii(
    body: bytes, elements: list[_PlyElement], source: str
) -> dict[str, dict[str, np.ndarray | list[np.ndarray]]]:
    tokens = body.decode("latin-1").split()
    pos = 0
    out: dict[str, dict[str, np.ndarray | list[np.ndarray]]] = {}
    for element in elements:
        where = f"element {element.name}"
        lists = [p for p in element.properties if p.count_dtype is not None]
        width = len(element.properties)
        table: np.ndarray | None = None
        if element.count and lists and len(lists) == 1 and element.properties[-1] is lists[0]:
            # fast path: every row has the same list length as the first
            try:
                k = int(tokens[pos + width - 1])
            except (IndexError, ValueError):
                k = -1
            if k >= 0:
                table = _ascii_table(tokens, pos, element.count, width + k)
                if table is not None and not np.all(table[:, width - 1] == k):
                    table = None
        if table is not None:
            columns: dict[str, np.ndarray | list[np.ndarray]] = {
                p.name: table[:, i] for i, p in enumerate(element.properties[:-1])
            }
            columns[lists[0].name] = table[:, width:].astype(np.int64)
            out[element.name] = columns
            pos += table.size
            continue
        if not lists:
            table = _ascii_table(tokens, pos, element.count, width)
            if table is None:
                raise MeshFileError(
                    f"data ends or is not numeric in the {element.count} rows", source, None, where
                )
            out[element.name] = {p.name: table[:, i] for i, p in enumerate(element.properties)}
            pos += table.size
            continue
        rows: dict[str, list] = {p.name: [] for p in element.properties}
        for row in range(element.count):
            for p in element.properties:
                try:
                    if p.count_dtype is None:
                        rows[p.name].append(float(tokens[pos]))
                        pos += 1
                    else:
                        k = int(tokens[pos])
                        if k < 0:
                            raise ValueError
                        rows[p.name].append(
                            np.array(tokens[pos + 1 : pos + 1 + k], dtype=np.float64)
                        )
                        if len(rows[p.name][-1]) != k:
                            raise IndexError
                        pos += 1 + k
                except (IndexError, ValueError):
                    raise MeshFileError(
                        f"row {row}: data ends or is not numeric", source, None, where
                    ) from None
        out[element.name] = {
            p.name: rows[p.name] if p.count_dtype is not None else np.array(rows[p.name])
            for p in element.properties
        }
    return out


def _ascii_table(tokens: list[str], pos: int, rows: int, width: int) -> np.ndarray | None:
    chunk = tokens[pos : pos + rows * width]
    if len(chunk) != rows * width:
        return None
    try:
        return np.array(chunk, dtype=np.float64).reshape(rows, width)
    except ValueError:
        return None


def _ply_binary(
    data: bytes, offset: int, order: str, elements: list[_PlyElement], source: str
) -> dict[str, dict[str, np.ndarray | list[np.ndarray]]]:
    out: dict[str, dict[str, np.ndarray | list[np.ndarray]]] = {}
    for element in elements:
        where = f"element {element.name}"
        props = element.properties
        lists = [p for p in props if p.count_dtype is not None]
        if element.count == 0:
            out[element.name] = {p.name: np.zeros(0) for p in props}
            continue
        # fixed layout: list lengths taken from the first row, verified for all rows
        fields, sizes, pos, ok = [], {}, offset, True
        for p in props:
            if p.count_dtype is None:
                fields.append((p.name, order + p.dtype.str[1:]))
                pos += p.dtype.itemsize
                continue
            cdt = np.dtype(order + p.count_dtype.str[1:])
            if pos + cdt.itemsize > len(data):
                ok = False
                break
            k = int(np.frombuffer(data, dtype=cdt, count=1, offset=pos)[0])
            sizes[p.name] = k
            fields.append((f"{p.name}__count", cdt))
            fields.append((p.name, order + p.dtype.str[1:], (k,)))
            pos += cdt.itemsize + k * p.dtype.itemsize
        record = np.dtype(fields) if ok else None
        if record is not None and offset + element.count * record.itemsize <= len(data):
            table = np.frombuffer(data, dtype=record, count=element.count, offset=offset)
            if all(np.all(table[f"{p.name}__count"] == sizes[p.name]) for p in lists):
                out[element.name] = {
                    p.name: table[p.name].astype(np.int64) if p.count_dtype else table[p.name]
                    for p in props
                }
                offset += element.count * record.itemsize
                continue
        if not lists:
            raise MeshFileError(
                f"data for {element.count} rows runs past the end of the file (truncated?)",
                source,
                f"byte {offset}",
                where,
            )
        columns, offset = _ply_binary_rows(data, offset, order, element, source)
        out[element.name] = columns
    return out


def _ply_binary_rows(
    data: bytes, offset: int, order: str, element: _PlyElement, source: str
) -> tuple[dict[str, np.ndarray | list[np.ndarray]], int]:
    """Row by row, for lists of differing lengths."""
    rows: dict[str, list] = {p.name: [] for p in element.properties}
    for row in range(element.count):
        for p in element.properties:
            dt = np.dtype(order + p.dtype.str[1:])
            k = 1
            if p.count_dtype is not None:
                cdt = np.dtype(order + p.count_dtype.str[1:])
                if offset + cdt.itemsize > len(data):
                    k = -1
                else:
                    k = int(np.frombuffer(data, dtype=cdt, count=1, offset=offset)[0])
                    offset += cdt.itemsize
            if k < 0 or offset + k * dt.itemsize > len(data):
                raise MeshFileError(
                    f"row {row}: data runs past the end of the file (truncated?)",
                    source,
                    f"byte {offset}",
                    f"element {element.name}",
                )
            values = np.frombuffer(data, dtype=dt, count=k, offset=offset)
            offset += k * dt.itemsize
            rows[p.name].append(values.astype(np.int64) if p.count_dtype is not None else values[0])
    columns = {
        p.name: rows[p.name] if p.count_dtype is not None else np.array(rows[p.name])
        for p in element.properties
    }
    return columns, offset


def _ply_faceset(
    values: dict[str, dict[str, np.ndarray | list[np.ndarray]]],
    elements: list[_PlyElement],
    source: str,
) -> FaceSet:
    declared = {(e.name, p.name): p.dtype for e in elements for p in e.properties}
    vertex = values.get("vertex")
    if vertex is None or not all(k in vertex for k in "xyz"):
        raise MeshFileError("no vertex element with x, y, z", source, None, "element vertex")
    points = np.stack([np.asarray(vertex[k], dtype=np.float64) for k in "xyz"], axis=1)
    if not np.isfinite(points).all():
        row = int(np.argmin(np.isfinite(points).all(axis=1)))
        raise MeshFileError(f"row {row}: vertex is not finite", source, None, "element vertex")
    face = values.get("face")
    key = next((k for k in ("vertex_indices", "vertex_index") if face and k in face), None)
    if face is None or key is None:
        raise MeshFileError("no face element with vertex_indices", source, None, "element face")
    lists = face[key]
    if isinstance(lists, np.ndarray) and lists.ndim == 2:
        counts = np.full(len(lists), lists.shape[1], dtype=np.int64)
        indices = lists.ravel()
    else:
        counts = np.array([len(f) for f in lists], dtype=np.int64)
        indices = np.concatenate(lists).astype(np.int64) if len(lists) else np.zeros(0, int)
    if len(counts) == 0:
        raise MeshFileError("no faces", source, None, "element face")
    face_of = np.repeat(np.arange(len(counts)), counts)
    if counts.min() < 3:
        row = int(np.argmax(counts < 3))
        raise MeshFileError(
            f"row {row}: a face needs at least 3 vertices, got {counts[row]}",
            source,
            None,
            "element face",
        )
    bad = (indices < 0) | (indices >= len(points))
    if bad.any():
        corner = int(np.argmax(bad))
        raise MeshFileError(
            f"row {face_of[corner]}: vertex index {indices[corner]} is out of range "
            f"({len(points)} vertices)",
            source,
            None,
            "element face",
        )
    normals = None
    if all(k in vertex for k in ("nx", "ny", "nz")):
        normals = np.stack([np.asarray(vertex[k], dtype=np.float64) for k in ("nx", "ny", "nz")], 1)
    color, colors, interpolation = None, None, None
    for name, element, what in (("face", face, "uniform"), ("vertex", vertex, "vertex")):
        if all(k in element for k in ("red", "green", "blue")):
            raw = [np.asarray(element[k]) for k in ("red", "green", "blue")]
            integer = declared[(name, "red")].kind in "iu"
            colors = _byte_colors(np.stack(raw, axis=1), integer)
            color, colors = _uniform_or_constant(colors)
            interpolation = what if colors is not None else None
    return FaceSet(
        name=_stem(source),
        points=points,
        face_vertex_counts=counts,
        face_vertex_indices=indices,
        color=color,
        normals=normals,
        normals_interpolation="vertex" if normals is not None else None,
        source_file=source,
        node_path="element face",
        colors=colors,
        colors_interpolation=interpolation,
    )


# -- OFF ----------------------------------------------------------------------------------------

_OFF_KEYWORD = re.compile(r"^(ST)?(C)?(N)?(4)?(n)?OFF$")


def load_off(path: str | os.PathLike[str]) -> list[FaceSet]:
    """Read an ASCII OFF file (``OFF``, ``COFF``, ``NOFF``, ``CNOFF``, ``STOFF``...).

    Parameters
    ----------
    path
        The ``.off`` file.

    Returns
    -------
    list of FaceSet
        One FaceSet.

    Raises
    ------
    MeshFileError
        Naming the file and ``line N``.
    """
    data, source = _read(path)
    text = _text(data, source, "OFF")
    lines = []
    for number, raw in enumerate(text.splitlines(), start=1):
        tokens = raw.split("#", 1)[0].split()
        if tokens:
            lines.append((number, tokens))

    def fail(message: str, number: int) -> MeshFileError:
        return MeshFileError(message, source, f"line {number}")

    if not lines:
        raise MeshFileError("not an OFF file (only comments)", source)
    number, tokens = lines[0]
    m = _OFF_KEYWORD.match(tokens[0])
    if m is None:
        raise fail(f"not an OFF file (header {tokens[0]!r})", number)
    _, has_color, has_normal, four, n_dim = m.groups()
    if four or n_dim or "BINARY" in tokens[1:2]:
        raise fail(f"{' '.join(tokens[:2])} files are not supported", number)
    rest = tokens[1:]
    cursor = 1
    if not rest:
        if len(lines) < 2:
            raise fail("no counts line", number)
        number, rest = lines[1]
        cursor = 2
    try:
        n_vertices, n_faces = int(rest[0]), int(rest[1])
    except (IndexError, ValueError):
        raise fail("the counts line needs vertex, face and edge counts", number) from None
    if n_vertices < 0 or n_faces <= 0:
        raise fail("no faces" if n_faces == 0 else "negative count", number)
    if len(lines) < cursor + n_vertices + n_faces:
        raise MeshFileError(
            f"expected {n_vertices} vertex and {n_faces} face lines, the file ends first "
            "(truncated?)",
            source,
            f"line {lines[-1][0]}",
        )
    need = 3 + (3 if has_normal else 0)
    vertex_rows = []
    for number, tokens in lines[cursor : cursor + n_vertices]:
        try:
            row = [float(t) for t in tokens]
        except ValueError:
            raise fail(f"bad number in vertex line {' '.join(tokens)!r}", number) from None
        if len(row) < need + (3 if has_color else 0) or not all(map(math.isfinite, row[:3])):
            raise fail(f"a vertex line needs {need + (3 if has_color else 0)} numbers", number)
        vertex_rows.append(row[: need + (3 if has_color else 0)])
    table = np.array(vertex_rows, dtype=np.float64).reshape(n_vertices, -1)
    counts, indices, face_colors = [], [], []
    for number, tokens in lines[cursor + n_vertices : cursor + n_vertices + n_faces]:
        try:
            k = int(tokens[0])
            face = [int(t) for t in tokens[1 : 1 + k]]
            extra = [float(t) for t in tokens[1 + k :]]
        except ValueError:
            raise fail(f"bad face line {' '.join(tokens)!r}", number) from None
        if k < 3 or len(face) != k:
            raise fail(f"a face needs at least 3 vertex indices, got {len(face)}", number)
        if min(face) < 0 or max(face) >= n_vertices:
            raise fail(f"vertex index out of range ({n_vertices} vertices)", number)
        counts.append(k)
        indices.extend(face)
        face_colors.append(extra[:3] if len(extra) in (3, 4) else None)
    color, colors, interpolation = None, None, None
    if has_color:
        rgb = table[:, need : need + 3]
        color, colors = _uniform_or_constant(_byte_colors(rgb, bool(np.max(rgb) > 1.0)))
        interpolation = "vertex" if colors is not None else None
    elif all(c is not None for c in face_colors):
        rgb = np.array(face_colors, dtype=np.float64)
        color, colors = _uniform_or_constant(_byte_colors(rgb, bool(np.max(rgb) > 1.0)))
        interpolation = "uniform" if colors is not None else None
    return [
        FaceSet(
            name=_stem(source),
            points=table[:, :3],
            face_vertex_counts=counts,
            face_vertex_indices=indices,
            color=color,
            normals=table[:, 3:6] if has_normal else None,
            normals_interpolation="vertex" if has_normal else None,
            source_file=source,
            colors=colors,
            colors_interpolation=interpolation,
        )
    ]


# -- glTF and the loader table ------------------------------------------------------------------


def _load_gltf(path: str | os.PathLike[str]) -> list[FaceSet]:
    # imported here: gltf imports this module for unique_names
    from usd_artbody.formats.gltf import load_gltf_meshes

    return load_gltf_meshes(path)


mesh_loaders: dict[str, Callable[[str | os.PathLike[str]], list[FaceSet]]] = {
    "obj": load_obj,
    "stl": load_stl,
    "ply": load_ply,
    "off": load_off,
    "gltf": _load_gltf,
    "glb": _load_gltf,
}
"""Loaders by lower-case file extension (no dot), as in trimesh's exchange modules."""
