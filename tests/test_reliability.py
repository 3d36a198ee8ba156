"""Guarantees a pipeline relies on: atomic writes, untouched inputs, deterministic output,
and only the project's own errors escaping from mutated real inputs."""

from __future__ import annotations

import hashlib
import json
from datetime import timedelta
from pathlib import Path

import pytest
from pxr import Sdf

from tests.fuzzing import measure, memory_bound
from tests.helpers import DATA, run_cli
from usd_artbody.errors import ArtBodyError
from usd_artbody.stage.authoring import save_layer
from usd_artbody.stage.safe_output import WriteError

pytest.importorskip("hypothesis", reason="hypothesis is a test dependency: pip install -e .[test]")
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_a_failed_write_leaves_the_previous_file_intact(tmp_path: Path, monkeypatch) -> None:
    target = tmp_path / "out.usda"
    layer = Sdf.Layer.CreateAnonymous(".usda")
    Sdf.CreatePrimInLayer(layer, "/A").specifier = Sdf.SpecifierDef
    layer.defaultPrim = "A"  # a valid stage: the stage guard checks what save_layer writes
    layer.pseudoRoot.SetInfo("upAxis", "Y")
    layer.pseudoRoot.SetInfo("metersPerUnit", 1.0)
    save_layer(layer, target)
    before = target.read_bytes()
    Sdf.CreatePrimInLayer(layer, "/B").specifier = Sdf.SpecifierDef
    real_export = Sdf.Layer.Export

    def half_then_fail(self, path, *args, **kwargs):
        Path(path).write_text("#usda 1.0\n(half a file")  # a crash mid-write
        raise OSError("disk full")

    monkeypatch.setattr(Sdf.Layer, "Export", half_then_fail)
    with pytest.raises(WriteError, match=r"^cannot write .*out\.usda: disk full$"):
        save_layer(layer, target)
    monkeypatch.setattr(Sdf.Layer, "Export", real_export)
    assert target.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.usda"]  # no temporary left


def test_commands_never_modify_their_inputs(human_stage: Path, tmp_path: Path) -> None:
    geo = Path("/usr/share/inventor/data/models/robots/cubeMan.iv")
    if not geo.is_file():
        pytest.fail("inventor-data is not installed")
    skel = tmp_path / "skel.json"
    assert run_cli("export-skeleton", human_stage, "-o", skel).code == 0
    inputs = [
        human_stage,
        geo,
        skel,
        DATA / "gltf" / "CesiumMan.glb",
        DATA / "usdskel" / "lbs.usda",
    ]
    before = {p: _digest(p) for p in inputs}
    runs = [
        ("pose", human_stage, "l_knee", "40", "-o", tmp_path / "a.usda"),
        ("import", geo, "-o", tmp_path / "b.usda"),
        ("bind", geo, "--skeleton", skel, "-o", tmp_path / "c.usda"),
        ("new", tmp_path / "d.usda", "--from", DATA / "gltf" / "CesiumMan.glb"),
        ("new", tmp_path / "e.usda", "--from", DATA / "usdskel" / "lbs.usda"),
        ("export-skel", human_stage, "-o", tmp_path / "f.usda"),
        ("check", human_stage),
        ("info", human_stage, "--json"),
    ]
    for args in runs:
        r = run_cli(*args)
        assert r.code == 0, (args, r)
    assert {p: _digest(p) for p in inputs} == before


def test_same_inputs_give_byte_identical_usda(tmp_path: Path) -> None:
    src = DATA / "gltf" / "CesiumMan.glb"
    outs = []
    for k in range(2):
        out = tmp_path / f"run{k}"
        out.mkdir()
        assert (
            run_cli(
                "bind", src, "--skeleton", src, "-o", out / "bound.usda", "--report", out / "r.json"
            ).code
            == 0
        )
        assert run_cli("export-skel", out / "bound.usda", "-o", out / "skel.usda").code == 0
        assert run_cli("new", out / "h.usda", "--template", "quadruped").code == 0
        outs.append(out)
    for name in ("bound.usda", "skel.usda", "h.usda", "r.json"):
        assert (outs[0] / name).read_bytes() == (outs[1] / name).read_bytes(), name


