"""glTF 2.0 reader: meshes as FaceSets, and skins (joint trees, bind matrices, weights).

Pure Python and numpy: the JSON, the GLB container, buffers, bufferViews and accessors are
parsed here, not by trimesh (which tests use as an independent reference).

Conventions
-----------
- **Matrices** in this module are 4x4 in glTF's own *column-vector* convention:
  ``p' = M @ [x, y, z, 1]``, translation in the last column; a child's world matrix is
  ``world[parent] @ local`` (the package's convention; USD's Gf matrices are the transpose).
  A node's local matrix is its ``matrix``, else ``T @ R @ S`` from translation, rotation
  (unit quaternion ``x, y, z, w``) and scale.
- **Which meshes**: the nodes of the default scene (``scene``, else the first scene, else every
  root node), depth first in children order; one FaceSet per primitive of each mesh node, so a
  mesh instanced by two nodes gives two sets of FaceSets.
- **Node paths** are ``node[n]/mesh[m]/primitive[p]`` with glTF's own array indices;
  ``group_path`` holds the names of the node and its named ancestors, root first.
- **Names**: the mesh's name, else the node's, else ``mesh_<m>``; made unique over the file with
  ``_1``, ``_2``... suffixes (see :func:`usd_artbody.formats.names.unique_names`).
- **Order**: points are the primitive's own vertices in accessor order (nothing merged or
  dropped) and face ``i`` is triangle ``i`` of the primitive: indices ``3i..3i+2`` for
  TRIANGLES, and glTF's formulas for TRIANGLE_STRIP and TRIANGLE_FAN. POINTS and LINES
  primitives have no faces and are skipped with a :class:`GltfWarning`.
- **Space**: a primitive of an unskinned node is carried to world space by the node's world
  matrix (normals by its inverse transpose); a mirroring matrix (negative determinant) makes
  the FaceSet ``"leftHanded"``, as glTF's winding rule says. A primitive of a *skinned* node
  is placed as the specification says: the node's own transform is ignored and each vertex
  goes to ``sum_k w_k * world[joint_k] @ inverseBind[joint_k] @ v`` with the joints' rest
  (node) world matrices, i.e. the skin at rest in world space. :func:`load_gltf_meshes`
  returns that, and so does :attr:`SkinnedFaceSet.faceset`; the stored bind-space points
  are :attr:`SkinnedFaceSet.bind_points`. World space is glTF's: Y up, metres,
  nothing guessed from the model's shape.
- **Colour**: ``color`` is the material's ``baseColorFactor`` (rgb), None without a material;
  ``COLOR_0`` gives per-vertex ``colors`` (times the factor). Normals are ``NORMAL``, per
  vertex. Textures are not read.
- **Accessors**: every componentType, ``normalized`` (glTF's int-to-float rules), byteStride,
  matrix column padding, accessors without a bufferView (zeros) and sparse accessors.
  Buffers are the GLB ``BIN`` chunk, ``data:`` URIs (base64) or files relative to the glTF
  file's folder; an absolute path, a URL or a path leading outside the folder is refused.

Bad input raises :class:`GltfError` naming the file, the place (``line L:C`` of the JSON,
``byte N`` of a GLB) and the JSON object (``accessor[3]``, ``node[7]``...).
"""

from __future__ import annotations

import base64
import binascii
import heapq
import json
import os
import struct
import urllib.parse
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pxr import Tf

from usd_artbody.errors import InputError
from usd_artbody.formats.names import unique_names
from usd_artbody.formats.opener import read_input
from usd_artbody.formats.resolver import AssetFolder, OutsideFolder
from usd_artbody.model.faceset import FaceSet

_GLB_MAGIC = b"glTF"
_CHUNK_JSON = 0x4E4F534A
_CHUNK_BIN = 0x004E4942

_COMPONENT_DTYPES: dict[int, np.dtype[Any]] = {
    5120: np.dtype("<i1"),
    5121: np.dtype("<u1"),
    5122: np.dtype("<i2"),
    5123: np.dtype("<u2"),
    5125: np.dtype("<u4"),
    5126: np.dtype("<f4"),
}
_NORMALIZE_DIVISORS = {5120: 127.0, 5121: 255.0, 5122: 32767.0, 5123: 65535.0}
_TYPE_SHAPES: dict[str, tuple[int, ...]] = {
    "SCALAR": (),
    "VEC2": (2,),
    "VEC3": (3,),
    "VEC4": (4,),
    "MAT2": (2, 2),
    "MAT3": (3, 3),
    "MAT4": (4, 4),
}
_TRIANGLES, _TRIANGLE_STRIP, _TRIANGLE_FAN = 4, 5, 6
_MODE_NAMES = {0: "POINTS", 1: "LINES", 2: "LINE_LOOP", 3: "LINE_STRIP"}
_UNSUPPORTED_REQUIRED = ("KHR_draco_mesh_compression", "EXT_meshopt_compression")

WEIGHT_SUM_TOLERANCE = 2e-3
"""How far a vertex's weights may sum from one before they are renormalised with a warning."""

MAX_ACCESSOR_ELEMENTS = 1 << 28
"""Largest ``count`` accepted for an accessor that has no bufferView (it is allocated)."""


class GltfError(InputError):
    """A glTF or GLB file could not be read.

    The message names the file, the place in it (``line L:C`` of the JSON text or ``byte N``
    of a GLB) when known, and the JSON object, e.g.
    ``man.glb: accessor[3]: needs 39276 bytes, bufferView[2] has 1200``.
    """


class GltfWarning(UserWarning):
    """Something in a glTF file was skipped while reading it."""


