"""glTF/GLB reader: skins of the Khronos samples, accessors, transforms, bad input."""

from __future__ import annotations

import base64
import json
import struct
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from usd_artbody.errors import InputError
from usd_artbody.formats.gltf.reader import (
    GltfError,
    GltfWarning,
    load_gltf_meshes,
    load_gltf_skin,
    node_local_matrix,
)
from usd_artbody.formats.table import load_geometry

GLTF = Path(__file__).resolve().parent / "data" / "gltf"
ERRORS = Path(__file__).resolve().parent / "data" / "meshes" / "errors"
CESIUM = GLTF / "CesiumMan.glb"
RIGGED = GLTF / "RiggedSimple.glb"
SIMPLE = GLTF / "SimpleSkin.gltf"


def _glb_json(path: Path) -> dict[str, Any]:
    """The JSON chunk of a GLB, read with struct alone (independent of the reader)."""
    data = path.read_bytes()
    (length,) = struct.unpack_from("<I", data, 12)
    return json.loads(data[20 : 20 + length])


def _lbs(points: np.ndarray, joints: np.ndarray, weights: np.ndarray, mats: np.ndarray):
    """Linear blend skinning: sum_k w_k * (M[j_k] @ [p, 1])."""
    homogeneous = np.c_[points, np.ones(len(points))]
    moved = np.einsum("nkij,nj->nki", mats[joints], homogeneous)[..., :3]
    return np.einsum("nk,nki->ni", weights, moved)


def _apply(matrix: np.ndarray, points: np.ndarray) -> np.ndarray:
    return points @ matrix[:3, :3].T + matrix[:3, 3]


# -- CesiumMan ----------------------------------------------------------------------------------

CESIUM_JOINTS = [
    "Skeleton_torso_joint_1",
    "Skeleton_torso_joint_2",
    "torso_joint_3",
    "Skeleton_neck_joint_1",
    "Skeleton_neck_joint_2",
    "Skeleton_arm_joint_L__4_",
    "Skeleton_arm_joint_R",
    "Skeleton_arm_joint_L__3_",
    "Skeleton_arm_joint_R__2_",
    "Skeleton_arm_joint_L__2_",
    "Skeleton_arm_joint_R__3_",
    "leg_joint_L_1",
    "leg_joint_R_1",
    "leg_joint_L_2",
    "leg_joint_R_2",
    "leg_joint_L_3",
    "leg_joint_R_3",
    "leg_joint_L_5",
    "leg_joint_R_5",
]


@pytest.fixture(scope="module")
def cesium():
    return load_gltf_skin(CESIUM)


def test_cesium_joints_form_a_tree(cesium):
    gltf = _glb_json(CESIUM)
    assert cesium.joint_count == 19
    assert cesium.joint_names == CESIUM_JOINTS
    assert cesium.joint_source_names == CESIUM_JOINTS
    # the file's joint order is already topological: kept as is
    np.testing.assert_array_equal(cesium.joint_nodes, gltf["skins"][0]["joints"])
    np.testing.assert_array_equal(cesium.skin_order, np.arange(19))
    np.testing.assert_array_equal(
        cesium.parents, [-1, 0, 1, 2, 3, 2, 2, 5, 6, 7, 8, 0, 0, 11, 12, 13, 14, 15, 16]
    )
    assert np.all(cesium.parents[1:] < np.arange(1, 19))
    assert cesium.skeleton_node == 3 and cesium.name == "Armature"
    # parents agree with the children lists of the JSON
    for j, node in enumerate(cesium.joint_nodes):
        if cesium.parents[j] >= 0:
            assert node in gltf["nodes"][cesium.joint_nodes[cesium.parents[j]]]["children"]


def test_cesium_rest_local_from_trs(cesium):
    gltf = _glb_json(CESIUM)
    for j, node in enumerate(cesium.joint_nodes):
        spec = gltf["nodes"][node]
        expected = np.eye(4)
        expected[:3, :3] = Rotation.from_quat(spec["rotation"]).as_matrix() * spec["scale"]
        expected[:3, 3] = spec["translation"]
        np.testing.assert_allclose(cesium.rest_local[j], expected, atol=1e-7)
    # no non-joint nodes between joints: world = parent world @ local
    for j in range(1, 19):
        np.testing.assert_allclose(
            cesium.rest_world[cesium.parents[j]] @ cesium.rest_local[j],
            cesium.rest_world[j],
            atol=1e-12,
        )


