"""Blender 4.2 imports our ``export-gltf`` output as an armature with the action, and its
evaluated vertices at the keyed frames match our linear blend skinning: the stage's display
points (:func:`usd_artbody.stage.render.gather`) for the rigid binding; for ``--smooth``, the
same weights as ``export-skel --smooth`` writes them, deformed by Pixar's ``UsdSkel`` bake.

Runs only where Blender's Python module is installed (``pip install -e .[blender]``, Python
3.11; CI installs it); elsewhere every test here is skipped with that reason. Blender runs in a
child process (bpy ships its own USD build, which must not share a process with usd-core's pxr)
and uses its own glTF importer (``io_import_scene_gltf2``), an implementation independent of
ours.

Conventions compared, by the glTF specification and Blender's documented importer: the file is
metres and Y up; Blender turns Y up into its Z up, (x, y, z) -> (x, -z, y), and keeps metres.
So a Z-up centimetre stage's points, times 0.01, are Blender's numbers without a turn; a Y-up
metre stage's points are turned. Blender places a key at glTF time t on frame ``t * fps``
(24 here, the export's time codes per second), so time code c of a stage starting at s is
frame ``(c - s)``.

Tolerance: both sides hold float32 (the file's accessors, Blender's vertices and bone
matrices): 1e-5 x the model's extent, while the posed frames move points by over 10 % of it.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest
from pxr import Gf, Sdf, Usd, UsdGeom, UsdSkel
from scipy.spatial import cKDTree

from tests.helpers import BOUND_HUMAN_POSES, run_blender_script, run_cli, write_bound_human
from usd_artbody.stage.render import gather

pytestmark = pytest.mark.skipif(
    importlib.util.find_spec("bpy") is None,
    reason="Blender's Python module is not installed: pip install -e .[blender] (Python 3.11)",
)

REL_TOL = 1e-5

BLENDER_SCRIPT = r"""
import json, os, sys
import bpy

path, out = sys.argv[1], sys.argv[2]
frames = [float(f) for f in sys.argv[3].split(",")]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=path)
scene = bpy.context.scene
res = {"fps": scene.render.fps / scene.render.fps_base, "meshes": {}, "armatures": {},
       "rest": {}, "frames": {}}
# The importer's bone display shape (an Icosphere) lives in its own collection.
objects = [o for o in scene.objects
           if "glTF_not_exported" not in {c.name for c in o.users_collection}]
for o in objects:
    if o.type == "MESH":
        res["meshes"][o.name] = [m.type for m in o.modifiers]
        mw = o.matrix_world
        res["rest"][o.name] = [list(mw @ v.co) for v in o.data.vertices]
    elif o.type == "ARMATURE":
        ad = o.animation_data
        act = ad.action if ad else None
        keys = sorted({k.co[0] for fc in act.fcurves for k in fc.keyframe_points}) if act else []
        res["armatures"][o.name] = {"bones": [b.name for b in o.data.bones], "keys": keys}
for f in frames:
    scene.frame_set(int(f))
    dg = bpy.context.evaluated_depsgraph_get()
    pts = {}
    for o in objects:
        if o.type != "MESH":
            continue
        ev = o.evaluated_get(dg)
        me = ev.to_mesh()
        mw = ev.matrix_world
        pts[o.name] = [list(mw @ v.co) for v in me.vertices]
        ev.to_mesh_clear()
    res["frames"][str(int(f))] = pts
with open(out, "w") as fh:
    json.dump(res, fh)
# bpy 4.2 crashes in its interpreter teardown after a glTF import (SIGSEGV once the
# results are written): leave without it.
sys.stdout.flush()
os._exit(0)
"""


def _blender(glb: Path, frames: list[int], tmp_path: Path) -> dict:
    return run_blender_script(BLENDER_SCRIPT, glb, frames, tmp_path)


def _to_blender(up: str, mpu: float) -> np.ndarray:
    """Stage space -> Blender's (Z up, metres), written out by hand: glTF's Y up is turned by
    Blender's importer (x, y, z) -> (x, -z, y); a Z-up stage is not turned at all."""
    turn = np.eye(3) if up == "Z" else np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])
    return turn * mpu


def _ours(stage: Usd.Stage, code: float | None) -> dict[str, np.ndarray]:
    """Our rigid skin: each piece's display points in world space at *code* (None: rest)."""
    return {
        g.path.rsplit("/", 1)[-1]: np.asarray(g.points, dtype=np.float64)
        for g in gather(stage, code, "display")
    }


