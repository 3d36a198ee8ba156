"""The plugin's Python side without the compiled shim: arguments, the plan of commands, the
layer cache, and the registration checks of a build for another usd-core."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from tests.conftest import DATA, REPO
from usd_artbody.errors import InputError
from usd_artbody.fileformat import layer_content
from usd_artbody.fileformat.arguments import parse_args, split_args


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("ARTBODY_CACHE_DIR", str(tmp_path / "c"))
    monkeypatch.setenv("ARTBODY_FILEFORMAT_TEXT_MAX", "0")  # everything through the cache
    return tmp_path / "c" / "layers"


def test_split_args_reads_sdf_format_args_syntax():
    assert split_args("skeleton=human20&bind=1") == {"skeleton": "human20", "bind": "1"}
    assert split_args("") == {}


@pytest.mark.parametrize(
    ("args", "says"),
    [
        ({"bogus": "1"}, "unknown format argument(s) bogus"),
        ({"upAxis": "X"}, "upAxis='X': expected Y or Z"),
        ({"metersPerUnit": "-2"}, "expected a positive number"),
        ({"bind": "maybe", "skeleton": "self"}, "bind='maybe': expected 1 or 0"),
        ({"bind": "1"}, "bind=1 needs skeleton"),
        ({"mode": "rigid"}, "mode needs bind=1"),
    ],
)
def test_bad_arguments_are_one_line_naming_the_file(args, says, tmp_path):
    asset = tmp_path / "a.obj"
    with pytest.raises(InputError) as err:
        parse_args(asset, args)
    assert says in str(err.value) and str(asset) in str(err.value)
    assert "\n" not in str(err.value)


def test_plan_matches_the_cli_paths(tmp_path):
    asset = str(tmp_path / "m.iv")
    steps = layer_content.plan(asset, parse_args(asset, {"skeleton": "self", "bind": "1"}))
    assert [s[0] for s in steps] == ["new-body", "bind"]
    assert steps[0][1]["from_file"] == asset and steps[1][1]["geometry"] == asset
    steps = layer_content.plan(asset, parse_args(asset, {"skeleton": "human20"}))
    assert [s[0] for s in steps] == ["import", "new-body"] and steps[1][1]["template"] == "human20"
    bvh = str(tmp_path / "w.bvh")
    assert [s[0] for s in layer_content.plan(bvh, parse_args(bvh, {}))] == ["new-body"]


def test_cache_hit_and_invalidation_by_mtime_and_arguments(cache, tmp_path):
    asset = tmp_path / "plain.obj"
    asset.write_text((DATA / "meshes" / "plain.obj").read_text())
    first = layer_content.content_for(asset)
    assert first.endswith(".usdc") and os.path.dirname(first) == str(cache)
    assert layer_content.content_for(asset) == first  # the same key: the cached file
    assert layer_content.content_for(asset, {"upAxis": "Z"}) != first
    st = asset.stat()
    os.utime(asset, ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))
    assert layer_content.content_for(asset) != first
    assert sorted(p.parent for p in tmp_path.rglob("*.usdc")) == [cache] * 3  # none beside it


def test_cached_usdc_holds_the_import_commands_stage(cache, tmp_path):
    from pxr import Sdf

    asset = tmp_path / "plain.obj"
    asset.write_text((DATA / "meshes" / "plain.obj").read_text())
    cached = Sdf.Layer.OpenAsAnonymous(layer_content.content_for(asset))
    ref = tmp_path / "ref.usda"
    from usd_artbody.frontends import cli

    assert cli.main(["import", str(asset), "-o", str(ref), "--no-journal"]) == 0
    theirs = Sdf.Layer.OpenAsAnonymous(str(ref))
    assert cached.ExportToString() == theirs.ExportToString()


def test_read_for_plugin_never_raises(tmp_path):
    out = layer_content.read_for_plugin(str(tmp_path / "gone.iv"), "")
    assert out == f"error\n{tmp_path / 'gone.iv'}: no such file"


def _fake_build(folder, **info):
    folder.mkdir()
    (folder / "libartbodyFileFormat.so").write_bytes(b"")
    here = f"{sys.version_info.major}.{sys.version_info.minor}"
    base = {"kind": "usd-core", "usdCore": "25.5", "usdLibrary": "libusd_ms-00000000.so",
            "python": here, "extensions": []}  # fmt: skip
    (folder / "build_info.json").write_text(json.dumps({**base, **info}))
    return folder


def test_a_build_for_another_usd_core_is_refused_in_one_line(tmp_path):
    from usd_artbody.fileformat.check import mismatch

    other = _fake_build(tmp_path / "other")
    why = mismatch(other)
    assert why is not None and "built for usd-core 25.5 (libusd_ms-00000000.so)" in why
    older_py = _fake_build(tmp_path / "py", python="3.9")
    assert mismatch(older_py) == (
        f"built for CPython 3.9, this is CPython {sys.version_info.major}.{sys.version_info.minor}"
    )
    # The start-up registration (the .pth's module) refuses it: one line, nothing registered.
    code = (
        "import os, sys; sys.path.insert(0, sys.argv[1]);"
        "import usd_artbody_fileformat._register as r;"
        "os.environ.pop('PXR_PLUGINPATH_NAME', None); r.register(sys.argv[2]);"
        "print(repr(os.environ.get('PXR_PLUGINPATH_NAME')))"
    )
    env = {k: v for k, v in os.environ.items() if k != "PXR_PLUGINPATH_NAME"}
    run = subprocess.run(
        [sys.executable, "-c", code, str(REPO / "fileformat"), str(other)],
        capture_output=True,
        text=True,
        timeout=60,
        env=env,
        check=False,
    )
    assert run.returncode == 0 and run.stdout.strip() == "None"
    refused = [ln for ln in run.stderr.splitlines() if str(other) in ln or "25.5" in ln]
    assert len(refused) == 1 and refused[0].startswith("usd-artbody-fileformat: not registered")


def test_cmake_registers_exactly_the_format_tables_extensions():
    """The C++ side registers one format class per extension listed in CMakeLists.txt; the
    Python side serves the format table's: the two lists must not drift apart."""
    import re
    from pathlib import Path

    from usd_artbody.fileformat.arguments import EXTENSIONS

    cmake = (Path(__file__).resolve().parents[1] / "fileformat" / "CMakeLists.txt").read_text()
    listed = re.search(r"set\(ARTBODY_EXTENSIONS ([a-z ]+) CACHE", cmake)
    assert listed is not None
    assert tuple(listed.group(1).split()) == EXTENSIONS


