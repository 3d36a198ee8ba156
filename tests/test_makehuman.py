"""MakeHuman reader: the .mhskel's joints on the base mesh and the .mhw's artist weights, checked
against the raw JSON and against makehuman_truth.json (per-face artist joints computed apart
from this reader)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from usd_artbody.binding.scoring import face_truth
from usd_artbody.errors import InputError
from usd_artbody.formats.makehuman import (
    joint_name,
    obj_used_vertices,
    obj_vertices,
    read_mhskel,
    read_mhw,
)
from usd_artbody.formats.obj import load_obj

MH = Path(__file__).resolve().parent / "data" / "makehuman"


@pytest.fixture(scope="module")
def base() -> np.ndarray:
    return obj_vertices(MH / "makehuman_body.obj")


def test_skeleton_joints_are_vertex_means(base: np.ndarray) -> None:
    raw = json.loads((MH / "default.mhskel").read_text())
    spec = read_mhskel(MH / "default.mhskel", base)
    assert len(spec.joints) == 163 and spec.meters_per_unit == pytest.approx(0.1)
    seen: set[str] = set()
    for j in spec.joints:  # parents before children
        assert j.parent is None or j.parent in seen, j.name
        seen.add(j.name)
    by_name = {j.name: j for j in spec.joints}
    for bone in ("upperarm01.L", "head", "toe1-1.R", "eye.L"):
        b = raw["bones"][bone]
        head = base[raw["joints"][b["head"]]].mean(axis=0)
        tail = base[raw["joints"][b["tail"]]].mean(axis=0)
        j = by_name[joint_name(bone)]
        np.testing.assert_allclose(j.position, head, atol=1e-12)
        np.testing.assert_allclose(j.tail, tail, atol=1e-12)
        assert j.parent == (joint_name(b["parent"]) if b["parent"] else None)
    # Standing figure, Y up, in decimetres: about 17 dm tall.
    heights = np.array([j.position[1] for j in spec.joints])
    assert 14.0 < heights.max() - base[:, 1].min() < 20.0


def test_weights_reproduce_the_truth_file(base: np.ndarray) -> None:
    spec = read_mhskel(MH / "default.mhskel", base)
    names = [j.name for j in spec.joints]
    w = read_mhw(MH / "default_weights.mhw", names, len(base))
    used = obj_used_vertices(MH / "makehuman_body.obj")
    (fs,) = load_obj(MH / "makehuman_body.obj")
    np.testing.assert_array_equal(fs.points, base[used])
    sums = w[used].sum(axis=1)  # artist weights: normalised up to rounding, none missing
    assert sums.min() > 0.9 and np.mean(np.abs(sums - 1) < 2e-3) > 0.99
    truth = json.loads((MH / "makehuman_truth.json").read_text())
    wu = w[used]
    order = np.argsort(-wu, axis=1)[:, :8]
    got = face_truth(fs, order, np.take_along_axis(wu, order, axis=1), len(names))
    expect = np.array([names.index(joint_name(truth["names"][i])) for i in truth["face_joint"]])
    assert np.mean(got == expect) > 0.995


def test_bad_files_name_the_element(tmp_path: Path, base: np.ndarray) -> None:
    bad = tmp_path / "bad.mhskel"
    bad.write_text(
        json.dumps(
            {
                "bones": {"a": {"head": "h", "tail": "t", "parent": "nobody"}},
                "joints": {"h": [0], "t": [1]},
            }
        )
    )
    with pytest.raises(InputError, match=r"bad\.mhskel: bones/a: parent 'nobody' is not a bone"):
        read_mhskel(bad, base)
    bad.write_text(
        json.dumps(
            {
                "bones": {"a": {"head": "h", "tail": "t", "parent": None}},
                "joints": {"h": [0], "t": [99999]},
            }
        )
    )
    with pytest.raises(InputError, match=r"bones/a/tail: joint 't' lists vertex 99999"):
        read_mhskel(bad, base)
    w = tmp_path / "bad.mhw"
    w.write_text(json.dumps({"weights": {"b": [[0, 1.0]]}}))
    with pytest.raises(InputError, match=r"weights/b: weights for a bone the skeleton lacks"):
        read_mhw(w, ["a"], 3)
    w.write_text("{not json")
    with pytest.raises(InputError, match=r"bad\.mhw: not a MakeHuman weights"):
        read_mhw(w, ["a"], 3)


def test_table_reads_mhskel_and_mhw_on_the_obj_beside_them(tmp_path: Path) -> None:
    """new --from default.mhskel: 163 joints at the vertex means, in decimetres, Y up; the
    .mhw through the table is read_mhw's matrix; without an OBJ beside it, one clear line."""
    from pxr import Usd, UsdGeom

    from tests.helpers import run_cli
    from usd_artbody.formats import table

    out = tmp_path / "mh.usda"
    r = run_cli("new", out, "--from", MH / "default.mhskel")
    assert r.code == 0 and "163 joints" in r.out, r
    stage = Usd.Stage.Open(str(out))
    assert UsdGeom.GetStageMetersPerUnit(stage) == pytest.approx(0.1)
    assert UsdGeom.GetStageUpAxis(stage) == "Y"
    base = obj_vertices(MH / "makehuman_body.obj")
    w = table.load_weights(MH / "default_weights.mhw")
    assert w.mesh_file.endswith("makehuman_body.obj")
    np.testing.assert_array_equal(
        w.weights, read_mhw(MH / "default_weights.mhw", w.joint_names, len(base))
    )
    lone = tmp_path / "lone"
    lone.mkdir()
    (lone / "default.mhskel").write_text((MH / "default.mhskel").read_text())
    r = run_cli("new", tmp_path / "x.usda", "--from", lone / "default.mhskel")
    assert r.code == 1 and str(lone / "default.mhskel") in r.err and "base mesh" in r.err, r
    assert r.err.count("\n") == 1, r.err
    r = run_cli("new", tmp_path / "y.usda", "--from", MH / "default.mhskel", "--up-axis", "Z")
    assert r.code == 1 and "states its own up axis" in r.err, r
