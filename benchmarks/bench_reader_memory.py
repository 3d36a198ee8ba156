"""Peak memory of every reader in the format table, per byte of input, through the real CLI.

For each format, inputs of growing size are generated (a grid mesh; a chain skeleton for the
skeleton-only formats) and each is read by a fresh child process running
``usd_artbody.frontends.cli.main`` (``artbody import IN -o OUT.usda --no-journal`` for
geometry, ``artbody new --from IN OUT.usda --no-journal`` for a skeleton/motion). The child's
peak resident set (``ru_maxrss`` from ``os.wait4``, the rusage of that one child) minus the same
format's peak on a tiny input (the interpreter, the imports, USD's plugins) is the memory the
input itself took; divided by the input's size it is the *multiple* docs/reliability.md states.

Run:  python benchmarks/bench_reader_memory.py [--quick] [--sizes 1,4,16] [--formats obj,stl]
Last line:  RESULT reader_memory worst=<format> multiple=<peak bytes per input byte>
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]

CHILD = "import sys\nfrom usd_artbody.frontends.cli import main\nsys.exit(main(sys.argv[1:]))\n"
"""What each child runs: the console script's own entry point."""

MIB = 2**20


# -- generated inputs ------------------------------------------------------------------------
def _grid(target: int, bytes_per_vertex: int) -> tuple[np.ndarray, np.ndarray]:
    """Points and triangles of a square grid of about *target* / *bytes_per_vertex* points."""
    side = max(2, int((target / bytes_per_vertex) ** 0.5))
    u, v = np.meshgrid(np.arange(side, dtype=np.float64), np.arange(side, dtype=np.float64))
    points = np.stack([u.ravel() * 0.01, v.ravel() * 0.01, np.sin(u.ravel()) * 0.01], axis=1)
    i = np.arange(side - 1)
    a = (i[None, :] + side * i[:, None]).ravel()
    tris = np.concatenate(
        [np.stack([a, a + 1, a + side], 1), np.stack([a + 1, a + side + 1, a + side], 1)]
    )
    return points, tris


def _lines(fmt: str, rows: np.ndarray) -> str:
    return "\n".join(fmt % tuple(r) for r in rows.tolist()) + "\n"


def gen_obj(path: Path, target: int) -> None:
    points, tris = _grid(target, 80)
    path.write_text(
        "o grid\n" + _lines("v %.6f %.6f %.6f", points) + _lines("f %d %d %d", tris + 1)
    )


def gen_off(path: Path, target: int) -> None:
    points, tris = _grid(target, 75)
    head = f"OFF\n{len(points)} {len(tris)} 0\n"
    path.write_text(head + _lines("%.6f %.6f %.6f", points) + _lines("3 %d %d %d", tris))


def gen_ply_ascii(path: Path, target: int) -> None:
    points, tris = _grid(target, 75)
    head = (
        f"ply\nformat ascii 1.0\nelement vertex {len(points)}\nproperty float x\n"
        f"property float y\nproperty float z\nelement face {len(tris)}\n"
        "property list uchar int vertex_indices\nend_header\n"
    )
    path.write_text(head + _lines("%.6f %.6f %.6f", points) + _lines("3 %d %d %d", tris))


def gen_ply_binary(path: Path, target: int) -> None:
    points, tris = _grid(target, 12 + 2 * 13)
    head = (
        f"ply\nformat binary_little_endian 1.0\nelement vertex {len(points)}\n"
        "property float x\nproperty float y\nproperty float z\n"
        f"element face {len(tris)}\nproperty list uchar int vertex_indices\nend_header\n"
    )
    faces = np.zeros(len(tris), dtype=[("n", "u1"), ("i", "<i4", 3)])
    faces["n"], faces["i"] = 3, tris
    path.write_bytes(head.encode() + points.astype("<f4").tobytes() + faces.tobytes())


def _triangles(target: int, bytes_per_triangle: int) -> np.ndarray:
    points, tris = _grid(target, bytes_per_triangle * 2)
    return points[tris]  # (n, 3, 3)


