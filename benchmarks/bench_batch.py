"""Batch throughput (issue 18): ``artbody batch`` on a LocalCluster of 1 and of 2 worker
processes vs the peer, the serial loop of ``artbody run`` processes (one per input: the way
to script a library without batch), on the same inputs and recipe.

Work: every Inventor model of Debian's inventor-data (``--quick``: the chess set), each
``import``, ``new-body --template human20``, ``bind``, ``check``, ``export-skel``, the stage
saved. Every side gets one untimed warm-up pass over 3 inputs, then the same timed runs over
all of them (``--force``: every input redone); the cluster's start is not timed (printed
apart: it is paid once per batch). The sides' results are compared: the same inputs ok and
the same failed. Targets: 1 -> 2 workers >= 1.7x on 2 cores; 1 worker faster than the loop.

Run:  python benchmarks/bench_batch.py [--quick] [--repeat N]
Last line:  RESULT batch speedup=<2 workers / 1 worker> vs_serial=<1 worker / serial loop>
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from timing import Timing, machine, measure, require

from usd_artbody.batch import engine, plan
from usd_artbody.batch.recipe import parse_recipe

MODELS = Path("/usr/share/inventor/data/models")
STEPS = [
    "import {input}",
    "new-body --template human20",
    "bind",
    "check",
    "export-skel -o {out}/{stem}.skel.usda",
]


def make_recipe(folder: Path, inputs: list[str]):
    text = f"inputs = {json.dumps(inputs)}\nsteps = {json.dumps(STEPS)}\n"
    path = folder / "recipe.toml"
    path.write_text(text)
    return parse_recipe(text, path)


def serial_loop(recipe, out: Path) -> dict[str, str]:
    """The peer: one ``artbody run`` process per input, the same lines; statuses by name."""
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir(parents=True)
    status = {}
    for task in plan.make_tasks(recipe, out):
        folder = out / task.name
        folder.mkdir()
        values = task.values(folder)
        script = folder / "steps.artbody"
        script.write_text("\n".join(s.format_map(values) for s in task.steps) + "\n")
        stage = folder / task.stage.format_map(values)
        cmd = [sys.executable, "-m", "usd_artbody.frontends.cli", "run", str(stage), str(script)]
        # The inputs live in the library, not beside the script: the user's command line lets
        # the script read them, as batch's recipe does for its own inputs.
        proc = subprocess.run(
            [*cmd, "-o", str(stage), "--no-journal", "--allow-outside"], capture_output=True
        )
        status[task.name] = "ok" if proc.returncode == 0 else "failed"
    return status


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="the chess set, 1 timed run")
    ap.add_argument("--repeat", type=int, help="timed runs per side (default 3; quick 1)")
    args = ap.parse_args(argv)
    require(MODELS.is_dir(), "Debian's inventor-data is not installed")
    repeat = args.repeat or (1 if args.quick else 3)
    pattern = str(MODELS / ("chess/*.iv" if args.quick else "**/*.iv"))
    print(machine())
    with tempfile.TemporaryDirectory(prefix="bench-batch-") as tmp:
        root = Path(tmp)
        recipe = make_recipe(root, [pattern])
        n = len(plan.make_tasks(recipe, root))
        (root / "warm").mkdir()
        warm = make_recipe(root / "warm", [str(MODELS / "chess" / "[kqr]*.iv")])
        print(f"{n} inputs, {repeat} timed run(s) per side after a 3-input warm-up")
        results: dict[str, dict[str, str]] = {}
        timings: dict[str, Timing] = {}

        serial: dict[str, str] = {}
        serial_loop(warm, root / "serial-warm")
        timings["serial"] = measure(
            lambda: serial.update(serial_loop(recipe, root / "serial")), repeat=repeat, warmup=0
        )
        results["serial"] = serial
        for workers in (1, 2):
            start = time.perf_counter()
            with engine.open_client(workers=workers, dashboard_address=None) as client:
                started = time.perf_counter() - start
                print(f"LocalCluster of {workers} worker(s) started in {started:.1f} s")
                engine.run_batch(warm, root / "warm-out", client=client, force=True)
                got: dict[str, str] = {}

                def run(client=client, workers=workers, got=got) -> None:
                    res = engine.run_batch(
                        recipe, root / f"dask{workers}", client=client, force=True
                    )
                    got.update({r["name"]: r["status"] for r in res.rows})

                timings[f"dask{workers}"] = measure(run, repeat=repeat, warmup=0)
                results[f"dask{workers}"] = got
    require(
        results["serial"] == results["dask1"] == results["dask2"],
        "the sides disagree on which inputs bind",
    )
    ok = sum(s == "ok" for s in results["serial"].values())
    print(f"results agree: {ok} ok, {n - ok} failed on every side")
    for side, t in timings.items():
        print(
            f"    {side:8s}: best {n / t.best:7.2f} inputs/s   median {n / t.median:7.2f} "
            f"inputs/s   ({', '.join(f'{r:.1f}' for r in t.runs)} s)"
        )
    speedup = timings["dask1"].median / timings["dask2"].median
    vs_serial = timings["serial"].median / timings["dask1"].median
    print(f"speed-up 1 -> 2 workers: {speedup:.2f}x (target >= 1.7x on 2 free cores)")
    print(f"1 worker vs the serial process loop: {vs_serial:.2f}x (target > 1)")
    print(f"load average now: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(f"RESULT batch speedup={speedup:.3f} vs_serial={vs_serial:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
