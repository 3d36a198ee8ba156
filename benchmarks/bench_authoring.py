"""Authoring time samples: ours (``animation.keys.write_samples``: Sdf, one change block, values
converted as whole arrays) vs the documented way to batch ``Set``: a per-sample
``UsdAttribute.Set(Gf.Quatf(...), t)`` loop inside ``Sdf.ChangeBlock``. Same body (100 joints),
same orient samples, each run into a fresh stage (made untimed); both timed by
``timing.measure`` (same warm-up and runs) and the results checked equal.
Targets (issue 5): <= 2 us per sample and >= 5x the baseline.

Run:  python benchmarks/bench_authoring.py [--quick] [--frames N]
Last line:  RESULT authoring ratio=<baseline/ours>
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
from bench_binding import human_with_fingers
from pxr import Gf, Sdf, Usd
from timing import machine, measure, pair, repeats, require

from usd_artbody.animation.keys import write_samples
from usd_artbody.kinematics.rotations import quat_normalize
from usd_artbody.model.body import ORIENT_OP, Body
from usd_artbody.model.body_build import build_body


def fresh_body() -> tuple[Usd.Stage, Body]:
    stage = Usd.Stage.Open(Sdf.Layer.CreateAnonymous(".usda"))
    return stage, build_body(stage, human_with_fingers(80))


def baseline(attrs: list[Usd.Attribute], q: np.ndarray) -> None:
    """The documented batch: every ``Set`` inside one ``Sdf.ChangeBlock``."""
    frames = q.shape[0]
    with Sdf.ChangeBlock():
        for j, attr in enumerate(attrs):
            for f in range(frames):
                w, x, y, z = q[f, j].tolist()
                attr.Set(Gf.Quatf(w, x, y, z), f)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="300 frames, 3 runs")
    ap.add_argument("--frames", type=int)
    ap.add_argument("--repeat", type=int)
    args = ap.parse_args(argv)
    frames = args.frames or (300 if args.quick else 10_000)
    repeat = args.repeat or (repeats(True) if not args.quick else 2)
    rng = np.random.default_rng(0)
    _, probe = fresh_body()
    n = len(probe.joints())
    q = quat_normalize(rng.normal(size=(frames, n, 4))).astype(np.float32)
    times = np.arange(frames, dtype=np.float64)
    current: dict[str, object] = {}

    def setup() -> None:
        current["stage"], body = fresh_body()
        current["body"] = body
        current["paths"] = [j.path for j in body.joints()]
        current["attrs"] = [j.prim.GetAttribute(ORIENT_OP) for j in body.joints()]

    def ours() -> None:
        write_samples(current["body"].layer, current["paths"], times, q)

    t_ours = measure(ours, repeat=repeat, setup=setup)
    ours_attrs = current["attrs"]
    ours_stage = current["stage"]  # noqa: F841  (keeps ours_attrs' stage alive)
    t_base = measure(lambda: baseline(current["attrs"], q), repeat=repeat, setup=setup)
    # Same result: every sample of every joint equal.
    for a, b in zip(ours_attrs, current["attrs"], strict=True):
        require(a.GetTimeSamples() == b.GetTimeSamples(), f"{a.GetPath()}: sample times differ")
        for f in range(frames):
            require(a.Get(f) == b.Get(f), f"{a.GetPath()} at {f}: values differ")
    count = n * frames
    print(machine())
    print(f"{n} joints x {frames} frames = {count:,} orient samples, a fresh stage per run")
    ratio = pair(
        "write_samples vs Set loop inside Sdf.ChangeBlock",
        t_ours,
        t_base,
        "ChangeBlock+Set",
        per=count,
        unit="us/sample",
        scale=1e6,
    )
    per = t_ours.median / count * 1e6
    print(
        f"targets: <= 2 us/sample ({per:.2f}: {'met' if per <= 2 else 'NOT met'}); >= 5x the "
        f"baseline ({ratio:.2f}x: {'met' if ratio >= 5 else 'NOT met'})"
    )
    print(f"RESULT authoring ratio={ratio:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
