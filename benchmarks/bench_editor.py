"""Browser editor latency, server side: a page event queued -> the stage changed -> the scene
messages sent (``SceneView.refresh``), for ``pose``, ``key`` and ``ik``, on the demo body and on
a 500k-triangle bound body (the demo's joints, each carrying a dense sphere).

    python benchmarks/bench_editor.py [--quick]

Median and p90 in milliseconds; the target is a pose of the 500k-triangle body in <= 100 ms.
The browser's own share (websocket + three.js) is measured by the e2e tests' page, not here.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


def _stage(folder: Path, dense: bool) -> Path:
    from tests.test_editor_stage_thread import make_bound

    path = make_bound(folder)
    if not dense:
        return path
    import trimesh

    from usd_artbody.commands.journal_store import EditSession
    from usd_artbody.stage.mesh_authoring import author_mesh

    session = EditSession.open(path)
    body = session.editor.body
    joints = body.joints()
    sphere = trimesh.creation.icosphere(subdivisions=6)  # 81920 triangles
    per = 500_000 // len(joints) + 1
    keep = sphere.faces[:per]
    for j in joints:
        author_mesh(
            session.stage,
            j.path.AppendChild("dense"),
            sphere.vertices * 4.0,
            np.full(len(keep), 3),
            keep.reshape(-1),
        )
    session.stage.GetRootLayer().Export(str(path))
    session.close()
    shutil.rmtree(path.with_name(path.name + ".artbody-journal"), ignore_errors=True)
    return path


def _measure(path: Path, reps: int) -> dict[str, list[float]]:
    import viser

    from usd_artbody.commands.journal_store import EditSession
    from usd_artbody.frontends.editor.scene import SceneView
    from usd_artbody.frontends.editor.server import free_port
    from usd_artbody.frontends.editor.stage_thread import StageThread

    with contextlib.redirect_stdout(io.StringIO()):
        server = viser.ViserServer(host="127.0.0.1", port=free_port("127.0.0.1"), verbose=False)
    session = EditSession.open(path)
    scene = SceneView(server)
    thread = StageThread(session, on_change=lambda o: scene.refresh(session.stage, 10.0))
    thread.call(lambda s: scene.refresh(s.stage, 10.0)).result(600)
    tris = sum(len(p.faces) for p in scene.pieces)
    out: dict[str, list[float]] = {"pose": [], "key": [], "ik": []}
    try:
        for k in range(reps):
            v = -10.0 - (k % 50)
            jobs = {
                "pose": ("pose", {"joint": "l_elbow", "values": [v]}),
                "key": ("key", {"joint": "l_knee", "values": [-v], "time": 10 + k % 5}),
                "ik": (
                    "ik",
                    {"effector": "l_wrist", "target": [40 + k % 7, 150, 20], "root": "l_shoulder"},
                ),
            }
            for name, (cmd, params) in jobs.items():
                t0 = time.perf_counter()
                o = thread.submit(cmd, params).result(600)  # after on_change: scene sent
                out[name].append(1000 * (time.perf_counter() - t0))
                assert o.ok, o.error
        assert scene.rebuilds == 1, "a pose must not resend the meshes"
    finally:
        thread.stop()
        session.close()
        server.stop()
    out["triangles"] = [float(tris)]
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a few repetitions (CI)")
    args = ap.parse_args(argv)
    reps = 5 if args.quick else 40
    ok = True
    pose_500k = float("nan")
    for label, dense in (("demo body", False), ("500k-triangle body", True)):
        with tempfile.TemporaryDirectory() as tmp:
            import os

            cwd = os.getcwd()
            os.chdir(tmp)
            try:
                res = _measure(_stage(Path(tmp), dense), reps)
            finally:
                os.chdir(cwd)
        tris = int(res.pop("triangles")[0])
        for name, ms in res.items():
            med = statistics.median(ms)
            p90 = float(np.percentile(ms, 90))
            print(f"{label:20} ({tris:7d} tris) {name:5} median {med:7.1f} ms  p90 {p90:7.1f} ms")
            if dense and name == "pose":
                pose_500k = med
                ok = ok and med <= 100
    print("pose of the 500k-triangle body <= 100 ms:", "yes" if ok else "NO")
    print(f"RESULT editor pose_500k_ms={pose_500k:.1f}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
