"""Build an arm from a skeleton file, pose it over time with the command set, print FK.

python examples/pose_arm.py [OUT.usda]
"""

from __future__ import annotations

import sys
from pathlib import Path

from pxr import Usd

from usd_artbody import Rig
from usd_artbody.commands import Editor
from usd_artbody.kinematics.rig import read_local

HERE = Path(__file__).resolve().parent


def main(out: str = "arm.usda") -> None:
    stage = Usd.Stage.CreateNew(out)
    ed = Editor(stage)
    ed.run("new-body", from_file=str(HERE / "arm.json"))
    for frame, bend in ((1, 0.0), (12, -90.0), (24, -150.0)):
        ed.run("pose", joint="elbow", values=[bend], time=frame)
    for frame, lift in ((1, 0.0), (12, 30.0), (24, 0.0)):
        ed.run("pose", joint="shoulder", values=[0, 0, lift], time=frame)
    stage.SetStartTimeCode(1)
    stage.SetEndTimeCode(24)
    stage.Save()
    body = ed.body
    rig = Rig.from_body(body)
    for frame in (1, 12, 24):
        q, t = read_local(body, rig, frame)
        _, ends = rig.link_points(rig.world_matrices(q, t))
        print(f"frame {frame:>2}: wrist end at {ends[-1].round(4).tolist()}")


if __name__ == "__main__":
    main(*sys.argv[1:])