@dataclass(eq=False)
class SkinnedFaceSet:
    """A skinned mesh primitive: its FaceSet (in bind space) and per-vertex influences.

    Parameters
    ----------
    faceset
        The primitive's geometry, skinned at rest in world space (what
        :func:`load_gltf_meshes` gives).
    joints
        (N, 4k) int32 joint indices per point, into :attr:`GltfSkin.joint_names` (not the
        file's ``skin.joints`` order); k = the number of ``JOINTS_n`` sets, usually 1.
    weights
        (N, 4k) float64 weights matching ``joints``; rows that do not sum to one (beyond
        :data:`WEIGHT_SUM_TOLERANCE`) are renormalised with a :class:`GltfWarning`.
    bind_points
        (N, 3) the points as stored, in the skeleton's bind space (what the inverse bind
        matrices apply to).
    """

    faceset: FaceSet
    joints: np.ndarray
    weights: np.ndarray
    bind_points: np.ndarray


@dataclass(eq=False)
class GltfSkin:
    """A glTF skin: the joint tree, its rest and bind transforms and the meshes it deforms.

    All matrices are 4x4 in column-vector convention (``p' = M @ p``); arrays indexed by joint
    are in :attr:`joint_names` order, which is topological (parents before children).

    Parameters
    ----------
    name
        The skin's name, or ``skin_<index>``.
    source_file
        The file read.
    skin_index
        Index of the skin in the file's ``skins``.
    joint_names
        Unique valid USD identifiers (``Tf.MakeValidIdentifier``, then ``_1``... suffixes); an
        unnamed joint node is called ``joint_<node>``.
    joint_source_names
        The nodes' own names ("" when unnamed).
    joint_nodes
        (n,) int node index of each joint.
    skin_order
        (n,) int position of each joint in the file's ``skin.joints`` list (JOINTS_0 values
        are positions in that list; :attr:`SkinnedFaceSet.joints` are remapped).
    parents
        (n,) int index of the nearest ancestor node that is a joint of this skin, -1 for roots;
        ``parents[j] < j``.
    rest_local
        (n, 4, 4) each joint node's own local matrix (TRS or ``matrix``) relative to its parent
        *node*. Equal to ``rest_world[parents[j]]^-1 @ rest_world[j]`` unless non-joint nodes
        sit between a joint and its parent joint.
    rest_world
        (n, 4, 4) world matrices of the joint nodes at rest (the nodes' own transforms),
        including every ancestor, joint or not.
    inverse_bind
        (n, 4, 4) the inverse bind matrices (identity when the skin has none).
    bind_world
        (n, 4, 4) ``inv(inverse_bind)``: where each joint was when the mesh was bound, in the
        space of the skinned meshes' points.
    skeleton_node
        The skin's ``skeleton`` node index, or None.
    bind_to_world
        (4, 4) the rigid placement of bind space in the file's world space at rest, when there
        is one: ``rest_world[j] @ inverse_bind[j]``, if it is the same matrix for every joint
        (then the skinned meshes at rest are ``bind_to_world`` applied to their points, and
        ``rest_world = bind_to_world @ bind_world``); None when the rest pose is not the bind
        pose. E.g. CesiumMan's bind space is its ``Armature`` node's space (Z up).
    meshes
        One :class:`SkinnedFaceSet` per primitive of every node (in the default scene) that
        uses this skin, in traversal order.
    """

    name: str
    source_file: str
    skin_index: int
    joint_names: list[str]
    joint_source_names: list[str]
    joint_nodes: np.ndarray
    skin_order: np.ndarray
    parents: np.ndarray
    rest_local: np.ndarray
    rest_world: np.ndarray
    inverse_bind: np.ndarray
    bind_world: np.ndarray
    skeleton_node: int | None = None
    bind_to_world: np.ndarray | None = None
    meshes: list[SkinnedFaceSet] = field(default_factory=list)

    @property
    def joint_count(self) -> int:
        """Number of joints."""
        return len(self.joint_names)


# -- public API ---------------------------------------------------------------------------------


def load_gltf_meshes(path: str | os.PathLike[str], allow_outside: bool = False) -> list[FaceSet]:
    """Read every mesh primitive of a glTF/GLB file's default scene as a FaceSet.

    Parameters
    ----------
    path
        A ``.gltf`` (JSON) or ``.glb`` (binary container) file.
    allow_outside
        Let buffer URIs lead outside the file's folder (:mod:`usd_artbody.formats.resolver`).

    Returns
    -------
    list of FaceSet
        One per primitive per mesh node, in traversal order, with unique names; unskinned
        ones in world space, skinned ones in bind space (see the module docstring).

    Raises
    ------
    GltfError
        On any malformed input.

    Warns
    -----
    GltfWarning
        For primitives skipped (points, lines, no POSITION).
    """
    doc = Document.open(path, allow_outside)
    records = _read_scene_primitives(doc)
    for record in records:
        if record.skin is not None and record.joints is not None and record.weights is not None:
            mats = skin_rest_matrices(doc, record.skin)
            fs = record.faceset
            fs.points = _blend(mats, record.joints, record.weights, fs.points)
            if fs.normals is not None:
                fs.normals = _blend(mats, record.joints, record.weights, fs.normals, vectors=True)
    return [record.faceset for record in records]


def skin_rest_matrices(doc: Document, skin: int, world: np.ndarray | None = None) -> np.ndarray:
    """(n, 4, 4) ``world[joint] @ inverseBind`` per joint of *skin*, in the file's
    ``skin.joints`` order (what JOINTS_0 indexes); *world* defaults to the rest node worlds."""
    joints, ibm = _skin_joints_and_ibm(doc, skin)
    w = doc.graph().world if world is None else world
    return w[joints] @ ibm


