"""cubeMan.iv (SGI's inventor-data): the skeleton taken from its own hierarchy (each
"X motion" Separator a joint), its 19 cubes bound without looking at their labels, and a pose
by inverse kinematics: the left hand reaches up and forward.

    python examples/cubeman/cubeman.py [OUT_DIR]
"""

from __future__ import annotations

import sys
from pathlib import Path

from pxr import Sdf, Usd

from usd_artbody.commands import Editor
from usd_artbody.stage.authoring import save_layer

MODEL = Path("/usr/share/inventor/data/models/robots/cubeMan.iv")


def main(out_dir: str = "cubeman_out") -> dict:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    layer = Sdf.Layer.CreateAnonymous(".usda")
    stage = Usd.Stage.Open(layer)
    ed = Editor(stage)
    ed.run("new-body", from_file=str(MODEL))  # the hierarchy is the skeleton
    r = ed.run("bind", geometry=str(MODEL), no_calibrate=True)
    print(r.message)
    target = [0.15, 0.95, 0.25]
    r = ed.run("ik", effector="lt_hand", target=target, root="lt_shoulder")
    print(r.message)
    path = save_layer(layer, out / "cubeman.usda")
    from usd_artbody.stage.render import render

    picture = render(
        stage, out / "cubeman.png", view="three-quarter", title="cubeMan: left hand placed by IK"
    )
    return {"stage": path, "picture": picture, "ik": r.data}


if __name__ == "__main__":
    main(*sys.argv[1:])
