"""Writing FaceSets to a stage: Mesh prims (or implicit Cube/Sphere/Cylinder/Cone prims) with
colour, a bound UsdPreviewSurface material, normals, orientation, extent and provenance.

Used by ``artbody import`` (geometry under ``/<Body>/Geom``) and by binding (pieces under
their joints, points in the joint's frame). Arrays go to USD in one call each (``Vt.*Array.
FromNumpy``). :func:`read_facesets` reads what ``import`` wrote back, with its provenance, for
``bind`` without a GEOMETRY file.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, UsdShade, Vt

from usd_artbody.formats.names import prim_names
from usd_artbody.model import schema as S
from usd_artbody.model.faceset import FaceSet
from usd_artbody.stage.matrices import to_gf

LOOKS = "Looks"


def material_for(stage: Usd.Stage, scope: Sdf.Path, color: Sequence[float]) -> UsdShade.Material:
    """The UsdPreviewSurface material of one diffuse colour under *scope* (made once)."""
    rgb = tuple(float(np.clip(c, 0.0, 1.0)) for c in color)
    name = "Color_" + "".join(f"{round(c * 255):02x}" for c in rgb)
    path = scope.AppendChild(name)
    prim = stage.GetPrimAtPath(path)
    if prim:
        return UsdShade.Material(prim)
    UsdGeom.Scope.Define(stage, scope)
    mat = UsdShade.Material.Define(stage, path)
    shader = UsdShade.Shader.Define(stage, path.AppendChild("PreviewSurface"))
    shader.CreateIdAttr("UsdPreviewSurface")
    shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(*rgb))
    shader.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(0.6)
    mat.CreateSurfaceOutput().ConnectToSource(shader.ConnectableAPI(), "surface")
    return mat


def _bind(stage: Usd.Stage, prim: Usd.Prim, color, looks: Sdf.Path | None) -> None:
    if color is None or looks is None:
        return
    UsdShade.MaterialBindingAPI.Apply(prim).Bind(material_for(stage, looks, color))


def record_source(
    prim: Usd.Prim,
    fs: FaceSet,
    face_indices: np.ndarray | None = None,
    case: str = "unbound",
    bind_flag: int = 0,
) -> None:
    """Apply ArtSkinAPI and author the faceset's provenance on *prim*: its source file,
    faceset and node, and the source index of each face (*face_indices*: the prim's faces among
    the faceset's, all of them when None; mapped through ``fs.source_faces`` when the faceset
    was itself read back from a stage)."""
    prim.ApplyAPI(S.SKIN_API)
    vt = Sdf.ValueTypeNames
    prim.CreateAttribute(S.SOURCE_FILE, vt.String, False).Set(str(fs.source_file))
    prim.CreateAttribute(S.SOURCE_FACESET, vt.String, False).Set(fs.name)
    prim.CreateAttribute(S.SOURCE_NODE, vt.String, False).Set(fs.node_path)
    idx = np.arange(fs.face_count) if face_indices is None else np.asarray(face_indices)
    if fs.source_faces is not None:
        idx = fs.source_faces[idx]
    prim.CreateAttribute(S.SOURCE_FACE_INDICES, vt.IntArray, False).Set(
        Vt.IntArray.FromNumpy(np.ascontiguousarray(idx, dtype=np.int32))
    )
    prim.CreateAttribute(S.CONNECTION_CASE, vt.Token, False, Sdf.VariabilityUniform).Set(case)
    if bind_flag:
        prim.CreateAttribute(S.BIND_FLAG, vt.Int, False).Set(int(bind_flag))


def author_mesh(
    stage: Usd.Stage,
    path: Sdf.Path,
    points: np.ndarray,
    counts: np.ndarray,
    indices: np.ndarray,
    *,
    color: Sequence[float] | None = None,
    normals: np.ndarray | None = None,
    normals_interpolation: str | None = None,
    orientation: str = "rightHanded",
    looks: Sdf.Path | None = None,
) -> UsdGeom.Mesh:
    """Define a Mesh prim from arrays (points in the prim's parent space)."""
    mesh = UsdGeom.Mesh.Define(stage, path)
    pts = np.ascontiguousarray(points, dtype=np.float32)
    mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(pts))
    mesh.CreateFaceVertexCountsAttr(
        Vt.IntArray.FromNumpy(np.ascontiguousarray(counts, dtype=np.int32))
    )
    mesh.CreateFaceVertexIndicesAttr(
        Vt.IntArray.FromNumpy(np.ascontiguousarray(indices, dtype=np.int32))
    )
    if len(pts):
        lo, hi = pts.min(axis=0), pts.max(axis=0)
    else:
        lo = hi = np.zeros(3, dtype=np.float32)
    mesh.CreateExtentAttr(Vt.Vec3fArray([Gf.Vec3f(*map(float, lo)), Gf.Vec3f(*map(float, hi))]))
    mesh.CreateOrientationAttr(orientation)
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    if normals is not None and normals_interpolation in ("vertex", "faceVarying", "uniform"):
        attr = mesh.CreateNormalsAttr(
            Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(normals, dtype=np.float32))
        )
        mesh.SetNormalsInterpolation(normals_interpolation)
        assert attr
    if color is not None:
        mesh.CreateDisplayColorAttr(Vt.Vec3fArray([Gf.Vec3f(*map(float, color))]))
    _bind(stage, mesh.GetPrim(), color, looks)
    return mesh


