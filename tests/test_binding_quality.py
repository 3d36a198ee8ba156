"""Binding quality on real data nobody here wrote: SGI's labelled robots (their hierarchy is
the truth), robotcop's 90 unlabelled facesets, and glTF models with artist skin weights."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from pxr import Usd

from tests.helpers import REPO, run_cli
from usd_artbody.binding.bind import BindOptions, bind_facesets
from usd_artbody.binding.preprocessing import skeleton_array
from usd_artbody.binding.scoring import face_truth, score
from usd_artbody.formats.gltf.reader import load_gltf_skin
from usd_artbody.formats.gltf.skeleton import skeleton_spec_from_skin
from usd_artbody.formats.inventor.reader import load_inventor
from usd_artbody.formats.inventor.skeleton import inventor_skeleton
from usd_artbody.kinematics.rig import Rig
from usd_artbody.model.body_build import build_body
from usd_artbody.model.faceset import FaceSet
from usd_artbody.model.skeleton_spec import load_skeleton_file
from usd_artbody.stage.validation import validate

ROBOTS = Path("/usr/share/inventor/data/models/robots")
GLTF = Path(__file__).resolve().parent / "data" / "gltf"


@pytest.fixture(scope="module")
def robots() -> Path:
    if not (ROBOTS / "cubeMan.iv").is_file():
        pytest.fail("inventor-data is not installed (apt-get install inventor-data)")
    return ROBOTS


def _rig(spec) -> tuple[Usd.Stage, Rig]:
    stage = Usd.Stage.CreateInMemory()
    return stage, Rig.from_body(build_body(stage, spec))


@pytest.mark.parametrize("name", ["cubeMan", "cylMan", "sphereMan", "kitMan"])
@pytest.mark.parametrize("mode", ["general", "paper"])
def test_sgi_robots_every_part_on_its_own_joint(robots: Path, name: str, mode: str) -> None:
    sk = inventor_skeleton(robots / f"{name}.iv")
    _, rig = _rig(sk.spec)
    # Bind without looking at labels: the facesets are renamed to plain numbers.
    plain = [
        FaceSet(
            f"part{i}",
            f.points,
            f.face_vertex_counts,
            f.face_vertex_indices,
            f.color,
            node_path=f.node_path,
        )
        for i, f in enumerate(sk.facesets)
    ]
    result = bind_facesets(plain, skeleton_array(rig), BindOptions(mode=mode, calibration="none"))
    names = np.array(result.skeleton.names)
    for i, f in enumerate(plain):
        got = names[result.face_elements(i)]
        assert set(got) == {sk.ground_truth[f.node_path]}, (f.node_path, set(got))


def test_robotcop_bound_with_its_skeleton(robots: Path, tmp_path: Path) -> None:
    src = robots / "robotcop.iv"
    skel = REPO / "examples" / "robotcop" / "robotcop_skeleton.json"
    assert len(load_skeleton_file(skel).joints) == 20
    out = tmp_path / "robotcop.usda"
    report = tmp_path / "report.json"
    r = run_cli("bind", src, "--skeleton", skel, "--no-calibrate", "-o", out, "--report", report)
    assert r.code == 0, r
    stage = Usd.Stage.Open(str(out))
    assert validate(stage) == []
    facesets = load_inventor(src)
    assert len(facesets) == 90
    # Every faceset bound, every face exactly once.
    seen: dict[str, list[int]] = {}
    for prim in stage.Traverse():
        if "ArtSkinAPI" in prim.GetAppliedSchemas():
            assert "ArtJointAPI" in prim.GetParent().GetAppliedSchemas()
            name = prim.GetAttribute("artbody:sourceFaceset").Get()
            seen.setdefault(name, []).extend(prim.GetAttribute("artbody:sourceFaceIndices").Get())
    for f in facesets:
        assert sorted(seen[f.name]) == list(range(f.face_count)), f.name
    # Splits only where a faceset spans a joint: the joint between two of its pieces lies
    # inside the faceset's box.
    rep = json.loads(report.read_text())
    elements = {e["name"]: e for e in rep["elements"]}
    by_name = {f.name: f for f in facesets}
    parents = {j.name: j.parent for j in load_skeleton_file(skel).joints}
    assert rep["splits"], "robotcop has facesets spanning joints (the torso)"
    for s in rep["splits"]:
        lo, hi = by_name[s["faceset"]].bounds()
        pieces = [p["element"] for p in s["pieces"]]
        for a in pieces:
            for b in pieces:
                if parents.get(b) == a:  # a is b's parent: their joint is b's origin
                    o = np.array(elements[b]["origin"])
                    assert np.all(o >= lo - 1e-6) and np.all(o <= hi + 1e-6), (s, b)
    assert sum(rep["cases"].values()) == 90


@pytest.mark.parametrize(
    "model,rigid,face_min,neighbour_min",
    [
        # A single-mesh skin takes the bone-heat path (argmax of the smooth field). Blender
        # 4.2's bone heat on the same meshes (benchmarks/bench_binding_quality.py): CesiumMan
        # 81.6 %, RiggedSimple 50.0 % (96 vertices left unweighted), SimpleSkin 0 % (fails).
        ("CesiumMan.glb", "auto", 0.92, 0.995),
        ("RiggedSimple.glb", "auto", 0.88, 1.0),
        ("SimpleSkin.gltf", "auto", 0.99, 1.0),
        # The paper's pipeline (nearest link, joint boundaries) on the same skins.
        ("CesiumMan.glb", "pipeline", 0.90, 0.99),
        ("RiggedSimple.glb", "pipeline", 0.99, 1.0),
        ("SimpleSkin.gltf", "pipeline", 0.99, 1.0),
    ],
)
def test_gltf_rebound_against_artist_weights(
    model: str, rigid: str, face_min: float, neighbour_min: float
) -> None:
    """Strip the artist's weights, bind to the model's own skeleton, score against them."""
    sk = load_gltf_skin(GLTF / model)
    _, rig = _rig(skeleton_spec_from_skin(sk, model.split(".")[0]))
    to_rig = np.array([rig.names.index(n) for n in sk.joint_names])
    faces, hits, near = 0, 0.0, 0.0
    for m in sk.meshes:
        fs = m.faceset
        truth = to_rig[face_truth(fs, m.joints, m.weights, len(sk.joint_names))]
        stripped = FaceSet(fs.name, fs.points, fs.face_vertex_counts, fs.face_vertex_indices)
        result = bind_facesets(
            [stripped], skeleton_array(rig), BindOptions(calibration="none", rigid=rigid)
        )
        assert result.paths[0]["path"] == ("bone heat" if rigid == "auto" else "pipeline")
        s = score(fs, result.face_elements(0), truth, rig.parents)
        faces += s.faces
        hits += s.face_accuracy * s.faces
        near += s.neighbour_accuracy * s.faces
    assert hits / faces >= face_min
    assert near / faces >= neighbour_min


@pytest.mark.parametrize(
    "rigid,face,area,neighbour",
    [("auto", 0.922, 0.873, 0.998), ("pipeline", 0.920, 0.877, 0.996)],
)
def test_cesiumman_figures(rigid: str, face: float, area: float, neighbour: float) -> None:
    """The figures recorded in docs/binding.md (within a rounding step): bone heat, and the
    paper's pipeline."""
    sk = load_gltf_skin(GLTF / "CesiumMan.glb")
    _, rig = _rig(skeleton_spec_from_skin(sk, "CesiumMan"))
    to_rig = np.array([rig.names.index(n) for n in sk.joint_names])
    m = sk.meshes[0]
    truth = to_rig[face_truth(m.faceset, m.joints, m.weights, len(sk.joint_names))]
    result = bind_facesets(
        [m.faceset], skeleton_array(rig), BindOptions(calibration="none", rigid=rigid)
    )
    s = score(m.faceset, result.face_elements(0), truth, rig.parents)
    assert s.faces == 4672
    assert s.face_accuracy == pytest.approx(face, abs=0.002)
    assert s.area_accuracy == pytest.approx(area, abs=0.002)
    assert s.neighbour_accuracy == pytest.approx(neighbour, abs=0.002)
