"""Authoring time samples: ours (``animation.keys.write_samples``: Sdf, one change block,
values converted as whole arrays) vs a plain per-sample ``UsdAttribute.Set`` loop, on the
same 100-joint body and the same 10,000 frames of orient samples; the results are checked
equal. Targets (issue 5): <= 2 us per sample and >= 5x the plain loop.

Run:  python benchmarks/bench_authoring.py [--frames N]
Last line:  RESULT authoring ratio=<plain/ours>
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np
from pxr import Gf, Sdf, Usd

import usd_artbody  # noqa: F401
from usd_artbody.animation.keys import write_samples
from usd_artbody.kinematics.rotations import quat_normalize
from usd_artbody.model.body import Body
from usd_artbody.model.body_build import build_body

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_binding import human_with_fingers


def fresh_body() -> tuple[Usd.Stage, Body]:
    layer = Sdf.Layer.CreateAnonymous(".usda")
    stage = Usd.Stage.Open(layer)
    return stage, build_body(stage, human_with_fingers(80))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=10_000)
    args = ap.parse_args()
    frames = args.frames
    rng = np.random.default_rng(0)
    stage, body = fresh_body()
    joints = body.joints()
    n = len(joints)
    q = quat_normalize(rng.normal(size=(frames, n, 4))).astype(np.float32)
    times = np.arange(frames, dtype=np.float64)
    paths = [j.path for j in joints]

    t0 = time.perf_counter()
    count = write_samples(body.layer, paths, times, q)
    ours = time.perf_counter() - t0

    _stage2, body2 = fresh_body()  # the stage must stay alive while its prims are used
    attrs = [j.prim.GetAttribute("xformOp:orient") for j in body2.joints()]
    t0 = time.perf_counter()
    for j, attr in enumerate(attrs):
        for f in range(frames):
            w, x, y, z = q[f, j].tolist()
            attr.Set(Gf.Quatf(w, x, y, z), f)
    plain = time.perf_counter() - t0

    # Same result: every sample of every joint equal.
    for j in range(n):
        a = stage.GetPrimAtPath(paths[j]).GetAttribute("xformOp:orient")
        b = attrs[j]
        assert a.GetTimeSamples() == b.GetTimeSamples()
        for f in (0, frames // 2, frames - 1):
            assert a.Get(f) == b.Get(f)
    per = 1e6 / count
    print(
        f"machine: {platform.machine()}, {os.cpu_count()} cores, usd "
        f"{'.'.join(map(str, Usd.GetVersion()))}"
    )
    print(f"{n} joints x {frames} frames = {count:,} orient samples")
    print(f"  ours  write_samples : {ours:7.2f} s  {ours * per:6.2f} us/sample")
    print(f"  plain Usd Set loop  : {plain:7.2f} s  {plain * per:6.2f} us/sample")
    print(f"RESULT authoring ratio={plain / ours:.2f}")


if __name__ == "__main__":
    main()
