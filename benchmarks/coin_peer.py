"""The Coin side of ``bench_inventor.py``, run by Debian's ``/usr/bin/python3`` (python3-pivy is
built for that interpreter, not for the project's): Coin's own reader in process,
``SoDB.readAll`` then a C++ traversal (``SoGetPrimitiveCountAction``) that visits every shape,
timed with the same helper as our side (``timing.measure``: same warm-up and runs).

Prints one JSON object: per file, the timing runs, Coin's triangle count and its world bounding
box (``SoGetBoundingBoxAction``, untimed), for the comparison with ours.

Run (by bench_inventor.py):  env -u DISPLAY /usr/bin/python3 benchmarks/coin_peer.py \
    --repeat N FILE...
"""

from __future__ import annotations

import argparse
import sys

from pivy import coin  # type: ignore[import-not-found]
from timing import WARMUP, dump, measure


def read(path: str):
    """The file's scene graph (ref'd), read by ``SoDB.readAll``."""
    stream = coin.SoInput()
    if not stream.openFile(path):
        raise SystemExit(f"{path}: Coin cannot open it")
    root = coin.SoDB.readAll(stream)
    stream.closeFile()
    if root is None:
        raise SystemExit(f"{path}: Coin cannot read it")
    root.ref()
    return root


def read_and_count(path: str) -> int:
    """The timed work: read, traverse every shape in C++, count triangles, free the graph."""
    root = read(path)
    action = coin.SoGetPrimitiveCountAction()
    action.apply(root)
    count = action.getTriangleCount()
    root.unref()
    return count


def bounds(path: str) -> list[list[float]]:
    root = read(path)
    action = coin.SoGetBoundingBoxAction(coin.SbViewportRegion(640, 480))
    action.apply(root)
    box = action.getBoundingBox()
    lo, hi = box.getMin().getValue(), box.getMax().getValue()
    root.unref()
    return [list(lo), list(hi)]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, required=True)
    parser.add_argument("--warmup", type=int, default=WARMUP)
    parser.add_argument("files", nargs="+")
    args = parser.parse_args(argv)
    coin.SoDB.init()
    out = {}
    for path in args.files:
        timing = measure(lambda p=path: read_and_count(p), repeat=args.repeat, warmup=args.warmup)
        out[path] = {
            "timing": timing.to_json(),
            "triangles": read_and_count(path),
            "bounds": bounds(path),
        }
    print(dump(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