def test_cesium_weights_and_bind_pose_identity(cesium):
    (mesh,) = cesium.meshes
    fs = mesh.faceset
    assert fs.name == "Cesium_Man" and fs.node_path == "node[2]/mesh[0]/primitive[0]"
    assert len(fs.points) == 3273 and fs.face_count == 4672
    assert mesh.joints.shape == (3273, 4) and mesh.weights.shape == (3273, 4)
    assert mesh.joints.min() >= 0 and mesh.joints.max() < 19
    np.testing.assert_allclose(mesh.weights.sum(axis=1), 1.0, atol=1e-6)
    # bind_world @ inverse_bind = identity: skinning the bind pose leaves points unchanged
    np.testing.assert_allclose(
        cesium.bind_world @ cesium.inverse_bind, np.tile(np.eye(4), (19, 1, 1)), atol=1e-6
    )
    bind = mesh.bind_points
    posed = _lbs(bind, mesh.joints, mesh.weights, cesium.bind_world @ cesium.inverse_bind)
    np.testing.assert_allclose(posed, bind, atol=1e-5)


def test_cesium_rest_is_bind_pose_in_armature_space(cesium):
    gltf = _glb_json(CESIUM)
    # not in world space: Z_UP and Armature nodes sit above the joints
    assert np.abs(cesium.rest_world - cesium.bind_world).max() > 1.0
    # ... but exactly in the Armature node's space: bind space = Armature space
    z_up = np.array(gltf["nodes"][0]["matrix"]).reshape(4, 4).T
    armature = np.array(gltf["nodes"][1]["matrix"]).reshape(4, 4).T
    armature_world = z_up @ armature
    np.testing.assert_allclose(
        np.linalg.inv(armature_world) @ cesium.rest_world, cesium.bind_world, atol=1e-5
    )
    np.testing.assert_allclose(cesium.bind_to_world, armature_world, atol=1e-6)
    np.testing.assert_allclose(armature_world[:3, :3], [[0, 1, 0], [0, 0, 1], [1, 0, 0]], atol=1e-7)
    # so skinning with the rest pose moves the mesh rigidly into world space (Y up)
    (mesh,) = cesium.meshes
    pts = mesh.bind_points
    posed = _lbs(pts, mesh.joints, mesh.weights, cesium.rest_world @ cesium.inverse_bind)
    np.testing.assert_allclose(posed, _apply(armature_world, pts), atol=1e-5)
    # points in bind space are Z up, 1.5 units tall
    assert pts[:, 2].min() == pytest.approx(0.0, abs=1e-6)
    assert pts[:, 2].max() == pytest.approx(1.50655, abs=1e-4)


def test_cesium_against_trimesh(cesium):
    (mesh,) = cesium.meshes
    scene = trimesh.load(CESIUM, process=False)
    (ref,) = scene.geometry.values()
    # identical stored vertex positions, in the same order, and the same triangles
    np.testing.assert_array_equal(mesh.bind_points, ref.vertices)
    np.testing.assert_array_equal(mesh.faceset.triangulated(), ref.faces)


def test_cesium_through_load_geometry(cesium):
    (fs,) = load_geometry(CESIUM)
    # skinned: placed by the skin at rest (the spec), so the figure stands in glTF's Y-up world
    mesh = cesium.meshes[0]
    world = _lbs(
        mesh.bind_points, mesh.joints, mesh.weights, cesium.rest_world @ cesium.inverse_bind
    )
    np.testing.assert_allclose(fs.points, world, atol=1e-6)
    np.testing.assert_allclose(fs.points, _apply(cesium.bind_to_world, mesh.bind_points), atol=1e-5)
    np.testing.assert_allclose(mesh.faceset.points, world, atol=1e-9)
    assert fs.points[:, 1].min() == pytest.approx(0.0, abs=1e-5)  # standing on the ground, Y up
    assert fs.points[:, 1].max() == pytest.approx(1.50655, abs=1e-4)
    assert fs.color == (1.0, 1.0, 1.0)
    assert fs.normals_interpolation == "vertex" and fs.normals.shape == (3273, 3)
    assert fs.group_path == ("Z_UP", "Armature", "Cesium_Man")