def gen_stl_binary(path: Path, target: int) -> None:
    t = _triangles(target, 50)
    rec = np.zeros(len(t), dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
    rec["v"] = t
    path.write_bytes(b"\0" * 80 + np.uint32(len(t)).tobytes() + rec.tobytes())


def gen_stl_ascii(path: Path, target: int) -> None:
    t = _triangles(target, 250).reshape(-1, 9)
    facet = (
        "facet normal 0 0 1\n outer loop\n  vertex %.6f %.6f %.6f\n  vertex %.6f %.6f %.6f\n"
        "  vertex %.6f %.6f %.6f\n endloop\nendfacet"
    )
    path.write_text("solid grid\n" + _lines(facet, t) + "endsolid grid\n")


def gen_glb(path: Path, target: int) -> None:
    points, tris = _grid(target, 12 + 2 * 12)
    pos = points.astype("<f4").tobytes()
    idx = tris.astype("<u4").tobytes()
    lo, hi = points.min(0).tolist(), points.max(0).tolist()
    doc = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "name": "grid"}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
        "buffers": [{"byteLength": len(pos) + len(idx)}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": len(pos)},
            {"buffer": 0, "byteOffset": len(pos), "byteLength": len(idx)},
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": len(points), "type": "VEC3",
             "min": lo, "max": hi},
            {"bufferView": 1, "componentType": 5125, "count": tris.size, "type": "SCALAR"},
        ],
    }  # fmt: skip
    js = json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    binary = pos + idx
    binary += b"\0" * (-len(binary) % 4)
    chunks = (
        np.uint32(len(js)).tobytes() + b"JSON" + js + np.uint32(len(binary)).tobytes() + b"BIN\0"
    )
    total = 12 + len(chunks) + len(binary)
    path.write_bytes(
        b"glTF" + np.uint32(2).tobytes() + np.uint32(total).tobytes() + chunks + binary
    )


def gen_usda(path: Path, target: int) -> None:
    points, tris = _grid(target, 60)
    pts = ", ".join(f"({x:.6f}, {y:.6f}, {z:.6f})" for x, y, z in points.tolist())
    idx = ", ".join(map(str, tris.ravel().tolist()))
    counts = ", ".join(["3"] * len(tris))
    path.write_text(
        '#usda 1.0\n(\n    defaultPrim = "grid"\n    upAxis = "Y"\n    metersPerUnit = 1\n)\n\n'
        'def Mesh "grid"\n{\n'
        f"    int[] faceVertexCounts = [{counts}]\n"
        f"    int[] faceVertexIndices = [{idx}]\n"
        f"    point3f[] points = [{pts}]\n"
        "}\n"
    )


def gen_inventor(path: Path, target: int) -> None:
    points, tris = _grid(target, 75)
    coords = ",\n".join(f"{x:.6f} {y:.6f} {z:.6f}" for x, y, z in points.tolist())
    faces = ",\n".join(f"{a}, {b}, {c}, -1" for a, b, c in tris.tolist())
    path.write_text(
        "#Inventor V2.1 ascii\n\nSeparator {\n  Coordinate3 { point [\n"
        f"{coords} ] }}\n  IndexedFaceSet {{ coordIndex [\n{faces} ] }}\n}}\n"
    )