def _smooth_lbs(stage: Usd.Stage, tmp_path: Path):
    """Our smooth skin (the weights ``--smooth`` gives, as ``export-skel --smooth`` writes
    them) deformed by Pixar's C++ LBS (``UsdSkel.BakeSkinning``): a function of the time code
    (None: the rest) to each mesh's world points."""
    skel = tmp_path / "smooth_skel.usda"
    assert run_cli("export-skel", stage.GetRootLayer().realPath, "-o", skel, "--smooth").code == 0
    rest_stage = Usd.Stage.Open(str(skel))
    baked = Usd.Stage.Open(str(skel))
    interval = Gf.Interval(baked.GetStartTimeCode(), baked.GetEndTimeCode())
    assert UsdSkel.BakeSkinning(UsdSkel.Root(baked.GetDefaultPrim()), interval)

    def points(code: float | None) -> dict[str, np.ndarray]:
        src = rest_stage if code is None else baked
        time = Usd.TimeCode.Default() if code is None else Usd.TimeCode(code)
        cache = UsdGeom.XformCache(time)
        out = {}
        for prim in src.Traverse():
            if prim.IsA(UsdGeom.Mesh):
                m = np.array(cache.GetLocalToWorldTransform(prim)).T
                p = np.array(UsdGeom.Mesh(prim).GetPointsAttr().Get(time), dtype=np.float64)
                out[prim.GetName()] = p @ m[:3, :3].T + m[:3, 3]
        return out

    return points


@pytest.mark.slow
@pytest.mark.parametrize("smooth", [False, True], ids=["rigid", "smooth"])
@pytest.mark.parametrize(("up", "mpu"), [("Y", 1.0), ("Z", 0.01)], ids=["y_m", "z_cm"])
def test_blender_deforms_our_gltf_like_our_lbs(
    up: str, mpu: float, smooth: bool, tmp_path: Path
) -> None:
    stage_path = write_bound_human(tmp_path)
    # The same stage read as Y up in metres, or as Z up in centimetres.
    layer = Sdf.Layer.FindOrOpen(str(stage_path))
    layer.pseudoRoot.SetInfo("upAxis", up)
    layer.pseudoRoot.SetInfo("metersPerUnit", mpu)
    layer.Save()
    glb = tmp_path / "human.glb"
    r = run_cli("export-gltf", stage_path, "-o", glb, *(["--smooth"] if smooth else []))
    assert r.code == 0, r.err
    stage = Usd.Stage.Open(str(stage_path))
    codes = sorted(BOUND_HUMAN_POSES)  # 1 (rest), 2 and 3: keyed time codes
    start = stage.GetStartTimeCode()
    assert stage.GetTimeCodesPerSecond() == 24.0
    frames = [round(c - start) for c in codes]
    got = _blender(glb, frames, tmp_path)

    # One armature, its bones the body's joints, with the action keyed on our frames.
    joints = [p.GetName() for p in stage.Traverse() if p.GetTypeName() == "Xform"]
    assert got["fps"] == 24.0 and len(got["armatures"]) == 1
    (arm,) = got["armatures"].values()
    assert len(arm["bones"]) == 20 and set(arm["bones"]) <= set(joints)
    assert [round(k, 6) for k in arm["keys"]] == [float(f) for f in frames]
    ours_at = _smooth_lbs(stage, tmp_path) if smooth else lambda code: _ours(stage, code)
    rest = ours_at(None)
    assert set(got["meshes"]) == set(rest) and all(
        mods == ["ARMATURE"] for mods in got["meshes"].values()
    )

    conv = _to_blender(up, mpu)
    extent = max(float(np.abs(p @ conv.T).max()) for p in rest.values())
    # Each Blender vertex is matched to our vertex at its rest place (within its piece; a
    # piece's coincident vertices deform alike), then compared frame by frame.
    match = {}
    for name, ours in rest.items():
        b_rest = np.array(got["rest"][name], dtype=np.float64)
        dist, idx = cKDTree(ours @ conv.T).query(b_rest)
        assert dist.max() <= REL_TOL * extent, (name, dist.max())
        match[name] = idx
    for code, frame in zip(codes, frames, strict=True):
        ours = ours_at(float(code))
        diff = moved = 0.0
        for name, idx in match.items():
            want = ours[name][idx] @ conv.T
            blend = np.array(got["frames"][str(frame)][name], dtype=np.float64)
            diff = max(diff, float(np.abs(blend - want).max()))
            moved = max(moved, float(np.abs(want - rest[name][idx] @ conv.T).max()))
        print(f"{up} {mpu:g} smooth={smooth} code {code}: max |Blender - ours| = {diff:.3g}")
        assert diff <= REL_TOL * extent, (code, diff, extent)
        if BOUND_HUMAN_POSES[code] != (0, 0, 0):
            assert moved >= 0.1 * extent, (code, moved)  # a real pose, not a trivial match
