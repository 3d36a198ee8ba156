"""USD geometry to FaceSets: Mesh prims (split by their GeomSubsets) and implicit shapes.

:func:`load_usd_meshes` walks a stage (instance proxies included, so instanced meshes are read
once per instance) and returns world-space FaceSets:

- **Mesh**: points, ``faceVertexCounts`` / ``faceVertexIndices`` at the requested time, carried
  to world space by ``UsdGeom.XformCache`` (normals by the inverse transpose). ``normals``
  come from ``primvars:normals`` if authored, else the ``normals`` attribute, with their
  interpolation (``varying`` read as ``vertex``); ``primvars:displayColor`` gives ``color``
  (constant) or ``colors`` (uniform, vertex, faceVarying; ``color`` is then the first) —
  indexed primvars are flattened. ``orientation`` is the mesh's, flipped when the world matrix
  mirrors (negative determinant), since the mirror is baked into the points. A Mesh without
  face subsets keeps all its points, in order, unused ones included.
- **GeomSubsets** (``elementType = "face"``) of one family split a Mesh: one FaceSet per
  subset, its faces in the subset's ``indices`` order (face ``i`` of the FaceSet is mesh face
  ``indices[i]``), and one more, named after the mesh, for the faces in no subset (omitted
  when empty). Their points are the mesh points their faces use, in mesh order. The family is
  ``subset_family`` if given, else the only family the mesh has, else ``materialBind`` if
  present, else the first in alphabetical order (with a :class:`UsdMeshWarning`).
- **Cube, Sphere, Cylinder, Cone** are tessellated (below) and carry ``primitive = {"type",
  "size" | "radius" [, "height", "axis"], "matrix"}`` with ``matrix`` the 4x4 world matrix
  (the package's column-vector convention, converted from ``GfMatrix4d`` by
  :func:`usd_artbody.stage.matrices.from_gf`), so a caller may keep them implicit.
  Tessellation, in the prim's own space, by :mod:`usd_artbody.formats.tessellate` at its
  :data:`~usd_artbody.formats.tessellate.USD` resolution (Sphere poles on Z: 288 faces, 266
  points; Cylinder 72 faces, 50 points; Cone 48 faces, 26 points; Cube 6 quads).
  ``extent`` is ignored.

Names are prim names (a subset's own name), made unique with ``_1``, ``_2``... suffixes;
``node_path`` is the prim path, ``PRIM:SUBSET`` for a subset; ``group_path`` the names of the
enclosing prims, root first (for a subset, the mesh's name last).

Other gprims (Capsule, Plane, Points, curves, NURBS...) are skipped with a warning. Malformed
topology (counts and indices that disagree, faces of fewer than 3 vertices, indices out of
range, subset indices out of range) raises :class:`UsdMeshError` naming the layer and the prim;
a primvar of the wrong size is dropped with a :class:`UsdMeshWarning`.
"""

from __future__ import annotations

import os
import warnings
from typing import Any

import numpy as np
from pxr import Sdf, Usd, UsdGeom

from usd_artbody.errors import InputError
from usd_artbody.formats import tessellate
from usd_artbody.formats.names import unique_names
from usd_artbody.formats.usd.assets import open_input_stage
from usd_artbody.model.faceset import FaceSet, face_corners
from usd_artbody.stage.matrices import from_gf

_IMPLICIT = ("Cube", "Sphere", "Cylinder", "Cone")


class UsdMeshError(InputError):
    """A USD mesh or shape could not be read; names the layer and the prim."""


class UsdMeshWarning(UserWarning):
    """Something on a USD stage was skipped while reading its geometry."""


