"""The FaceSet container the Inventor reader (and the other readers) produce."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from usd_artbody.model.faceset import FaceSet


def square_and_triangle() -> FaceSet:
    points = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [5, 5, 5], [9, 9, 9]]
    return FaceSet("mixed", points, [4, 3], [0, 1, 2, 3, 0, 2, 4])


def test_coerces_dtypes_and_shapes():
    fs = square_and_triangle()
    assert fs.points.dtype == np.float64 and fs.points.shape == (6, 3)
    assert fs.face_vertex_counts.dtype == np.int32
    assert fs.face_vertex_indices.dtype == np.int32
    assert fs.face_count == 2
    assert fs.orientation == "rightHanded" and fs.primitive is None


def test_triangle_count_and_fan_triangulation():
    fs = square_and_triangle()
    assert fs.triangle_count() == 3
    np.testing.assert_array_equal(fs.triangulated(), [[0, 1, 2], [0, 2, 3], [0, 2, 4]])
    tris = FaceSet("t", np.eye(3), [3], [2, 1, 0])
    np.testing.assert_array_equal(tris.triangulated(), [[2, 1, 0]])
    empty = FaceSet("e", np.zeros((0, 3)), [], [])
    assert empty.triangulated().shape == (0, 3) and empty.triangle_count() == 0


def test_bounds_cover_used_points_only():
    lo, hi = square_and_triangle().bounds()
    np.testing.assert_array_equal(lo, [0, 0, 0])
    np.testing.assert_array_equal(hi, [5, 5, 5])  # point 5 is unused
    with pytest.raises(ValueError, match="no faces"):
        FaceSet("e", np.zeros((0, 3)), [], []).bounds()


def test_color_becomes_a_float_tuple():
    fs = FaceSet("c", np.eye(3), [3], [0, 1, 2], color=np.array([1, 0.5, 0]))
    assert fs.color == (1.0, 0.5, 0.0)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"face_vertex_counts": [4]}, "add up to 4, but there are 3 indices"),
        ({"face_vertex_counts": [2, 1]}, "fewer than 3 vertices"),
        ({"face_vertex_indices": [0, 1, 3]}, "out of range"),
        ({"orientation": "sideways"}, "orientation"),
        ({"normals": np.zeros((2, 3)), "normals_interpolation": "vertex"}, "2 normals"),
        ({"normals_interpolation": "vertex"}, "without normals"),
        ({"normals": np.zeros((1, 3)), "normals_interpolation": "bogus"}, "interpolation"),
        ({"colors": np.zeros((2, 3)), "colors_interpolation": "uniform"}, "2 colors"),
    ],
)
def test_validation(kwargs, message):
    fields = {
        "name": "bad",
        "points": np.eye(3),
        "face_vertex_counts": [3],
        "face_vertex_indices": [0, 1, 2],
        **kwargs,
    }
    with pytest.raises(ValueError, match=message):
        FaceSet(**fields)


@pytest.mark.parametrize(
    ("interpolation", "count"), [("vertex", 6), ("faceVarying", 7), ("uniform", 2), ("constant", 1)]
)
def test_primvar_sizes(interpolation, count):
    fs = FaceSet(
        "ok",
        square_and_triangle().points,
        [4, 3],
        [0, 1, 2, 3, 0, 2, 4],
        normals=np.zeros((count, 3)),
        normals_interpolation=interpolation,
    )
    assert fs.normals.shape == (count, 3)


def test_repr_is_short():
    text = repr(square_and_triangle())
    assert text == ("FaceSet(name='mixed', points=6, faces=2, triangles=3, node_path='')")


_MODELS = Path("/usr/share/inventor/data/models")


@pytest.mark.skipif(not _MODELS.is_dir(), reason="needs Debian's inventor-data")
def test_plain_face_set_fast_path_equals_the_general_code(monkeypatch) -> None:
    """The reader's fast path for plain IndexedFaceSets gives the FaceSets the general code
    gives (every field, exactly), over SGI's sample models, ASCII and binary; and it is taken
    (robotcop's 90 shapes)."""
    import warnings

    from usd_artbody.formats.inventor import reader

    files = sorted([*_MODELS.glob("*.iv"), *(_MODELS / "robots").glob("*.iv")])
    taken = []
    fast = reader._Traversal._plain_face_set

    def counting(self, *args, **kwargs):
        done = fast(self, *args, **kwargs)
        taken.append(done)
        return done

    def load_all() -> list:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return [reader.load_inventor(f) for f in files]

    monkeypatch.setattr(reader._Traversal, "_plain_face_set", counting)
    with_fast = load_all()
    assert sum(taken) >= 90
    monkeypatch.setattr(reader._Traversal, "_plain_face_set", lambda self, *a, **k: False)
    general = load_all()
    for f, ours, theirs in zip(files, with_fast, general, strict=True):
        assert len(ours) == len(theirs), f
        for a, b in zip(ours, theirs, strict=True):
            assert a.name == b.name and a.node_path == b.node_path, f
            assert a.color == b.color and a.orientation == b.orientation, f
            for attr in ("points", "face_vertex_counts", "face_vertex_indices", "normals"):
                x, y = getattr(a, attr), getattr(b, attr)
                assert (x is None) == (y is None), (f, attr)
                if x is not None:
                    np.testing.assert_array_equal(x, y, err_msg=f"{f}: {attr}")
            assert a.normals_interpolation == b.normals_interpolation, f
            assert a.colors_interpolation == b.colors_interpolation, f
