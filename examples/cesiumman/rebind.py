"""CesiumMan (glTF, artist-weighted): strip its skin weights, bind the mesh to the model's own
skeleton with the paper's algorithm, and score the result against the artist's weights.

    python examples/cesiumman/rebind.py [OUT_DIR]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from pxr import Sdf, Usd

from usd_artbody.binding.bind import BindOptions, bind_facesets
from usd_artbody.binding.preprocessing import skeleton_array
from usd_artbody.binding.scoring import face_truth, score
from usd_artbody.commands import Editor
from usd_artbody.formats.gltf.reader import load_gltf_skin
from usd_artbody.kinematics.rig import Rig
from usd_artbody.stage.authoring import save_layer

MODEL = Path(__file__).resolve().parents[2] / "tests" / "data" / "gltf" / "CesiumMan.glb"


def main(out_dir: str = "cesiumman_out") -> dict:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    layer = Sdf.Layer.CreateAnonymous(".usda")
    stage = Usd.Stage.Open(layer)
    ed = Editor(stage)
    ed.run("new-body", from_file=str(MODEL))  # the model's own skeleton
    rig = Rig.from_body(ed.body)
    skin = load_gltf_skin(MODEL)
    mesh = skin.meshes[0]
    to_rig = np.array([rig.names.index(n) for n in skin.joint_names])
    truth = to_rig[face_truth(mesh.faceset, mesh.joints, mesh.weights, len(skin.joint_names))]
    result = bind_facesets([mesh.faceset], skeleton_array(rig), BindOptions(calibration="none"))
    s = score(mesh.faceset, result.face_elements(0), truth, rig.parents)
    print(f"CesiumMan re-bound: {s}")
    ed.run("bind", geometry=str(MODEL), no_calibrate=True)  # the same binding, on the stage
    path = save_layer(layer, out / "cesiumman.usda")
    from usd_artbody.stage.render import render

    picture = render(stage, out / "cesiumman.png", view="three-quarter")
    return {"score": s, "stage": path, "picture": picture}


if __name__ == "__main__":
    main(*sys.argv[1:])
