"""legoDog.iv (SGI's inventor-data, 86 Lego bricks): the built-in quadruped skeleton,
calibrated onto the bricks (eq. 3), bound, and keyed into a trot — the paper's "animals with
four legs".

    python examples/legodog/legodog.py [OUT_DIR]
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

from pxr import Sdf, Usd

from usd_artbody.authoring import save_layer
from usd_artbody.commands import Editor

MODEL = Path("/usr/share/inventor/data/models/toys/legoDog.iv")


def main(out_dir: str = "legodog_out") -> dict[str, Path]:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    layer = Sdf.Layer.CreateAnonymous(".usda")
    stage = Usd.Stage.Open(layer)
    ed = Editor(stage)
    ed.run("new-body", template="quadruped")
    r = ed.run(
        "bind",
        geometry=str(MODEL),
        calibrate="uniform",
        report_text=str(out / "binding_report.txt"),
    )
    print(r.message)
    # A trot: diagonal legs together, half a cycle apart.
    for f in range(0, 17, 2):
        s = math.sin(2 * math.pi * f / 16)
        for leg, phase in (("l_shoulder", 1), ("r_hip", 1), ("r_shoulder", -1), ("l_hip", -1)):
            ed.run("key", joint=leg, values=[0, 25 * s * phase, 0], time=f, interpolation="cubic")
        ed.run("key", joint="tail1", values=[0, 0, 20 * s], time=f, interpolation="cubic")
        ed.run("key", joint="head", values=[0, 8 * s, 0], time=f, interpolation="cubic")
    ed.run("time-range", start=0, end=16, fps=24)
    files = {"stage": save_layer(layer, out / "legodog.usda")}
    from usd_artbody.render import render

    files["picture"] = render(
        stage,
        out / "legodog.png",
        time=4,
        view="three-quarter",
        title="legoDog bound to the quadruped skeleton (frame 4)",
    )
    return files


if __name__ == "__main__":
    main(*sys.argv[1:])
