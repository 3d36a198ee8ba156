"""The one opener and the one folder policy: FIFOs are refused (never read, so nothing
hangs), and assets named by an input stay inside its folder, symbolic links included."""

from __future__ import annotations

import base64
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from usd_artbody.errors import InputError
from usd_artbody.formats import tessellate
from usd_artbody.formats.gltf.reader import GltfError, load_gltf_meshes
from usd_artbody.formats.names import body_name, identifier, prim_names, unique_names
from usd_artbody.formats.opener import read_input

ROOT = Path(__file__).resolve().parents[1]

# One triangle as a glTF buffer: 3 float32 points.
TRIANGLE = b"".join(
    int(v).to_bytes(4, "little") for v in (0, 0, 0, 0x3F800000, 0, 0, 0, 0x3F800000, 0)
)


def _gltf(uri: str) -> dict:
    return {
        "asset": {"version": "2.0"},
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
             "min": [0, 0, 0], "max": [1, 1, 0]}
        ],
        "bufferViews": [{"buffer": 0, "byteLength": 36}],
        "buffers": [{"byteLength": 36, "uri": uri}],
    }  # fmt: skip


def _run_isolated(code: str) -> subprocess.CompletedProcess:
    """Run *code* in a fresh interpreter with a timeout: a reader that blocks on a FIFO fails
    the test instead of hanging the suite."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True,
        text=True,
        timeout=60,
        env=env,
        check=False,
    )


def test_fifo_geometry_is_refused(tmp_path: Path):
    fifo = tmp_path / "pipe.obj"
    os.mkfifo(fifo)
    r = _run_isolated(f"""
        from usd_artbody.errors import InputError
        from usd_artbody.formats.table import load_geometry
        try:
            load_geometry({str(fifo)!r})
        except InputError as e:
            print(e)
        """)
    assert r.stdout.strip() == f"{fifo}: cannot open: a FIFO, not a regular file", r.stderr


def test_fifo_gltf_buffer_is_refused(tmp_path: Path):
    os.mkfifo(tmp_path / "data.bin")
    (tmp_path / "m.gltf").write_text(json.dumps(_gltf("data.bin")))
    r = _run_isolated(f"""
        from usd_artbody.formats.gltf.reader import GltfError, load_gltf_meshes
        try:
            load_gltf_meshes({str(tmp_path / "m.gltf")!r})
        except GltfError as e:
            print(e)
        """)
    expected = f"{tmp_path / 'm.gltf'}: buffer[0]: URI 'data.bin': cannot open: a FIFO"
    assert r.stdout.startswith(expected), r.stdout + r.stderr


@pytest.mark.parametrize("allow_outside", [False, True])
def test_fifo_usd_sublayer_is_refused(tmp_path: Path, allow_outside: bool):
    os.mkfifo(tmp_path / "pipe.usda")
    (tmp_path / "root.usda").write_text("#usda 1.0\n(\n    subLayers = [@./pipe.usda@]\n)\n")
    r = _run_isolated(f"""
        from usd_artbody.errors import InputError
        from usd_artbody.formats.table import load_geometry
        try:
            load_geometry({str(tmp_path / "root.usda")!r}, allow_outside={allow_outside})
        except InputError as e:
            print(e)
        """)
    assert r.stdout.startswith(f"{tmp_path / 'root.usda'}: sublayer @./pipe.usda@: "), r.stderr
    assert "cannot open: a FIFO, not a regular file" in r.stdout


def test_directory_and_device_are_refused(tmp_path: Path):
    with pytest.raises(InputError, match="cannot open: a directory, not a regular file"):
        read_input(tmp_path)
    with pytest.raises(InputError, match="cannot open: a character device, not a regular"):
        read_input("/dev/zero")


def test_gltf_buffer_leading_outside_is_refused(tmp_path: Path):
    (tmp_path / "outside.bin").write_bytes(TRIANGLE)
    (tmp_path / "model").mkdir()
    gltf = tmp_path / "model" / "m.gltf"
    gltf.write_text(json.dumps(_gltf("../outside.bin")))
    with pytest.raises(GltfError) as info:
        load_gltf_meshes(gltf)
    assert info.value.node == "buffer[0]"
    assert f"URI '../outside.bin' leads outside {tmp_path / 'model'}" in info.value.message
    (fs,) = load_gltf_meshes(gltf, allow_outside=True)
    assert fs.points.tolist() == [[0, 0, 0], [1, 0, 0], [0, 1, 0]]


def test_gltf_buffer_symlink_leading_outside_is_outside(tmp_path: Path):
    (tmp_path / "secret.bin").write_bytes(TRIANGLE)
    (tmp_path / "model").mkdir()
    (tmp_path / "model" / "data.bin").symlink_to(tmp_path / "secret.bin")
    gltf = tmp_path / "model" / "m.gltf"
    gltf.write_text(json.dumps(_gltf("data.bin")))
    with pytest.raises(GltfError, match=r"leads outside .* \(to .*secret\.bin\)"):
        load_gltf_meshes(gltf)
    inline = "data:application/octet-stream;base64," + base64.b64encode(TRIANGLE).decode()
    gltf.write_text(json.dumps(_gltf(inline)))
    assert len(load_gltf_meshes(gltf)) == 1  # an embedded buffer names no file


def test_tessellator_counts():
    """Face and point counts by hand: a sphere of s slices and b bands has 2 fans of s
    triangles and (b - 2) s quads on 2 + (b - 1) s points; a cylinder of n sides n quads and
    2 n cap triangles on 2 n + 2 points; a cone n + n triangles on n + 2 points."""
    inv, usd = tessellate.INVENTOR, tessellate.USD
    for res, sphere_faces, sphere_points in ((inv, 120, 102), (usd, 288, 266)):
        points, counts, _ = tessellate.sphere(1.0, res)
        assert (len(counts), len(points)) == (sphere_faces, sphere_points)
    points, counts, _ = tessellate.sphere(1.0, inv)
    assert int((counts - 2).sum()) == 200  # ivfix's 200 triangles
    for res, n in ((inv, 16), (usd, 24)):
        points, counts, _ = tessellate.cylinder(1.0, 2.0, res)
        assert (len(counts), len(points), int((counts - 2).sum())) == (3 * n, 2 * n + 2, 4 * n)
    points, counts, _ = tessellate.cone(1.0, 2.0, usd)
    assert (len(counts), len(points)) == (48, 26)
    points, counts, indices = tessellate.box(2.0, 4.0, 6.0)
    assert (len(counts), len(points), len(indices)) == (6, 8, 24)
    assert points.max(axis=0).tolist() == [1.0, 2.0, 3.0]
    z_points, _, _ = tessellate.cylinder(1.0, 2.0, usd, axis="Z")
    assert z_points[:, 2].min() == -1.0 and z_points[:, 2].max() == 1.0


def test_names_keep_the_sources_case():
    assert identifier("RiggedFigure") == "RiggedFigure"
    assert identifier("Arm (upper)") == "Arm_upper" and identifier("2nd") == "_2nd"
    assert body_name("/x/RiggedFigure.glb") == "RiggedFigure"
    assert unique_names(["Hip", "Hip", "Hip_1"]) == ["Hip", "Hip_2", "Hip_1"]
    assert prim_names(["Body", "", "left arm"], taken=["Body"]) == ["Body_1", "mesh", "left_arm"]
