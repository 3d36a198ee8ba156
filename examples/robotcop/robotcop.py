"""robotcop.iv (SGI's inventor-data): bind its 90 unlabelled facesets to the 20-joint skeleton
in robotcop_skeleton.json, key a seated "wave and kick", write the stage and pictures.

    python examples/robotcop/robotcop.py [OUT_DIR]

Needs Debian's inventor-data (/usr/share/inventor/data/models/robots/robotcop.iv).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

from pxr import Sdf, Usd

from usd_artbody.authoring import save_layer
from usd_artbody.commands import Editor

HERE = Path(__file__).resolve().parent
MODEL = Path("/usr/share/inventor/data/models/robots/robotcop.iv")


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
    for f in range(0, 25, 4):
        s = math.sin(2 * math.pi * f / 24)
        ed.run("key", joint="r_elbow", values=[-60 - 40 * s], time=f, interpolation="cubic")
        ed.run("key", joint="r_shoulder", values=[0, 0, 20 * s], time=f, interpolation="cubic")
        ed.run("key", joint="l_knee", values=[60 + 40 * s], time=f, interpolation="cubic")
        ed.run("key", joint="head", values=[0, 0, 25 * s], time=f, interpolation="cubic")
    ed.run("time-range", start=0, end=24, fps=24)
    files = {"stage": save_layer(layer, out / "robotcop.usda")}
    from usd_artbody.render import render

    files["picture"] = render(
        stage,
        out / "robotcop.png",
        time=6,
        view="three-quarter",
        title="robotcop bound to its 20-joint skeleton (frame 6)",
    )
    print(f"wrote {files['stage']} and {files['picture']}")
    return files


if __name__ == "__main__":
    main(*sys.argv[1:])