# -- RiggedSimple and SimpleSkin ----------------------------------------------------------------


def test_rigged_simple():
    skin = load_gltf_skin(RIGGED)
    assert skin.joint_names == ["Bone", "Bone_001"]
    assert skin.joint_source_names == ["Bone", "Bone.001"]
    np.testing.assert_array_equal(skin.parents, [-1, 0])
    (mesh,) = skin.meshes
    assert mesh.faceset.name == "Cylinder" and len(mesh.faceset.points) == 160
    assert mesh.faceset.face_count == 188
    np.testing.assert_allclose(mesh.weights.sum(axis=1), 1.0, atol=1e-6)
    assert set(np.unique(mesh.joints[mesh.weights > 0])) == {0, 1}
    # the bone's own matrix: translation (0, -1.36e-7, -4.18)
    np.testing.assert_allclose(
        skin.rest_local[0][:3, 3], [0, -1.3597299641787686e-07, -4.1803297996521]
    )
    # bind space is the Z_UP node's child space
    np.testing.assert_allclose(
        skin.bind_to_world, [[1, 0, 0, 0], [0, 0, 1, 0], [0, -1, 0, 0], [0, 0, 0, 1]], atol=1e-7
    )
    posed = _lbs(mesh.bind_points, mesh.joints, mesh.weights, skin.bind_world @ skin.inverse_bind)
    np.testing.assert_allclose(posed, mesh.bind_points, atol=1e-5)
    assert mesh.faceset.color == pytest.approx((0.2796354, 0.64, 0.2109439))
    (ref,) = trimesh.load(RIGGED, process=False).geometry.values()
    np.testing.assert_array_equal(mesh.bind_points, ref.vertices)
    # at rest in world space: the Z_UP node turns bind space's Z up to glTF's Y up
    np.testing.assert_allclose(
        mesh.faceset.points, _apply(skin.bind_to_world, mesh.bind_points), atol=1e-5
    )
    np.testing.assert_array_equal(mesh.faceset.triangulated(), ref.faces)


def test_simple_skin_hand_values():
    skin = load_gltf_skin(SIMPLE)
    assert skin.joint_names == ["joint_1", "joint_2"]  # unnamed nodes 1 and 2
    assert skin.joint_source_names == ["", ""]
    np.testing.assert_array_equal(skin.parents, [-1, 0])
    np.testing.assert_array_equal(skin.joint_nodes, [1, 2])
    assert skin.skeleton_node is None
    expected_ibm = np.tile(np.eye(4), (2, 1, 1))
    expected_ibm[1, 1, 3] = -1.0
    np.testing.assert_array_equal(skin.inverse_bind, expected_ibm)
    np.testing.assert_allclose(skin.bind_world[1][:3, 3], [0, 1, 0])
    np.testing.assert_allclose(skin.rest_world, skin.bind_world)
    np.testing.assert_allclose(skin.bind_to_world, np.eye(4))
    (mesh,) = skin.meshes
    fs = mesh.faceset
    np.testing.assert_array_equal(
        fs.points, [[x, y, 0] for y in (0, 0.5, 1, 1.5, 2) for x in (-0.5, 0.5)]
    )
    np.testing.assert_array_equal(fs.face_vertex_indices[:6], [0, 1, 3, 0, 3, 2])
    # JOINTS_0 sits in a bufferView of byteStride 16 shared with WEIGHTS_0
    np.testing.assert_array_equal(mesh.joints, [[0, 0, 0, 0]] * 2 + [[0, 1, 0, 0]] * 8)
    np.testing.assert_allclose(
        mesh.weights[:, :2], [[1 - k / 4, k / 4] for k in range(5) for _ in range(2)]
    )
    assert fs.name == "mesh_0" and fs.color is None


