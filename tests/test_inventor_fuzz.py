"""Mutated Inventor files (bytes flipped, cut, duplicated, deleted, counts overwritten) must
give FaceSets or an InventorError: never another exception, a hang or a huge allocation
(tracemalloc's peak stays within ``tests.fuzzing.memory_bound`` of the input's size).

Seeds are SGI sample models (binary V2.1 and V2.0; CI installs inventor-data, and these tests
fail if it is missing) and the ASCII fixtures in tests/data/inventor/.
"""

from __future__ import annotations

import io
import struct
import warnings
from datetime import timedelta
from pathlib import Path

import pytest

from tests.fuzzing import measure, memory_bound
from usd_artbody.formats.inventor.reader import InventorError, load_inventor
from usd_artbody.model.faceset import FaceSet

pytest.importorskip("hypothesis", reason="hypothesis is a test dependency: pip install -e .[test]")
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

MODELS = Path("/usr/share/inventor/data/models")
DATA = Path(__file__).resolve().parent / "data" / "inventor"

SGI_SEEDS = [
    "robots/cubeMan.iv",
    "robots/kitMan.iv",
    "toys/legoDog.iv",
    "buildings/windmill.iv",
    "machines/simpleMonitor.iv",
    "household/manillaFolder.iv",
    "scenes/curtain.iv",  # V2.0 binary
    "scenes/stagedancers.iv",  # V2.0 binary with a File node
    "bird.iv",  # V1.0 ASCII
    "simple/quadMesh.iv",
]
FIXTURE_SEEDS = [
    "kits.iv",
    "kits.bin.iv",
    "material_binding.iv",
    "normal_binding.bin.iv",
    "shapes.iv",
    "array.iv",
    "syntax.iv",
    "syntax.bin.iv",
    "vrml1.wrl",
    "include/main.iv",
]

SETTINGS = settings(
    max_examples=200,
    deadline=timedelta(seconds=10),
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    derandomize=True,
    database=None,
)


@pytest.fixture(scope="session")
def seeds() -> dict[str, tuple[Path, bytes]]:
    if not all((MODELS / rel).is_file() for rel in SGI_SEEDS):
        pytest.fail(
            f"SGI's sample models are missing from {MODELS}: "
            "install the Debian package inventor-data (CI does)"
        )
    paths = [MODELS / rel for rel in SGI_SEEDS] + [DATA / rel for rel in FIXTURE_SEEDS]
    return {str(p): (p, p.read_bytes()) for p in paths}


_BIG_WORDS = [0, 1, 3, 0xFF, 0x4000, 0x10000, 0x7FFFFFFF, 0x80000000, 0xFFFFFFFF]


@st.composite
def mutations(draw, seeds: dict[str, tuple[Path, bytes]]) -> tuple[Path, bytes]:
    path, original = seeds[draw(st.sampled_from(sorted(seeds)))]
    data = bytearray(original)
    for _ in range(draw(st.integers(1, 4))):
        if not data:
            break
        i = draw(st.integers(0, len(data) - 1))
        j = min(len(data), i + draw(st.integers(1, 64)))
        op = draw(st.sampled_from(["flip", "cut", "duplicate", "delete", "word", "digit"]))
        if op == "flip":
            data[i] ^= draw(st.integers(1, 255))
        elif op == "cut":
            del data[i:]
        elif op == "duplicate":
            data[i:i] = data[i:j]
        elif op == "delete":
            del data[i:j]
        elif op == "word":  # aligned, so that binary counts and lengths get hit
            i -= i % 4
            data[i : i + 4] = struct.pack(">I", draw(st.sampled_from(_BIG_WORDS)))
        else:  # ASCII numbers: a digit becomes something else
            data[i : i + 1] = draw(st.sampled_from([b"9", b"99999", b"-", b"-1", b"]", b"}", b"~"]))
    return path, bytes(data)


def _read(path: Path, data: bytes) -> list[FaceSet] | InventorError:
    stream = io.BytesIO(data)
    stream.name = str(path)  # File nodes resolve next to the original file
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            return load_inventor(stream)
        except InventorError as error:
            return error


def test_seeds_read_cleanly(seeds):
    for path, data in seeds.values():
        result = _read(path, data)
        assert isinstance(result, list) and result, f"{path}: {result}"


@pytest.mark.slow
def test_mutated_files_give_facesets_or_inventor_error(seeds):
    @SETTINGS
    @given(mutations(seeds))
    def check(case: tuple[Path, bytes]) -> None:
        path, data = case
        m = measure(_read, path, data)
        if m.error is not None:
            raise m.error
        assert m.peak <= memory_bound(len(data)), f"{m.peak} bytes for {len(data)} bytes"
        result = m.result
        if isinstance(result, InventorError):
            assert result.path and result.location, result
        else:
            assert all(isinstance(fs, FaceSet) for fs in result)

    check()
