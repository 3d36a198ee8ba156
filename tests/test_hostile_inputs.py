"""Issue 12's reproducers: small hostile inputs that hung, ate memory or crashed the CLI.

Each hostile file is written to a temporary folder and run through the CLI: through the real
``artbody`` entry point in a child process with a wall-clock limit where the failure was a hang
or a bomb (a watchdog inside the process would not catch a blocking ``open``), in this process
(:func:`tests.helpers.run_cli`) where it was a wrong answer or a traceback. Every refusal must be
one line, exit 1.
"""

from __future__ import annotations

import os
import random
import shlex
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.helpers import run_cli
from usd_artbody.frontends.script import shell_words

ROOT = Path(__file__).resolve().parent.parent


def artbody(*args: str | Path, limit: float = 60.0) -> tuple[int, str, float]:
    """Run the real CLI entry point in a child process; (exit code, stderr, seconds)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    start = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "usd_artbody.frontends.cli", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=limit,
        env=env,
    )
    return done.returncode, done.stderr, time.perf_counter() - start


def one_line_error(code: int, err: str) -> str:
    assert code == 1, err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "error:" in lines[0] and "Traceback" not in err, err
    return lines[0]


def reference_bomb(folder: Path, width: int, depth: int) -> Path:
    """*depth* layers, each prim of *width* children referencing the next: width**depth prims."""
    folder.mkdir()
    for d in range(depth):
        kids = "".join(
            f'  def Xform "c{i}" (references = @./l{d + 1}.usda@) {{}}\n'
            if d < depth - 1
            else f'  def Mesh "m{i}" {{}}\n'
            for i in range(width)
        )
        (folder / f"l{d}.usda").write_text(
            f'#usda 1.0\n(defaultPrim = "R")\ndef Xform "R" {{\n{kids}}}\n'
        )
    return folder / "l0.usda"


# -- FIFOs and bombs, through the real entry point ----------------------------------------------
@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this platform")
def test_a_fifo_sublayer_or_reference_is_refused_not_waited_on(tmp_path: Path) -> None:
    os.mkfifo(tmp_path / "pipe.usda")
    (tmp_path / "sub.usda").write_text("#usda 1.0\n(\n  subLayers = [@./pipe.usda@]\n)\n")
    (tmp_path / "ref.usda").write_text('#usda 1.0\ndef Xform "A" (references = @./pipe.usda@) {}\n')
    for name, arc in (("sub.usda", "sublayer"), ("ref.usda", "reference")):
        code, err, _ = artbody("info", tmp_path / name, limit=30)
        line = one_line_error(code, err)
        assert f"{arc} @./pipe.usda@: cannot open: a FIFO, not a regular file" in line
    code, err, _ = artbody("import", tmp_path / "pipe.usda", "-o", tmp_path / "o.usda", limit=30)
    assert "a FIFO" in one_line_error(code, err)


def test_a_reference_bomb_is_refused_in_under_a_second(tmp_path: Path) -> None:
    bomb = reference_bomb(tmp_path / "bomb", 10, 8)  # 10**8 prims from 8 small files
    size = sum(f.stat().st_size for f in bomb.parent.iterdir())
    assert size < 4000
    for command in (["info", bomb], ["import", bomb, "-o", tmp_path / "o.usda"]):
        code, err, _ = artbody(*command, limit=30)
        line = one_line_error(code, err)
        assert "more than 100,000 prims" in line and "--max-prims" in line
        assert not (tmp_path / "o.usda").exists()
    # the budget check itself, without the interpreter's start-up: well under a second
    from usd_artbody.formats.usd.assets import open_input_stage
    from usd_artbody.formats.usd.budget import CompositionBudgetError

    start = time.perf_counter()
    with pytest.raises(CompositionBudgetError):
        open_input_stage(bomb)
    assert time.perf_counter() - start < 1.0


def test_max_prims_lifts_the_budget_and_the_count_is_exact(tmp_path: Path) -> None:
    from pxr import Sdf, Usd

    from usd_artbody.formats.usd.assets import check_layers
    from usd_artbody.formats.usd.budget import (
        CompositionBudgetError,
        check_budget,
        composition_budget,
    )

    bomb = reference_bomb(tmp_path / "small", 6, 4)  # 1 + 6 + 36 + 216 + 1296 prims
    root = Sdf.Layer.FindOrOpen(str(bomb))
    layers = check_layers(root)
    stage = Usd.Stage.Open(root)
    composed = sum(1 for _ in stage.Traverse())
    assert check_budget(root, layers) == composed == 1 + 6 + 36 + 216 + 1296
    with composition_budget(max_prims=1000), pytest.raises(CompositionBudgetError):
        check_budget(root, layers)
    r = run_cli("--max-prims", "1000", "info", bomb)
    assert r.code == 1 and "over the budget of 1,000" in r.err
    r = run_cli("--max-prims", "2000", "info", bomb)
    assert "no articulated body" in r.err  # composed, then found no body: the budget let it


def test_an_inherit_bomb_in_one_file_is_refused(tmp_path: Path) -> None:
    text = [
        '#usda 1.0\nclass "C0" {\n' + "".join(f' def Mesh "m{i}" {{}}\n' for i in range(10)) + "}\n"
    ]
    for d in range(1, 9):
        kids = "".join(f' def Xform "c{i}" (inherits = </C{d - 1}>) {{}}\n' for i in range(10))
        text.append(f'class "C{d}" {{\n{kids}}}\n')
    text.append('def Xform "Top" (inherits = </C8>) {}\n')
    (tmp_path / "inh.usda").write_text("".join(text))
    r = run_cli("info", tmp_path / "inh.usda")
    assert r.code == 1 and "more than 100,000 prims" in r.err


# -- per-group, per-joint and per-line paths are linear -----------------------------------------
def _seconds(fn) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def test_obj_groups_and_bvh_joints_read_in_linear_time(tmp_path: Path) -> None:
    from usd_artbody.animation.bvh_motion import bvh_skeleton_spec
    from usd_artbody.formats.bvh import load_bvh
    from usd_artbody.formats.obj import load_obj

    def obj(n: int) -> Path:
        path = tmp_path / f"g{n}.obj"
        path.write_text(
            "".join(f"g g{i}\nv {i} 0 0\nv {i} 1 0\nv {i} 0 1\nf -3 -2 -1\n" for i in range(n))
        )
        return path

    def bvh(n: int) -> Path:
        path = tmp_path / f"j{n}.bvh"
        joint = (
            "JOINT j{}\n{{\nOFFSET 0 1 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n"
            "End Site\n{{\nOFFSET 0 1 0\n}}\n}}\n"
        )
        path.write_text(
            "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n"
            + "".join(joint.format(i) for i in range(n))
            + "}\nMOTION\nFrames: 1\nFrame Time: 0.04\n"
            + " ".join(["0"] * (3 + 3 * n))
            + "\n"
        )
        return path

    small, large = obj(1000), obj(8000)
    t_small, t_large = _seconds(lambda: load_obj(small)), _seconds(lambda: load_obj(large))
    assert len(load_obj(large)) == 8000
    assert t_large < 8 * t_small * 2.5 + 0.2  # 8x the groups: about 8x the time, not 64x
    small, large = bvh(500), bvh(4000)
    t_small = _seconds(lambda: bvh_skeleton_spec(load_bvh(small), "b"))
    t_large = _seconds(lambda: bvh_skeleton_spec(load_bvh(large), "b"))
    assert t_large < 8 * t_small * 2.5 + 0.2


def test_script_words_split_linearly_and_as_shlex_does() -> None:
    rng = random.Random(12)
    alphabet = " a\"\\'\tb\n#x"
    for _ in range(20000):
        text = "".join(rng.choice(alphabet) for _ in range(rng.randint(0, 14)))
        try:
            expected: object = shlex.split(text, comments=False, posix=True)
        except ValueError as exc:
            expected = ("error", str(exc))
        try:
            got: object = shell_words(text)
        except ValueError as exc:
            got = ("error", str(exc))
        assert got == expected, text
    seconds = _seconds(lambda: shell_words("pose " + "x" * 10_000_000))
    assert seconds < 2.0  # shlex: a 1 MB word took 26 s, 10 MB never ended


# -- clean errors -------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("name", "data", "expected"),
    [
        ("big.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 1" + "0" * 30 + "\n", "line 4"),
        ("underscore.obj", "v 1_0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "line 1: bad number"),
        ("arabic.obj", "v \u0661 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "line 1: bad number"),
        ("under.off", "OFF\n3 1 0\n1_0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", "line 3"),
        ("under.stl", "solid s\nfacet normal 0 0 1\nouter loop\nvertex 1_0 0 0\n", "line 4"),
        (
            "count.ply",
            b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
            b"property float y\nproperty float z\nelement face 1\n"
            b"property list uint uint vertex_indices\nend_header\n" + b"\0" * 36 + b"\xff" * 4,
            "element face",
        ),
        (
            "under.ply",
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
            "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
            "end_header\n1_0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
            "not a plain ASCII number",
        ),
    ],
)
def test_mesh_garbage_is_one_line(
    tmp_path: Path, name: str, data: str | bytes, expected: str
) -> None:
    path = tmp_path / name
    path.write_bytes(data if isinstance(data, bytes) else data.encode())
    r = run_cli("import", path, "-o", tmp_path / "o.usda")
    line = one_line_error(r.code, r.err)
    assert name in line and expected in line
    assert not (tmp_path / "o.usda").exists()


def _nested_bvh(levels: int, offset: str = "0 1 0") -> str:
    head = "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n"
    body = "".join(
        f"JOINT j{i}\n{{\nOFFSET {offset}\nCHANNELS 1 Zrotation\n" for i in range(levels)
    )
    tail = "End Site\n{\nOFFSET 0 1 0\n}\n" + "}\n" * (levels + 1)
    return (
        head
        + body
        + tail
        + "MOTION\nFrames: 1\nFrame Time: 0.04\n"
        + " ".join(["0"] * (3 + levels))
        + "\n"
    )


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (_nested_bvh(1000), "nested more than 200 levels"),
        (_nested_bvh(2, "1e308 0 0"), "OFFSET: '1e308' is larger than 1e+12"),
        (_nested_bvh(2, "1_0 0 0"), "is not a number"),
        (_nested_bvh(2).replace("Frames: 1", "Frames: \u0661"), "Frames:"),
    ],
)
def test_bvh_garbage_is_one_line(
    tmp_path: Path, human_stage: Path, text: str, expected: str
) -> None:
    path = tmp_path / "bad.bvh"
    path.write_text(text)
    r = run_cli("new", tmp_path / "o.usda", "--from", path)
    assert expected in one_line_error(r.code, r.err)


def test_a_nesting_within_the_cap_still_builds(tmp_path: Path) -> None:
    path = tmp_path / "deep.bvh"
    path.write_text(_nested_bvh(150))
    r = run_cli("new", tmp_path / "o.usda", "--from", path)
    assert r.code == 0, r
    assert "151 joints" in r.out  # the root and 150 joints (End Sites are not joints)


def test_time_range_out_of_bounds_is_refused(human_stage: Path, tmp_path: Path) -> None:
    for args in (["0", "1e300", "--fps", "24"], ["0", "10", "--fps", "1e300"]):
        r = run_cli("time-range", human_stage, *args, "-o", tmp_path / "o.usda")
        assert "time-range:" in one_line_error(r.code, r.err)
    r = run_cli("time-range", human_stage, "0", "1e9", "--fps", "1e6", "-o", tmp_path / "o.usda")
    assert r.code == 0, r


def test_an_output_that_is_a_directory_is_one_line(human_stage: Path, tmp_path: Path) -> None:
    (tmp_path / "d.usda").mkdir()
    r = run_cli("pose", human_stage, "spine", "1", "2", "3", "-o", tmp_path / "d.usda")
    assert "Is a directory" in one_line_error(r.code, r.err)


# -- script, shell: files only where the command line allowed ------------------------------------
def test_a_script_line_cannot_write_or_read_outside(tmp_path: Path) -> None:
    work, elsewhere = tmp_path / "work", tmp_path / "elsewhere"
    work.mkdir()
    elsewhere.mkdir()
    stage = work / "h.usda"
    assert run_cli("new", stage).code == 0
    notes = elsewhere / "notes.txt"
    notes.write_text("keep me\n")
    cube = work / "cube.obj"
    cube.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    outside_cube = elsewhere / "cube.obj"
    outside_cube.write_text(cube.read_text())
    script = work / "s.artbody"
    script.write_text(f"bind-report {cube} --report {notes}\n")
    r = run_cli("run", stage, script, "-o", work / "out.usda")
    line = one_line_error(r.code, r.err)
    assert "s.artbody:line 1" in line and "--report" in line and "--allow-outside" in line
    assert notes.read_text() == "keep me\n" and not (work / "out.usda").exists()
    script.write_text(f"import {outside_cube}\n")  # reading is confined too
    r = run_cli("run", stage, script, "-o", work / "out.usda")
    assert "GEOMETRY" in one_line_error(r.code, r.err)
    # the script's own folder, the stage's and -o's are allowed; --allow-outside lifts it
    script.write_text(f"bind-report {cube} --report {work / 'notes.txt'}\n")
    assert run_cli("run", stage, script, "-o", work / "out.usda").code == 0, r
    script.write_text(f"bind-report {cube} --report {notes}\n")
    r = run_cli("run", stage, script, "-o", work / "out.usda", "--allow-outside")
    assert r.code == 0, r
    assert notes.read_text() != "keep me\n"


def test_a_shell_line_cannot_write_outside(tmp_path: Path) -> None:
    import io

    from usd_artbody.frontends.shell import Shell

    stage = tmp_path / "h.usda"
    assert run_cli("new", stage).code == 0
    target = tmp_path.parent / f"{tmp_path.name}-outside.usda"
    err = io.StringIO()
    shell = Shell(
        stage,
        stdin=io.StringIO(f"save {target}\nexport-skeleton -o {target}\n"),
        stdout=io.StringIO(),
        stderr=err,
        interactive=False,
    )
    assert shell.run() == 1
    assert not target.exists()
    assert err.getvalue().count("refused without --allow-outside") == 2, err.getvalue()