def _mutate(data: bytes, draw) -> bytes:
    kind = draw(st.sampled_from(["flip", "cut", "dup", "insert"]))
    if not data:
        return data
    i = draw(st.integers(0, len(data) - 1))
    if kind == "flip":
        return data[:i] + bytes([data[i] ^ draw(st.integers(1, 255))]) + data[i + 1 :]
    if kind == "cut":
        return data[:i]
    if kind == "dup":
        j = draw(st.integers(i, min(len(data), i + 64)))
        return data[:j] + data[i:j] + data[j:]
    return data[:i] + draw(st.binary(min_size=1, max_size=8)) + data[i:]


def _only_our_errors_within_memory(read, path: Path) -> None:
    """``read(path)`` returns or raises our error, its peak memory within the bound."""
    m = measure(read, path)
    if m.error is not None and not isinstance(m.error, ArtBodyError):
        raise m.error
    size = path.stat().st_size
    assert m.peak <= memory_bound(size), f"{m.peak} bytes of memory for {size} bytes of input"


_FUZZ = settings(
    max_examples=60,
    deadline=timedelta(seconds=10),
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)


@pytest.mark.slow
@_FUZZ
@given(data=st.data())
def test_mutated_bvh_gives_only_our_errors(data, tmp_path: Path) -> None:
    from usd_artbody.formats.bvh import load_bvh

    src = (DATA / "bvh" / "fairmotion_sinusoidal.bvh").read_bytes()
    path = tmp_path / "m.bvh"
    path.write_bytes(_mutate(src, data.draw))
    _only_our_errors_within_memory(load_bvh, path)


@pytest.mark.slow
@_FUZZ
@given(data=st.data())
def test_mutated_gltf_gives_only_our_errors(data, tmp_path: Path) -> None:
    from usd_artbody.formats.gltf.reader import load_gltf_skin

    src = (DATA / "gltf" / "SimpleSkin.gltf").read_bytes()
    path = tmp_path / "m.gltf"
    path.write_bytes(_mutate(src, data.draw))
    _only_our_errors_within_memory(load_gltf_skin, path)


@pytest.mark.slow
@_FUZZ
@given(data=st.data())
def test_mutated_skeleton_files_give_only_our_errors(data, tmp_path: Path) -> None:
    from usd_artbody.model.skeleton_spec import load_skeleton_file

    src = (
        Path(__file__).resolve().parents[1] / "usd_artbody" / "templates" / "human20.json"
    ).read_bytes()
    path = tmp_path / "m.json"
    path.write_bytes(_mutate(src, data.draw))
    _only_our_errors_within_memory(lambda p: json.dumps(load_skeleton_file(p).to_json()), path)


_RUNS_CODE = {"eval", "exec", "compile", "__import__", "breakpoint"}
_RUNS_MODULES = {
    "pickle", "cPickle", "_pickle", "marshal", "shelve", "dill", "cloudpickle", "joblib",
    "yaml", "subprocess", "runpy", "code", "codeop", "ctypes",
}  # fmt: skip
_RUNS_ATTRS = {
    ("np", "load"), ("numpy", "load"), ("os", "system"), ("os", "popen"), ("os", "execv"),
    ("os", "execvp"), ("os", "spawnv"), ("os", "startfile"), ("importlib", "import_module"),
}  # fmt: skip


def test_nothing_from_an_input_is_executed_or_unpickled() -> None:
    """No reader (nor anything else in the package) evaluates, compiles, unpickles or runs a
    program: no eval/exec/compile, no pickle/marshal/shelve/yaml, no np.load, no subprocess."""
    import ast

    package = Path(__file__).resolve().parents[1] / "usd_artbody"
    found = []
    for path in sorted(package.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
        for node in ast.walk(tree):
            where = f"{path.relative_to(package.parent)}:{getattr(node, 'lineno', 0)}"
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
                if node.func.id in _RUNS_CODE:
                    found.append(f"{where}: {node.func.id}()")
            elif isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name):
                if (node.value.id, node.attr) in _RUNS_ATTRS:
                    found.append(f"{where}: {node.value.id}.{node.attr}")
            elif isinstance(node, ast.Import):
                found += [
                    f"{where}: import {a.name}"
                    for a in node.names
                    if a.name.split(".")[0] in _RUNS_MODULES
                ]
            elif isinstance(node, ast.ImportFrom) and node.module:
                if node.module.split(".")[0] in _RUNS_MODULES:
                    found.append(f"{where}: from {node.module} import ...")
    assert found == []
