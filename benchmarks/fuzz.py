"""A longer fuzz run than CI's: mutate real inputs (Inventor ASCII and binary, BVH, glTF,
skeleton files) and check that only the project's own errors come out, each input within a
time bound. Prints how many inputs were tried.

Run:  python benchmarks/fuzz.py [--seconds 60] [--seed 0]
Last line:  RESULT fuzz inputs=<n> failures=<m>
"""

from __future__ import annotations

import argparse
import random
import tempfile
import time
import warnings
from pathlib import Path

from usd_artbody.errors import ArtBodyError

REPO = Path(__file__).resolve().parents[1]
DATA = REPO / "tests" / "data"


def mutate(data: bytes, rng: random.Random) -> bytes:
    if not data:
        return data
    i = rng.randrange(len(data))
    kind = rng.choice(["flip", "cut", "dup", "insert", "digits"])
    if kind == "flip":
        return data[:i] + bytes([data[i] ^ rng.randrange(1, 256)]) + data[i + 1 :]
    if kind == "cut":
        return data[:i]
    if kind == "dup":
        j = min(len(data), i + rng.randrange(1, 256))
        return data[:j] + data[i:j] + data[j:]
    if kind == "digits":
        return data[:i] + str(rng.choice([-1, 0, 2**31, 10**9, 1e308])).encode() + data[i:]
    return data[:i] + bytes(rng.randrange(256) for _ in range(rng.randrange(1, 9))) + data[i:]


def readers():
    from usd_artbody.readers.bvh import load_bvh
    from usd_artbody.readers.gltf import load_gltf_skin
    from usd_artbody.readers.inventor import load_inventor
    from usd_artbody.skeleton_spec import load_skeleton_file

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
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--per-input", type=float, default=2.0, help="time bound per input (s)")
    args = ap.parse_args()
    rng = random.Random(args.seed)
    tried = failures = slow = 0
    counts: dict[str, int] = {}
    end = time.monotonic() + args.seconds
    with tempfile.TemporaryDirectory() as tmp:
        cases = readers()
        while time.monotonic() < end:
            name, fn, sources, ext = rng.choice(cases)
            src = rng.choice(sources)
            path = Path(tmp) / f"m{ext or src.suffix}"
            path.write_bytes(mutate(src.read_bytes(), rng))
            t0 = time.monotonic()
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    fn(path)
            except ArtBodyError:
                pass
            except Exception as exc:  # what we hunt for
                failures += 1
                print(f"FAIL {name} from {src.name}: {type(exc).__name__}: {exc}")
            if time.monotonic() - t0 > args.per_input:
                slow += 1
                print(f"SLOW {name} from {src.name}: {time.monotonic() - t0:.1f} s")
            tried += 1
            counts[name] = counts.get(name, 0) + 1
    print(f"tried {tried} inputs in {args.seconds:g} s: {counts}; {slow} over {args.per_input:g} s")
    print(f"RESULT fuzz inputs={tried} failures={failures + slow}")


if __name__ == "__main__":
    main()