def test_no_such_skin():
    with pytest.raises(GltfError, match="no skin 3"):
        load_gltf_skin(SIMPLE, skin=3)


def test_node_local_matrix():
    m = node_local_matrix(
        {"translation": [1, 2, 3], "rotation": [0, 0, np.sin(np.pi / 4), np.cos(np.pi / 4)],
         "scale": [2, 1, 1]}
    )  # fmt: skip
    # rotation of 90 degrees about z after scaling x by 2, then translation
    np.testing.assert_allclose(m @ [1, 0, 0, 1], [1, 4, 3, 1], atol=1e-12)
    col_major = list(range(16))
    np.testing.assert_array_equal(node_local_matrix({"matrix": col_major})[0], [0, 4, 8, 12])


# -- synthetic files ----------------------------------------------------------------------------


class _Builder:
    """Makes small glTF files: one binary buffer, views and accessors appended in order."""

    def __init__(self) -> None:
        self.bin = bytearray()
        self.views: list[dict[str, Any]] = []
        self.accessors: list[dict[str, Any]] = []

    def view(self, data: bytes, stride: int | None = None) -> int:
        while len(self.bin) % 4:
            self.bin.append(0)
        spec: dict[str, Any] = {"buffer": 0, "byteOffset": len(self.bin), "byteLength": len(data)}
        if stride:
            spec["byteStride"] = stride
        self.bin += data
        self.views.append(spec)
        return len(self.views) - 1

    def accessor(self, view: int | None, ctype: int, kind: str, count: int, **extra) -> int:
        spec = {"componentType": ctype, "type": kind, "count": count, **extra}
        if view is not None:
            spec["bufferView"] = view
        self.accessors.append(spec)
        return len(self.accessors) - 1

    def array(self, values, dtype: str, ctype: int, kind: str, **extra) -> int:
        data = np.asarray(values, dtype=dtype)
        return self.accessor(self.view(data.tobytes()), ctype, kind, len(data), **extra)

    def document(self, **parts) -> dict[str, Any]:
        uri = "data:application/octet-stream;base64," + base64.b64encode(self.bin).decode()
        return {
            "asset": {"version": "2.0"},
            "buffers": [{"byteLength": len(self.bin), "uri": uri}],
            "bufferViews": self.views,
            "accessors": self.accessors,
            **parts,
        }

    def write(self, path: Path, **parts) -> Path:
        path.write_text(json.dumps(self.document(**parts)))
        return path

    def write_glb(self, path: Path, **parts) -> Path:
        doc = self.document(**parts)
        doc["buffers"] = [{"byteLength": len(self.bin)}]
        text = json.dumps(doc).encode()
        text += b" " * (-len(text) % 4)
        binary = bytes(self.bin) + b"\0" * (-len(self.bin) % 4)
        body = struct.pack("<II", len(text), 0x4E4F534A) + text
        body += struct.pack("<II", len(binary), 0x004E4942) + binary
        path.write_bytes(b"glTF" + struct.pack("<II", 2, 12 + len(body)) + body)
        return path


QUAD = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], dtype=np.float32)


def _quad_builder() -> tuple[_Builder, dict[str, Any]]:
    """A quad whose POSITION and NORMAL are interleaved (stride 24), with ubyte colours."""
    b = _Builder()
    interleaved = np.zeros(4, dtype=[("p", "<f4", (3,)), ("n", "<f4", (3,))])
    interleaved["p"] = QUAD
    interleaved["n"] = [0, 0, 1]
    view = b.view(interleaved.tobytes(), stride=24)
    position = b.accessor(view, 5126, "VEC3", 4)
    normal = b.accessor(view, 5126, "VEC3", 4, byteOffset=12)
    colours = np.zeros((4, 4), dtype=np.uint8)  # VEC3 ubyte padded to 4 bytes
    colours[:, :3] = [[255, 0, 0], [0, 255, 0], [0, 0, 255], [255, 255, 255]]
    color = b.accessor(b.view(colours.tobytes(), stride=4), 5121, "VEC3", 4, normalized=True)
    indices = b.array([0, 1, 2, 2, 1, 3], "<u2", 5123, "SCALAR")
    strip = b.array([0, 1, 2, 3], "<u1", 5121, "SCALAR")
    attributes = {"POSITION": position, "NORMAL": normal, "COLOR_0": color}
    mesh = {
        "name": "quad",
        "primitives": [
            {"attributes": attributes, "indices": indices, "material": 0},
            {"attributes": {"POSITION": position}, "indices": strip, "mode": 5},
            {"attributes": {"POSITION": position}, "mode": 1},  # lines: skipped
        ],
    }
    return b, mesh


