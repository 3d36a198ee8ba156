"""Scale: a 5,000,000-triangle humanoid mesh binds and exports (Xform form saved, UsdSkel form
exported) within 4 GiB of memory. Prints times and the peak resident memory, and exits 1 when
a peak is over the limit.

Two runs: in this process through the API, and as a user runs it: the model written to a
binary PLY file, then ``artbody bind model.ply --skeleton human20 -o bound.usdc`` and
``artbody export-skel`` as separate processes, each child's peak RSS measured
(``RUSAGE_CHILDREN``).

Run:  python benchmarks/bench_scale.py [--quick] [--triangles N]
Last line:  RESULT scale peak_gib=<largest peak RSS in GiB>
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from pxr import Sdf, Usd

import usd_artbody  # noqa: F401
from usd_artbody.binding.bind import BindOptions, bind_facesets
from usd_artbody.binding.preprocessing import skeleton_array
from usd_artbody.binding.stage_writer import write_binding
from usd_artbody.kinematics.rig import Rig
from usd_artbody.model.body_build import build_body
from usd_artbody.model.skeleton_spec import load_template
from usd_artbody.stage.authoring import save_layer
from usd_artbody.stage.usdskel import export_usdskel
from usd_artbody.templates.sample_data import tube_mesh


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--triangles", type=int)
    ap.add_argument("--quick", action="store_true", help="200,000 triangles")
    args = ap.parse_args()
    args.triangles = args.triangles or (200_000 if args.quick else 5_000_000)
    t0 = time.perf_counter()
    layer = Sdf.Layer.CreateAnonymous(".usda")
    stage = Usd.Stage.Open(layer)
    body = build_body(stage, load_template("human20"))
    rig = Rig.from_body(body)
    skel = skeleton_array(rig)
    groups = [[0, 1, 2, 3], list(range(4, 12)), list(range(12, 20))]
    facesets = tube_mesh(skel.origins, skel.ends, groups, args.triangles)
    tris = sum(f.triangle_count() for f in facesets)
    t1 = time.perf_counter()
    result = bind_facesets(facesets, skel, BindOptions(calibration="none"))
    t2 = time.perf_counter()
    write_binding(stage, body, result)
    with tempfile.TemporaryDirectory() as tmp:
        save_layer(layer, Path(tmp) / "bound.usdc")
        t3 = time.perf_counter()
        export_usdskel(stage, Path(tmp) / "skel.usdc")
        t4 = time.perf_counter()
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20  # KiB -> GiB
    print(f"{tris:,} triangles in {len(facesets)} facesets, 20 joints")
    print("in process (API):")
    print(
        f"  generate {t1 - t0:6.1f} s | bind {t2 - t1:6.1f} s | write+save {t3 - t2:6.1f} s"
        f" | export UsdSkel {t4 - t3:6.1f} s"
    )
    print(f"  peak resident memory {peak:.2f} GiB (limit 4 GiB)")
    cli_peak = cli_run(facesets)
    worst = max(peak, cli_peak)
    print(f"RESULT scale peak_gib={worst:.2f}")
    if worst > 4.0:
        sys.exit(1)


def cli_run(facesets) -> float:
    """The model as a binary PLY file, bound and exported by the ``artbody`` CLI in child
    processes; returns the largest child's peak RSS (GiB)."""
    import numpy as np
    import trimesh

    print("as a user runs it (artbody CLI on a PLY file):")
    with tempfile.TemporaryDirectory() as tmp:
        ply = Path(tmp) / "model.ply"
        points, faces, base = [], [], 0
        for fs in facesets:
            points.append(fs.points)
            faces.append(fs.triangulated() + base)
            base += len(fs.points)
        mesh = trimesh.Trimesh(np.concatenate(points), np.concatenate(faces), process=False)
        mesh.export(str(ply), file_type="ply", encoding="binary")
        print(f"  model.ply: {ply.stat().st_size / 2**20:.0f} MiB")
        steps = [
            [
                "bind",
                str(ply),
                "--skeleton",
                "human20",
                "--no-calibrate",
                "-o",
                str(Path(tmp) / "bound.usdc"),
            ],
            ["export-skel", str(Path(tmp) / "bound.usdc"), "-o", str(Path(tmp) / "skel.usdc")],
        ]
        for argv in steps:
            t0 = time.perf_counter()
            subprocess.run(
                [sys.executable, "-m", "usd_artbody.frontends.cli", *argv],
                check=True,
                stdout=subprocess.DEVNULL,
            )
            print(f"  artbody {argv[0]:12s} {time.perf_counter() - t0:6.1f} s")
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 2**20
    print(f"  largest child peak resident memory {peak:.2f} GiB (limit 4 GiB)")
    return peak


if __name__ == "__main__":
    main()
