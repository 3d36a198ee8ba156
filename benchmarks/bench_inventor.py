"""Benchmark the Inventor reader against SGI's ivcat on the same files.

Reads, in this process, robots/robotcop.iv (binary, from Debian's inventor-data), ivcat's ASCII
rendition of it, and a generated ASCII IndexedFaceSet of about 1,000,000 triangles (and ivcat's
binary rendition of that), and times ``ivcat`` converting each of the same files (a whole
process, output discarded). Best of a few runs each. The last line printed is::

    RESULT inventor ratio=<ours / ivcat for the 1M-triangle ASCII file>

Run: ``python benchmarks/bench_inventor.py [--runs N]``.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from usd_artbody.formats.inventor.reader import InventorWarning, load_inventor

ROBOTCOP = Path("/usr/share/inventor/data/models/robots/robotcop.iv")


def write_grid(path: Path, side: int = 708) -> int:
    """Write an ASCII IndexedFaceSet: a side x side grid of points, 2 triangles per cell.

    Formatted as ivcat writes (one value per line, commas, 6 significant digits).

    Returns
    -------
    int
        The number of triangles.
    """
    ys, xs = np.mgrid[0:side, 0:side]
    x, y = xs.ravel() * 0.01, ys.ravel() * 0.01
    z = np.sin(xs.ravel() * 0.1) * np.cos(ys.ravel() * 0.1)
    cell = (ys[:-1, :-1] * side + xs[:-1, :-1]).ravel()
    triangles = np.concatenate(
        [
            np.stack([cell, cell + 1, cell + side + 1], axis=1),
            np.stack([cell, cell + side + 1, cell + side], axis=1),
        ]
    )
    with open(path, "w") as f:
        f.write("#Inventor V2.1 ascii\n\nSeparator {\n    Coordinate3 {\n\tpoint\t[ ")
        f.write(
            ",\n\t\t  ".join(f"{a:.6g} {b:.6g} {c:.6g}" for a, b, c in zip(x, y, z, strict=True))
        )
        f.write(" ]\n    }\n    IndexedFaceSet {\n\tcoordIndex\t[ ")
        f.write(",\n\t\t  ".join(f"{a}, {b}, {c}, -1" for a, b, c in triangles))
        f.write(" ]\n    }\n}\n")
    return len(triangles)


def best_of(runs: int, action) -> float:
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        action()
        times.append(time.perf_counter() - start)
    return min(times)


def time_ours(path: Path, runs: int) -> tuple[float, int]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InventorWarning)
        facesets = load_inventor(path)  # warm up imports and caches
        seconds = best_of(runs, lambda: load_inventor(path))
    return seconds, sum(fs.triangle_count() for fs in facesets)


def time_ivcat(ivcat: str, path: Path, runs: int) -> float:
    def convert() -> None:
        subprocess.run([ivcat, str(path)], stdout=subprocess.DEVNULL, check=True)

    return best_of(runs, convert)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5, help="runs per timing (best is kept)")
    args = parser.parse_args(argv)
    ivcat = shutil.which("ivcat")
    if ivcat is None or not ROBOTCOP.is_file():
        print("needs ivcat (inventor-clients) and robotcop.iv (inventor-data)", file=sys.stderr)
        return 1
    with tempfile.TemporaryDirectory() as tmp:
        tmp_dir = Path(tmp)
        robot_ascii = tmp_dir / "robotcop_ascii.iv"
        with open(robot_ascii, "wb") as f:
            subprocess.run([ivcat, str(ROBOTCOP)], stdout=f, check=True)
        grid = tmp_dir / "grid_1m_ascii.iv"
        triangles = write_grid(grid)
        grid_binary = tmp_dir / "grid_1m_binary.iv"
        with open(grid_binary, "wb") as f:
            subprocess.run([ivcat, "-b", str(grid)], stdout=f, check=True)
        cases = [
            ("robotcop.iv (binary)", ROBOTCOP, args.runs * 4),
            ("robotcop.iv (ivcat ASCII)", robot_ascii, args.runs * 4),
            (f"grid {triangles:,} triangles (ASCII)", grid, args.runs),
            (f"grid {triangles:,} triangles (binary)", grid_binary, args.runs),
        ]
        header = ("file", "MB", "triangles", "ours s", "ivcat s", "ratio")
        print("{:38s} {:>6s} {:>10s} {:>8s} {:>8s} {:>6s}".format(*header))
        ratio = float("nan")
        for label, path, runs in cases:
            ours, tris = time_ours(path, runs)
            theirs = time_ivcat(ivcat, path, runs)
            size = path.stat().st_size / 1e6
            print(
                f"{label:38s} {size:6.1f} {tris:10,d} {ours:8.3f} {theirs:8.3f} "
                f"{ours / theirs:6.2f}"
            )
            if path == grid:
                ratio = ours / theirs
    print("ours: load_inventor in this process, best of runs; ivcat: whole process, best of runs")
    print(f"RESULT inventor ratio={ratio:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