def load_usd_meshes(
    path_or_stage: str | os.PathLike[str] | Usd.Stage,
    time: Usd.TimeCode | float = Usd.TimeCode.Default(),  # noqa: B008 (immutable value)
    *,
    subset_family: str | None = None,
    allow_outside: bool = False,
) -> list[FaceSet]:
    """Read every Mesh and implicit Cube/Sphere/Cylinder/Cone of a stage as world FaceSets.

    Parameters
    ----------
    path_or_stage
        A USD file (``.usd``, ``.usda``, ``.usdc``, ``.usdz``) or an open stage.
    time
        The time code at which points, transforms and primvars are read.
    subset_family
        The GeomSubset family that splits meshes (see the module docstring for the default).
    allow_outside
        Let the file's sublayers, references, payloads and clips lead outside its folder
        (by default they are refused: :mod:`usd_artbody.formats.usd.assets`). Not used when
        an open stage is given.

    Returns
    -------
    list of FaceSet
        In stage traversal order (subsets of a mesh in their child order, then the remainder),
        with unique names.

    Raises
    ------
    UsdMeshError
        If the file cannot be opened, or a Mesh or subset is malformed.
    OutsideAssetError
        If an arc of the file leads outside its folder (without *allow_outside*).

    Warns
    -----
    UsdMeshWarning
        For skipped gprims, empty meshes and badly sized primvars.
    """
    stage, source = _open(path_or_stage, allow_outside)
    time = time if isinstance(time, Usd.TimeCode) else Usd.TimeCode(float(time))
    reader = _Reader(stage, source, time, subset_family)
    predicate = Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)
    for prim in Usd.PrimRange.Stage(stage, predicate):
        reader.read(prim)
    for name, fs in zip(
        unique_names([f.name for f in reader.facesets]), reader.facesets, strict=True
    ):
        fs.name = name
    for message in reader.messages():
        warnings.warn(message, UsdMeshWarning, stacklevel=2)
    return reader.facesets


def read_prim_facesets(
    stage: Usd.Stage,
    prim: Usd.Prim,
    time: Usd.TimeCode | float = Usd.TimeCode.Default(),  # noqa: B008 (immutable value)
) -> list[FaceSet]:
    """The world-space FaceSet of one Mesh (whole: its GeomSubsets do not split it) or
    implicit Cube/Sphere/Cylinder/Cone prim, as :func:`load_usd_meshes` reads it; empty for
    other prims and for meshes without faces (with a :class:`UsdMeshWarning`)."""
    layer = stage.GetRootLayer()
    time = time if isinstance(time, Usd.TimeCode) else Usd.TimeCode(float(time))
    reader = _Reader(stage, layer.realPath or layer.identifier, time, None, split_subsets=False)
    reader.read(prim)
    for message in reader.messages():
        warnings.warn(message, UsdMeshWarning, stacklevel=2)
    return reader.facesets


def _open(
    path_or_stage: str | os.PathLike[str] | Usd.Stage, allow_outside: bool
) -> tuple[Usd.Stage, str]:
    if isinstance(path_or_stage, Usd.Stage):
        layer = path_or_stage.GetRootLayer()
        return path_or_stage, layer.realPath or layer.identifier
    source = os.fspath(path_or_stage)
    return open_input_stage(source, allow_outside=allow_outside, error=UsdMeshError), source


def _world_matrix(cache: UsdGeom.XformCache, prim: Usd.Prim) -> np.ndarray:
    """The prim's column-vector local-to-world matrix."""
    return from_gf(cache.GetLocalToWorldTransform(prim))


def _to_world(points: np.ndarray, matrix: np.ndarray) -> np.ndarray:
    """Points (N, 3) through a column-vector matrix: ``(M @ p^T)^T``."""
    return points @ matrix[:3, :3].T + matrix[:3, 3]


