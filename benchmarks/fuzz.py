"""A longer fuzz run than CI's: mutate real inputs (Inventor ASCII and binary, BVH, glTF,
skeleton files, edit scripts) and check that only the project's own errors come out, each input
within a time bound and within a memory bound (tracemalloc's peak <= 32 MiB + 256 x the input's
size; for a script the input is the script and the stage it edits). Prints how many inputs were
tried (each reader gets an equal share of the time), the slowest, and the largest peak memory
per reader.

With ``--cli`` it runs the inputs through the real entry point instead (``cli.main`` in a child
process per input, ``--workers`` at a time, each killed after ``--limit`` seconds): every reader
of the format table and edit scripts, each to exit 0 or 1 with no traceback, no hang and no
output left on failure.

Run:  python benchmarks/fuzz.py [--seconds 60] [--seed 0] [--cli [--workers 2] [--limit 30]]
Last line:  RESULT fuzz inputs=<n> failures=<m> max_peak_mib=<p> max_bound_fraction=<f>
            (--cli: RESULT fuzz_cli inputs=<n> failures=<m>)
"""

from __future__ import annotations

import argparse
import os
import random
import resource
import sys
import tempfile
import time
import tracemalloc
from collections import Counter
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
DATA = REPO / "tests" / "data"
sys.path.insert(0, str(REPO))

from tests.fuzzing import (  # noqa: E402  (after the path is set)
    CLI_SECONDS,
    CliOutcome,
    ScriptRunner,
    fuzz_cli,
    measure,
    memory_bound,
    mutate_bytes,
    mutate_script,
    script_seeds,
    script_workspace,
)
from usd_artbody.errors import ArtBodyError  # noqa: E402

mutate = mutate_bytes


def main_cli(args: argparse.Namespace) -> None:
    """``--cli``: mutated inputs through ``cli.main`` in child processes (``--workers`` at a
    time, each killed after ``--limit`` seconds), batches until the time is spent."""
    end = time.monotonic() + args.seconds
    outcomes: list[CliOutcome] = []
    batch = 0
    while time.monotonic() < end:
        seed = args.seed * 1000 + batch
        outcomes += fuzz_cli(4 * args.workers, seed, args.workers, args.limit, in_turn=False)
        batch += 1
    bad = [o for o in outcomes if o.problem()]
    for o in bad:
        print(f"FAIL {o.label}: {o.problem()}")
    codes = Counter("hang" if o.code is None else str(o.code) for o in outcomes)
    slowest = max(outcomes, key=lambda o: o.seconds)
    print(f"tried {len(outcomes)} inputs through the CLI in {args.seconds:g} s: {dict(codes)}")
    print(f"slowest child {slowest.seconds:.1f} s ({slowest.label}), limit {args.limit:g} s")
    print(f"RESULT fuzz_cli inputs={len(outcomes)} failures={len(bad)}")
    if bad:
        sys.exit(1)


