"""The Inventor reader against SGI's own sample models and tools (Debian inventor-data and
inventor-clients): every model read from its binary file and from ivcat's ASCII rendition must
give the same FaceSets, and ivdowngrade's V2.0 / V1.0 renditions the same geometry.

CI installs both packages; if they are missing these tests fail (never skip) and say so.
"""

from __future__ import annotations

import shutil
import subprocess
import warnings
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from usd_artbody.formats.inventor.reader import (
    InventorError,
    InventorWarning,
    load_inventor,
    read_inventor_scene,
)
from usd_artbody.model.faceset import FaceSet

MODELS = Path("/usr/share/inventor/data/models")


def _inventor_files() -> list[str]:
    if not MODELS.is_dir():
        return ["(inventor-data is not installed)"]
    return sorted(
        str(p.relative_to(MODELS))
        for p in MODELS.rglob("*")
        if p.is_file() and p.read_bytes()[:10] in (b"#Inventor ", b"#VRML V1.0")
    )


MODEL_FILES = _inventor_files()

# Files that cannot be read, with the reason; each must raise InventorError.
FAILING = {
    "scenes/chesschairs.iv": (
        "its File node names /usr/share/data/models/chess/chessboard.iv, an absolute path that "
        "does not exist on Debian (ivcat and Coin fail on it too)"
    ),
}

# ivdowngrade renditions that do not keep the geometry, with the reason.
DOWNGRADE_BROKEN = {
    # ivdowngrade moves a VertexProperty into a Separator, so a later USE of the shape
    # outside it has no coordinates: an error in the downgraded file
    ("2.0", "simple/quadMesh.iv"): "error",
    ("2.0", "simple/triangleStripSet.iv"): "error",
    ("2.0", "simple/indexedTriangleMesh.iv"): "error",
    ("1.0", "simple/quadMesh.iv"): "error",
    ("1.0", "simple/triangleStripSet.iv"): "error",
    # ivdowngrade -v 1.0 drops the Rotor (a V2.0 node), which turns the sails
    ("1.0", "buildings/windmill.iv"): "differs",
}


@pytest.fixture(scope="session")
def models() -> Path:
    if not MODELS.is_dir() or len(MODEL_FILES) < 90:
        pytest.fail(
            f"SGI's sample models are missing from {MODELS}: "
            "install the Debian package inventor-data (CI does)"
        )
    return MODELS


def _tool(name: str) -> str:
    exe = shutil.which(name)
    if exe is None:
        pytest.fail(f"{name} is not on PATH: install the Debian package inventor-clients (CI does)")
    return exe


def _render_all(command: list[str], out_dir: Path, models: Path, stdout: bool) -> dict[str, str]:
    """Run an SGI tool on every model into a mirrored tree; returns failures (rel -> stderr)."""

    def run(rel: str) -> tuple[str, int, str]:
        target = out_dir / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        if stdout:
            with open(target, "wb") as f:
                r = subprocess.run([*command, str(models / rel)], stdout=f, stderr=subprocess.PIPE)
        else:
            r = subprocess.run(
                [*command, str(models / rel), str(target)], capture_output=True, check=False
            )
        return rel, r.returncode, r.stderr.decode(errors="replace")

    with ThreadPoolExecutor(max_workers=4) as pool:
        results = list(pool.map(run, MODEL_FILES))
    return {rel: err for rel, code, err in results if code != 0}


@pytest.fixture(scope="session")
def ivcat_tree(models: Path, tmp_path_factory) -> tuple[Path, dict[str, str]]:
    """ivcat's ASCII rendition of every model, mirrored so that File nodes still resolve."""
    out = tmp_path_factory.mktemp("ivcat")
    failures = _render_all([_tool("ivcat")], out, models, stdout=True)
    return out, failures


@pytest.fixture(scope="session")
def downgraded(models: Path, tmp_path_factory) -> dict[str, Path]:
    tool = _tool("ivdowngrade")
    trees = {}
    for version in ("2.0", "1.0"):
        out = tmp_path_factory.mktemp(f"ivdowngrade{version}")
        _render_all([tool, "-v", version], out, models, stdout=False)
        trees[version] = out
    return trees


def _load(path: Path) -> list[FaceSet]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InventorWarning)
        return load_inventor(path)


def _assert_same_facesets(ours: list[FaceSet], theirs: list[FaceSet]) -> None:
    assert [fs.name for fs in ours] == [fs.name for fs in theirs]
    for a, b in zip(ours, theirs, strict=True):
        where = f"{a.name} ({a.node_path})"
        assert a.node_path == b.node_path, where
        assert a.group_path == b.group_path, where
        np.testing.assert_array_equal(a.face_vertex_counts, b.face_vertex_counts, err_msg=where)
        np.testing.assert_array_equal(a.face_vertex_indices, b.face_vertex_indices, err_msg=where)
        # ivcat prints 6 significant digits: float32 precision of the values it wrote
        scale = max(float(np.abs(a.points).max()), 1e-6)
        np.testing.assert_allclose(a.points, b.points, rtol=0, atol=2e-5 * scale, err_msg=where)
        assert a.orientation == b.orientation, where
        assert (a.color is None) == (b.color is None), where
        if a.color is not None:
            np.testing.assert_allclose(a.color, b.color, atol=1e-5, err_msg=where)
        assert a.colors_interpolation == b.colors_interpolation, where
        assert a.normals_interpolation == b.normals_interpolation, where
        if a.normals is not None:
            np.testing.assert_allclose(a.normals, b.normals, atol=1e-4, err_msg=where)
        assert (a.primitive is None) == (b.primitive is None), where


