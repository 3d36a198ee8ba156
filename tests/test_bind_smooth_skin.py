"""bind with smooth skins: a bone-heat faceset written whole under /<Body>/SmoothSkin with its
weights; Pixar's UsdSkel bake of the exported form, with a joint turned, equals our own
posing of it, and at rest both give back the original points."""

from __future__ import annotations

import shutil
import warnings
from pathlib import Path

import numpy as np
from pxr import Gf, Usd, UsdGeom, UsdSkel

from usd_artbody.binding.bind import BindOptions, bind_facesets
from usd_artbody.binding.preprocessing import skeleton_array
from usd_artbody.binding.smooth_skin import posed_smooth_skins
from usd_artbody.binding.stage_writer import write_binding
from usd_artbody.formats.gltf import load_gltf_skin
from usd_artbody.formats.gltf.skeleton import skeleton_spec_from_skin
from usd_artbody.kinematics.rig import Rig
from usd_artbody.model.body import Body
from usd_artbody.model.body_build import build_body
from usd_artbody.model.faceset import FaceSet
from usd_artbody.stage.usdskel import export_usdskel
from usd_artbody.stage.validation import validate

GLTF = Path(__file__).resolve().parent / "data" / "gltf"


def test_smooth_skin_written_posed_and_exported(tmp_path: Path) -> None:
    sk = load_gltf_skin(GLTF / "CesiumMan.glb")
    path = tmp_path / "bound.usda"
    stage = Usd.Stage.CreateNew(str(path))
    body = build_body(stage, skeleton_spec_from_skin(sk, "CesiumMan"))
    rig = Rig.from_body(body)
    m = sk.meshes[0].faceset
    fs = FaceSet(m.name, m.points, m.face_vertex_counts, m.face_vertex_indices)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result = bind_facesets([fs], skeleton_array(rig), BindOptions(calibration="none"))
    written = write_binding(stage, body, result, smooth_skin=True)
    assert [str(p) for p in written] == [f"{body.path}/SmoothSkin/{fs.name}"]
    stage.Save()
    assert validate(stage) == []
    # At rest the posed skin is the mesh itself.
    (posed,) = posed_smooth_skins(stage)
    np.testing.assert_allclose(posed.points, fs.points, atol=1e-5)
    # Turn a shoulder and pose it ourselves...
    body = Body.find(stage)
    arm = next(j for j in body.joints() if j.name == "Skeleton_arm_joint_L__4_")
    xf = UsdGeom.Xformable(arm.prim)
    orient = next(op for op in xf.GetOrderedXformOps() if "orient" in op.GetOpName())
    q = orient.Get()
    turn = Gf.Quatf(float(np.cos(0.4)), Gf.Vec3f(float(np.sin(0.4)), 0.0, 0.0))
    orient.Set(q * turn)
    stage.Save()
    (posed,) = posed_smooth_skins(stage)
    moved = np.linalg.norm(posed.points - fs.points, axis=1)
    assert moved.max() > 0.05 and np.mean(moved > 1e-4) < 0.5  # the arm moves, not all
    # ... and by Pixar's bake of the exported UsdSkel form.
    out = tmp_path / "skel.usda"
    export_usdskel(stage, out)
    baked = tmp_path / "baked.usda"
    shutil.copy(out, baked)
    b = Usd.Stage.Open(str(baked))
    assert UsdSkel.BakeSkinning(UsdSkel.Root(b.GetDefaultPrim()), Gf.Interval.GetFullInterval())
    meshes = [p for p in b.Traverse() if p.IsA(UsdGeom.Mesh)]
    assert len(meshes) == 1
    pts = np.array(UsdGeom.Mesh(meshes[0]).GetPointsAttr().Get(), dtype=np.float64)
    w = np.array(UsdGeom.XformCache().GetLocalToWorldTransform(meshes[0])).T
    np.testing.assert_allclose(pts @ w[:3, :3].T + w[:3, 3], posed.points, atol=1e-4)
