"""Blender 4.2 imports our UsdSkel form and deforms it as Pixar's UsdSkel.BakeSkinning does.

Runs only where Blender's Python module is installed (``pip install -e .[blender]``, Python
3.11); elsewhere every test here is skipped with that reason, and is then not a pass. Blender
runs in a child process: bpy ships its own USD build, which must not share a process with
usd-core's pxr.

Blender's documented conversions (docs/dcc.md) are applied to Pixar's world points before the
comparison: a Y-up file is turned by +90 degrees about X, metersPerUnit is *not* applied.

Tolerance: Blender keeps vertex coordinates, bone matrices and the skinning sums in float32
(Pixar's bake writes float32 points too), so the two sides differ by a few float32 ulps of
the model's extent. Measured with bpy 4.2.0: at most 3.5e-7 x extent (6.1e-5 at an extent
of 175, where a float32 ulp is 1.5e-5: 4 ulps) over the frames below, rigid and smooth; the
bound is 2e-6 x extent (about 23 ulps there), while the posed frames move points by 18-89 %
of the extent.
"""

from __future__ import annotations

import importlib.util
import shutil
from pathlib import Path

import numpy as np
import pytest
from pxr import Gf, Usd, UsdGeom, UsdSkel

from tests.helpers import run_blender_script, run_cli, write_bound_human

# find_spec locates bpy without importing it into this (pxr) process.
pytestmark = pytest.mark.skipif(
    importlib.util.find_spec("bpy") is None,
    reason="Blender's Python module is not installed: pip install -e .[blender] (Python 3.11)",
)

REL_TOL = 2e-6
# Y-up (x, y, z) -> Blender's Z-up (x, -z, y): +90 degrees about X.
Y_UP_TO_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])

BLENDER_SCRIPT = r"""
import json, sys
import bpy

path, out = sys.argv[1], sys.argv[2]
frames = [int(f) for f in sys.argv[3].split(",")]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.wm.usd_import(filepath=path, import_skeletons=True, set_frame_range=True)
scene = bpy.context.scene
res = {"frame_range": [scene.frame_start, scene.frame_end], "meshes": {}, "armatures": {},
       "frames": {}}
for o in scene.objects:
    if o.type == "MESH":
        res["meshes"][o.name] = [m.type for m in o.modifiers]
    elif o.type == "ARMATURE":
        ad = o.animation_data
        res["armatures"][o.name] = {
            "bones": [b.name for b in o.data.bones],
            "action": bool(ad and ad.action and ad.action.fcurves),
        }
for f in frames:
    scene.frame_set(f)
    dg = bpy.context.evaluated_depsgraph_get()
    pts = {}
    for o in scene.objects:
        if o.type != "MESH":
            continue
        ev = o.evaluated_get(dg)
        me = ev.to_mesh()
        mw = ev.matrix_world
        pts[o.name] = [list(mw @ v.co) for v in me.vertices]
        ev.to_mesh_clear()
    res["frames"][str(f)] = pts
with open(out, "w") as fh:
    json.dump(res, fh)
"""


def _blender_import(skel: Path, frames: list[int], tmp_path: Path) -> dict:
    return run_blender_script(BLENDER_SCRIPT, skel, frames, tmp_path)


def _world_points(stage: Usd.Stage, time: float) -> dict[str, np.ndarray]:
    cache = UsdGeom.XformCache(time)
    out = {}
    for prim in stage.Traverse():
        if prim.IsA(UsdGeom.Mesh):
            m = np.array(cache.GetLocalToWorldTransform(prim)).T
            pts = np.array(UsdGeom.Mesh(prim).GetPointsAttr().Get(time), dtype=np.float64)
            out[prim.GetName()] = pts @ m[:3, :3].T + m[:3, 3]
    return out


def _pixar_baked(skel: Path, tmp_path: Path) -> Usd.Stage:
    """A copy of *skel* baked in memory by Pixar's C++ (the file under test stays as is)."""
    baked_path = tmp_path / (skel.stem + "_baked.usda")
    shutil.copy(skel, baked_path)
    baked = Usd.Stage.Open(str(baked_path))
    interval = Gf.Interval(baked.GetStartTimeCode(), baked.GetEndTimeCode())
    assert UsdSkel.BakeSkinning(UsdSkel.Root(baked.GetDefaultPrim()), interval)
    return baked


