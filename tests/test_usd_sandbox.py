"""USD inputs stay in their folder: sublayers, references, payloads and clips that lead outside
the input file's folder are refused (naming the layer, the prim and the arc) before anything
outside is opened, unless the user allows it (``allow_outside=True``, ``--allow-outside``).

Fixtures: ``tests/data/usd_sandbox/input/*.usda`` (each with one arc leading up to
``../outside.usda``, and ``inside.usda`` whose arcs all stay inside); absolute paths, symbolic
links and packages are built in ``tmp_path``.
"""

from __future__ import annotations

import os
import re
import shutil
import warnings
from pathlib import Path

import pytest
from pxr import Sdf, Usd

from tests.helpers import DATA, run_cli
from usd_artbody.errors import InputError
from usd_artbody.formats.skeleton_sources import skeleton_spec_of
from usd_artbody.formats.table import load_geometry
from usd_artbody.formats.usd.assets import (
    OutsideAssetError,
    UsdLayerError,
    open_input_stage,
    open_stage,
)
from usd_artbody.formats.usd.meshes import load_usd_meshes

SANDBOX = DATA / "usd_sandbox"
INPUT = SANDBOX / "input"

MESH = """
def Mesh "{name}"
{{
    int[] faceVertexCounts = [3]
    int[] faceVertexIndices = [0, 1, 2]
    point3f[] points = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]
}}
"""


def _meshes(path: Path, **kw) -> list[str]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return [f.node_path for f in load_usd_meshes(path, **kw)]


# (fixture, layer the error names, prim it names, arc it names)
REFUSED = [
    ("reference_up.usda", "reference_up.usda", "</Geo>", "reference @../outside.usda@"),
    ("sublayer_up.usda", "sublayer_up.usda", None, "sublayer @../outside.usda@"),
    ("payload_up.usda", "payload_up.usda", "</Geo/Heavy>", "payload @../outside.usda@"),
    ("variant_up.usda", "variant_up.usda", "</Geo{look=secret}>", "reference @../outside.usda@"),
    ("nested_up.usda", "parts/nested.usda", "</Nested>", "reference @../../outside.usda@"),
    ("clip_up.usda", "clip_up.usda", "</Geo>", "clip 'default' asset @../outside.usda@"),
    ("expression.usda", "expression.usda", "</Geo>", "is a variable expression"),
]


@pytest.mark.parametrize(("name", "layer", "prim", "arc"), REFUSED)
def test_arcs_leading_outside_are_refused(name: str, layer: str, prim: str | None, arc: str):
    with pytest.raises(OutsideAssetError) as info:
        _meshes(INPUT / name)
    error = info.value
    assert isinstance(error, InputError)
    assert error.path == str(INPUT / layer)
    assert error.node == prim
    message = str(error)
    assert arc in message and "\n" not in message
    assert "--allow-outside" in message
    if "expression" not in name:
        assert f"leads outside {INPUT}" in message and str(SANDBOX / "outside.usda") in message
    if name == "nested_up.usda":  # the error also names the input that brought the layer in
        assert f"in a layer of {INPUT / name}" in message


@pytest.mark.parametrize(
    "name", [r[0] for r in REFUSED if r[0] not in ("clip_up.usda", "variant_up.usda")]
)
def test_allow_outside_follows_them(name: str):
    assert any(p.endswith("SecretMesh") for p in _meshes(INPUT / name, allow_outside=True))


def test_arcs_inside_the_folder_are_followed():
    """Sublayer, reference, payload (loaded), internal reference: all inside, all read."""
    assert _meshes(INPUT / "inside.usda") == [
        "/SublayerMesh",
        "/Geo/Referenced/PartMesh",
        "/Geo/Loaded/PayloadMesh",
        "/Geo/Internal/PartMesh",
    ]
    stage = open_input_stage(INPUT / "inside.usda", load=Usd.Stage.LoadNone)
    assert not stage.GetPrimAtPath("/Geo/Loaded").IsLoaded()


def test_nothing_outside_is_opened(tmp_path: Path):
    """The outside file is not USD at all: had it been opened, USD would fail to parse it.
    The refusal comes first, and the outside layer is not in the layer registry."""
    (tmp_path / "in").mkdir()
    junk = tmp_path / "junk.usda"
    junk.write_text("#usda 1.0\n( this is not usd\n")
    main = tmp_path / "in" / "main.usda"
    main.write_text('#usda 1.0\ndef Xform "A" (references = @../junk.usda@</X>) {}\n')
    with pytest.raises(OutsideAssetError, match=r"reference @\.\./junk\.usda@ leads outside"):
        open_input_stage(main)
    assert Sdf.Layer.Find(str(junk)) is None