class _Reader:
    def __init__(
        self,
        stage: Usd.Stage,
        source: str,
        time: Usd.TimeCode,
        family: str | None,
        split_subsets: bool = True,
    ) -> None:
        self.split_subsets = split_subsets
        self.stage = stage
        self.source = source
        self.time = time
        self.family = family
        self.cache = UsdGeom.XformCache(time)
        self.facesets: list[FaceSet] = []
        self.skipped: dict[str, tuple[int, str]] = {}
        self.notes: list[str] = []

    def messages(self) -> list[str]:
        out = [f"{self.source}: {note}" for note in self.notes]
        for type_name, (count, first) in self.skipped.items():
            out.append(f"{self.source}: skipped {count} {type_name} prim(s), first {first}")
        return out

    def error(self, message: str, prim_path: Sdf.Path | str) -> UsdMeshError:
        return UsdMeshError(message, self.source, None, str(prim_path))

    def read(self, prim: Usd.Prim) -> None:
        if prim.IsA(UsdGeom.Mesh):
            self._mesh(UsdGeom.Mesh(prim))
        elif prim.GetTypeName() in _IMPLICIT and prim.IsA(UsdGeom.Gprim):
            self._implicit(prim)
        elif prim.IsA(UsdGeom.Gprim):
            count, first = self.skipped.get(prim.GetTypeName(), (0, str(prim.GetPath())))
            self.skipped[prim.GetTypeName()] = (count + 1, first)

    # -- meshes ---------------------------------------------------------------------------------

    def _mesh(self, mesh: UsdGeom.Mesh) -> None:
        prim = mesh.GetPrim()
        path = prim.GetPath()
        t = self.time
        points = _array(mesh.GetPointsAttr().Get(t), np.float64).reshape(-1, 3)
        counts = _array(mesh.GetFaceVertexCountsAttr().Get(t), np.int64)
        indices = _array(mesh.GetFaceVertexIndicesAttr().Get(t), np.int64)
        if len(counts) == 0:
            self.notes.append(f"mesh {path} has no faces; skipped")
            return
        if int(counts.sum()) != len(indices):
            raise self.error(
                f"faceVertexCounts add up to {int(counts.sum())}, there are {len(indices)} "
                "faceVertexIndices",
                path,
            )
        if counts.min() < 3:
            face = int(np.argmax(counts < 3))
            raise self.error(f"face {face} has {counts[face]} vertices (needs 3)", path)
        if len(indices) and (indices.min() < 0 or indices.max() >= len(points)):
            bad = int(np.argmax((indices < 0) | (indices >= len(points))))
            raise self.error(
                f"faceVertexIndices[{bad}] = {indices[bad]} is out of range ({len(points)} points)",
                path,
            )
        if not np.isfinite(points).all():
            raise self.error("points are not finite", path)
        matrix = _world_matrix(self.cache, prim)
        linear = matrix[:3, :3]
        world = _to_world(points, matrix)
        orientation = mesh.GetOrientationAttr().Get(t) or UsdGeom.Tokens.rightHanded
        if np.linalg.det(linear) < 0:
            orientation = "leftHanded" if orientation == "rightHanded" else "rightHanded"
        sizes = {
            "constant": 1,
            "uniform": len(counts),
            "vertex": len(points),
            "varying": len(points),
            "faceVarying": len(indices),
        }
        normals = self._normals(mesh, sizes, linear)
        display = self._primvar(mesh.GetDisplayColorPrimvar(), sizes, path, "displayColor")
        winding = str(orientation)
        ancestors = tuple(str(p.name) for p in path.GetParentPath().GetPrefixes())
        starts = np.cumsum(counts) - counts
        subsets = self._subsets(mesh)
        if not subsets:
            color, colors = _split_colors(display)
            self.facesets.append(
                FaceSet(
                    name=prim.GetName(),
                    points=world,
                    face_vertex_counts=counts,
                    face_vertex_indices=indices,
                    color=color,
                    normals=normals[0] if normals else None,
                    normals_interpolation=normals[1] if normals else None,
                    node_path=str(path),
                    group_path=ancestors,
                    colors=colors[0] if colors else None,
                    colors_interpolation=colors[1] if colors else None,
                    orientation=winding,
                    source_file=self.source,
                )
            )
            return
        in_subset = np.zeros(len(counts), dtype=bool)
        parts: list[tuple[str, str, tuple[str, ...], np.ndarray]] = []
        for subset in subsets:
            faces = _array(subset.GetIndicesAttr().Get(t), np.int64)
            if len(faces) and (faces.min() < 0 or faces.max() >= len(counts)):
                raise self.error(
                    f"subset face index out of range ({len(counts)} faces)",
                    subset.GetPath(),
                )
            in_subset[faces] = True
            name = subset.GetPrim().GetName()
            parts.append((name, f"{path}:{name}", (*ancestors, prim.GetName()), faces))
        rest = np.flatnonzero(~in_subset)
        if len(rest):
            parts.append((prim.GetName(), str(path), ancestors, rest))
        for name, node_path, group_path, faces in parts:
            corners = face_corners(starts[faces], counts[faces])
            corner_points = indices[corners]
            used = np.unique(corner_points)
            pick = {"constant": None, "uniform": faces, "vertex": used, "faceVarying": corners}
            sub_normals = _pick(normals, pick)
            color, colors = _split_colors(_pick(display, pick))
            self.facesets.append(
                FaceSet(
                    name=name,
                    points=world[used],
                    face_vertex_counts=counts[faces],
                    face_vertex_indices=np.searchsorted(used, corner_points),
                    color=color,
                    normals=sub_normals[0] if sub_normals else None,
                    normals_interpolation=sub_normals[1] if sub_normals else None,
                    node_path=node_path,
                    group_path=group_path,
                    colors=colors[0] if colors else None,
                    colors_interpolation=colors[1] if colors else None,
                    orientation=winding,
                    source_file=self.source,
                )
            )

    def _subsets(self, mesh: UsdGeom.Mesh) -> list[UsdGeom.Subset]:
        if not self.split_subsets:
            return []
        subsets = [
            s
            for s in UsdGeom.Subset.GetAllGeomSubsets(UsdGeom.Imageable(mesh.GetPrim()))
            if s.GetElementTypeAttr().Get() == UsdGeom.Tokens.face
        ]
        if not subsets:
            return []
        families = sorted({s.GetFamilyNameAttr().Get() or "" for s in subsets})
        family = self.family
        if family is None:
            if len(families) == 1:
                family = families[0]
            else:
                family = "materialBind" if "materialBind" in families else families[0]
                others = ", ".join(repr(f) for f in families if f != family)
                self.notes.append(
                    f"mesh {mesh.GetPath()}: split by subset family {family!r}, ignoring {others}"
                )
        return [s for s in subsets if (s.GetFamilyNameAttr().Get() or "") == family]

    def _normals(
        self, mesh: UsdGeom.Mesh, sizes: dict[str, int], linear: np.ndarray
    ) -> tuple[np.ndarray, str] | None:
        path = mesh.GetPath()
        primvar = UsdGeom.PrimvarsAPI(mesh.GetPrim()).GetPrimvar("normals")
        if primvar and primvar.HasAuthoredValue():
            found = self._primvar(primvar, sizes, path, "primvars:normals")
        else:
            values = mesh.GetNormalsAttr().Get(self.time)
            found = None
            if values is not None and len(values):
                interp = str(mesh.GetNormalsInterpolation())
                found = self._sized(_array(values, np.float64), interp, sizes, path, "normals")
        if found is None:
            return None
        values, interpolation = found
        try:
            values = values @ np.linalg.inv(linear)  # inverse transpose: (L^-T n^T)^T = n L^-1
        except np.linalg.LinAlgError:
            self.notes.append(f"mesh {path}: singular world matrix; normals dropped")
            return None
        lengths = np.linalg.norm(values, axis=1, keepdims=True)
        values = np.divide(values, lengths, out=values, where=lengths > 0)
        return values, interpolation

    def _primvar(
        self, primvar: UsdGeom.Primvar, sizes: dict[str, int], path: Sdf.Path, what: str
    ) -> tuple[np.ndarray, str] | None:
        if not primvar or not primvar.HasAuthoredValue():
            return None
        values = primvar.ComputeFlattened(self.time)
        if values is None or len(values) == 0:
            return None
        interp = str(primvar.GetInterpolation())
        return self._sized(_array(values, np.float64), interp, sizes, path, what)

    def _sized(
        self,
        values: np.ndarray,
        interpolation: str,
        sizes: dict[str, int],
        path: Sdf.Path,
        what: str,
    ) -> tuple[np.ndarray, str] | None:
        values = values.reshape(-1, 3) if values.size % 3 == 0 else values
        if interpolation not in sizes or values.ndim != 2 or len(values) != sizes[interpolation]:
            self.notes.append(
                f"mesh {path}: {what} has {len(values)} values for {interpolation!r} "
                "interpolation; dropped"
            )
            return None
        return values, "vertex" if interpolation == "varying" else interpolation

    # -- implicit shapes ----------------------------------------------------------------------

    def _implicit(self, prim: Usd.Prim) -> None:
        t = self.time
        kind = prim.GetTypeName()
        path = prim.GetPath()
        points, counts, indices, params = implicit_shape(prim, t)
        if not all(np.isfinite(v) for v in params.values() if isinstance(v, float)):
            raise self.error(f"{kind} has a non-finite size", path)
        matrix = _world_matrix(self.cache, prim)
        display = UsdGeom.Gprim(prim).GetDisplayColorPrimvar()
        color = None
        if display and display.HasAuthoredValue():
            values = display.ComputeFlattened(t)
            if values is not None and len(values):
                c = values[0]
                color = (float(c[0]), float(c[1]), float(c[2]))
        orientation = "leftHanded" if np.linalg.det(matrix[:3, :3]) < 0 else "rightHanded"
        self.facesets.append(
            FaceSet(
                name=prim.GetName(),
                points=_to_world(points, matrix),
                face_vertex_counts=counts,
                face_vertex_indices=indices,
                color=color,
                orientation=orientation,
                source_file=self.source,
                node_path=str(path),
                group_path=tuple(str(p.name) for p in path.GetParentPath().GetPrefixes()),
                primitive={"type": kind, **params, "matrix": matrix},
            )
        )


