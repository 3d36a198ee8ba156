"""MakeHuman's 163-bone production rig (face, eye, tongue, twist and finger bones) bound to its
body by bone heat, scored against the artist's weights (.mhw) and the per-face truth file.

Blender 4.2's bone heat on the same OBJ and bones, measured by
benchmarks/bench_binding_quality.py on this machine: 64.1 % face accuracy, L1 0.738 (with or
without merged seams). Ours must be at least as good on both."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest
from pxr import Usd

from usd_artbody.binding.bind import BindOptions, bind_facesets
from usd_artbody.binding.preprocessing import skeleton_array
from usd_artbody.binding.scoring import score
from usd_artbody.formats.makehuman import (
    joint_name,
    obj_used_vertices,
    obj_vertices,
    read_mhskel,
    read_mhw,
)
from usd_artbody.formats.obj import load_obj
from usd_artbody.kinematics.rig import Rig
from usd_artbody.model.body_build import build_body

MH = Path(__file__).resolve().parent / "data" / "makehuman"
BLENDER_FACE = 0.641
BLENDER_L1 = 0.738


@pytest.fixture(scope="module")
def makehuman():
    obj = MH / "makehuman_body.obj"
    v = obj_vertices(obj)
    spec = read_mhskel(MH / "default.mhskel", v)
    stage = Usd.Stage.CreateInMemory()
    rig = Rig.from_body(build_body(stage, spec))
    (fs,) = load_obj(obj)
    artist = read_mhw(MH / "default_weights.mhw", list(rig.names), len(v))
    artist = artist[obj_used_vertices(obj)].astype(np.float64)
    artist /= artist.sum(axis=1, keepdims=True)
    truth_file = json.loads((MH / "makehuman_truth.json").read_text())
    truth = np.array(
        [rig.names.index(joint_name(truth_file["names"][i])) for i in truth_file["face_joint"]]
    )
    return stage, rig, fs, artist, truth


def _bind(makehuman, **options):
    _, rig, fs, _, _ = makehuman
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the skeleton fits: no fit warning
        return bind_facesets([fs], skeleton_array(rig), BindOptions(calibration="none", **options))


@pytest.fixture(scope="module")
def bound(makehuman):
    return _bind(makehuman)


def test_makehuman_beats_blender_bone_heat(makehuman, bound) -> None:
    _, rig, fs, artist, truth = makehuman
    result = bound
    assert result.paths[0]["path"] == "bone heat"
    s = score(fs, result.face_elements(0), truth, rig.parents)
    assert s.face_accuracy == pytest.approx(0.708, abs=0.005)
    assert s.face_accuracy > BLENDER_FACE
    heat = result.smooth[0].heat
    ours = heat.dense(rig.count)
    assert np.all(heat.weights.sum(axis=1) > 0.999)  # nobody unweighted
    l1 = float(np.abs(ours - artist).sum(axis=1).mean())
    assert l1 == pytest.approx(0.676, abs=0.005)
    assert l1 < BLENDER_L1


def test_face_and_eye_bones_do_not_steal_the_head(makehuman, bound) -> None:
    _, rig, _, artist, _ = makehuman
    result = bound
    reasons = result.paths[0]["nonDeforming"]
    names = list(rig.names)
    # Bones the artist gave no weight at all are all found non-deforming...
    unweighted = {names[j] for j in np.nonzero(artist.sum(axis=0) == 0)[0]} - {"root"}
    assert unweighted <= set(reasons), unweighted - set(reasons)
    for bone in ("eye_L", "eye_R", "tongue00", "jaw", "oculi02_L", "temporalis02_R"):
        assert bone in reasons, bone
    # ... and no limb, spine, finger or toe bone is.
    for name in names:
        if name.startswith(("upperarm", "lowerarm", "finger", "toe", "spine", "upperleg", "foot")):
            assert name not in reasons, (name, reasons.get(name))
    got = np.array(names)[result.face_elements(0)]
    assert not set(got) & set(reasons)


def test_exclude_and_include_patterns(makehuman) -> None:
    rig = makehuman[1]
    result = _bind(makehuman, exclude=("breast_*",), include=("jaw",))
    reasons = result.paths[0]["nonDeforming"]
    assert reasons["breast_L"] == reasons["breast_R"] == "excluded by pattern"
    assert "jaw" not in reasons
    names = list(rig.names)
    heat = result.smooth[0].heat
    used = set(np.array(names)[np.unique(heat.indices[heat.weights > 0])])
    assert "jaw" in used and not {"breast_L", "breast_R"} & used


def test_report_says_which_path_and_why(bound) -> None:
    from usd_artbody.binding.report import dumps, report_text

    options = BindOptions(calibration="none")
    rep = json.loads(dumps(bound, options))
    (path,) = rep["paths"]
    assert path["path"] == "bone heat" and path["why"].startswith("whole skin")
    assert path["nonDeforming"]["eye_L"].startswith("helper rig inside head's volume")
    assert rep["fit"]["ok"] is True
    text = report_text(bound, options)
    assert "Path body: bone heat (whole skin" in text
    assert "  not deforming: tongue00: " in text
