"""import-rig: a rigged glTF as it is, checked against an independent glTF evaluation
(tests/gltf_reference.py): joints at every key time, the smooth skin's LBS, the four doors."""

from __future__ import annotations

import base64
import json
from pathlib import Path

import numpy as np
import pytest
from pxr import Usd

from tests.gltf_reference import Gltf
from tests.helpers import run_cli
from usd_artbody.binding.smooth_skin import posed_smooth_skins
from usd_artbody.formats.gltf.reader import GltfError, GltfWarning, load_gltf_meshes
from usd_artbody.formats.gltf.rig import read_rig
from usd_artbody.formats.gltf.skeleton import gltf_skeleton_spec
from usd_artbody.kinematics.rig import Rig, read_local
from usd_artbody.model.body import Body

GLTF = Path(__file__).resolve().parent / "data" / "gltf"
SAMPLES = ["CesiumMan.glb", "RiggedSimple.glb", "SimpleSkin.gltf"]


def _accessor(blob: bytearray, acc: list, views: list, arr: np.ndarray, kind: str, ct: int):
    data = np.ascontiguousarray(arr, {5126: "<f4", 5123: "<u2", 5125: "<u4"}[ct])
    if kind == "MAT4":
        data = np.ascontiguousarray(data.transpose(0, 2, 1))
    while len(blob) % 4:
        blob.append(0)
    views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": data.nbytes})
    blob.extend(data.tobytes())
    a = {"bufferView": len(views) - 1, "componentType": ct, "count": len(data), "type": kind}
    if kind == "VEC3" or kind == "SCALAR":
        flat = data.reshape(len(data), -1)
        a["min"], a["max"] = flat.min(0).tolist(), flat.max(0).tolist()
    acc.append(a)
    return len(acc) - 1


def write_unusual(path: Path, weights_scale: float = 1.0, cm: float = 0.01) -> Path:
    """A leg in centimetres under an armature node rotated 90 degrees about X, scaled by *cm*
    and offset; two skins (leg and foot) over the same joints; the skinned mesh nodes carry
    their own (ignored) transforms; a clip turns the knee and moves the hip."""
    blob, acc, views = bytearray(), [], []
    hip = np.array([0.0, 0.0, 100.0])  # armature space: Z up, centimetres
    knee, foot = np.array([0.0, 0.0, -50.0]), np.array([0.0, 0.0, -45.0])
    nodes = [
        {"name": "Armature", "children": [1, 4, 5], "translation": [2.0, 0.0, -1.0],
         "rotation": [-0.7071068, 0, 0, 0.7071068], "scale": [cm, cm, cm]},
        {"name": "hip", "translation": hip.tolist(), "children": [2]},
        {"name": "knee", "translation": knee.tolist(), "children": [3]},
        {"name": "foot", "translation": foot.tolist()},
        {"name": "LegMesh", "mesh": 0, "skin": 0, "translation": [9, 9, 9]},
        {"name": "FootMesh", "mesh": 1, "skin": 1, "rotation": [0, 0.7071068, 0, 0.7071068]},
    ]  # fmt: skip
    world = np.cumsum([hip, knee, foot], axis=0)

    def ibm(positions: np.ndarray) -> np.ndarray:
        m = np.tile(np.eye(4), (len(positions), 1, 1))
        m[:, :3, 3] = -positions
        return m

    z = np.linspace(world[0, 2], world[1, 2] - 20, 6)
    leg = np.array([[x, 0.0, zz] for zz in z for x in (-8.0, 8.0)])
    w_knee = np.clip((world[0, 2] - leg[:, 2]) / (world[0, 2] - world[1, 2]), 0, 1)
    leg_j = np.tile([0, 1, 0, 0], (len(leg), 1))
    leg_w = np.c_[1 - w_knee, w_knee, np.zeros((len(leg), 2))] * weights_scale
    foot_pts = np.array([[x, y, world[2, 2]] for x in (-5.0, 5.0) for y in (0.0, 20.0)])
    meshes = []
    for pts, j, w, tri in (
        (leg, leg_j, leg_w, [[2 * i, 2 * i + 1, 2 * i + 3, 2 * i, 2 * i + 3, 2 * i + 2]
                             for i in range(5)]),
        (foot_pts, np.tile([1, 0, 0, 0], (4, 1)), np.tile([1.0, 0, 0, 0], (4, 1)),
         [[0, 1, 3, 0, 3, 2]]),
    ):  # fmt: skip
        attrs = {
            "POSITION": _accessor(blob, acc, views, pts, "VEC3", 5126),
            "JOINTS_0": _accessor(blob, acc, views, j, "VEC4", 5123),
            "WEIGHTS_0": _accessor(blob, acc, views, w, "VEC4", 5126),
        }
        idx = _accessor(blob, acc, views, np.array(tri).reshape(-1), "SCALAR", 5125)
        meshes.append({"primitives": [{"attributes": attrs, "indices": idx}]})
    skins = [
        {"joints": [1, 2, 3], "inverseBindMatrices":
         _accessor(blob, acc, views, ibm(world), "MAT4", 5126)},
        {"joints": [3, 2], "inverseBindMatrices":
         _accessor(blob, acc, views, ibm(world[[2, 1]]), "MAT4", 5126)},
    ]  # fmt: skip
    times = np.array([0.0, 0.5, 1.0])
    angles = np.radians([0.0, 40.0, 90.0])
    q = np.c_[np.sin(angles / 2), np.zeros((3, 2)), np.cos(angles / 2)]
    hip_t = hip + np.array([[0, 0, 0], [10, 0, 0], [10, 5, -10.0]])
    t_acc = _accessor(blob, acc, views, times, "SCALAR", 5126)
    anim = {
        "name": "Kick",
        "samplers": [
            {"input": t_acc, "output": _accessor(blob, acc, views, q, "VEC4", 5126)},
            {"input": t_acc, "output": _accessor(blob, acc, views, hip_t, "VEC3", 5126)},
        ],
        "channels": [
            {"sampler": 0, "target": {"node": 2, "path": "rotation"}},
            {"sampler": 1, "target": {"node": 1, "path": "translation"}},
        ],
    }
    gltf = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": nodes,
        "meshes": meshes,
        "skins": skins,
        "animations": [anim],
        "accessors": acc,
        "bufferViews": views,
        "buffers": [
            {
                "byteLength": len(blob),
                "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode(),
            }
        ],
    }
    path.write_text(json.dumps(gltf))
    return path


