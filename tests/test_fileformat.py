"""The USD file format plugin (fileformat/): USD opens our formats as the commands' stages.

The plugin is built once per session (cmake + g++ against the installed usd-core) into a
cache folder keyed by its sources, unless usd-artbody-fileformat is installed and built for
this usd-core. Every check runs in a fresh interpreter (USD reads PXR_PLUGINPATH_NAME once)
with faulthandler and a timeout. Without a compiler the tests skip, except under ``CI``, where
a missing build fails.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from tests.conftest import DATA, REPO
from usd_artbody.frontends import cli

ROBOTS = Path("/usr/share/inventor/data/models/robots")
SOURCE = REPO / "fileformat"
PLUGIN_LIB = "libartbodyFileFormat.so"
TIMEOUT = 300


def _need(what: str) -> None:
    if os.environ.get("CI"):
        pytest.fail(f"the file format plugin cannot be built here: {what}")
    pytest.skip(f"the file format plugin cannot be built here: {what}")


def _source_hash() -> str:
    h = hashlib.sha256(f"{sys.version_info[:2]}{sys.prefix}".encode())
    for f in sorted(SOURCE.rglob("*")):
        if f.is_file() and "build" not in f.relative_to(SOURCE).parts[:1]:
            if f.suffix in (".cpp", ".h", ".in", ".txt", ".py", ".json"):
                h.update(f.relative_to(SOURCE).as_posix().encode() + f.read_bytes())
    return h.hexdigest()[:16]


def _installed_plugin() -> Path | None:
    try:
        import usd_artbody_fileformat as installed  # type: ignore[import-not-found]
    except ImportError:
        return None
    return Path(installed.PLUGIN_DIR) if installed.mismatch() is None else None


@pytest.fixture(scope="session")
def plugin() -> dict:
    """{"dir": plugin folder, "env": the environment its subprocesses need}."""
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    installed = _installed_plugin()
    if installed is not None:  # its .pth registers it in every interpreter
        return {"dir": installed, "env": env}
    for tool in ("cmake", "g++"):
        if shutil.which(tool) is None:
            _need(f"no {tool} on PATH")
    cache = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "usd-artbody"
    build = cache / "fileformat-build" / _source_hash()
    if not (build / PLUGIN_LIB).is_file():
        build.mkdir(parents=True, exist_ok=True)
        steps = [
            ["cmake", "-S", str(SOURCE), "-B", str(build), "-DCMAKE_BUILD_TYPE=Release",
             f"-DPython_EXECUTABLE={sys.executable}"],
            ["cmake", "--build", str(build), "-j", "2"],
        ]  # fmt: skip
        for cmd in steps:
            run = subprocess.run(cmd, capture_output=True, text=True, timeout=600, check=False)
            if run.returncode != 0:
                _need(f"{' '.join(cmd[:2])} failed: {(run.stderr or run.stdout)[-2000:]}")
    env["PXR_PLUGINPATH_NAME"] = str(build)
    return {"dir": build, "env": env}


FLAT = """
def flat_text(stage):
    layer = stage.Flatten()
    layer.documentation = ""
    return layer.ExportToString()