def test_elf_symbols_equal_binutils_nm():
    """The ABI check's own ELF reader gives the same dynamic symbols as ``nm -D`` (binutils,
    the independent reference) on usd-core's library."""
    import shutil
    import subprocess
    from pathlib import Path

    from usd_artbody.fileformat.elf_symbols import dynamic_symbols

    nm = shutil.which("nm")
    assert nm is not None, "binutils' nm is needed (apt-get install binutils)"
    import pxr

    libs = sorted((Path(pxr.__file__).parents[1] / "usd_core.libs").glob("libusd_ms*"))
    assert libs, "usd-core's monolithic library was not found"
    undefined, defined = dynamic_symbols(libs[0])

    def nm_names(flag: str) -> set[str]:
        out = subprocess.run([nm, "-D", flag, str(libs[0])], capture_output=True, text=True)
        return {line.split()[-1].split("@")[0] for line in out.stdout.splitlines() if line.strip()}

    assert defined == nm_names("--defined-only") and len(defined) > 10_000
    assert undefined == nm_names("--undefined-only")


@pytest.mark.parametrize(
    ("args", "says"),
    [
        ({"rig": "1"}, "rig and clip read glTF (gltf, glb), not .obj"),
        ({"clip": "Walk"}, "rig and clip read glTF"),
        ({"rig": "maybe"}, "rig='maybe': expected 1 or 0"),
    ],
)
def test_rig_arguments_need_gltf(args, says, tmp_path):
    asset = tmp_path / "a.obj"
    with pytest.raises(InputError) as err:
        parse_args(asset, args)
    assert says in str(err.value) and str(asset) in str(err.value)


def test_rig_takes_no_geometry_arguments(tmp_path):
    asset = tmp_path / "a.glb"
    with pytest.raises(InputError) as err:
        parse_args(asset, {"rig": "1", "upAxis": "Z", "skeleton": "human20"})
    assert "skeleton, upAxis cannot go with it" in str(err.value), err.value


@pytest.mark.parametrize("clip", [None, "animation_0"])
def test_rig_layer_is_the_import_rig_commands_stage(clip, cache, tmp_path):
    """rig=1 (and clip=NAME) give the stage 'artbody import-rig [--clip NAME]' writes."""
    from pxr import Sdf

    from usd_artbody.frontends import cli

    asset = tmp_path / "CesiumMan.glb"
    asset.write_bytes((DATA / "gltf" / "CesiumMan.glb").read_bytes())
    args = {"clip": clip} if clip else {"rig": "1"}
    steps = layer_content.plan(str(asset), parse_args(asset, args))
    assert [s[0] for s in steps] == ["import-rig"] and steps[0][1]["clip"] == clip
    layer = Sdf.Layer.OpenAsAnonymous(layer_content.content_for(asset, args))
    ref = tmp_path / "ref.usda"
    extra = ["--clip", clip] if clip else []
    assert cli.main(["import-rig", str(asset), "-o", str(ref), "--no-journal", *extra]) == 0
    theirs = Sdf.Layer.OpenAsAnonymous(str(ref))
    assert layer.ExportToString() == theirs.ExportToString()
    assert dict(layer.customLayerData)["artbody:clips"]["animation_0"][1] == 48.0
    skel = [p for p in layer.rootPrims[0].nameChildren if p.typeName == "Xform"]
    assert skel, "the rig's joints are on the layer"


def test_unknown_clip_is_one_line_naming_the_file(cache, tmp_path):
    asset = tmp_path / "CesiumMan.glb"
    asset.write_bytes((DATA / "gltf" / "CesiumMan.glb").read_bytes())
    out = layer_content.read_for_plugin(str(asset), "clip=Dance")
    assert out.startswith(f"error\n{asset}") and "Dance" in out and out.count("\n") == 1, out
