"""robotcop.iv (SGI's inventor-data): bind its 90 unlabelled facesets to the 20-joint skeleton
in robotcop_skeleton.json, stand it up and key a walk, write the stage and a picture.

The model sits (thighs forward, knees bent), so the walk is placed by inverse kinematics: at
every other frame each ankle is sent to a point on a stepping curve under its hip (forward and
back, lifted while it swings forward) and each wrist to a point beside the hip, swinging
opposite; the ankles are keyed to keep the feet level. A walk in place, one cycle in 24
frames. Its limits (robotcop_skeleton.json) are relative to the seated rest: the hips extend
by up to 90 degrees and the knees straighten by up to 60, so it can stand.

    python examples/robotcop/robotcop.py [OUT_DIR]

Needs Debian's inventor-data (/usr/share/inventor/data/models/robots/robotcop.iv).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

from pxr import Sdf, Usd

from usd_artbody.commands import Editor
from usd_artbody.stage.authoring import save_layer

HERE = Path(__file__).resolve().parent
MODEL = Path("/usr/share/inventor/data/models/robots/robotcop.iv")
HIP_X = {"l": 84.0, "r": -153.0}  # mm, the hips' sideways positions (Z up, facing -Y)
HAND_X = {"l": 240.0, "r": -275.0}


def step_target(side: str, frame: int, phase: float) -> tuple[tuple, tuple]:
    """Where the ankle and the wrist of *side* go at *frame*: the ankle 650 mm under the hip,
    120 mm forward and back, lifted up to 60 mm while it moves forward; the wrist beside the
    hip, swinging 90 mm the other way."""
    a = 2 * math.pi * frame / 24 + phase
    ankle = (HIP_X[side], 20 + 120 * math.cos(a), -650 + 60 * max(0.0, math.sin(a)))
    wrist = (HAND_X[side], 20 - 90 * math.cos(a), -60.0)
    return ankle, wrist


def main(out_dir: str = "robotcop_out") -> dict[str, Path]:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    layer = Sdf.Layer.CreateAnonymous(".usda")
    stage = Usd.Stage.Open(layer)
    ed = Editor(stage)
    ed.run("new-body", from_file=str(HERE / "robotcop_skeleton.json"))
    r = ed.run(
        "bind", geometry=str(MODEL), no_calibrate=True, report_text=str(out / "binding_report.txt")
    )
    print(r.message)
    for f in range(0, 25, 2):
        for side, phase in (("l", 0.0), ("r", math.pi)):
            ankle, wrist = step_target(side, f, phase)
            ed.run(
                "ik",
                effector=f"{side}_ankle",
                target=list(ankle),
                root=f"{side}_hip",
                point="origin",
                time=f,
                key=True,
            )
            hip = ed.body.joint(f"{side}_hip").dof_values(f)[1]
            knee = ed.body.joint(f"{side}_knee").dof_values(f)[0]
            ed.run("key", joint=f"{side}_ankle", values=[-(hip + knee), 0], time=f)
            ed.run(
                "ik",
                effector=f"{side}_wrist",
                target=list(wrist),
                root=f"{side}_shoulder",
                point="origin",
                time=f,
                key=True,
            )
    ed.run("time-range", start=0, end=24, fps=24)
    files = {"stage": save_layer(layer, out / "robotcop.usda")}
    from usd_artbody.stage.render import render

    files["picture"] = render(
        stage,
        out / "robotcop.png",
        time=6,
        view="three-quarter",
        title="robotcop bound to its 20-joint skeleton, walking (frame 6)",
    )
    print(f"wrote {files['stage']} and {files['picture']}")
    return files


if __name__ == "__main__":
    main(*sys.argv[1:])