def test_absolute_paths_and_links_leading_outside(tmp_path: Path):
    inside, outside = tmp_path / "in", tmp_path / "elsewhere"
    inside.mkdir()
    outside.mkdir()
    secret = outside / "secret.usda"
    secret.write_text("#usda 1.0\n" + MESH.format(name="Secret"))
    absolute = inside / "absolute.usda"
    absolute.write_text(f"#usda 1.0\n(\n    subLayers = [@{secret}@]\n)\n")
    with pytest.raises(OutsideAssetError, match=f"sublayer @{re.escape(str(secret))}@"):
        _meshes(absolute)
    assert _meshes(absolute, allow_outside=True) == ["/Secret"]
    # A symbolic link inside the folder to a file outside it is outside (real paths count).
    os.symlink(secret, inside / "link.usda")
    linked = inside / "linked.usda"
    linked.write_text('#usda 1.0\ndef Xform "A" (references = @./link.usda@</Secret>) {}\n')
    with pytest.raises(OutsideAssetError, match=r"reference @\./link\.usda@ leads outside"):
        _meshes(linked)
    # An absolute path that stays inside is fine.
    (inside / "part.usda").write_text("#usda 1.0\n" + MESH.format(name="Part"))
    ok = inside / "ok.usda"
    ok.write_text(f'#usda 1.0\ndef "A" (references = @{inside / "part.usda"}@</Part>) {{}}\n')
    assert _meshes(ok) == ["/A"]
    # A missing file outside is refused as well (nothing there to open, but it points out).
    missing = inside / "missing.usda"
    missing.write_text("#usda 1.0\n(\n    subLayers = [@../nowhere/none.usda@]\n)\n")
    with pytest.raises(OutsideAssetError, match=r"none\.usda"):
        open_input_stage(missing)


def test_packages(tmp_path: Path):
    """Inside a .usdz, package-relative paths cannot leave the package; an absolute path in a
    packaged layer still can, and is refused."""
    inside = tmp_path / "in"
    inside.mkdir()
    src = tmp_path / "src"
    src.mkdir()
    (src / "root.usda").write_text(
        '#usda 1.0\ndef "A" (references = @part.usda@</Part>) {}\n'
        f'def "B" (references = @{tmp_path / "secret.usda"}@</Secret>) {{}}\n'
    )
    (src / "part.usda").write_text("#usda 1.0\n" + MESH.format(name="Part"))
    (tmp_path / "secret.usda").write_text("#usda 1.0\n" + MESH.format(name="Secret"))
    package = inside / "pack.usdz"
    writer = Sdf.ZipFileWriter.CreateNew(str(package))
    writer.AddFile(str(src / "root.usda"), "root.usda")
    writer.AddFile(str(src / "part.usda"), "part.usda")
    writer.Save()
    with pytest.raises(OutsideAssetError) as info:
        _meshes(package)
    assert info.value.path == str(package) and info.value.node == "</B>"
    assert _meshes(package, allow_outside=True) == ["/A", "/B"]
    good = inside / "good.usdz"
    (src / "root.usda").write_text('#usda 1.0\ndef "A" (references = @part.usda@</Part>) {}\n')
    writer = Sdf.ZipFileWriter.CreateNew(str(good))
    writer.AddFile(str(src / "root.usda"), "root.usda")
    writer.AddFile(str(src / "part.usda"), "part.usda")
    writer.Save()
    assert _meshes(good) == ["/A"]
    host = inside / "host.usda"
    host.write_text('#usda 1.0\ndef "H" (references = @./good.usdz@</A>) {}\n')
    assert _meshes(host) == ["/H"]


def test_an_unreadable_layer_inside_names_its_arc(tmp_path: Path):
    (tmp_path / "bad.usda").write_text("#usda 1.0\n( this is not usd\n")
    main = tmp_path / "main.usda"
    main.write_text('#usda 1.0\ndef Xform "A" (payload = @./bad.usda@</X>) {}\n')
    with pytest.raises(UsdLayerError, match=r"</A>: payload @\./bad\.usda@: USD cannot open it"):
        open_input_stage(main)


def test_every_usd_reader_is_sandboxed(tmp_path: Path, human_stage: Path):
    """Geometry, skeleton sources (a body stage, a UsdSkel stage) and stages to edit."""
    with pytest.raises(OutsideAssetError):
        load_geometry(INPUT / "reference_up.usda")
    assert load_geometry(INPUT / "reference_up.usda", allow_outside=True)
    (tmp_path / "in").mkdir()
    shutil.copy(DATA / "usdskel" / "lbs.usda", tmp_path / "lbs.usda")
    for src in (human_stage, tmp_path / "lbs.usda"):
        via = tmp_path / "in" / f"via_{src.stem}.usda"
        via.write_text(f"#usda 1.0\n(\n    subLayers = [@../{src.name}@]\n)\n")
        with pytest.raises(OutsideAssetError, match=f"sublayer @../{src.name}@"):
            skeleton_spec_of(str(via))
        with pytest.raises(OutsideAssetError):
            open_stage(via)
        assert open_stage(via, allow_outside=True).GetPrimAtPath(
            "/Human" if src == human_stage else "/Root"
        )


