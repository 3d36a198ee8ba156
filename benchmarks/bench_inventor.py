"""Inventor reading: ours (``load_inventor``) vs Coin's reader in process, on the same files.

Peer: Coin 4 (Debian's ``python3-pivy``) reading each file with ``SoDB.readAll`` and visiting
every shape with a C++ traversal (``SoGetPrimitiveCountAction``), run in a
``/usr/bin/python3`` child (pivy is built for that interpreter) that times itself with the
same helper, warm-up and number of runs as our side (``timing.measure``) and reports JSON.
Ours: ``load_inventor`` in this process (parse, traverse, FaceSets out). Both must count the
same triangles and the same world bounding box. SGI's ``ivcat`` converting each file (a whole
process) is printed for the record only.

Files: robots/robotcop.iv (binary, Debian's inventor-data), ivcat's ASCII form of it, and a
generated ASCII IndexedFaceSet of about 1,000,000 triangles and its binary form (``--quick``:
a 20,000-triangle grid). Targets (issue 11): <= 1.5x Coin on robotcop binary, <= 1.0x on the
1M ASCII file.

Run:  python benchmarks/bench_inventor.py [--quick]
Last line:  RESULT inventor robotcop_binary=<ours/coin> grid_ascii=<ours/coin>
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import warnings
from pathlib import Path

import numpy as np
from timing import Timing, fail, machine, measure, repeats, require

from usd_artbody.formats.inventor.reader import InventorWarning, load_inventor

HERE = Path(__file__).resolve().parent
ROBOTCOP = Path("/usr/share/inventor/data/models/robots/robotcop.iv")
SYSTEM_PYTHON = "/usr/bin/python3"


def write_grid(path: Path, side: int = 708) -> int:
    """Write an ASCII IndexedFaceSet: a side x side grid of points, 2 triangles per cell,
    formatted as ivcat writes (one value per line, commas, 6 significant digits). Returns the
    number of triangles."""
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


def ours(path: Path, repeat: int) -> tuple[Timing, int, np.ndarray]:
    """Our timing, triangle count and world bounds (lo, hi) of *path*."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InventorWarning)
        timing = measure(lambda: load_inventor(path), repeat=repeat)
        facesets = load_inventor(path)
    box = np.array([f.bounds() for f in facesets if f.face_count])
    return (
        timing,
        sum(f.triangle_count() for f in facesets),
        np.array([box[:, 0].min(0), box[:, 1].max(0)]),
    )


def coin(paths: list[Path], repeat: int) -> dict[str, dict]:
    """Coin's report per file (see coin_peer.py)."""
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "PYTHONPATH")}
    cmd = [SYSTEM_PYTHON, str(HERE / "coin_peer.py"), "--repeat", str(repeat)]
    proc = subprocess.run(
        cmd + [str(p) for p in paths], capture_output=True, text=True, env=env, cwd=HERE
    )
    if proc.returncode != 0:
        last = (proc.stderr.strip().splitlines() or ["no output"])[-1]
        fail(f"Coin peer ({SYSTEM_PYTHON} coin_peer.py) failed: {last}")
    return json.loads(proc.stdout)


def ivcat_time(ivcat: str, path: Path, repeat: int) -> Timing:
    """ivcat converting *path* to ASCII as a whole process (for the record only)."""
    return measure(
        lambda: subprocess.run([ivcat, str(path)], stdout=subprocess.DEVNULL, check=True),
        repeat=repeat,
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a 20k-triangle grid, 3 runs")
    parser.add_argument("--repeat", type=int, help="timed runs per file and side")
    args = parser.parse_args(argv)
    repeat = args.repeat or repeats(args.quick)
    ivcat = shutil.which("ivcat")
    require(ROBOTCOP.is_file(), f"{ROBOTCOP}: missing (apt-get install inventor-data)")
    require(ivcat is not None, "ivcat: missing (apt-get install inventor-clients)")
    require(Path(SYSTEM_PYTHON).is_file(), f"{SYSTEM_PYTHON}: missing (python3-pivy needs it)")
    print(machine())
    with tempfile.TemporaryDirectory() as tmp:
        tmp_dir = Path(tmp)
        robot_ascii = tmp_dir / "robotcop_ascii.iv"
        with open(robot_ascii, "wb") as f:
            subprocess.run([ivcat, str(ROBOTCOP)], stdout=f, check=True)
        grid = tmp_dir / "grid_ascii.iv"
        triangles = write_grid(grid, side=101 if args.quick else 708)
        grid_binary = tmp_dir / "grid_binary.iv"
        with open(grid_binary, "wb") as f:
            subprocess.run([ivcat, "-b", str(grid)], stdout=f, check=True)
        cases = [
            ("robotcop_binary", "robotcop.iv (binary)", ROBOTCOP),
            ("robotcop_ascii", "robotcop.iv (ivcat ASCII)", robot_ascii),
            ("grid_ascii", f"grid {triangles:,} triangles (ASCII)", grid),
            ("grid_binary", f"grid {triangles:,} triangles (binary)", grid_binary),
        ]
        peer = coin([p for _, _, p in cases], repeat)
        head = ("file", "MB", "triangles", "ours ms", "Coin ms", "ours/Coin", "ivcat ms")
        print("{:36s} {:>6s} {:>10s} {:>10s} {:>10s} {:>9s} {:>9s}".format(*head))
        ratios = {}
        for key, label, path in cases:
            t_ours, tris, box = ours(path, repeat)
            report = peer[str(path)]
            t_coin = Timing.from_json(report["timing"])
            require(
                tris == report["triangles"],
                f"{path}: ours {tris} triangles, Coin {report['triangles']}",
            )
            scale = float(np.abs(box).max())
            err = float(np.abs(box - np.array(report["bounds"])).max())
            require(err <= 1e-5 * scale, f"{path}: bounding boxes differ by {err:.3g}")
            t_ivcat = ivcat_time(ivcat, path, repeat)
            ratios[key] = t_ours.median / t_coin.median
            print(
                f"{label:36s} {path.stat().st_size / 1e6:6.1f} {tris:10,d} "
                f"{t_ours.median * 1e3:10.2f} {t_coin.median * 1e3:10.2f} {ratios[key]:9.2f} "
                f"{t_ivcat.median * 1e3:9.1f}"
            )
            print(
                f"{'':36s} {'best':>17s} {t_ours.best * 1e3:10.2f} {t_coin.best * 1e3:10.2f} "
                f"{t_ours.best / t_coin.best:9.2f} {t_ivcat.best * 1e3:9.1f}"
            )
    print(
        f"medians (best below) of {repeat} runs after 1 warm-up, both sides; triangle counts "
        "and bounding boxes agree; ivcat (a whole process) for the record only"
    )
    print(
        f"targets: robotcop binary <= 1.5x Coin ({ratios['robotcop_binary']:.2f}x: "
        f"{'met' if ratios['robotcop_binary'] <= 1.5 else 'NOT met'}); 1M ASCII <= 1.0x "
        f"({ratios['grid_ascii']:.2f}x{'' if not args.quick else ', quick grid'}: "
        f"{'met' if ratios['grid_ascii'] <= 1.0 else 'NOT met'})"
    )
    print(
        f"RESULT inventor robotcop_binary={ratios['robotcop_binary']:.2f} "
        f"grid_ascii={ratios['grid_ascii']:.2f}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