def readers():
    from usd_artbody.formats.bvh import load_bvh
    from usd_artbody.formats.gltf.reader import load_gltf_skin
    from usd_artbody.formats.inventor.reader import load_inventor
    from usd_artbody.model.skeleton_spec import load_skeleton_file

    inv = sorted((DATA / "inventor").glob("*.iv"))
    return [
        ("inventor", load_inventor, [p for p in inv if p.stat().st_size < 200_000], ".iv"),
        ("bvh", load_bvh, sorted((DATA / "bvh").glob("*.bvh")), ".bvh"),
        (
            "gltf",
            load_gltf_skin,
            [DATA / "gltf" / "SimpleSkin.gltf", DATA / "gltf" / "RiggedSimple.glb"],
            None,
        ),
        (
            "skeleton",
            load_skeleton_file,
            [REPO / "usd_artbody" / "templates" / "human20.json"],
            ".json",
        ),
    ]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--quick", action="store_true", help="5 seconds")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--per-input", type=float, default=2.0, help="time bound per input (s)")
    ap.add_argument("--cli", action="store_true", help="through cli.main, a child per input")
    ap.add_argument("--workers", type=int, default=2, help="--cli: children at a time")
    ap.add_argument("--limit", type=float, default=CLI_SECONDS, help="--cli: wall clock (s)")
    args = ap.parse_args()
    if args.quick:
        args.seconds = 5.0
    if args.cli:
        main_cli(args)
        return
    rng = random.Random(args.seed)
    tried = failures = slow = heavy = 0
    counts: dict[str, int] = {}
    peaks: dict[str, tuple[int, int]] = {}  # reader -> (largest peak, its input size)
    slowest: dict[str, float] = {}
    spent: dict[int, float] = {}  # reader -> seconds spent on it
    worst_fraction = per_byte = 0.0
    tracemalloc.start()
    with tempfile.TemporaryDirectory() as tmp:
        cases = readers()
        work = script_workspace(Path(tmp) / "scripts")
        os.chdir(work)  # what a mutated script writes lands here
        runner = ScriptRunner()
        seeds = script_seeds()
        end = time.monotonic() + args.seconds
        while time.monotonic() < end:
            kind = min(range(len(cases) + 1), key=lambda k: spent.get(k, 0.0))  # equal time each
            t_input = time.monotonic()
            if kind == len(cases):
                name, label = "script", rng.choice(sorted(seeds))
                data = mutate_script(seeds[label], rng.choice, rng.randint)
                size = len(data) + runner.stage_size
                m = measure(runner, data, "m.artbody")
            else:
                name, fn, sources, ext = cases[kind]
                src = rng.choice(sources)
                label = src.name
                path = Path(tmp) / f"m{ext or src.suffix}"
                data = mutate(src.read_bytes(), rng)
                path.write_bytes(data)
                size = len(data)
                m = measure(fn, path)
            if m.error is not None and not isinstance(m.error, ArtBodyError):
                failures += 1  # what we hunt for
                print(f"FAIL {name} from {label}: {type(m.error).__name__}: {m.error}")
            if m.seconds > args.per_input:
                slow += 1
                print(f"SLOW {name} from {label}: {m.seconds:.1f} s")
            fraction = m.peak / memory_bound(size)
            if size >= 1024:
                per_byte = max(per_byte, m.peak / size)
            worst_fraction = max(worst_fraction, fraction)
            if fraction > 1:
                heavy += 1
                print(f"HEAVY {name} from {label}: {m.peak / 2**20:.1f} MiB for {size} bytes")
            if m.peak > peaks.get(name, (-1, 0))[0]:
                peaks[name] = (m.peak, size)
            slowest[name] = max(slowest.get(name, 0.0), m.seconds)
            tried += 1
            counts[name] = counts.get(name, 0) + 1
            spent[kind] = spent.get(kind, 0.0) + time.monotonic() - t_input
            del m
        os.chdir(REPO)
    tracemalloc.stop()
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KiB on Linux
    print(f"tried {tried} inputs in {args.seconds:g} s: {counts}")
    print(f"{slow} over {args.per_input:g} s; slowest per reader (s): ", end="")
    print(", ".join(f"{k} {v:.2f}" for k, v in sorted(slowest.items())))
    print(f"{heavy} over the memory bound; largest peak per reader (MiB, for an input of bytes): ")
    print(", ".join(f"{k} {p / 2**20:.2f} ({s})" for k, (p, s) in sorted(peaks.items())))
    print(
        f"worst peak / bound: {worst_fraction:.3f}; largest peak / size (inputs >= 1 KiB): "
        f"{per_byte:.0f}; whole-process max RSS {rss:.0f} MiB"
    )
    top = max((p for p, _ in peaks.values()), default=0) / 2**20
    print(
        f"RESULT fuzz inputs={tried} failures={failures + slow + heavy} "
        f"max_peak_mib={top:.2f} max_bound_fraction={worst_fraction:.3f}"
    )
    if failures + slow + heavy:
        sys.exit(1)


if __name__ == "__main__":
    main()