def test_interleaved_colours_transforms_and_instancing(tmp_path: Path):
    b, mesh = _quad_builder()
    path = b.write(
        tmp_path / "quad.gltf",
        scene=0,
        scenes=[{"nodes": [0]}],
        nodes=[
            {"name": "root", "translation": [10, 0, 0], "children": [1, 2]},
            {"name": "a", "mesh": 0, "scale": [2, 2, 2]},
            {"name": "b", "mesh": 0, "scale": [-1, 1, 1]},
        ],
        meshes=[mesh],
        materials=[{"pbrMetallicRoughness": {"baseColorFactor": [0.5, 1, 1, 1]}}],
    )
    with pytest.warns(GltfWarning, match="skipped 2 primitive"):
        facesets = load_geometry(path)
    assert [fs.name for fs in facesets] == ["quad", "quad_1", "quad_2", "quad_3"]
    assert [fs.node_path for fs in facesets] == [
        "node[1]/mesh[0]/primitive[0]",
        "node[1]/mesh[0]/primitive[1]",
        "node[2]/mesh[0]/primitive[0]",
        "node[2]/mesh[0]/primitive[1]",
    ]
    a, a_strip, mirrored, _ = facesets
    np.testing.assert_allclose(a.points, QUAD * 2 + [10, 0, 0])
    np.testing.assert_array_equal(a.triangulated(), [[0, 1, 2], [2, 1, 3]])
    # glTF strip: triangle i is (v_i, v_(i+1+i%2), v_(i+2-i%2)): (0, 1, 2), (1, 3, 2), the
    # indexed quad's triangles up to rotation
    np.testing.assert_array_equal(a_strip.triangulated(), [[0, 1, 2], [1, 3, 2]])
    assert a.color == (0.5, 1.0, 1.0)
    np.testing.assert_allclose(a.colors, [[0.5, 0, 0], [0, 1, 0], [0, 0, 1], [0.5, 1, 1]])
    np.testing.assert_allclose(a.normals, [[0, 0, 1]] * 4)
    assert a.group_path == ("root", "a") and a.orientation == "rightHanded"
    np.testing.assert_allclose(mirrored.points, QUAD * [-1, 1, 1] + [10, 0, 0])
    assert mirrored.orientation == "leftHanded"
    np.testing.assert_allclose(mirrored.normals, [[0, 0, 1]] * 4)


def test_glb_container_and_sparse_accessor(tmp_path: Path):
    b = _Builder()
    base = b.array(QUAD, "<f4", 5126, "VEC3")
    sparse_idx = b.view(np.array([1, 3], dtype="<u2").tobytes())
    sparse_val = b.view(np.array([[5, 0, 0], [5, 5, 0]], dtype="<f4").tobytes())
    sparse = {
        "count": 2,
        "indices": {"bufferView": sparse_idx, "componentType": 5123},
        "values": {"bufferView": sparse_val},
    }
    with_base = b.accessor(b.accessors[base]["bufferView"], 5126, "VEC3", 4, sparse=sparse)
    zeros = b.accessor(None, 5126, "VEC3", 4, sparse=sparse)
    indices = b.array([0, 1, 2, 2, 1, 3], "<u2", 5123, "SCALAR")
    path = b.write_glb(
        tmp_path / "sparse.glb",
        nodes=[{"mesh": 0}, {"mesh": 1}],
        meshes=[
            {
                "name": "s",
                "primitives": [{"attributes": {"POSITION": with_base}, "indices": indices}],
            },
            {"name": "z", "primitives": [{"attributes": {"POSITION": zeros}, "indices": indices}]},
        ],
    )
    s, z = load_geometry(path)
    np.testing.assert_array_equal(s.points, [[0, 0, 0], [5, 0, 0], [0, 1, 0], [5, 5, 0]])
    np.testing.assert_array_equal(z.points, [[0, 0, 0], [5, 0, 0], [0, 0, 0], [5, 5, 0]])
    np.testing.assert_array_equal(s.triangulated(), [[0, 1, 2], [2, 1, 3]])
    # the base accessor itself is untouched by the other's sparse substitution
    (plain,) = load_gltf_meshes(
        b.write(tmp_path / "plain.gltf", nodes=[{"mesh": 0}], meshes=[
            {"primitives": [{"attributes": {"POSITION": base}, "indices": indices}]}
        ])
    )  # fmt: skip
    np.testing.assert_array_equal(plain.points, QUAD)