def _primitive_prim(stage: Usd.Stage, path: Sdf.Path, fs: FaceSet, looks) -> Usd.Prim | None:
    """An implicit prim for a tessellated Inventor primitive, or None if unsupported."""
    prim_info = fs.primitive or {}
    kind = prim_info.get("type")
    matrix = prim_info.get("matrix")
    if kind not in ("Cube", "Sphere", "Cylinder", "Cone") or matrix is None:
        return None
    full = {"Cylinder": {"SIDES", "TOP", "BOTTOM"}, "Cone": {"SIDES", "BOTTOM"}}
    if kind in full and set(prim_info.get("parts", full[kind])) != full[kind]:
        return None  # an open cylinder or cone is no USD implicit prim: keep the mesh
    m = np.asarray(matrix, dtype=np.float64)
    if kind == "Cube":
        # Inventor's width, height, depth; a USD Cube's one edge length
        size = np.broadcast_to(
            np.asarray(prim_info.get("size", (2.0, 2.0, 2.0)), dtype=np.float64), (3,)
        )
        geom = UsdGeom.Cube.Define(stage, path)
        geom.CreateSizeAttr(1.0)
        m = m @ np.diag([*size, 1.0])  # column vectors: scale first
        half = 0.5
    elif kind == "Sphere":
        geom = UsdGeom.Sphere.Define(stage, path)
        r = float(prim_info.get("radius", 1.0))
        geom.CreateRadiusAttr(r)
        half = r
    else:
        cls = UsdGeom.Cylinder if kind == "Cylinder" else UsdGeom.Cone
        geom = cls.Define(stage, path)
        r = float(prim_info.get("radius", prim_info.get("bottomRadius", 1.0)))
        h = float(prim_info.get("height", 2.0))
        geom.CreateRadiusAttr(r)
        geom.CreateHeightAttr(h)
        axis = str(prim_info.get("axis", "Y"))  # Inventor's are along Y
        geom.CreateAxisAttr(axis)
        half = None
        corner = [r, r, r]
        corner["XYZ".index(axis)] = h / 2
        geom.CreateExtentAttr(Vt.Vec3fArray([Gf.Vec3f(*(-c for c in corner)), Gf.Vec3f(*corner)]))
    if half is not None:
        geom.CreateExtentAttr(Vt.Vec3fArray([Gf.Vec3f(-half), Gf.Vec3f(half)]))
    geom.AddTransformOp().Set(to_gf(m))
    if fs.color is not None:
        geom.CreateDisplayColorAttr(Vt.Vec3fArray([Gf.Vec3f(*fs.color)]))
    _bind(stage, geom.GetPrim(), fs.color, looks)
    return geom.GetPrim()


