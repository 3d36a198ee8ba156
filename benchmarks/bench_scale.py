"""Scale: a 5,000,000-triangle humanoid mesh binds and exports (Xform form saved, UsdSkel form
exported) within 4 GiB of memory. Prints times and the peak resident memory.

Run:  python benchmarks/bench_scale.py [--triangles N]
Last line:  RESULT scale peak_gib=<peak RSS in GiB>
"""

from __future__ import annotations

import argparse
import resource
import tempfile
import time
from pathlib import Path

from pxr import Sdf, Usd

import usd_artbody  # noqa: F401
from usd_artbody.authoring import save_layer
from usd_artbody.binding.bind import BindOptions, bind_facesets
from usd_artbody.binding.preprocessing import skeleton_array
from usd_artbody.binding.stage_writer import write_binding
from usd_artbody.rig import Rig
from usd_artbody.sample_data import tube_mesh
from usd_artbody.skeleton_spec import build_body, load_template
from usd_artbody.usdskel import export_usdskel


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--triangles", type=int, default=5_000_000)
    args = ap.parse_args()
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
    print(
        f"  generate {t1 - t0:6.1f} s | bind {t2 - t1:6.1f} s | write+save {t3 - t2:6.1f} s"
        f" | export UsdSkel {t4 - t3:6.1f} s"
    )
    print(f"  peak resident memory {peak:.2f} GiB (limit 4 GiB)")
    print(f"RESULT scale peak_gib={peak:.2f}")


if __name__ == "__main__":
    main()