def gen_bvh(path: Path, target: int) -> None:
    """A 20-joint chain and as many frames as fill *target* (a motion file's size is frames)."""
    joints = 20
    out = ["HIERARCHY", "ROOT j0", "{", "  OFFSET 0 0 0",
           "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"]  # fmt: skip
    for k in range(1, joints):
        out += [f"JOINT j{k}", "{", "  OFFSET 0 1 0", "  CHANNELS 3 Zrotation Xrotation Yrotation"]
    out += ["End Site", "{", "  OFFSET 0 1 0", "}"] + ["}"] * joints
    channels = 6 + 3 * (joints - 1)
    frame = " ".join(f"{(k % 7) * 1.5:.4f}" for k in range(channels))
    frames = max(2, target // (len(frame) + 1))
    out += ["MOTION", f"Frames: {frames}", "Frame Time: 0.033333"]
    path.write_text("\n".join(out) + "\n" + (frame + "\n") * frames)


def gen_skeleton_json(path: Path, target: int) -> None:
    """Chains of 10 joints under one root, filling *target* (about 110 bytes a joint); a
    single chain thousands deep crashes the process (see docs/reliability.md)."""
    n = max(2, target // 110)
    joints = [{"name": "j0", "parent": None, "type": "free", "position": [0.0, 0.0, 0.0]}]
    joints += [
        {
            "name": f"j{k}",
            "parent": "j0" if k % 10 == 1 else f"j{k - 1}",
            "type": "ball",
            "position": [k * 1e-4, (k % 10) * 0.01, 0.0],
        }
        for k in range(1, n)
    ]
    doc = {"format": "artbody-skeleton/1", "name": "Chain", "upAxis": "Y", "joints": joints}
    path.write_text(json.dumps(doc))


def gen_mhskel(path: Path, target: int) -> None:
    """A MakeHuman skeleton of chains of 10 bones filling *target*, each joint the mean of
    two vertices of a small base mesh written beside it (``<stem>.obj``, MakeHuman's rule)."""
    n = max(2, target // 230)
    joints: dict[str, list[int]] = {}
    bones: dict[str, dict[str, object]] = {}
    for k in range(n):
        joints[f"b{k}____head"] = [2 * k, 2 * k + 1]
        joints[f"b{k}____tail"] = [2 * k + 1, 2 * k + 2]
        parent = None if k == 0 else ("b0" if k % 10 == 1 else f"b{k - 1}")
        bones[f"b{k}"] = {"head": f"b{k}____head", "tail": f"b{k}____tail", "parent": parent}
    path.write_text(json.dumps({"name": "chain", "version": 110, "bones": bones, "joints": joints}))
    verts = "".join(f"v {k * 1e-3:.4f} {(k % 20) * 0.05:.4f} 0\n" for k in range(2 * n + 1))
    path.with_suffix(".obj").write_text(verts + "f 1 2 3\n")


@dataclass(frozen=True)
class Case:
    """One reader and how to feed it: the table's format, a generator, the CLI command."""

    name: str
    fmt: str
    suffix: str
    generate: Callable[[Path, int], None]
    command: str  # "import" or "new"


CASES = (
    Case("inventor", "inventor", ".iv", gen_inventor, "import"),
    Case("obj", "obj", ".obj", gen_obj, "import"),
    Case("stl-binary", "stl", ".stl", gen_stl_binary, "import"),
    Case("stl-ascii", "stl", ".stl", gen_stl_ascii, "import"),
    Case("ply-binary", "ply", ".ply", gen_ply_binary, "import"),
    Case("ply-ascii", "ply", ".ply", gen_ply_ascii, "import"),
    Case("off", "off", ".off", gen_off, "import"),
    Case("glb", "gltf", ".glb", gen_glb, "import"),
    Case("bvh", "bvh", ".bvh", gen_bvh, "new"),
    Case("usda", "usd", ".usda", gen_usda, "import"),
    Case("skeleton-json", "skeleton_json", ".json", gen_skeleton_json, "new"),
    Case("mhskel", "makehuman", ".mhskel", gen_mhskel, "new"),
)
"""Every format of :data:`usd_artbody.formats.table.FORMATS` (text and binary variants apart)."""


STATED = {
    "inventor": 8,
    "obj": 14,
    "stl-binary": 14,
    "stl-ascii": 14,
    "ply-binary": 10,
    "ply-ascii": 20,
    "off": 8,
    "glb": 12,
    "bvh": 26,
    "usda": 30,
    "skeleton-json": 220,
    "mhskel": 145,
}
"""The multiple docs/reliability.md states per case: peak bytes (over the tiny input's) per
byte of input, through ``artbody import``/``new --from``, about 1.5x the largest measured on
1-16 MiB inputs (2026-12-17). A skeleton file's is per joint (~15 KB of stage a joint)."""

MID_MIB = {"skeleton-json": 0.25, "mhskel": 0.25}
"""The mid size ``tests/test_reader_memory.py`` checks, where not 2 MiB."""


@dataclass
class Run:
    """One child run: its exit status, peak RSS (bytes) and wall time."""

    status: int
    peak: int
    seconds: float
    stderr: str


def run_cli(case: Case, src: Path, out: Path, env: dict[str, str] | None = None) -> Run:
    """Read *src* through ``cli.main`` in a fresh child; its own peak RSS from ``wait4``."""
    if case.command == "import":
        argv = ["import", str(src), "-o", str(out), "--no-journal"]
    else:
        argv = ["new", "--from", str(src), str(out), "--no-journal"]
    child_env = dict(os.environ if env is None else env)
    child_env["PYTHONPATH"] = str(REPO) + os.pathsep + child_env.get("PYTHONPATH", "")
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        [sys.executable, "-c", CHILD, *argv],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        env=child_env,
    )
    assert proc.stderr is not None
    err = proc.stderr.read().decode("utf-8", "replace")
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    out.unlink(missing_ok=True)
    return Run(proc.returncode, usage.ru_maxrss * 1024, time.perf_counter() - t0, err)


def generate(case: Case, path: Path, size: int) -> None:
    """Write *case*'s input of about *size* bytes from a child process: Linux carries a
    process's peak RSS across fork and exec, so a parent grown by building a large input would
    lend the children its own peak."""
    subprocess.run(
        [sys.executable, __file__, "--generate", case.name, str(path), str(size)], check=True
    )


def measure_case(case: Case, sizes_mib: list[float], folder: Path) -> list[tuple[int, Run, float]]:
    """(input bytes, run, peak bytes per input byte) for each size; the baseline is a tiny
    input of the same format."""
    tiny = folder / f"tiny{case.suffix}"
    generate(case, tiny, 2000)
    base = min((run_cli(case, tiny, folder / "o.usda") for _ in range(2)), key=lambda r: r.peak)
    if base.status != 0:
        raise SystemExit(f"{case.name}: tiny input failed: {base.stderr}")
    rows = []
    for mib in sizes_mib:
        src = folder / f"in{case.suffix}"
        generate(case, src, int(mib * MIB))
        size = src.stat().st_size
        r = run_cli(case, src, folder / "o.usda")
        if r.status != 0:
            raise SystemExit(f"{case.name} {size} bytes: exit {r.status}: {r.stderr[-500:]}")
        rows.append((size, r, max(r.peak - base.peak, 0) / size))
        src.unlink()
    return rows


def main() -> None:
    if sys.argv[1:2] == ["--generate"]:
        name, path, size = sys.argv[2:5]
        next(c for c in CASES if c.name == name).generate(Path(path), int(size))
        return
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="sizes 1 and 4 MiB")
    ap.add_argument("--sizes", default="1,4,16", help="input sizes in MiB")
    ap.add_argument("--formats", default="", help="comma-separated case names (default: all)")
    args = ap.parse_args()
    sizes = [1.0, 4.0] if args.quick else [float(s) for s in args.sizes.split(",")]
    wanted = set(filter(None, args.formats.split(",")))
    cases = [c for c in CASES if not wanted or c.name in wanted]
    worst = ("", 0.0)
    with tempfile.TemporaryDirectory() as tmp:
        for case in cases:
            rows = measure_case(case, sizes, Path(tmp))
            cells = "  ".join(
                f"{size / MIB:5.1f} MiB: {r.peak / MIB:6.0f} MiB peak {m:5.1f}x {r.seconds:5.1f} s"
                for size, r, m in rows
            )
            print(f"{case.name:14s} {cells}", flush=True)
            top = max(m for _, _, m in rows)
            if top > worst[1]:
                worst = (case.name, top)
    print(f"RESULT reader_memory worst={worst[0]} multiple={worst[1]:.1f}")


if __name__ == "__main__":
    main()
