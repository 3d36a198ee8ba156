"""artbody batch on a LocalCluster of 2 worker processes over real inputs: every Inventor model
of Debian's inventor-data, the glTF and BVH data, deliberately broken files; a worker killed
mid-task; an interrupted batch resumed. Nothing lost, nothing done twice, every stage checked."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from tests.helpers import DATA, REPO, run_cli
from usd_artbody.batch import engine, plan
from usd_artbody.batch.manifest import read_manifest
from usd_artbody.batch.recipe import load_recipe

pytestmark = pytest.mark.slow
pytest.importorskip("distributed", reason="the 'batch' extra (dask[distributed]) is not installed")
MODELS = Path("/usr/share/inventor/data/models")
BROKEN = sorted((DATA / "batch").iterdir())
GEOMETRY_STEPS = [
    "import {input}",
    "new-body --template human20",
    "bind",
    "check",
    "export-skel -o {out}/{stem}.skel.usda",
]
BVH_STEPS = ["new-body --from {input}", "motion {input}", "check", "export-skel -o {out}/s.usda"]


@pytest.fixture(scope="module")
def client() -> Iterator[Any]:
    with engine.open_client(workers=2, dashboard_address=":0") as c:
        assert len(c.nthreads()) == 2
        yield c


def _write_recipe(folder: Path, inputs: list[str], steps: list[str]) -> Path:
    path = folder / "recipe.toml"
    path.write_text(f"inputs = {json.dumps(inputs)}\nsteps = {json.dumps(steps)}\n")
    return path


def _serial_run(tmp: Path, lines: list[str]) -> Any:
    """The reference: the same lines through ``artbody run`` in this process."""
    script = tmp / "ref.artbody"
    script.write_text("\n".join(lines) + "\n")
    return run_cli("run", tmp / "ref.usda", script, "-o", tmp / "ref.usda", "--no-journal")


def _check_outputs(out: Path, rows: list[dict[str, Any]]) -> None:
    for row in rows:
        if row["status"] not in ("ok", "skipped"):
            continue
        for rel in row["outputs"]:
            assert (out / rel).is_file(), rel
        stages = [out / r for r in row["outputs"] if r.endswith(".usda")]
        assert stages, row["name"]
        for stage in stages:
            res = run_cli("check", stage)
            assert res.code == 0, (stage, res.out, res.err)
    assert not (out / plan.PARTIAL).exists()


def test_a_whole_library_with_broken_files_then_a_rerun(client: Any, tmp_path: Path) -> None:
    if not MODELS.is_dir():
        pytest.skip("Debian's inventor-data is not installed (apt-get install inventor-data)")
    lib = tmp_path / "lib"
    shutil.copytree(MODELS, lib / "inventor")
    shutil.copytree(DATA / "gltf", lib / "gltf")
    shutil.copytree(DATA / "batch", lib / "broken")
    (lib / "bvh").mkdir()
    for src in sorted((DATA / "bvh").glob("*.bvh")) + sorted(
        (DATA / "bvh" / "errors").glob("n*.bvh")
    ):
        shutil.copy(src, lib / "bvh" / src.name)
    geometry = sorted(lib.glob("inventor/**/*.iv")) + sorted(lib.glob("gltf/*.gl*"))
    geometry += sorted(lib.glob("broken/*"))
    recipe = load_recipe(
        _write_recipe(lib, ["inventor/**/*.iv", "gltf/*.gl*", "broken/*"], GEOMETRY_STEPS)
    )
    out = tmp_path / "out"
    first = engine.run_batch(recipe, out, client=client)
    rows = first.rows
    assert [r["input"] for r in rows] == [str(p.resolve()) for p in geometry]
    assert json.loads(first.manifest.read_text())["rows"] == rows
    assert {r["status"] for r in rows} <= {"ok", "failed"}
    by_name = {Path(r["input"]).name: r for r in rows}
    for broken in BROKEN:
        row = by_name[broken.name]
        assert row["status"] == "failed" and row["outputs"] == []
        assert str(lib / "broken" / broken.name) in row["error"] and "\n" not in row["error"]
    failed = [r for r in rows if r["status"] == "failed"]
    assert len(failed) < len(rows) / 4
    # every failure is artbody run's own failure on that input, with the same message
    for row in failed:
        task = next(t for t in plan.make_tasks(recipe, out) if t.input == row["input"])
        ref = _serial_run(tmp_path, [s.format_map(task.values(tmp_path)) for s in task.steps])
        assert ref.code == 1
        assert row["error"].split(": ", 1)[1] in " ".join(ref.err.split()), (row, ref.err)
    ok = [r for r in rows if r["status"] == "ok"]
    assert all(r["attempts"] == 1 and r["check"][0]["errors"] == 0 for r in ok)
    assert all(r["binding"]["pieces"] >= 1 for r in ok)
    workers = {r["worker"] for r in ok}
    assert len(workers) == 2  # both worker processes took inputs
    _check_outputs(out, rows)

    # a second run: the ok inputs are up to date (skipped, their records untouched), the
    # failed ones are tried again
    again = engine.run_batch(recipe, out, client=client)
    for before, after in zip(rows, again.rows, strict=True):
        if before["status"] == "ok":
            assert after["status"] == "skipped"
            assert after["started"] == before["started"]
        else:
            assert after["status"] == "failed" and after["error"] == before["error"]
    _check_outputs(out, again.rows)

    # the BVH data: a skeleton and its motion from each file
    bvh = load_recipe(_write_recipe(lib / "bvh", ["*.bvh"], BVH_STEPS))
    result = engine.run_batch(bvh, tmp_path / "bvh", client=client)
    names = {Path(r["input"]).name: r["status"] for r in result.rows}
    assert names == {
        p.name: ("failed" if p.name.startswith("n") else "ok") for p in (lib / "bvh").glob("*.bvh")
    }
    _check_outputs(tmp_path / "bvh", result.rows)


def _tasks(dask_worker: Any) -> tuple[list[str], int, int]:
    """On a worker: the batch keys it is executing, how many it holds, its pid."""
    tasks = dask_worker.state.tasks
    executing = [str(ts.key) for ts in tasks.values() if ts.state == "executing"]
    held = sum(str(k).startswith("artbody-batch-") for k in tasks)
    return executing, held, os.getpid()


def _run_killing(client: Any, recipe: Any, out: Path, kills: set[int]) -> tuple[Any, set[int]]:
    """Run *recipe* (one input) and kill the worker process running attempt N, N in *kills*,
    as soon as the worker says it is executing it. Returns the result and the attempts killed."""
    done: dict[str, Any] = {}
    batch = threading.Thread(
        target=lambda: done.update(result=engine.run_batch(recipe, out, client=client))
    )
    batch.start()
    killed: set[int] = set()
    while batch.is_alive():
        time.sleep(0.05)
        try:
            states = client.run(_tasks, on_error="ignore")  # a restarting worker: left out
        except Exception:
            continue
        for keys, _, pid in states.values():
            for key in keys:
                attempt = int(key.split("-")[3])
                if attempt not in kills or attempt in killed:
                    continue
                os.kill(pid, signal.SIGKILL)
                killed.add(attempt)
    batch.join()
    return done["result"], killed


def test_a_worker_killed_mid_task_is_retried_once(client: Any, tmp_path: Path) -> None:
    lib = tmp_path / "lib"
    lib.mkdir()
    for name in ("once.glb", "twice.glb"):  # binding CesiumMan takes a second or two
        shutil.copy(DATA / "gltf" / "CesiumMan.glb", lib / name)
    # the checks make each input take a few seconds: time to be killed in the middle
    steps = GEOMETRY_STEPS + ["check --warnings"] * 24
    out = tmp_path / "out"
    # one input per batch: a killed worker holds no other input
    once, killed = _run_killing(
        client, load_recipe(_write_recipe(lib, ["once.glb"], steps)), out, {1}
    )
    assert killed == {1}
    row = once.rows[0]
    assert row["status"] == "ok" and row["attempts"] == 2, row
    assert sorted(p.name for p in (out / "once").iterdir()) == [
        "artbody-batch.json",
        "once.skel.usda",
        "once.usda",
    ]
    assert read_manifest(out)["rows"] == once.rows
    _check_outputs(out, once.rows)

    twice, killed = _run_killing(
        client, load_recipe(_write_recipe(lib, ["twice.glb"], steps)), out, {1, 2}
    )
    assert killed == {1, 2}
    row = twice.rows[0]
    assert row["status"] == "failed" and row["attempts"] == 2, row
    assert row["error"].startswith("its worker died 2 time(s)")
    assert not (out / "twice").exists()
    assert read_manifest(out)["rows"] == twice.rows
    assert not (out / plan.PARTIAL).exists()


def test_an_interrupted_cli_batch_resumes(client: Any, tmp_path: Path) -> None:
    if not MODELS.is_dir():
        pytest.skip("Debian's inventor-data is not installed (apt-get install inventor-data)")
    lib = tmp_path / "lib"
    shutil.copytree(MODELS / "chess", lib / "chess")
    shutil.copytree(MODELS / "household", lib / "household")
    recipe_path = _write_recipe(lib, ["*/*.iv"], GEOMETRY_STEPS)
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "usd_artbody.frontends.cli",
            "batch",
            str(recipe_path),
            "-o",
            str(out),
            "--workers",
            "1",
        ],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline and proc.poll() is None:
            rows = read_manifest(out)["rows"]
            if sum(r.get("status") == "ok" for r in rows) >= 3:
                break
            time.sleep(0.1)
        assert proc.poll() is None, proc.communicate()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130, err
    assert "Dask dashboard at " in err
    before = read_manifest(out)["rows"]
    tasks = plan.make_tasks(load_recipe(recipe_path), out)
    assert [r["input"] for r in before] == [t.input for t in tasks]
    ok_before = {r["name"] for r in before if r["status"] == "ok"}
    # done = a complete folder (an input may finish after the manifest's last write)
    done_before = {t.name: plan.read_done(t.out) for t in tasks if plan.read_done(t.out)}
    assert ok_before <= set(done_before)
    assert 3 <= len(done_before) < len(tasks)
    assert any(r["status"] == "interrupted" for r in before)

    res = run_cli("batch", recipe_path, "-o", out, "--json")  # a new LocalCluster, resumed
    assert res.code in (0, 1), res.err
    assert json.loads(res.out)["manifest"] == str(out / "manifest.json")
    after = read_manifest(out)["rows"]
    assert [r["input"] for r in after] == [t.input for t in tasks]
    for row in after:
        if row["name"] in done_before:  # not done twice
            assert row["status"] == "skipped"
            assert row["started"] == done_before[row["name"]]["started"]
        else:
            assert row["status"] in ("ok", "failed")
    assert json.loads(res.out)["counts"]["skipped"] == len(done_before)
    _check_outputs(out, after)


def test_the_benchmark_quick_mode_agrees() -> None:
    if not MODELS.is_dir():
        pytest.skip("Debian's inventor-data is not installed (apt-get install inventor-data)")
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.run(
        [sys.executable, str(REPO / "benchmarks" / "bench_batch.py"), "--quick"],
        capture_output=True,
        text=True,
        env=env,
        cwd=REPO / "benchmarks",
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    last = proc.stdout.strip().splitlines()[-1]
    assert last.startswith("RESULT batch speedup=")
    figures = dict(w.split("=") for w in last.split()[2:])
    assert float(figures["speedup"]) > 0
    # one warm worker process against a fresh artbody process per input: a wide margin
    assert float(figures["vs_serial"]) > 1.0, proc.stdout