def _bounds(facesets: list[FaceSet]) -> tuple[np.ndarray, np.ndarray]:
    lows, highs = zip(*(fs.bounds() for fs in facesets), strict=True)
    return np.min(lows, axis=0), np.max(highs, axis=0)


def test_every_file_is_walked(models):
    others = {str(p.relative_to(models)) for p in models.rglob("*") if p.is_file()}
    others -= set(MODEL_FILES)
    assert {Path(rel).name for rel in others} == {"README"}


@pytest.mark.parametrize("rel", MODEL_FILES)
def test_model_reads_like_its_ivcat_rendition(rel, models, ivcat_tree):
    out, ivcat_failures = ivcat_tree
    if rel in FAILING:
        assert rel in ivcat_failures, f"ivcat now reads {rel}; drop it from FAILING"
        with pytest.raises(InventorError, match="File names '/usr/share/data/models/chess"):
            _load(models / rel)
        with pytest.raises(InventorError, match="no such file"):
            load_inventor(models / rel, allow_outside=True)
        return
    assert rel not in ivcat_failures, ivcat_failures.get(rel)
    ours = _load(models / rel)
    theirs = _load(out / rel)
    _assert_same_facesets(ours, theirs)
    for fs in ours:
        assert fs.source_file == str(models / rel) or "File[" in fs.node_path


@pytest.mark.slow
@pytest.mark.parametrize("version", ["2.0", "1.0"])
def test_downgraded_models_keep_their_geometry(version, models, downgraded):
    """ivdowngrade's V2.0 / V1.0 ASCII: node kits, VertexProperty... rewritten the old way."""
    problems = []
    for rel in MODEL_FILES:
        if rel in FAILING or not rel.endswith(".iv"):
            continue
        expected = DOWNGRADE_BROKEN.get((version, rel))
        path = downgraded[version] / rel
        assert read_inventor_scene(path).version == version
        if expected == "error":
            with pytest.raises(InventorError, match="coordinates"):
                _load(path)
            continue
        ours, theirs = _load(models / rel), _load(path)
        same = len(ours) == len(theirs) and [fs.triangle_count() for fs in ours] == [
            fs.triangle_count() for fs in theirs
        ]
        if same and ours:
            lo, hi = _bounds(ours)
            lo2, hi2 = _bounds(theirs)
            scale = max(np.abs(lo).max(), np.abs(hi).max(), 1e-6)
            tolerance = 1e-4 * scale
            same = np.allclose(lo, lo2, atol=tolerance) and np.allclose(hi, hi2, atol=tolerance)
        if same == (expected == "differs"):
            problems.append(rel)
    assert problems == []


@pytest.mark.parametrize(
    ("rel", "facesets", "triangles"),
    [
        ("robots/robotcop.iv", 90, 11222),
        ("robots/roboHand.iv", 17, 1056),
        ("toys/legoDog.iv", 86, 1032),
        ("robots/cubeMan.iv", 19, 228),
    ],
)
def test_triangle_counts(rel, facesets, triangles, models):
    result = _load(models / rel)
    assert len(result) == facesets
    assert sum(fs.triangle_count() for fs in result) == triangles


def test_cubes_are_cubes(models):
    for rel, count in (("toys/legoDog.iv", 86), ("robots/cubeMan.iv", 19)):
        result = _load(models / rel)
        assert [fs.primitive["type"] for fs in result] == ["Cube"] * count
        assert {fs.triangle_count() for fs in result} == {12}


@pytest.mark.parametrize(
    ("rel", "low", "high", "decimals"),
    [
        ("robots/cubeMan.iv", (-0.250, -0.972, -0.094), (0.250, 0.780, 0.277), 3),
        ("robots/robotcop.iv", (-305.5, -644.8, -481.8), (263.0, 222.6, 818.2), 1),
    ],
)
def test_world_bounds(rel, low, high, decimals, models):
    lo, hi = _bounds(_load(models / rel))
    np.testing.assert_array_equal(np.round(lo, decimals), low)
    np.testing.assert_array_equal(np.round(hi, decimals), high)


def test_cube_man_is_named_by_its_labels(models):
    result = _load(models / "robots/cubeMan.iv")
    assert result[0].name == "hips data"
    shin = next(fs for fs in result if fs.name == "lt shin data")
    assert shin.group_path == (
        "all motion",
        "hips motion",
        "lt thigh motion",
        "lt shin motion",
        "lt shin data",
    )
    assert len({fs.name for fs in result}) == len(result)


def test_kit_man_is_named_by_its_kits(models):
    result = _load(models / "robots/kitMan.iv")
    names = [fs.name for fs in result]
    assert "LEFT_FOOT" in names and "RIGHT_SHIN" in names
    foot = result[names.index("LEFT_FOOT")]
    assert foot.group_path[:4] == ("ROBOT", "LEFT_THIGH", "LEFT_SHIN", "LEFT_FOOT")
    assert foot.primitive["type"] == "Sphere"


def test_unsupported_nodes_are_reported(models):
    with pytest.warns(InventorWarning, match=r"skipped 32 NurbsSurface node\(s\)"):
        assert load_inventor(models / "household/teapot.iv") == []