def _files(tmp_path: Path) -> list[Path]:
    return [GLTF / s for s in SAMPLES] + [write_unusual(tmp_path / "Unusual.gltf")]


def _size(points: np.ndarray) -> float:
    return float(np.linalg.norm(points.max(axis=0) - points.min(axis=0)))


def check_rig_stage(stage_path: Path, ref: Gltf, anim: int | None, start: float = 0.0) -> None:
    """The body's joints and smooth skin at every key time equal the glTF's own evaluation."""
    stage = Usd.Stage.Open(str(stage_path))
    body = Body.find(stage)
    rig = Rig.from_body(body)
    tcps = stage.GetTimeCodesPerSecond()
    joints = [n for s in ref.json["skins"] for n in s["joints"]]
    by_name = {ref.json["nodes"][n].get("name") or f"joint_{n}": n for n in joints}
    nodes = [by_name[next(k for k in by_name if k.replace(".", "_") == name)]
             for name in rig.names]  # fmt: skip
    rest_ref = ref.worlds(None)[nodes]
    rest_ours = rig.fk()  # the rest pose, world space
    size = _size(ref.skinned_points(None))
    times = ref.key_times(anim) if anim is not None else np.zeros(1)
    for t in times:
        code = start + round(float(t) * tcps, 4)
        w_ref = ref.worlds(anim, float(t))[nodes]
        w_ours = rig.world_matrices(*read_local(body, rig, code))
        np.testing.assert_allclose(w_ours[:, :3, 3], w_ref[:, :3, 3], atol=1e-5 * size)
        # the joints' motion from rest, as matrices (our joint frames aim X along the link)
        moved_ref = w_ref @ np.linalg.inv(rest_ref)
        moved_ours = w_ours @ np.linalg.inv(rest_ours)
        np.testing.assert_allclose(moved_ours[:, :3, :3], moved_ref[:, :3, :3], atol=1e-5)
        pts = np.concatenate([s.points for s in posed_smooth_skins(stage, code)])
        np.testing.assert_allclose(pts, ref.skinned_points(anim, float(t)), atol=1e-5 * size)


@pytest.mark.parametrize("name", [*SAMPLES, "Unusual.gltf"])
def test_import_rig_matches_gltf_at_every_key(tmp_path: Path, name: str) -> None:
    src = GLTF / name if name in SAMPLES else write_unusual(tmp_path / name)
    out = tmp_path / "rig.usda"
    r = run_cli("import-rig", src, "-o", out, "--json")
    assert r.code == 0, r.err
    data = json.loads(r.out)
    ref = Gltf(src)
    n_joints = len({n for s in ref.json["skins"] for n in s["joints"]})
    assert data["joints"] == n_joints
    stage = Usd.Stage.Open(str(out))
    assert Usd.Stage.Open(str(out)).GetMetadata("upAxis") == "Y"
    assert stage.GetMetadata("metersPerUnit") == 1.0
    check_rig_stage(out, ref, 0)


def test_clip_option_and_ranges(tmp_path: Path) -> None:
    src = write_unusual(tmp_path / "Unusual.gltf")
    out = tmp_path / "kick.usda"
    r = run_cli("import-rig", src, "--clip", "Kick", "--time-codes-per-second", "30", "-o", out)
    assert r.code == 0, r.err
    stage = Usd.Stage.Open(str(out))
    assert stage.GetTimeCodesPerSecond() == 30
    assert dict(stage.GetRootLayer().customLayerData)["artbody:clips"]["Kick"] == (0, 30)
    check_rig_stage(out, Gltf(src), 0)
    bad = run_cli("import-rig", src, "--clip", "Walk", "-o", tmp_path / "no.usda")
    assert bad.code == 1 and "no animation named 'Walk'" in bad.err and "Kick" in bad.err
    assert len(bad.err.strip().splitlines()) == 1 and not (tmp_path / "no.usda").exists()


