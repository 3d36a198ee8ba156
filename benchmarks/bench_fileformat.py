"""What opening a big Inventor file through the USD file format plugin costs.

Compared, on the same generated ``.iv`` (a grid of N triangles, ASCII IndexedFaceSet):

* **commands**: ``artbody import FILE -o OUT.usdc`` (in a fresh interpreter) plus
  ``Usd.Stage.Open(OUT.usdc)`` and a traversal that reads every mesh's points;
* **plugin, cold**: ``Usd.Stage.Open(FILE)`` through the plugin with an empty layer cache
  (it runs the same commands, writes the cached ``.usdc``, USD's usdc format reads it in);
* **plugin, warm**: the same with the cache filled (a second process).

Each side runs in its own fresh interpreter, the same number of repetitions; the median is
reported. The target is plugin cold <= 1.5 x commands. ``--quick`` (CI) uses 100k triangles
and one repetition. Needs the plugin registered (installed, or ``PXR_PLUGINPATH_NAME``).

    python benchmarks/bench_fileformat.py [--triangles N] [--repeat R] [--quick]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

READ = """
import sys, time
t = time.perf_counter()
from pxr import Usd, UsdGeom
s = Usd.Stage.Open(sys.argv[1])
n = sum(len(UsdGeom.Mesh(p).GetPointsAttr().Get()) for p in s.Traverse() if p.IsA(UsdGeom.Mesh))
print(n, time.perf_counter() - t)
"""


def write_grid(path: Path, triangles: int) -> None:
    """An ASCII Inventor file: one IndexedFaceSet of *triangles* triangles on a grid."""
    side = max(2, int((triangles / 2) ** 0.5))
    with open(path, "w") as f:
        f.write("#Inventor V2.1 ascii\n\nSeparator {\n Coordinate3 { point [\n")
        for j in range(side + 1):
            f.write(",\n".join(f"{i} {j} {(i * j) % 7 * 0.1:.1f}" for i in range(side + 1)))
            f.write(",\n" if j < side else "\n")
        f.write(" ] }\n IndexedFaceSet { coordIndex [\n")
        w = side + 1
        rows = []
        for j in range(side):
            for i in range(side):
                a = j * w + i
                rows.append(f"{a},{a + 1},{a + w + 1},-1,{a},{a + w + 1},{a + w},-1")
        f.write(",\n".join(rows))
        f.write("\n ] }\n}\n")


def run(argv: list[str], env: dict[str, str]) -> tuple[float, str]:
    t = time.perf_counter()
    done = subprocess.run(argv, capture_output=True, text=True, env=env, check=False)
    if done.returncode != 0:
        sys.exit(f"failed: {' '.join(argv)}\n{done.stderr[-2000:]}")
    return time.perf_counter() - t, done.stdout


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--triangles", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="100k triangles, one repetition")
    args = ap.parse_args()
    if args.quick:
        args.triangles, args.repeat = 100_000, 1
    with tempfile.TemporaryDirectory() as tmp:
        tmp_path = Path(tmp)
        asset = tmp_path / "grid.iv"
        write_grid(asset, args.triangles)
        env = {**os.environ, "PYTHONPATH": str(REPO)}
        py = [sys.executable, "-c"]
        commands, cold, warm = [], [], []
        for r in range(args.repeat):
            out = tmp_path / f"out{r}.usdc"
            cli = [sys.executable, "-m", "usd_artbody.frontends.cli", "import", str(asset)]
            t_import, _ = run([*cli, "-o", str(out), "--no-journal"], env)
            t_open, ref = run([*py, READ, str(out)], env)
            commands.append(t_import + t_open)
            cache = {**env, "ARTBODY_CACHE_DIR": str(tmp_path / f"cache{r}")}
            t_cold, got = run([*py, READ, str(asset)], cache)
            cold.append(t_cold)
            if got.split()[0] != ref.split()[0]:
                sys.exit(f"the plugin read {got.split()[0]} points, the commands {ref.split()[0]}")
            warm.append(run([*py, READ, str(asset)], cache)[0])
        size = asset.stat().st_size / 1e6
        c, k, w = (statistics.median(x) for x in (commands, cold, warm))
        print(f"grid.iv: {args.triangles:,} triangles, {size:.1f} MB, {ref.split()[0]} points")
        print(f"  artbody import + open .usdc : {c:7.2f} s")
        print(f"  plugin open, cold cache     : {k:7.2f} s  ({k / c:.2f} x, target <= 1.5)")
        print(f"  plugin open, warm cache     : {w:7.2f} s  ({w / c:.2f} x)")
        if k > 1.5 * c:
            sys.exit("plugin open costs more than 1.5 x the commands")
        print(f"RESULT fileformat cold_ratio={k / c:.3f} warm_ratio={w / c:.3f}")


if __name__ == "__main__":
    main()