def test_skin_joint_order_is_made_topological(tmp_path: Path):
    b = _Builder()
    position = b.array(QUAD, "<f4", 5126, "VEC3")
    joints = b.array([[0, 0, 0, 0], [0, 1, 0, 0], [1, 0, 0, 0], [1, 0, 0, 0]], "<u1", 5121, "VEC4")
    weights = b.array(
        [[1, 0, 0, 0], [0.5, 0.5, 0, 0], [1, 0, 0, 0], [1, 0, 0, 0]], "<f4", 5126, "VEC4"
    )
    indices = b.array([0, 1, 2, 2, 1, 3], "<u4", 5125, "SCALAR")
    path = b.write(
        tmp_path / "order.gltf",
        nodes=[
            {"name": "skinned", "mesh": 0, "skin": 0, "translation": [100, 0, 0]},
            {"name": "hip", "translation": [0, 1, 0], "children": [2]},
            {"name": "offset", "translation": [0, 0, 3], "children": [3]},  # not a joint
            {"name": "knee", "translation": [0, -1, 0]},
        ],
        skins=[{"joints": [3, 1]}],  # child listed first
        meshes=[
            {
                "primitives": [
                    {
                        "attributes": {"POSITION": position, "JOINTS_0": joints,
                                       "WEIGHTS_0": weights},
                        "indices": indices,
                    }
                ]
            }
        ],
    )  # fmt: skip
    skin = load_gltf_skin(path)
    assert skin.joint_names == ["hip", "knee"]
    np.testing.assert_array_equal(skin.skin_order, [1, 0])
    np.testing.assert_array_equal(skin.parents, [-1, 0])
    # JOINTS_0 index 0 meant the file's first joint (knee, now 1)
    (mesh,) = skin.meshes
    np.testing.assert_array_equal(
        mesh.joints, [[1, 1, 1, 1], [1, 0, 1, 1], [0, 1, 1, 1], [0, 1, 1, 1]]
    )
    # the skinned node's own translation is ignored: stored points, placed by the joints
    np.testing.assert_array_equal(mesh.bind_points, QUAD)
    # rest_local is the node's own transform; the non-joint node shows in rest_world only
    np.testing.assert_allclose(skin.rest_local[1][:3, 3], [0, -1, 0])
    np.testing.assert_allclose(skin.rest_world[1][:3, 3], [0, 0, 3])
    np.testing.assert_array_equal(skin.inverse_bind, np.tile(np.eye(4), (2, 1, 1)))
    assert skin.bind_to_world is None  # rest pose differs from the (identity) bind pose


def test_external_buffer_and_refused_paths(tmp_path: Path):
    b = _Builder()
    position = b.array(QUAD[:3], "<f4", 5126, "VEC3")
    doc = b.document(
        nodes=[{"mesh": 0}], meshes=[{"primitives": [{"attributes": {"POSITION": position}}]}]
    )
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "data one.bin").write_bytes(bytes(b.bin))
    doc["buffers"] = [{"byteLength": len(b.bin), "uri": "sub/data%20one.bin"}]
    (tmp_path / "ext.gltf").write_text(json.dumps(doc))
    (fs,) = load_gltf_meshes(tmp_path / "ext.gltf")
    np.testing.assert_array_equal(fs.points, QUAD[:3])
    for uri, fragment in [
        ("../outside.bin", "outside"),
        (str(tmp_path / "sub" / "data one.bin"), "absolute"),
        ("http://example.invalid/a.bin", "not a relative file path"),
        ("missing.bin", "cannot open: No such file"),
        ("data:application/octet-stream;base64,@@@", "base64"),
    ]:
        doc["buffers"] = [{"byteLength": len(b.bin), "uri": uri}]
        (tmp_path / "bad.gltf").write_text(json.dumps(doc))
        with pytest.raises(GltfError, match=fragment) as info:
            load_gltf_meshes(tmp_path / "bad.gltf")
        assert info.value.node == "buffer[0]"