def test_four_doors_agree(tmp_path: Path) -> None:
    """import (mesh), new --from, bind --skeleton and new-body --from: the same world points
    and joint positions, glTF's world (Y up, metres), for the unusual armature too."""
    for src in _files(tmp_path):
        ref = Gltf(src)
        mesh = np.concatenate([fs.points for fs in load_gltf_meshes(src)])
        np.testing.assert_allclose(mesh, ref.skinned_points(None), atol=1e-5 * _size(mesh))
        spec = gltf_skeleton_spec(src)
        assert (spec.up_axis, spec.meters_per_unit) == ("Y", 1.0)
        world = ref.worlds(None)
        joints = {ref.json["nodes"][n].get("name") or f"joint_{n}": n
                  for s in ref.json["skins"] for n in s["joints"]}  # fmt: skip
        first = {j.name: np.array(j.position) for j in spec.joints}
        for name, node in list(joints.items())[:1]:
            key = name.replace(".", "_")
            np.testing.assert_allclose(first[key], world[node, :3, 3], atol=1e-6)
        stages = {}
        for door, args in {
            "new": ("new", tmp_path / "a.usda", "--from", src),
            "bind": ("bind", src, "--skeleton", src, "-o", tmp_path / "b.usda"),
        }.items():
            r = run_cli(*args)
            assert r.code == 0, (door, r.err)
            stages[door] = Path(args[1] if door == "new" else args[-1])
        r = run_cli("import", src, "-o", tmp_path / "c.usda")
        assert r.code == 0, r.err
        r = run_cli("new-body", tmp_path / "c.usda", "--from", src, "--in-place")
        assert r.code == 0, r.err
        stages["new-body"] = tmp_path / "c.usda"
        positions = {}
        for door, p in stages.items():
            st = Usd.Stage.Open(str(p))
            rig = Rig.from_body(Body.find(st))
            positions[door] = dict(zip(rig.names, rig.fk()[:, :3, 3], strict=True))
        for door in ("bind", "new-body"):
            for k, v in positions["new"].items():
                np.testing.assert_allclose(positions[door][k], v, atol=1e-6, err_msg=door)
        for name, node in joints.items():
            got = positions["new"][name.replace(".", "_")]
            np.testing.assert_allclose(got, world[node, :3, 3], atol=1e-5 * _size(mesh))


def test_bad_rigs(tmp_path: Path) -> None:
    src = write_unusual(tmp_path / "Unusual.gltf")
    doc = json.loads(src.read_text())
    cases = {
        "missing_node": (lambda g: g["animations"][0]["channels"][0]["target"].update(node=99),
                         "animation[0].channels[0].target.node"),
        "joint_range": (lambda g: g["skins"][1].update(joints=[3]), "out of range"),
        "scaled_joint": (lambda g: g["nodes"][2].update(scale=[1, 2, 1]), "node[2]"),
        "no_skin": (lambda g: g.pop("skins") and [n.pop("skin", None) for n in g["nodes"]],
                    "has no skin"),
    }  # fmt: skip
    for name, (change, fragment) in cases.items():
        g = json.loads(json.dumps(doc))
        change(g)
        bad = tmp_path / f"{name}.gltf"
        bad.write_text(json.dumps(g))
        r = run_cli("import-rig", bad, "-o", tmp_path / f"{name}.usda")
        assert r.code == 1, (name, r.err)
        assert fragment in r.err and str(bad.name) in r.err, (name, r.err)
        assert len(r.err.strip().splitlines()) == 1 and "Traceback" not in r.err
        assert not (tmp_path / f"{name}.usda").exists()
    huge = tmp_path / "huge.gltf"
    huge.write_text('{"asset": {"version": "2.0"}, "nodes": [{"mesh": ' + "9" * 5000 + "}]}")
    r = run_cli("import", huge, "-o", tmp_path / "huge.usda")
    assert r.code == 1 and "huge.gltf" in r.err and len(r.err.strip().splitlines()) == 1


def test_weights_and_units_warn(tmp_path: Path) -> None:
    src = write_unusual(tmp_path / "Heavy.gltf", weights_scale=2.0)
    with pytest.warns(GltfWarning, match=r"Heavy.gltf: node\[4\].*do not sum to one"):
        rig = read_rig(src)
    np.testing.assert_allclose(rig.meshes[0].weights.sum(axis=1), 1.0)
    big = write_unusual(tmp_path / "Giant.gltf", cm=1.0)  # centimetres taken as metres
    r = run_cli("import-rig", big, "-o", tmp_path / "giant.usda")
    assert r.code == 0 and "Giant.gltf: the model is" in r.err and "metres" in r.err
    with pytest.raises(GltfError, match="no skin 5"):
        from usd_artbody.formats.gltf.reader import load_gltf_skin

        load_gltf_skin(src, 5)