def _demo(tmp_path: Path) -> Path:
    """The demo: walk cycle, Y-up, metersPerUnit 0.01 (centimetres)."""
    assert run_cli("demo", "-o", tmp_path / "demo", "--no-pictures").code == 0
    return tmp_path / "demo" / "demo.usda"


def _human(tmp_path: Path) -> Path:
    """The Editor-built body of test_usdskel: rest at 1, posed at 2 and 3, a moved root."""
    return write_bound_human(tmp_path)


# (source, rest frame, posed frames): the human's frame 1 is its rest pose; the demo walks
# from frame 0 on.
CASES = {"human": (_human, 1, [2, 3]), "demo": (_demo, None, [0, 30, 47])}


@pytest.mark.slow
@pytest.mark.parametrize("smooth", [False, True], ids=["rigid", "smooth"])
@pytest.mark.parametrize("case", sorted(CASES))
def test_blender_deforms_like_pixar_bake(case: str, smooth: bool, tmp_path: Path) -> None:
    make, rest, posed = CASES[case]
    src = make(tmp_path)
    skel = tmp_path / "skel.usda"
    args = ["export-skel", src, "-o", skel] + (["--smooth"] if smooth else [])
    r = run_cli(*args)
    assert r.code == 0, r

    exported = Usd.Stage.Open(str(skel))
    assert UsdGeom.GetStageUpAxis(exported) == "Y"
    # The demo is in centimetres: Blender's points equal the stage's unscaled numbers.
    assert UsdGeom.GetStageMetersPerUnit(exported) == 0.01  # both bodies are in centimetres
    (skeleton,) = [p for p in exported.Traverse() if p.IsA(UsdSkel.Skeleton)]
    joints = UsdSkel.Skeleton(skeleton).GetJointsAttr().Get()
    frames = ([rest] if rest is not None else []) + posed
    got = _blender_import(skel, frames, tmp_path)

    # An armature whose bones are the joints ('.' would become '_'; our names have none),
    # with a keyed action; every mesh piece gets an Armature modifier.
    assert len(got["armatures"]) == 1
    (arm,) = got["armatures"].values()
    assert arm["action"]
    assert sorted(arm["bones"]) == sorted(j.split("/")[-1].replace(".", "_") for j in joints)
    assert got["frame_range"] == [exported.GetStartTimeCode(), exported.GetEndTimeCode()]
    rest_pts = _world_points(exported, Usd.TimeCode.Default())  # unskinned, bind pose
    assert set(got["meshes"]) == set(rest_pts) and len(rest_pts) >= 18
    assert all(mods == ["ARMATURE"] for mods in got["meshes"].values())

    baked = _pixar_baked(skel, tmp_path)
    extent = max(float(np.abs(p).max()) for p in rest_pts.values())
    for f in frames:
        ref = {n: p @ Y_UP_TO_Z_UP.T for n, p in _world_points(baked, float(f)).items()}
        blend = {n: np.array(p, dtype=np.float64) for n, p in got["frames"][str(f)].items()}
        assert set(blend) == set(ref)
        diff = max(float(np.abs(blend[n] - ref[n]).max()) for n in ref)
        moved = max(float(np.abs(ref[n] - rest_pts[n] @ Y_UP_TO_Z_UP.T).max()) for n in ref)
        print(
            f"{case} {'smooth' if smooth else 'rigid'} frame {f}: max |Blender - Pixar| = "
            f"{diff:.3g} ({diff / extent:.3g} x extent {extent:.4g}), moved {moved:.4g}"
        )
        assert diff <= REL_TOL * extent, (f, diff, extent)
        if f == rest:
            assert moved <= REL_TOL * extent, (f, moved)
        else:
            assert moved >= 0.1 * extent, (f, moved)  # a real pose, not a trivial match