def _blend(
    mats: np.ndarray,
    joints: np.ndarray,
    weights: np.ndarray,
    values: np.ndarray,
    vectors: bool = False,
) -> np.ndarray:
    """Linear blend skinning of points (or unit vectors, renormalised) by (n, 4, 4) *mats*."""
    blended = np.einsum("nk,nkij->nij", weights, mats[joints])
    if not vectors:
        return np.einsum("nij,nj->ni", blended[:, :3, :3], values) + blended[:, :3, 3]
    out = np.einsum("nij,nj->ni", np.linalg.inv(blended[:, :3, :3]).transpose(0, 2, 1), values)
    lengths = np.linalg.norm(out, axis=1, keepdims=True)
    return np.divide(out, lengths, out=out, where=lengths > 0)


def _skin_joints_and_ibm(doc: Document, skin: int) -> tuple[list[int], np.ndarray]:
    """A skin's joint nodes and inverse bind matrices, in the file's order, checked."""
    where = f"skin[{skin}]"
    spec = doc.obj(doc.array("skins")[skin], where)
    joints = doc.index_list(spec.get("joints"), "nodes", f"{where}.joints")
    if not joints:
        raise doc.error("has no joints", where)
    if len(set(joints)) != len(joints):
        raise doc.error("lists a joint node twice", where)
    ibm_ref = spec.get("inverseBindMatrices")
    if ibm_ref is None:
        return joints, np.tile(np.eye(4), (len(joints), 1, 1))
    index = doc.index(ibm_ref, "accessors", f"{where}.inverseBindMatrices")
    inverse_bind = doc.accessor(index, types=("MAT4",), floats=True)
    if len(inverse_bind) < len(joints):
        raise doc.error(
            f"has {len(inverse_bind)} inverse bind matrices for {len(joints)} joints",
            f"accessor[{index}]",
        )
    if not np.all(np.isfinite(inverse_bind)):
        raise doc.error("an inverse bind matrix is not finite", f"accessor[{index}]")
    return joints, inverse_bind[: len(joints)]


def load_gltf_skin(
    path: str | os.PathLike[str], skin: int = 0, allow_outside: bool = False
) -> GltfSkin:
    """Read one skin of a glTF/GLB file: joints, rest and bind matrices, skinned meshes.

    Parameters
    ----------
    path
        A ``.gltf`` or ``.glb`` file.
    skin
        Index into the file's ``skins``.
    allow_outside
        Let buffer URIs lead outside the file's folder.

    Returns
    -------
    GltfSkin

    Raises
    ------
    GltfError
        If the file is malformed, has no such skin, or its joints do not form a tree.
    """
    return read_skin(Document.open(path, allow_outside), skin)


def read_skin(doc: Document, skin: int) -> GltfSkin:
    """:func:`load_gltf_skin` on an open document."""
    skins = doc.array("skins")
    if not isinstance(skin, int) or not 0 <= skin < len(skins):
        raise doc.error(f"no skin {skin} (the file has {len(skins)})", "skins")
    where = f"skin[{skin}]"
    spec = doc.obj(skins[skin], where)
    joints, file_ibm = _skin_joints_and_ibm(doc, skin)
    graph = doc.graph()
    joint_set = {node: k for k, node in enumerate(joints)}

    def parent_joint(node: int) -> int:
        p = graph.parents[node]
        while p >= 0 and p not in joint_set:
            p = graph.parents[p]
        return joint_set[p] if p >= 0 else -1

    file_parents = [parent_joint(node) for node in joints]
    order = _topological_order(file_parents)
    new_index = np.empty(len(joints), dtype=np.int64)
    new_index[order] = np.arange(len(joints))
    parents = np.array(
        [new_index[file_parents[k]] if file_parents[k] >= 0 else -1 for k in order],
        dtype=np.int64,
    )
    joint_nodes = np.array([joints[k] for k in order], dtype=np.int64)

    inverse_bind = file_ibm[order]
    try:
        bind_world = np.linalg.inv(inverse_bind)
    except np.linalg.LinAlgError as exc:
        raise doc.error("an inverse bind matrix is singular", where) from exc

    source_names = [str(doc.node(n).get("name", "")) for n in joint_nodes]
    names = unique_names(
        [
            Tf.MakeValidIdentifier(s) if s else f"joint_{n}"
            for s, n in zip(source_names, joint_nodes, strict=True)
        ]
    )
    rest_world = graph.world[joint_nodes]
    placements = rest_world @ inverse_bind
    scale = max(1.0, float(np.abs(placements).max()))
    same = np.allclose(placements, placements[0], rtol=0.0, atol=1e-5 * scale)
    skeleton = spec.get("skeleton")
    meshes = []
    for record in _read_scene_primitives(doc):
        if record.skin != skin:
            continue
        joints_arr = new_index[record.joints] if record.joints is not None else None
        if joints_arr is None or record.joints is None or record.weights is None:
            raise doc.error("a skinned primitive needs JOINTS_0 and WEIGHTS_0", record.where)
        mats = graph.world[joints] @ file_ibm
        fs = record.faceset
        stored = fs.points
        fs.points = _blend(mats, record.joints, record.weights, stored)
        if fs.normals is not None:
            fs.normals = _blend(mats, record.joints, record.weights, fs.normals, vectors=True)
        meshes.append(SkinnedFaceSet(fs, joints_arr.astype(np.int32), record.weights, stored))
    return GltfSkin(
        name=str(spec.get("name") or f"skin_{skin}"),
        source_file=doc.source,
        skin_index=skin,
        joint_names=names,
        joint_source_names=source_names,
        joint_nodes=joint_nodes,
        skin_order=np.asarray(order, dtype=np.int64),
        parents=parents,
        rest_local=graph.local[joint_nodes],
        rest_world=rest_world,
        inverse_bind=inverse_bind,
        bind_world=bind_world,
        skeleton_node=doc.index(skeleton, "nodes", f"{where}.skeleton")
        if skeleton is not None
        else None,
        bind_to_world=placements[0].copy() if same else None,
        meshes=meshes,
    )


