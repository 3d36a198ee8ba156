"""The fit check: a skeleton that does not fit its skin (moved beside it, arms posed away from
the mesh's, nowhere near it) is reported with measured figures, and is an error with strict."""

from __future__ import annotations

import copy
import warnings
from pathlib import Path

import numpy as np
import pytest
from pxr import Usd

from usd_artbody.binding.bind import BindOptions, bind_facesets
from usd_artbody.binding.fit import FitWarning
from usd_artbody.binding.preprocessing import skeleton_array
from usd_artbody.errors import ArtBodyError
from usd_artbody.formats.gltf import load_gltf_skin
from usd_artbody.formats.gltf.skeleton import skeleton_spec_from_skin
from usd_artbody.kinematics.rig import Rig
from usd_artbody.model.body_build import build_body

GLTF = Path(__file__).resolve().parent / "data" / "gltf"


@pytest.fixture(scope="module")
def cesium():
    sk = load_gltf_skin(GLTF / "CesiumMan.glb")
    stage = Usd.Stage.CreateInMemory()
    rig = Rig.from_body(build_body(stage, skeleton_spec_from_skin(sk, "CesiumMan")))
    return stage, skeleton_array(rig), sk.meshes[0].faceset


def _bind(skel, fs, strict=False):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = bind_facesets([fs], skel, BindOptions(calibration="none", strict=strict))
    return result, [w for w in caught if issubclass(w.category, FitWarning)]


def test_own_skeleton_fits(cesium) -> None:
    _, skel, fs = cesium
    result, caught = _bind(skel, fs)
    assert caught == []
    assert result.paths[0]["fit"]["linksInside"] == pytest.approx(0.932, abs=0.005)


def test_skeleton_beside_the_mesh_warns_and_strict_fails(cesium) -> None:
    _, skel, fs = cesium
    moved = copy.deepcopy(skel)
    side = np.array([0.3, 0.0, 0.0])  # CesiumMan stands Y up, 1.14 m wide (X), as glTF says
    moved.origins = moved.origins + side
    moved.ends = moved.ends + side
    _, caught = _bind(moved, fs)
    assert len(caught) == 1
    msg = str(caught[0].message)
    assert "does not fit the skin: 12% of the links inside the skin" in msg
    assert "\n" not in msg
    with pytest.raises(ArtBodyError, match=r"12% of the links inside the skin.*--strict"):
        _bind(moved, fs, strict=True)


def test_arms_posed_off_the_mesh_warn(cesium) -> None:
    """An A-pose skeleton over a T-pose mesh: the arm chains turned 30 degrees down."""
    _, skel, fs = cesium
    posed = copy.deepcopy(skel)
    a = np.radians(30.0)
    for chain in (slice(5, 8), slice(8, 11)):  # the left and right arm elements
        pivot = posed.origins[chain][0].copy()
        s = 1.0 if pivot[0] < 0 else -1.0  # arms along X, Y up: turn each one down
        rot = np.array([[np.cos(a), -s * np.sin(a), 0], [s * np.sin(a), np.cos(a), 0], [0, 0, 1]])
        posed.origins[chain] = (posed.origins[chain] - pivot) @ rot.T + pivot
        posed.ends[chain] = (posed.ends[chain] - pivot) @ rot.T + pivot
    assert all("arm" in n for n in posed.names[5:11])
    result, caught = _bind(posed, fs)
    assert len(caught) == 1 and "64% of the links inside the skin" in str(caught[0].message)
    assert result.paths[0]["fit"]["linksInside"] == pytest.approx(0.644, abs=0.005)