def implicit_shape(
    prim: Usd.Prim,
    time: Usd.TimeCode | float = Usd.TimeCode.Default(),  # noqa: B008 (immutable value)
) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
    """Tessellate an implicit Cube/Sphere/Cylinder/Cone prim in its **own** space (no
    transform applied), at *time*, as :func:`load_usd_meshes` does.

    Returns
    -------
    (points, counts, indices, params)
        ``params`` is ``{"size"}`` or ``{"radius"[, "height", "axis"]}`` as read.

    Raises
    ------
    ValueError
        If *prim* is none of the four shapes.
    """
    t = time if isinstance(time, Usd.TimeCode) else Usd.TimeCode(float(time))
    kind = prim.GetTypeName()
    params: dict[str, Any]
    if kind == "Cube":
        size = float(UsdGeom.Cube(prim).GetSizeAttr().Get(t))
        points, counts, indices = tessellate.box(size, size, size)
        params = {"size": size}
    elif kind == "Sphere":
        radius = float(UsdGeom.Sphere(prim).GetRadiusAttr().Get(t))
        points, counts, indices = tessellate.sphere(radius, tessellate.USD, "Z")
        params = {"radius": radius}
    elif kind in ("Cylinder", "Cone"):
        shape = UsdGeom.Cylinder(prim) if kind == "Cylinder" else UsdGeom.Cone(prim)
        radius = float(shape.GetRadiusAttr().Get(t))
        height = float(shape.GetHeightAttr().Get(t))
        axis = str(shape.GetAxisAttr().Get(t))
        maker = tessellate.cylinder if kind == "Cylinder" else tessellate.cone
        points, counts, indices = maker(radius, height, tessellate.USD, axis=axis)
        params = {"radius": radius, "height": height, "axis": axis}
    else:
        raise ValueError(f"{prim.GetPath()}: {kind or 'typeless'} is no implicit shape")
    return points, counts, indices, params


def _array(value: Any, dtype: type) -> np.ndarray:
    if value is None:
        return np.zeros(0, dtype=dtype)
    return np.asarray(value, dtype=dtype)


def _pick(
    primvar: tuple[np.ndarray, str] | None, pick: dict[str, np.ndarray | None]
) -> tuple[np.ndarray, str] | None:
    """Restrict a (values, interpolation) primvar to a subset's faces / points / corners."""
    if primvar is None:
        return None
    values, interpolation = primvar
    index = pick[interpolation]
    return (values if index is None else values[index]), interpolation


def _split_colors(
    display: tuple[np.ndarray, str] | None,
) -> tuple[tuple[float, float, float] | None, tuple[np.ndarray, str] | None]:
    """(color, (colors, interpolation)) from a displayColor primvar."""
    if display is None or len(display[0]) == 0:
        return None, None
    values, interpolation = display
    first = (float(values[0, 0]), float(values[0, 1]), float(values[0, 2]))
    if interpolation == "constant" or np.all(values == values[0]):
        return first, None
    return first, (values, interpolation)