def node_worlds(parents: np.ndarray, local: np.ndarray) -> np.ndarray | None:
    """World matrices of every node: ``world[n] = world[parent[n]] @ local[n]`` (column
    vectors); None if the parents have a cycle. *local* may carry leading batch axes
    (``(..., nodes, 4, 4)``, e.g. one set per animation time)."""
    n_nodes = len(parents)
    world = np.full(local.shape, np.nan)
    done = np.zeros(n_nodes, dtype=bool)
    for n in range(n_nodes):
        chain = []
        p = n
        while p >= 0 and not done[p]:
            chain.append(p)
            if len(chain) > n_nodes:
                return None
            p = int(parents[p])
        above = (
            world[..., p, :, :] if p >= 0 else np.broadcast_to(np.eye(4), (*local.shape[:-3], 4, 4))
        )
        for c in reversed(chain):
            above = above @ local[..., c, :, :]
            world[..., c, :, :] = above
            done[c] = True
    return world


def node_local_matrix(node: dict[str, Any]) -> np.ndarray:
    """A glTF node's local matrix, column-vector convention.

    Parameters
    ----------
    node
        The node's JSON object: ``matrix`` (16 numbers, column-major), or any of
        ``translation``, ``rotation`` (quaternion x, y, z, w) and ``scale``.

    Returns
    -------
    numpy.ndarray
        (4, 4) float64 ``T @ R @ S`` (or the matrix).

    Raises
    ------
    ValueError
        If a field has the wrong length or is not numeric.
    """
    if "matrix" in node:
        m = np.asarray(node["matrix"], dtype=np.float64)
        if m.shape != (16,):
            raise ValueError("matrix needs 16 numbers")
        return m.reshape(4, 4).T.copy()
    t = np.asarray(node.get("translation", (0.0, 0.0, 0.0)), dtype=np.float64)
    q = np.asarray(node.get("rotation", (0.0, 0.0, 0.0, 1.0)), dtype=np.float64)
    s = np.asarray(node.get("scale", (1.0, 1.0, 1.0)), dtype=np.float64)
    if t.shape != (3,) or q.shape != (4,) or s.shape != (3,):
        raise ValueError("translation and scale need 3 numbers, rotation 4")
    norm = np.linalg.norm(q)
    if not np.isfinite(norm) or norm == 0.0:
        raise ValueError("rotation is not a unit quaternion")
    x, y, z, w = q / norm
    r = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    m = np.eye(4)
    m[:3, :3] = r * s
    m[:3, 3] = t
    return m


# -- the document -------------------------------------------------------------------------------


@dataclass
class _Graph:
    parents: np.ndarray  # (nodes,) parent node or -1
    local: np.ndarray  # (nodes, 4, 4)
    world: np.ndarray  # (nodes, 4, 4)