def author_facesets(
    stage: Usd.Stage,
    parent: Sdf.Path,
    facesets: Sequence[FaceSet],
    *,
    looks: Sdf.Path | None = None,
    keep_primitives: bool = False,
) -> list[Sdf.Path]:
    """Write each FaceSet as a child of *parent* (points as they are: world space when the
    parent chain is identity). Returns the prim paths, in faceset order."""
    UsdGeom.Scope.Define(stage, parent) if not stage.GetPrimAtPath(parent) else None
    taken = [c.GetName() for c in stage.GetPrimAtPath(parent).GetChildren()]
    names = prim_names([fs.name for fs in facesets], taken)
    # Make every new prim's spec in one change block first: defined one by one through the Usd
    # API, each new sibling recomposes the parent's children, quadratic in the faceset count.
    layer = stage.GetEditTarget().GetLayer()
    with Sdf.ChangeBlock():
        for name in names:
            spec = Sdf.CreatePrimInLayer(layer, parent.AppendChild(name))
            spec.specifier = Sdf.SpecifierDef
    paths = []
    for fs, name in zip(facesets, names, strict=True):
        path = parent.AppendChild(name)
        prim = _primitive_prim(stage, path, fs, looks) if keep_primitives else None
        if prim is None:
            prim = author_mesh(
                stage,
                path,
                fs.points,
                fs.face_vertex_counts,
                fs.face_vertex_indices,
                color=fs.color,
                normals=fs.normals,
                normals_interpolation=fs.normals_interpolation,
                orientation=fs.orientation,
                looks=looks,
            ).GetPrim()
        record_source(prim, fs)
        paths.append(path)
    return paths


def read_facesets(stage: Usd.Stage, parent: Sdf.Path) -> list[tuple[Sdf.Path, FaceSet]]:
    """The facesets below *parent* (a body's ``Geom``, as :func:`author_facesets` wrote them),
    each with the path of its prim, in prim order.

    Every Mesh and implicit Cube/Sphere/Cylinder/Cone prim below *parent* (active, defined)
    is one FaceSet in world space (:func:`~usd_artbody.formats.usd.meshes.read_prim_facesets`:
    its GeomSubsets do not split it), with its colour, normals and orientation. Its provenance
    is the prim's ArtSkinAPI one when it has it: the faceset's name, source file and node are
    the ``artbody:sourceFaceset``, ``sourceFile`` and ``sourceNode`` of the prim, and
    ``source_faces`` its ``artbody:sourceFaceIndices``, so pieces bound from it point at the
    original file's faces. (An implicit prim is tessellated here as USD defines it, which is
    not the tessellation the source file gave: its face indices are then kept only if their
    count matches.) A prim without provenance is its own source: the stage's file, the prim's
    name and path.
    """
    from usd_artbody.formats.usd.meshes import read_prim_facesets
    from usd_artbody.stage.authoring import has_api

    root = stage.GetPrimAtPath(parent)
    if not root:
        return []
    out = []
    for prim in Usd.PrimRange(root):
        if not prim.IsA(UsdGeom.Gprim):
            continue
        found = read_prim_facesets(stage, prim)
        if not found:
            continue
        (fs,) = found
        if has_api(prim, S.SKIN_API):
            fs.name = _authored(prim, S.SOURCE_FACESET) or fs.name
            fs.source_file = _authored(prim, S.SOURCE_FILE) or fs.source_file
            fs.node_path = _authored(prim, S.SOURCE_NODE) or fs.node_path
            faces = _authored(prim, S.SOURCE_FACE_INDICES)
            if faces is not None and len(faces) == fs.face_count:
                fs.source_faces = np.asarray(faces, dtype=np.int32)
        out.append((prim.GetPath(), fs))
    return out


def _authored(prim: Usd.Prim, name: str):
    attr = prim.GetAttribute(name)
    return attr.Get() if attr and attr.HasAuthoredValue() else None