def _one_line_error(r, *needles: str) -> None:
    assert r.code == 1, r
    assert len(r.err.strip().splitlines()) == 1 and "Traceback" not in r.err, r.err
    for n in needles:
        assert n in r.err, (n, r.err)


def test_cli_refuses_and_allows(tmp_path: Path, human_stage: Path):
    out = tmp_path / "out.usda"
    geo = INPUT / "reference_up.usda"
    # import: USD geometry
    r = run_cli("import", geo, "-o", out)
    _one_line_error(r, str(geo), "</Geo>", "reference @../outside.usda@", "--allow-outside")
    assert not out.exists()
    assert run_cli("import", geo, "-o", out, "--allow-outside").code == 0
    assert "SecretMesh" in out.read_text()
    out.unlink()
    # bind: the geometry, and the --skeleton source
    r = run_cli("bind", geo, "--skeleton", "human20", "-o", out)
    _one_line_error(r, str(geo), "reference @../outside.usda@")
    assert not out.exists()
    (tmp_path / "in").mkdir()
    skel = tmp_path / "in" / "skel.usda"
    skel.write_text(
        '#usda 1.0\n(\n    defaultPrim = "Human"\n    metersPerUnit = 1\n    upAxis = "Y"\n'
        f"    subLayers = [@../{human_stage.name}@]\n)\n"
    )
    r = run_cli("bind", INPUT / "inside.usda", "--skeleton", skel, "-o", out, "--no-calibrate")
    _one_line_error(r, str(skel), f"sublayer @../{human_stage.name}@")
    assert not out.exists()
    r = run_cli("bind", INPUT / "inside.usda", "--skeleton", skel, "-o", out, "--allow-outside")
    assert r.code == 0, r
    # new --from a stage
    r = run_cli("new", tmp_path / "n.usda", "--from", skel)
    _one_line_error(r, str(skel), "sublayer")
    assert not (tmp_path / "n.usda").exists()
    assert run_cli("new", tmp_path / "n.usda", "--from", skel, "--allow-outside").code == 0
    # stages read or edited by the other subcommands
    for args in (
        ("info", skel),
        ("fk", skel),
        ("check", skel),
        ("export-skel", skel, "-o", tmp_path / "s.usda"),
        ("export-skeleton", skel, "-o", tmp_path / "s.json"),
        ("pose", skel, "l_elbow", "-30", "-o", tmp_path / "p.usda"),
    ):
        _one_line_error(run_cli(*args), str(skel), "sublayer", "--allow-outside")
        r = run_cli(*args, "--allow-outside")
        assert r.code == 0, (args, r)
    script = tmp_path / "edits.artbody"
    script.write_text("pose l_elbow -30\n")
    _one_line_error(run_cli("run", skel, script, "-o", tmp_path / "r.usda"), "sublayer")
    assert run_cli("run", skel, script, "-o", tmp_path / "r.usda", "--allow-outside").code == 0
    for args in (("shell", skel), ("undo", skel), ("render", skel, "-o", tmp_path / "p.png")):
        _one_line_error(run_cli(*args), str(skel), "sublayer", "--allow-outside")


@pytest.mark.parametrize("uri", ["http://example.invalid/x.usda", "file:///etc/x.usda"])
def test_uris_are_refused(tmp_path: Path, uri: str):
    main = tmp_path / "main.usda"
    main.write_text(f'#usda 1.0\ndef Xform "A" (references = @{uri}@</X>) {{}}\n')
    with pytest.raises(OutsideAssetError, match=rf"</A>: reference @{re.escape(uri)}@ is a URI"):
        open_input_stage(main)


@pytest.mark.slow
def test_search_paths_resolving_outside_are_refused(tmp_path: Path):
    """``@model.usda@`` is a search path: USD looks next to the layer, then along
    PXR_AR_DEFAULT_SEARCH_PATH. Found outside, it is refused (the resolver reads that variable
    once, so this runs in a fresh process)."""
    import subprocess
    import sys

    (tmp_path / "in").mkdir()
    (tmp_path / "lib").mkdir()
    shutil.copy(SANDBOX / "outside.usda", tmp_path / "lib" / "model.usda")
    main = tmp_path / "in" / "main.usda"
    main.write_text('#usda 1.0\ndef "A" (references = @model.usda@</Secret>) {}\n')
    code = (
        "import sys\n"
        "from usd_artbody.formats.usd.assets import OutsideAssetError, open_input_stage\n"
        "try:\n    open_input_stage(sys.argv[1])\nexcept OutsideAssetError as e:\n    print(e)\n"
    )
    env = {**os.environ, "PXR_AR_DEFAULT_SEARCH_PATH": str(tmp_path / "lib")}
    r = subprocess.run(
        [sys.executable, "-c", code, str(main)], env=env, capture_output=True, text=True
    )
    assert (
        f"</A>: reference @model.usda@ leads outside {(tmp_path / 'in').resolve()}" in r.stdout
    ), r