class Document:
    """The parsed JSON of one glTF file, with lazily loaded buffers (:meth:`open` it; the
    other readers of this package, animation and rig, work on it)."""

    def __init__(
        self,
        source: str,
        gltf: dict[str, Any],
        bin_chunk: bytes | None,
        allow_outside: bool = False,
    ) -> None:
        self.source = source
        self.assets = AssetFolder.of(source, allow_outside)
        self.gltf = gltf
        self.bin_chunk = bin_chunk
        self._buffers: dict[int, bytes] = {}
        self._graph: _Graph | None = None

    # construction

    @classmethod
    def open(cls, path: str | os.PathLike[str], allow_outside: bool = False) -> Document:
        source = os.fspath(path)
        data = read_input(source, GltfError)
        if data[:4] == _GLB_MAGIC:
            text, bin_chunk, json_offset = _split_glb(data, source)
        else:
            if not data.strip():
                raise GltfError("empty file", source)
            text, bin_chunk, json_offset = data, None, None
        gltf = _parse_json(text, source, json_offset)
        doc = cls(source, gltf, bin_chunk, allow_outside)
        doc._check_asset()
        return doc

    def _check_asset(self) -> None:
        asset = self.gltf.get("asset")
        if not isinstance(asset, dict) or not isinstance(asset.get("version"), str):
            raise self.error("no asset.version: not a glTF 2.0 file", "asset")
        major = asset["version"].split(".")[0]
        if major != "2":
            raise self.error(f"glTF version {asset['version']} is not supported", "asset")
        required = self.gltf.get("extensionsRequired", [])
        for name in required if isinstance(required, list) else []:
            if name in _UNSUPPORTED_REQUIRED:
                raise self.error(f"required extension {name} is not supported", "asset")

    # errors and JSON access

    def error(
        self, message: str, node: str | None = None, location: str | None = None
    ) -> GltfError:
        return GltfError(message, self.source, location, node)

    def array(self, key: str) -> list[Any]:
        value = self.gltf.get(key, [])
        if not isinstance(value, list):
            raise self.error("must be an array", key)
        return value

    def obj(self, value: Any, where: str) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise self.error("must be a JSON object", where)
        return value

    def index(self, value: Any, key: str, where: str) -> int:
        count = len(self.array(key))
        if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < count:
            raise self.error(f"{value!r} is not an index into {key} (it has {count})", where)
        return value

    def index_list(self, value: Any, key: str, where: str) -> list[int]:
        if not isinstance(value, list):
            raise self.error(f"must be an array of indices into {key}", where)
        return [self.index(v, key, where) for v in value]

    def node(self, index: int) -> dict[str, Any]:
        return self.obj(self.array("nodes")[index], f"node[{index}]")

    def integer(
        self, spec: dict[str, Any], key: str, where: str, default: int | None = None
    ) -> int:
        value = spec.get(key, default)
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise self.error(f"{key} must be a non-negative integer, not {value!r}", where)
        return value

    # node hierarchy

    def graph(self) -> _Graph:
        if self._graph is not None:
            return self._graph
        nodes = self.array("nodes")
        parents = np.full(len(nodes), -1, dtype=np.int64)
        local = np.empty((len(nodes), 4, 4))
        for n in range(len(nodes)):
            spec = self.node(n)
            for child in self.index_list(spec.get("children", []), "nodes", f"node[{n}]"):
                if parents[child] >= 0 or child == n:
                    raise self.error(f"node {child} has more than one parent", f"node[{n}]")
                parents[child] = n
            try:
                local[n] = node_local_matrix(spec)
            except (ValueError, TypeError) as exc:
                raise self.error(str(exc), f"node[{n}]") from exc
        world = node_worlds(parents, local)
        if world is None:
            raise self.error("the node hierarchy has a cycle", "nodes")
        self._graph = _Graph(parents, local, world)
        return self._graph

    def scene_roots(self) -> list[int]:
        scenes = self.array("scenes")
        if not scenes:
            parents = self.graph().parents
            return [int(n) for n in np.flatnonzero(parents < 0)]
        scene = self.index(self.gltf.get("scene", 0), "scenes", "scene")
        spec = self.obj(scenes[scene], f"scene[{scene}]")
        roots = self.index_list(spec.get("nodes", []), "nodes", f"scene[{scene}].nodes")
        parents = self.graph().parents
        if len(set(roots)) != len(roots):
            raise self.error("lists a node twice", f"scene[{scene}]")
        for n in roots:
            if parents[n] >= 0:
                raise self.error(f"node {n} is a scene root but has a parent", f"scene[{scene}]")
        return roots

    # buffers and accessors

    def buffer(self, index: int) -> bytes:
        if index in self._buffers:
            return self._buffers[index]
        where = f"buffer[{index}]"
        spec = self.obj(self.array("buffers")[index], where)
        length = self.integer(spec, "byteLength", where)
        uri = spec.get("uri")
        if uri is None:
            if index != 0 or self.bin_chunk is None:
                raise self.error("has no uri and there is no GLB BIN chunk", where)
            data = self.bin_chunk
        elif not isinstance(uri, str):
            raise self.error("uri must be a string", where)
        elif uri.startswith("data:"):
            data = self._data_uri(uri, where)
        else:
            data = self._external(uri, where)
        if len(data) < length:
            raise self.error(f"byteLength is {length} but only {len(data)} bytes were read", where)
        self._buffers[index] = data
        return data

    def _data_uri(self, uri: str, where: str) -> bytes:
        head, sep, payload = uri.partition(",")
        if not sep or not head.endswith(";base64"):
            raise self.error("only base64 data: URIs are supported", where)
        try:
            return base64.b64decode(payload, validate=True)
        except (binascii.Error, ValueError) as exc:
            raise self.error(f"bad base64 data: {exc}", where) from exc

    def _external(self, uri: str, where: str) -> bytes:
        parts = urllib.parse.urlsplit(uri)
        if parts.scheme or parts.netloc:
            raise self.error(f"URI {uri!r} is not a relative file path", where)
        relative = urllib.parse.unquote(parts.path)
        if not self.assets.allow_outside and (
            Path(relative).is_absolute() or relative.startswith(("/", "\\"))
        ):
            raise self.error(f"URI {uri!r} is an absolute path", where)
        anchor = Path(self.source).parent
        try:
            target = self.assets.resolve(relative, anchor, f"URI {uri!r}")
        except OutsideFolder as exc:
            raise self.error(str(exc), where) from None
        try:
            return read_input(target, InputError, f"URI {uri!r}")
        except InputError as exc:
            raise self.error(exc.message, where) from None

    def _view(self, index: int) -> tuple[bytes, int, int, int | None]:
        """(buffer data, byteOffset, byteLength, byteStride) of a bufferView, checked."""
        where = f"bufferView[{index}]"
        spec = self.obj(self.array("bufferViews")[index], where)
        buffer = self.index(spec.get("buffer"), "buffers", where)
        offset = self.integer(spec, "byteOffset", where, 0)
        length = self.integer(spec, "byteLength", where)
        stride = spec.get("byteStride")
        if stride is not None:
            stride = self.integer(spec, "byteStride", where)
            if not 4 <= stride <= 252 or stride % 4:
                raise self.error(f"byteStride {stride} is not a multiple of 4 in 4..252", where)
        data = self.buffer(buffer)
        if offset + length > len(data):
            raise self.error(
                f"bytes {offset}..{offset + length} lie outside buffer {buffer} "
                f"({len(data)} bytes)",
                where,
            )
        return data, offset, length, stride

    def accessor(
        self,
        index: int,
        types: tuple[str, ...] | None = None,
        components: tuple[int, ...] | None = None,
        floats: bool = False,
    ) -> np.ndarray:
        """The elements of an accessor: (count, *shape), float64 or int64.

        Normalized integers become floats; matrices come out as (count, n, n) row-major.
        ``floats`` converts integers to float64 as well; ``types`` and ``components`` restrict
        what is accepted.
        """
        where = f"accessor[{index}]"
        spec = self.obj(self.array("accessors")[index], where)
        kind = spec.get("type")
        ctype = spec.get("componentType")
        kind = kind if isinstance(kind, str) else repr(kind)
        ctype = ctype if isinstance(ctype, int) and not isinstance(ctype, bool) else -1
        if kind not in _TYPE_SHAPES or (types is not None and kind not in types):
            raise self.error(f"type {kind!r} where {types or list(_TYPE_SHAPES)} is needed", where)
        if ctype not in _COMPONENT_DTYPES or (components is not None and ctype not in components):
            raise self.error(f"componentType {ctype!r} is not allowed here", where)
        count = self.integer(spec, "count", where)
        normalized = spec.get("normalized", False) is True
        dtype = _COMPONENT_DTYPES[ctype]
        shape = _TYPE_SHAPES[kind]
        if "bufferView" in spec:
            view = self.index(spec["bufferView"], "bufferViews", f"{where}.bufferView")
            values = self._strided(
                view, self.integer(spec, "byteOffset", where, 0), count, dtype, shape, where
            )
        else:
            if count > MAX_ACCESSOR_ELEMENTS:
                raise self.error(f"count {count} is too large", where)
            values = np.zeros((count, *shape), dtype=dtype)
        if "sparse" in spec:
            self._apply_sparse(
                self.obj(spec["sparse"], f"{where}.sparse"), values, dtype, shape, where
            )
        if normalized and ctype in _NORMALIZE_DIVISORS:
            return np.maximum(values.astype(np.float64) / _NORMALIZE_DIVISORS[ctype], -1.0)
        if dtype.kind == "f" or floats:
            return values.astype(np.float64)
        return values.astype(np.int64)

    def _strided(
        self,
        view: int,
        offset: int,
        count: int,
        dtype: np.dtype,
        shape: tuple[int, ...],
        where: str,
    ) -> np.ndarray:
        data, view_offset, view_length, stride = self._view(view)
        size = dtype.itemsize
        elem_shape: tuple[int, ...]
        elem_strides: tuple[int, ...]
        if len(shape) == 2:  # matrices: columns padded to 4 bytes
            n = shape[0]
            column = -(-n * size // 4) * 4
            element = column * n
            elem_shape, elem_strides = (n, n), (column, size)
        else:
            comps = shape[0] if shape else 1
            element = comps * size
            elem_shape, elem_strides = shape, (size,) if shape else ()
        step = stride if stride else element
        if stride and stride < element:
            raise self.error(f"byteStride {stride} is smaller than an element ({element})", where)
        needed = offset + (step * (count - 1) + element if count else 0)
        if needed > view_length:
            raise self.error(f"needs {needed} bytes, bufferView[{view}] has {view_length}", where)
        values = np.ndarray(
            (count, *elem_shape),
            dtype=dtype,
            buffer=data,
            offset=view_offset + offset,
            strides=(step, *elem_strides),
        )
        if len(shape) == 2:
            values = values.transpose(0, 2, 1)  # stored column by column
        return values.copy()

    def _apply_sparse(
        self,
        sparse: dict[str, Any],
        values: np.ndarray,
        dtype: np.dtype,
        shape: tuple[int, ...],
        where: str,
    ) -> None:
        count = self.integer(sparse, "count", f"{where}.sparse")
        idx_spec = self.obj(sparse.get("indices"), f"{where}.sparse.indices")
        val_spec = self.obj(sparse.get("values"), f"{where}.sparse.values")
        ictype = idx_spec.get("componentType")
        if ictype not in (5121, 5123, 5125):
            raise self.error(f"sparse indices componentType {ictype!r}", where)
        iview = self.index(idx_spec.get("bufferView"), "bufferViews", f"{where}.sparse.indices")
        vview = self.index(val_spec.get("bufferView"), "bufferViews", f"{where}.sparse.values")
        indices = self._packed(
            iview,
            self.integer(idx_spec, "byteOffset", where, 0),
            count,
            _COMPONENT_DTYPES[ictype],
            (),
            where,
        ).astype(np.int64)
        if count and (indices.max() >= len(values) or np.any(np.diff(indices) <= 0)):
            raise self.error("sparse indices are not strictly increasing within count", where)
        replacement = self._packed(
            vview, self.integer(val_spec, "byteOffset", where, 0), count, dtype, shape, where
        )
        values[indices] = replacement

    def _packed(
        self,
        view: int,
        offset: int,
        count: int,
        dtype: np.dtype,
        shape: tuple[int, ...],
        where: str,
    ) -> np.ndarray:
        """Read tightly packed elements (sparse data ignores byteStride)."""
        data, view_offset, view_length, _ = self._view(view)
        n = int(np.prod(shape, dtype=np.int64)) if shape else 1
        needed = offset + count * n * dtype.itemsize
        if needed > view_length:
            raise self.error(f"needs {needed} bytes, bufferView[{view}] has {view_length}", where)
        flat = np.frombuffer(data, dtype=dtype, count=count * n, offset=view_offset + offset)
        values = flat.reshape(count, *shape)
        if len(shape) == 2:
            values = values.transpose(0, 2, 1)
        return values.copy()


def _split_glb(data: bytes, source: str) -> tuple[bytes, bytes | None, int]:
    """Check a GLB container; return (JSON bytes, BIN chunk or None, offset of the JSON)."""
    if len(data) < 20:
        raise GltfError("truncated GLB header", source, "byte 0")
    _, version, length = struct.unpack_from("<4sII", data, 0)
    if version != 2:
        raise GltfError(f"GLB version {version} is not supported", source, "byte 4")
    if length > len(data):
        raise GltfError(
            f"GLB header says {length} bytes, the file has {len(data)}", source, "byte 8"
        )
    chunks: list[tuple[int, int, int]] = []
    offset = 12
    while offset < length:
        if offset + 8 > length:
            raise GltfError("truncated chunk header", source, f"byte {offset}")
        chunk_length, chunk_type = struct.unpack_from("<II", data, offset)
        if offset + 8 + chunk_length > length:
            raise GltfError(
                f"chunk of {chunk_length} bytes runs past the end", source, f"byte {offset}"
            )
        chunks.append((chunk_type, offset + 8, chunk_length))
        offset += 8 + chunk_length
    if not chunks or chunks[0][0] != _CHUNK_JSON:
        raise GltfError("the first GLB chunk is not JSON", source, "byte 12")
    _, start, size = chunks[0]
    bin_chunk = None
    if len(chunks) > 1 and chunks[1][0] == _CHUNK_BIN:
        _, bstart, bsize = chunks[1]
        bin_chunk = data[bstart : bstart + bsize]
    return data[start : start + size], bin_chunk, start


def _parse_json(text: bytes, source: str, offset: int | None) -> dict[str, Any]:
    try:
        decoded = text.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        where = f"byte {exc.start + (offset or 0)}"
        raise GltfError("JSON is not UTF-8 (not a glTF file?)", source, where) from exc
    try:
        gltf = json.loads(decoded)
    except json.JSONDecodeError as exc:
        where = f"line {exc.lineno}:{exc.colno}" if offset is None else f"byte {offset + exc.pos}"
        raise GltfError(f"bad JSON: {exc.msg}", source, where) from exc
    except RecursionError as exc:
        raise GltfError("JSON nested too deeply", source) from exc
    except ValueError as exc:  # e.g. an integer of more digits than Python converts
        raise GltfError(f"bad JSON: {str(exc).split(';')[0]}", source) from exc
    if not isinstance(gltf, dict):
        raise GltfError("the JSON is not an object", source)
    return gltf


def _topological_order(parents: list[int]) -> list[int]:
    """Joints ordered parents first, keeping the file's order wherever it allows."""
    children: dict[int, list[int]] = {}
    ready = []
    for k, p in enumerate(parents):
        if p < 0:
            ready.append(k)
        else:
            children.setdefault(p, []).append(k)
    heapq.heapify(ready)
    order = []
    while ready:
        k = heapq.heappop(ready)
        order.append(k)
        for c in children.get(k, ()):
            heapq.heappush(ready, c)
    return order


# -- primitives ---------------------------------------------------------------------------------


@dataclass
class _Primitive:
    faceset: FaceSet
    where: str
    skin: int | None
    joints: np.ndarray | None
    weights: np.ndarray | None


def _read_scene_primitives(doc: Document) -> list[_Primitive]:
    """Every triangle primitive of the default scene's mesh nodes, names made unique."""
    graph = doc.graph()
    records: list[_Primitive] = []
    skipped: list[str] = []
    meshes = doc.array("meshes")
    stack: list[tuple[int, tuple[str, ...]]] = [(n, ()) for n in reversed(doc.scene_roots())]
    visits = 0
    while stack:
        n, names = stack.pop()
        visits += 1
        if visits > len(graph.parents):
            raise doc.error("the node hierarchy has a cycle", f"node[{n}]")
        spec = doc.node(n)
        node_name = spec.get("name")
        if isinstance(node_name, str) and node_name:
            names = (*names, node_name)
        if "mesh" in spec:
            m = doc.index(spec["mesh"], "meshes", f"node[{n}].mesh")
            skin = spec.get("skin")
            if skin is not None:
                skin = doc.index(skin, "skins", f"node[{n}].skin")
            mesh = doc.obj(meshes[m], f"mesh[{m}]")
            base = mesh.get("name") or node_name or f"mesh_{m}"
            primitives = mesh.get("primitives")
            if not isinstance(primitives, list):
                raise doc.error("primitives must be an array", f"mesh[{m}]")
            for p, prim in enumerate(primitives):
                where = f"node[{n}]/mesh[{m}]/primitive[{p}]"
                record = _read_primitive(doc, prim, where, str(base), names, graph.world[n], skin)
                if record is None:
                    skipped.append(where)
                else:
                    records.append(record)
        children = doc.index_list(spec.get("children", []), "nodes", f"node[{n}]")
        stack.extend((c, names) for c in reversed(children))
    for name, record in zip(unique_names([r.faceset.name for r in records]), records, strict=True):
        record.faceset.name = name
    if skipped:
        warnings.warn(
            f"{doc.source}: skipped {len(skipped)} primitive(s) without triangles or POSITION, "
            f"first {skipped[0]}",
            GltfWarning,
            stacklevel=3,
        )
    return records


def _read_primitive(
    doc: Document,
    prim: Any,
    where: str,
    name: str,
    group_path: tuple[str, ...],
    world: np.ndarray,
    skin: int | None,
) -> _Primitive | None:
    prim = doc.obj(prim, where)
    attributes = doc.obj(prim.get("attributes", {}), f"{where}.attributes")
    mode = prim.get("mode", _TRIANGLES)
    if not isinstance(mode, int) or isinstance(mode, bool):
        raise doc.error(f"mode must be an integer, not {mode!r}", where)
    if mode in _MODE_NAMES:
        return None
    if mode not in (_TRIANGLES, _TRIANGLE_STRIP, _TRIANGLE_FAN):
        raise doc.error(f"unknown mode {mode!r}", where)
    if "POSITION" not in attributes:
        return None

    def attribute(key: str, types: tuple[str, ...]) -> np.ndarray:
        index = doc.index(attributes[key], "accessors", f"{where}.attributes.{key}")
        return doc.accessor(index, types=types)

    points = attribute("POSITION", ("VEC3",)).astype(np.float64)
    n_points = len(points)
    if "indices" in prim:
        index = doc.index(prim["indices"], "accessors", f"{where}.indices")
        indices = doc.accessor(index, types=("SCALAR",), components=(5121, 5123, 5125))
        if len(indices) and (indices.max() >= n_points):
            raise doc.error(
                f"index {int(indices.max())} is out of range ({n_points} points)",
                f"accessor[{index}]",
            )
    else:
        indices = np.arange(n_points, dtype=np.int64)
    triangles = _triangles(doc, indices, mode, where)

    normals = attribute("NORMAL", ("VEC3",)) if "NORMAL" in attributes else None
    if normals is not None and len(normals) != n_points:
        raise doc.error(f"{len(normals)} normals for {n_points} points", where)
    color, colors = _colors(doc, prim, attributes, n_points, where)

    orientation = "rightHanded"
    if skin is None:
        points = points @ world[:3, :3].T + world[:3, 3]
        linear = world[:3, :3]
        if normals is not None:
            try:
                normals = normals @ np.linalg.inv(linear)
            except np.linalg.LinAlgError as exc:
                raise doc.error("the node's world matrix is singular", where) from exc
            lengths = np.linalg.norm(normals, axis=1, keepdims=True)
            normals = np.divide(normals, lengths, out=normals, where=lengths > 0)
        if np.linalg.det(linear) < 0:
            orientation = "leftHanded"

    joints = weights = None
    if skin is not None:
        joints, weights = _influences(doc, attributes, n_points, skin, where)

    faceset = FaceSet(
        name=name,
        points=points,
        face_vertex_counts=np.full(len(triangles), 3, dtype=np.int32),
        face_vertex_indices=triangles.ravel(),
        color=color,
        normals=normals,
        normals_interpolation="vertex" if normals is not None else None,
        orientation=orientation,
        source_file=doc.source,
        node_path=where,
        group_path=group_path,
        colors=colors,
        colors_interpolation="vertex" if colors is not None else None,
    )
    return _Primitive(faceset, where, skin, joints, weights)


def _triangles(doc: Document, indices: np.ndarray, mode: int, where: str) -> np.ndarray:
    n = len(indices)
    if mode == _TRIANGLES:
        if n % 3:
            raise doc.error(f"{n} indices is not a whole number of triangles", where)
        return indices.reshape(-1, 3)
    if n < 3:
        return np.zeros((0, 3), dtype=np.int64)
    i = np.arange(n - 2)
    if mode == _TRIANGLE_STRIP:  # glTF: {v_i, v_(i+1+i%2), v_(i+2-i%2)}
        return np.stack([indices[i], indices[i + 1 + i % 2], indices[i + 2 - i % 2]], axis=1)
    return np.stack([indices[i + 1], indices[i + 2], np.full(n - 2, indices[0])], axis=1)


def _colors(
    doc: Document, prim: dict[str, Any], attributes: dict[str, Any], n_points: int, where: str
) -> tuple[tuple[float, float, float] | None, np.ndarray | None]:
    factor = None
    if "material" in prim:
        m = doc.index(prim["material"], "materials", f"{where}.material")
        material = doc.obj(doc.array("materials")[m], f"material[{m}]")
        pbr = doc.obj(material.get("pbrMetallicRoughness", {}), f"material[{m}]")
        value = np.asarray(pbr.get("baseColorFactor", (1.0, 1.0, 1.0, 1.0)), dtype=np.float64)
        if value.shape != (4,):
            raise doc.error("baseColorFactor needs 4 numbers", f"material[{m}]")
        factor = value[:3]
    colors = None
    if "COLOR_0" in attributes:
        index = doc.index(attributes["COLOR_0"], "accessors", f"{where}.attributes.COLOR_0")
        values = doc.accessor(index, types=("VEC3", "VEC4"), floats=True)
        if len(values) != n_points:
            raise doc.error(f"{len(values)} colours for {n_points} points", where)
        colors = values[:, :3] * (factor if factor is not None else 1.0)
    color = (float(factor[0]), float(factor[1]), float(factor[2])) if factor is not None else None
    return color, colors


def _influences(
    doc: Document, attributes: dict[str, Any], n_points: int, skin: int, where: str
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Concatenated JOINTS_n and WEIGHTS_n (file joint positions), checked; None if absent."""
    spec = doc.obj(doc.array("skins")[skin], f"skin[{skin}]")
    joint_count = len(doc.index_list(spec.get("joints"), "nodes", f"skin[{skin}].joints"))
    joint_sets, weight_sets = [], []
    k = 0
    while f"JOINTS_{k}" in attributes or f"WEIGHTS_{k}" in attributes:
        if f"JOINTS_{k}" not in attributes or f"WEIGHTS_{k}" not in attributes:
            raise doc.error(f"JOINTS_{k} and WEIGHTS_{k} must come together", where)
        j_index = doc.index(attributes[f"JOINTS_{k}"], "accessors", f"{where}.JOINTS_{k}")
        w_index = doc.index(attributes[f"WEIGHTS_{k}"], "accessors", f"{where}.WEIGHTS_{k}")
        joints = doc.accessor(j_index, types=("VEC4",), components=(5121, 5123))
        weights = doc.accessor(w_index, types=("VEC4",), components=(5121, 5123, 5126), floats=True)
        if len(joints) != n_points or len(weights) != n_points:
            raise doc.error(f"JOINTS_{k}/WEIGHTS_{k} do not have one entry per point", where)
        if len(joints) and joints.max() >= joint_count:
            raise doc.error(
                f"joint {int(joints.max())} is out of range (the skin has {joint_count})",
                f"accessor[{j_index}]",
            )
        if len(weights) and (not np.all(np.isfinite(weights)) or weights.min() < 0):
            raise doc.error("weights must be finite and non-negative", f"accessor[{w_index}]")
        joint_sets.append(joints)
        weight_sets.append(weights)
        k += 1
    if not joint_sets:
        return None, None
    weights = np.concatenate(weight_sets, axis=1)
    sums = weights.sum(axis=1)
    if len(sums) and sums.min() <= 0.0:
        bad = int(np.argmin(sums))
        raise doc.error(f"vertex {bad} has no weight on any joint", f"{where}.WEIGHTS_0")
    off = np.abs(sums - 1.0) > WEIGHT_SUM_TOLERANCE
    if np.any(off):
        first = int(np.flatnonzero(off)[0])
        warnings.warn(
            f"{doc.source}: {where}: the weights of {int(off.sum())} vertices do not sum to one "
            f"(vertex {first}: {sums[first]:.4g}); renormalised",
            GltfWarning,
            stacklevel=4,
        )
    return np.concatenate(joint_sets, axis=1), weights / sums[:, None]
