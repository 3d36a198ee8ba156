"""legoDog.iv (SGI's inventor-data; Thad Beier's Lego dog, 10 bricks and their studs, 86
facesets): a quadruped skeleton laid on the bricks, bound, and keyed into a trot — the paper's
"animals with four legs".

The dog is a toy, not an animal: it is 6.6 cm tall and 15 cm long, four layers of 2×4 bricks
whose legs are single bricks lying flat under the body (front legs reaching forward, hind legs
under the hips, the tail between them). The built-in ``quadruped`` template stands on long
vertical legs, so calibrating it onto these bricks (eq. 3) would put its knees in mid-air;
instead ``legodog_skeleton.json`` places eight joints on the bricks (measured from their
boxes): pelvis and chest along the body, the head on the two stacked head bricks, a tail, and
one revolute joint per leg about the dog's lateral axis where the leg brick meets the body, as a
Lego hinge would be. The trot rocks the diagonal legs together, half a cycle apart.

    python examples/legodog/legodog.py [OUT_DIR]
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

from pxr import Sdf, Usd

from usd_artbody.commands import Editor
from usd_artbody.stage.authoring import save_layer

HERE = Path(__file__).resolve().parent
MODEL = Path("/usr/share/inventor/data/models/toys/legoDog.iv")


def main(out_dir: str = "legodog_out") -> dict[str, Path]:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    layer = Sdf.Layer.CreateAnonymous(".usda")
    stage = Usd.Stage.Open(layer)
    ed = Editor(stage)
    ed.run("new-body", from_file=str(HERE / "legodog_skeleton.json"))
    r = ed.run(
        "bind", geometry=str(MODEL), no_calibrate=True, report_text=str(out / "binding_report.txt")
    )
    print(r.message)
    # A trot: diagonal legs together, half a cycle apart; the tail wags, the head nods.
    for f in range(0, 17, 2):
        s = math.sin(2 * math.pi * f / 16)
        for leg, phase in (
            ("l_front_leg", 1),
            ("r_hind_leg", 1),
            ("r_front_leg", -1),
            ("l_hind_leg", -1),
        ):
            ed.run("key", joint=leg, values=[25 * s * phase], time=f, interpolation="cubic")
        ed.run("key", joint="tail", values=[0, 0, 30 * s], time=f, interpolation="cubic")
        ed.run("key", joint="head", values=[0, 10 * s, 0], time=f, interpolation="cubic")
    ed.run("time-range", start=0, end=16, fps=24)
    files = {"stage": save_layer(layer, out / "legodog.usda")}
    from usd_artbody.stage.render import render

    files["picture"] = render(
        stage,
        out / "legodog.png",
        time=4,
        view="three-quarter",
        title="legoDog bound to its skeleton (frame 4)",
    )
    print(f"wrote {files['stage']} and {files['picture']}")
    return files


if __name__ == "__main__":
    main(*sys.argv[1:])
