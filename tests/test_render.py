"""artbody render draws every implicit shape USD defines (Cube, Sphere, Cylinder, Cone), where
it is: each shape, added to a fixed frame, changes exactly the pixels of its projection."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from pxr import Usd, UsdGeom

from tests.helpers import run_cli

pytest.importorskip("matplotlib", reason="rendering needs matplotlib: pip install -e .[render]")

SIZE = 400


def _frame(path: Path) -> Usd.Stage:
    """Two small cubes at (-1, -1) and (1, 1): a square frame the front view fills."""
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, "Y")
    for name, at in (("lo", (-1.0, -1.0, 0.0)), ("hi", (1.0, 1.0, 0.0))):
        cube = UsdGeom.Cube.Define(stage, f"/World/{name}")
        cube.CreateSizeAttr(0.1)
        cube.AddTranslateOp().Set(at)
    return stage


def _add(stage: Usd.Stage, kind: str, at: tuple[float, float, float]) -> None:
    if kind == "Sphere":
        UsdGeom.Sphere.Define(stage, "/World/shape").CreateRadiusAttr(0.3)
    else:
        cls = UsdGeom.Cylinder if kind == "Cylinder" else UsdGeom.Cone
        shape = cls.Define(stage, "/World/shape")
        shape.CreateRadiusAttr(0.2)
        shape.CreateHeightAttr(0.6)
        shape.CreateAxisAttr("Z")
    UsdGeom.Xformable(stage.GetPrimAtPath("/World/shape")).AddTranslateOp().Set(at)


def _pixels(path: Path) -> np.ndarray:
    from matplotlib.image import imread

    return imread(str(path))[..., :3]


@pytest.mark.parametrize(
    ("kind", "at", "half"),
    [
        ("Sphere", (0.4, 0.3, 0.0), (0.3, 0.3)),
        ("Cylinder", (-0.4, 0.2, 0.0), (0.2, 0.2)),  # axis Z: a disc in the front view
        ("Cone", (0.2, -0.5, 0.0), (0.2, 0.2)),
    ],
)
def test_render_draws_implicit_shapes(tmp_path: Path, kind: str, at, half) -> None:
    pictures = []
    for with_shape in (False, True):
        usd = tmp_path / f"{kind}{int(with_shape)}.usda"
        stage = _frame(usd)
        if with_shape:
            _add(stage, kind, at)
        stage.Save()
        png = tmp_path / f"{kind}{int(with_shape)}.png"
        r = run_cli("render", usd, "-o", png, "--view", "front", "--size", SIZE)
        assert r.code == 0, r
        pictures.append(_pixels(png))
    changed = np.abs(pictures[1] - pictures[0]).max(axis=2) > 0.05
    rows, cols = np.nonzero(changed)
    assert len(rows) > 100, f"{kind} was not drawn"
    # The frame spans x, y in [-1.05, 1.05] plus a 5% pad: world -> pixel.
    span = 2.1 * 1.1
    lo = -1.05 - 0.05 * 2.1

    def col(x: float) -> float:
        return (x - lo) / span * SIZE

    def row(y: float) -> float:
        return (lo + span - y) / span * SIZE

    tol = 3.0
    assert col(at[0] - half[0]) - tol <= cols.min() and cols.max() <= col(at[0] + half[0]) + tol
    assert row(at[1] + half[1]) - tol <= rows.min() and rows.max() <= row(at[1] - half[1]) + tol
    # ... and it fills its projection: the changed pixels reach its edges.
    assert cols.max() - cols.min() >= (col(at[0] + half[0]) - col(at[0] - half[0])) - 2 * tol
    assert rows.max() - rows.min() >= (row(at[1] - half[1]) - row(at[1] + half[1])) - 2 * tol