"""


def run_usd(plugin: dict, code: str, tmp: Path, timeout: float = TIMEOUT) -> dict:
    """Run *code* in a fresh interpreter with the plugin registered; it sets ``result``
    (JSON-able), which is returned. The process must exit 0, cleanly, in time."""
    script = tmp / f"probe_{abs(hash(code))}.py"
    script.write_text(
        "import json, faulthandler, sys\nfaulthandler.enable()\n"
        "from pxr import Sdf, Tf, Usd\nresult = None\n"
        + FLAT
        + textwrap.dedent(code)
        + "\nprint('RESULT:' + json.dumps(result))\n"
    )
    env = {**plugin["env"], "ARTBODY_CACHE_DIR": str(tmp / "cache")}
    run = subprocess.run(
        [sys.executable, "-X", "faulthandler", str(script)],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
        cwd=tmp,
        check=False,
    )
    assert "Fatal Python error" not in run.stderr, run.stderr[-3000:]
    assert run.returncode == 0, run.stderr[-3000:]
    lines = [ln for ln in run.stdout.splitlines() if ln.startswith("RESULT:")]
    assert lines, run.stdout[-2000:]
    return {"result": json.loads(lines[-1][7:]), "stderr": run.stderr}


def _cli(*argv: str) -> None:
    assert cli.main([*argv, "--no-journal"]) == 0


def _copy(src: Path, tmp: Path, name: str | None = None) -> Path:
    dst = tmp / (name or src.name)
    shutil.copyfile(src, dst)
    return dst


# -- registration ---------------------------------------------------------------------------
def test_every_extension_is_registered(plugin, tmp_path):
    from usd_artbody.fileformat import EXTENSIONS

    info = json.loads((plugin["dir"] / "build_info.json").read_text())
    assert sorted(info["extensions"]) == sorted(EXTENSIONS)  # CMake's list = the readers'
    out = run_usd(
        plugin,
        f"""
        result = {{}}
        for ext in {list(EXTENSIONS)!r}:
            fmt = Sdf.FileFormat.FindByExtension(ext)
            result[ext] = [str(fmt.formatId), str(fmt.target), fmt.GetFileExtensions()]
        """,
        tmp_path,
    )["result"]
    for ext in EXTENSIONS:
        assert out[ext] == [f"artbody_{ext}", "usd", [ext]]


def test_abi_every_imported_pxr_symbol_is_exported_by_usd_core(plugin):
    from usd_artbody.fileformat.check import abi_missing

    lib = _usd_lib()
    so = plugin["dir"] / PLUGIN_LIB
    if shutil.which("nm") is None:
        _need("no nm on PATH for the ABI check")
    missing = abi_missing(so, lib)
    assert missing == []
    run = subprocess.run(["nm", "-D", "--undefined-only", str(so)], capture_output=True, text=True)
    assert "pxrInternal" in run.stdout  # the check looked at real imports


def _usd_lib() -> Path:
    import glob

    import pxr

    libs = glob.glob(str(Path(pxr.__file__).parents[1] / "usd_core.libs" / "libusd_ms-*.so"))
    assert libs
    return Path(libs[0])


# -- the same scene as the commands ---------------------------------------------------------
CASES = {
    "robotcop.iv": (ROBOTS / "robotcop.iv", "import"),  # 620 KB: the .usdc path
    "cubeMan.iv": (ROBOTS / "cubeMan.iv", "import"),  # binary Inventor, small: usda text
    "CesiumMan.glb": (DATA / "gltf" / "CesiumMan.glb", "import"),
    "features.bvh": (DATA / "bvh" / "features.bvh", "new"),
}


@pytest.mark.parametrize("name", list(CASES))
def test_open_equals_the_commands_stage(plugin, tmp_path, name):
    src, how = CASES[name]
    if not src.is_file():
        _need(f"{src} is missing (Debian's inventor-data)")
    asset = _copy(src, tmp_path)
    ref = tmp_path / "cli.usda"
    if how == "import":
        _cli("import", str(asset), "-o", str(ref))
    else:
        _cli("new", str(ref), "--from", str(asset))
    out = run_usd(
        plugin,
        f"""
        ours = Usd.Stage.Open({str(asset)!r})
        theirs = Usd.Stage.Open({str(ref)!r})
        from pxr import UsdGeom
        meshes = [p for p in ours.Traverse() if p.IsA(UsdGeom.Mesh)]
        points = sum(len(UsdGeom.Mesh(p).GetPointsAttr().Get()) for p in meshes)
        samples = sum(len(a.GetTimeSamples()) for p in ours.Traverse() for a in p.GetAttributes())
        result = {{
            "same": flat_text(ours) == flat_text(theirs),
            "prims": len(list(ours.Traverse())), "meshes": len(meshes), "points": points,
            "samples": samples, "format": ours.GetRootLayer().GetFileFormat().formatId,
        }}
        """,
        tmp_path,
    )["result"]
    assert out["same"], name
    assert out["format"] == "artbody_" + asset.suffix[1:]
    if how == "import":
        assert out["meshes"] > 0 and out["points"] > 0
    else:
        assert out["samples"] > 0  # the BVH's motion is on the joints


def test_format_args_give_the_bound_body_artbody_bind_writes(plugin, tmp_path):
    asset = _copy(ROBOTS / "cubeMan.iv", tmp_path)
    ref = tmp_path / "bound.usda"
    _cli("bind", str(asset), "--skeleton", str(asset), "-o", str(ref))
    out = run_usd(
        plugin,
        f"""
        ours = Usd.Stage.Open({str(asset)!r} + ":SDF_FORMAT_ARGS:skeleton=self&bind=1")
        theirs = Usd.Stage.Open({str(ref)!r})
        plain = Usd.Stage.Open({str(asset)!r})
        joints = [p for p in ours.Traverse() if "ArtJointAPI" in p.GetAppliedSchemas()]
        skinned = [p for p in ours.Traverse() if "ArtSkinAPI" in p.GetAppliedSchemas()]
        result = {{"same": flat_text(ours) == flat_text(theirs), "joints": len(joints),
                   "skinned": len(skinned),
                   "differs_from_plain": flat_text(ours) != flat_text(plain)}}
        """,
        tmp_path,
    )["result"]
    assert out == {"same": True, "joints": out["joints"], "skinned": out["skinned"],
                   "differs_from_plain": True}  # fmt: skip
    assert out["joints"] > 5 and out["skinned"] > 0


def test_units_and_axis_args_match_import_options(plugin, tmp_path):
    asset = _copy(DATA / "meshes" / "plain.obj", tmp_path)
    ref = tmp_path / "z.usda"
    _cli("import", str(asset), "--up-axis", "Z", "--meters-per-unit", "0.001", "-o", str(ref))
    out = run_usd(
        plugin,
        f"""
        from pxr import UsdGeom
        ours = Usd.Stage.Open({str(asset)!r} + ":SDF_FORMAT_ARGS:upAxis=Z&metersPerUnit=0.001")
        theirs = Usd.Stage.Open({str(ref)!r})
        result = {{"same": flat_text(ours) == flat_text(theirs),
                   "up": UsdGeom.GetStageUpAxis(ours), "mpu": UsdGeom.GetStageMetersPerUnit(ours)}}
        """,
        tmp_path,
    )["result"]
    assert out == {"same": True, "up": "Z", "mpu": 0.001}


def test_a_reference_composes_the_rigged_body(plugin, tmp_path):
    asset = _copy(ROBOTS / "cubeMan.iv", tmp_path)
    ref = tmp_path / "bound.usda"
    _cli("bind", str(asset), "--skeleton", str(asset), "-o", str(ref))
    shot = tmp_path / "shot.usda"
    shot.write_text(
        '#usda 1.0\ndef Xform "Hero" (references = '
        "@./cubeMan.iv:SDF_FORMAT_ARGS:skeleton=self&bind=1@) {}\n"
    )
    out = run_usd(
        plugin,
        f"""
        from pxr import UsdGeom
        s = Usd.Stage.Open({str(shot)!r})
        b = Usd.Stage.Open({str(ref)!r})
        def joints(stage, root):
            return sorted(str(p.GetPath()).split("/", 2)[-1] for p in Usd.PrimRange(root)
                          if "ArtJointAPI" in p.GetAppliedSchemas())
        hero = s.GetPrimAtPath("/Hero")
        body = b.GetDefaultPrim()
        result = {{"hero": joints(s, hero), "bound": joints(b, body),
                   "points": sum(len(UsdGeom.Mesh(p).GetPointsAttr().Get())
                                 for p in Usd.PrimRange(hero) if p.IsA(UsdGeom.Mesh))}}
        """,
        tmp_path,
    )["result"]
    assert out["hero"] == out["bound"] and len(out["hero"]) > 5
    assert out["points"] > 0


def test_300_references_read_on_worker_threads_without_deadlock(plugin, tmp_path):
    src = (DATA / "meshes" / "plain.obj").read_text()
    lines = ["#usda 1.0", 'def Xform "World" {']
    for i in range(300):
        (tmp_path / f"m{i}.obj").write_text(src + f"v {i} 0 3\nf 1 2 6\n")  # 300 distinct files
        lines.append(f'    def Xform "M{i}" (references = @./m{i}.obj@) {{}}')
    (tmp_path / "many.usda").write_text("\n".join([*lines, "}"]) + "\n")
    out = run_usd(
        plugin,
        f"""
        from pxr import UsdGeom
        s = Usd.Stage.Open({str(tmp_path / "many.usda")!r})
        counts = [sum(len(UsdGeom.Mesh(p).GetPointsAttr().Get()) for p in Usd.PrimRange(c)
                      if p.IsA(UsdGeom.Mesh)) for c in s.GetPrimAtPath("/World").GetChildren()]
        result = counts
        """,
        tmp_path,
        timeout=240,
    )["result"]
    assert out == [6] * 300  # plain.obj's five vertices and the added one


def test_reload_reads_the_changed_file_and_save_is_refused(plugin, tmp_path):
    asset = tmp_path / "shape.obj"
    asset.write_text((DATA / "meshes" / "plain.obj").read_text())
    before = asset.read_bytes()
    out = run_usd(
        plugin,
        f"""
        import os
        from pxr import UsdGeom
        def points(layer):
            s = Usd.Stage.Open(layer)
            return sum(len(UsdGeom.Mesh(p).GetPointsAttr().Get()) for p in s.Traverse()
                       if p.IsA(UsdGeom.Mesh))
        layer = Sdf.Layer.FindOrOpen({str(asset)!r})
        first = points(layer)
        with open({str(asset)!r}, "a") as f:
            f.write("v 9 9 9\\nf 1 2 6\\n")
        st = os.stat({str(asset)!r})
        os.utime({str(asset)!r}, ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))
        reloaded = layer.Reload()
        second = points(layer)
        grown = open({str(asset)!r}, "rb").read()
        layer.customLayerData = {{"edited": True}}
        try:
            saved = layer.Save()
        except Tf.ErrorException as exc:
            saved = "refused: " + str(exc).splitlines()[-1]
        exported = layer.Export({str(tmp_path / "copy.usda")!r})
        result = {{"first": first, "reloaded": reloaded, "second": second, "saved": saved,
                   "untouched": open({str(asset)!r}, "rb").read() == grown,
                   "exported": exported}}
        """,
        tmp_path,
    )["result"]
    assert out["first"] == 5 and out["reloaded"] is True and out["second"] == 6
    assert out["saved"] is False or str(out["saved"]).startswith("refused")
    assert out["untouched"] and out["exported"]
    assert asset.read_bytes().startswith(before)
    assert "#usda" in (tmp_path / "copy.usda").read_text()


@pytest.mark.parametrize(
    ("name", "text", "args", "says"),
    [
        ("broken.iv", "#Inventor V2.1 ascii\nSeparator { Coordinate3 { point [ 0 0 0, 1", "",
         "never closed"),
        ("empty.bvh", "HIERARCHY\n", "", "empty.bvh"),
        ("ok.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "bogus=1",
         "unknown format argument(s) bogus"),
        ("ok2.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "upAxis=X", "upAxis='X'"),
    ],
)  # fmt: skip
def test_bad_input_is_usds_failed_to_open_layer_naming_the_file(
    plugin, tmp_path, name, text, args, says
):
    (tmp_path / name).write_text(text)
    path = str(tmp_path / name) + (f":SDF_FORMAT_ARGS:{args}" if args else "")
    out = run_usd(
        plugin,
        f"""
        try:
            Usd.Stage.Open({path!r})
            result = "opened"
        except Tf.ErrorException as exc:
            result = str(exc)
        """,
        tmp_path,
    )["result"]
    assert "Failed to open layer @" in out and name in out
    assert says in out


def test_cat_and_check_plugin(plugin, tmp_path):
    asset = _copy(DATA / "meshes" / "plain.obj", tmp_path)
    out = run_usd(
        plugin,
        f"""
        from usd_artbody.fileformat.cli_commands import cat
        from usd_artbody.fileformat.check import check_plugin
        text = cat({str(asset)!r})
        findings = [str(f) for f in check_plugin()]
        try:
            cat({str(tmp_path / "missing.iv")!r})
            bad = None
        except Exception as exc:
            bad = type(exc).__name__ + ": " + str(exc)
        result = {{"text": text, "findings": findings, "bad": bad}}
        """,
        tmp_path,
    )["result"]
    assert out["text"].startswith("#usda 1.0") and "def Mesh" in out["text"]
    assert all(f.startswith("ok") for f in out["findings"]), out["findings"]
    assert any(".iv: registered format artbody_iv" in f for f in out["findings"])
    assert out["bad"] == f"ArtBodyError: {tmp_path / 'missing.iv'}: USD could not open it"


def test_process_exits_cleanly_after_worker_thread_reads(plugin, tmp_path):
    asset = _copy(ROBOTS / "cubeMan.iv", tmp_path)
    run = run_usd(
        plugin,
        f"""
        import threading
        stages = []
        ts = [threading.Thread(target=lambda: stages.append(Usd.Stage.Open({str(asset)!r})))
              for _ in range(4)]
        [t.start() for t in ts]; [t.join() for t in ts]
        result = len({{len(list(s.Traverse())) for s in stages}})
        """,
        tmp_path,
        timeout=120,
    )
    assert run["result"] == 1  # the same layer for all: one prim count