def _broken(tmp_path: Path, change) -> Path:
    b, mesh = _quad_builder()
    mesh["primitives"] = mesh["primitives"][:1]
    doc = b.document(nodes=[{"mesh": 0}], meshes=[mesh], materials=[{}])
    change(doc)
    path = tmp_path / "broken.gltf"
    path.write_text(json.dumps(doc))
    return path


@pytest.mark.parametrize(
    ("change", "node", "fragment"),
    [
        (lambda d: d["accessors"][0].update(count=40), "accessor[0]", "needs"),
        (lambda d: d["accessors"][0].update(componentType=9999), "accessor[0]", "componentType"),
        (lambda d: d["bufferViews"][0].update(byteStride=7), "bufferView[0]", "byteStride"),
        (lambda d: d["bufferViews"][0].update(byteLength=10**9), "bufferView[0]", "outside"),
        (lambda d: d["meshes"][0]["primitives"][0].update(indices=99), None, "not an index"),
        (lambda d: d["nodes"].append({"children": [1]}) or d["nodes"].append({"children": [0]}),
         None, "more than one parent"),
        (lambda d: d["nodes"][0].update(rotation=[0, 0]), "node[0]", "rotation"),
        (lambda d: d.pop("asset"), "asset", "asset.version"),
        (lambda d: d.update(extensionsRequired=["KHR_draco_mesh_compression"]), "asset", "draco"),
    ],
)  # fmt: skip
def test_bad_documents(tmp_path: Path, change, node, fragment):
    path = _broken(tmp_path, change)
    with pytest.raises(GltfError, match=fragment) as info:
        load_geometry(path)
    assert isinstance(info.value, InputError) and info.value.path == str(path)
    if node:
        assert info.value.node == node


def test_index_out_of_range(tmp_path: Path):
    def change(d):
        raw = base64.b64decode(d["buffers"][0]["uri"].split(",")[1])
        bad = np.array([0, 1, 9, 2, 1, 3], dtype="<u2").tobytes()
        d["bufferViews"].append({"buffer": 0, "byteOffset": len(raw), "byteLength": len(bad)})
        d["buffers"][0] = {
            "byteLength": len(raw) + len(bad),
            "uri": "data:;base64," + base64.b64encode(raw + bad).decode(),
        }
        d["accessors"][3]["bufferView"] = len(d["bufferViews"]) - 1

    path = _broken(tmp_path, change)
    with pytest.raises(GltfError, match="index 9 is out of range") as info:
        load_geometry(path)
    assert info.value.node == "accessor[3]"


@pytest.mark.parametrize(
    ("name", "location", "fragment"),
    [
        ("bad_json.gltf", "line 1:42", "bad JSON"),
        ("version1.gltf", None, "version 1.0"),
        ("truncated.glb", "byte 8", "15104 bytes"),
        ("garbage.glb", "byte 12", "runs past the end"),
    ],
)
def test_bad_files(name: str, location: str | None, fragment: str):
    path = ERRORS / name
    with pytest.raises(GltfError, match=fragment) as info:
        load_geometry(path)
    assert info.value.location == location and info.value.path == str(path)


def test_empty_and_garbage_gltf(tmp_path: Path):
    (tmp_path / "empty.gltf").write_bytes(b"")
    (tmp_path / "junk.glb").write_bytes(bytes(range(200)))
    with pytest.raises(GltfError, match="empty"):
        load_geometry(tmp_path / "empty.gltf")
    with pytest.raises(GltfError):
        load_geometry(tmp_path / "junk.glb")
