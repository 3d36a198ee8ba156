"""A BVH clip applied to the 20-joint human: the bvhio example's motion retargeted by joint
names onto human20, written as keys, and exported back to BVH.

    python examples/bvh/apply_bvh.py [OUT_DIR]
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from pxr import Sdf, Usd

from usd_artbody.commands import Editor
from usd_artbody.stage.authoring import save_layer

HERE = Path(__file__).resolve().parent


def main(out_dir: str = "bvh_out") -> dict[str, Path]:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    layer = Sdf.Layer.CreateAnonymous(".usda")
    stage = Usd.Stage.Open(layer)
    ed = Editor(stage)
    ed.run("new-body", template="human20")
    names = json.loads((HERE / "names.json").read_text())
    r = ed.run("motion", bvh=str(HERE / "clip.bvh"), map=str(HERE / "names.json"))
    print(r.message)
    files = {"stage": save_layer(layer, out / "human_with_clip.usda"), "map": HERE / "names.json"}
    from usd_artbody.animation.bvh_motion import bvh_from_body
    from usd_artbody.formats.bvh import write_bvh

    files["bvh"] = write_bvh(bvh_from_body(ed.body), out / "human20.bvh")
    print(f"mapped {len(names)} joints; wrote {files['stage']} and {files['bvh']}")
    return files


if __name__ == "__main__":
    main(*sys.argv[1:])
