"""Copying a body out of a body stage (``new --from X.usda``, ``bind --skeleton X.usda``) keeps
its specs as they were: ``uniform`` attributes stay uniform, ``prepend apiSchemas`` stays a
prepended list op, whether the body is in one layer or composed from several."""

from __future__ import annotations

from pathlib import Path

import pytest
from pxr import Sdf, Usd

from tests.helpers import run_cli, write_mannequin
from usd_artbody.model.body import Body


def _specs(layer: Sdf.Layer, root: Sdf.Path) -> dict[str, object]:
    """What matters of every spec at and below *root*: per prim its apiSchemas list op and
    type, per attribute its type, variability and default."""
    out: dict[str, object] = {}

    def visit(spec: Sdf.PrimSpec) -> None:
        op = spec.GetInfo("apiSchemas") if spec.HasInfo("apiSchemas") else None
        out[str(spec.path)] = (
            spec.typeName,
            spec.specifier,
            None if op is None else (op.isExplicit, tuple(op.prependedItems)),
            tuple(op.explicitItems) if op is not None else (),
        )
        for a in spec.attributes:
            out[str(a.path)] = (str(a.typeName), a.variability, a.default)
        for child in spec.nameChildren:
            visit(child)

    visit(layer.GetPrimAtPath(root))
    return out


def _bound_body(tmp_path: Path) -> Path:
    """A body stage with uniform attributes on joints and on bound pieces (connectionCase)."""
    src = tmp_path / "src.usda"
    r = run_cli("bind", write_mannequin(tmp_path), "--skeleton", "human20", "-o", src)
    assert r.code == 0, r
    return src


def test_new_from_a_body_stage_copies_its_specs_faithfully(tmp_path: Path) -> None:
    src = _bound_body(tmp_path)
    out = tmp_path / "copy.usda"
    r = run_cli("new", out, "--from", src)
    assert r.code == 0, r
    a, b = Sdf.Layer.FindOrOpen(str(src)), Sdf.Layer.FindOrOpen(str(out))
    want, got = _specs(a, Sdf.Path("/Human")), _specs(b, Sdf.Path("/Human"))
    assert got == want
    body = want["/Human"]
    assert body[2] == (False, ("ArtBodyRootAPI",))  # prepended, not explicit
    assert want["/Human/pelvis.artbody:jointType"][1] == Sdf.VariabilityUniform
    assert any(k.endswith(".artbody:sourceFaceIndices") for k in want)  # pieces copied too
    assert "prepend apiSchemas" in out.read_text()
    assert "uniform token artbody:jointType" in out.read_text()


def test_bind_skeleton_from_a_body_stage_keeps_uniform_and_list_ops(tmp_path: Path) -> None:
    src = tmp_path / "skeleton.usda"
    assert run_cli("new", src, "--template", "human20").code == 0
    geo = write_mannequin(tmp_path)
    out = tmp_path / "bound.usda"
    r = run_cli("bind", geo, "--skeleton", src, "-o", out)
    assert r.code == 0, r
    layer = Sdf.Layer.FindOrOpen(str(out))
    for joint in ("pelvis", "pelvis/spine", "pelvis/l_hip/l_knee"):
        spec = layer.GetPrimAtPath(f"/Human/{joint}")
        assert spec.GetInfo("apiSchemas").prependedItems == ["ArtJointAPI"], joint
        assert spec.attributes["artbody:jointType"].variability == Sdf.VariabilityUniform
    assert layer.GetPrimAtPath("/Human").GetInfo("apiSchemas").prependedItems == ["ArtBodyRootAPI"]


def test_a_body_composed_from_layers_is_copied_with_its_variability(tmp_path: Path) -> None:
    """The body in a sublayer, an opinion over it in the root layer: flattened, then the
    variability and the prepended apiSchemas put back from the composed stage."""
    base = tmp_path / "base.usda"
    assert run_cli("new", base, "--template", "human20").code == 0
    top = Sdf.Layer.CreateNew(str(tmp_path / "top.usda"))
    top.subLayerPaths.append("./base.usda")
    top.defaultPrim = "Human"
    over = Sdf.CreatePrimInLayer(top, "/Human/pelvis")
    over.specifier = Sdf.SpecifierOver
    Sdf.AttributeSpec(over, "artbody:linkLength", Sdf.ValueTypeNames.Float).default = 0.2
    top.Save()
    out = tmp_path / "copy.usda"
    r = run_cli("new", out, "--from", tmp_path / "top.usda")
    assert r.code == 0, r
    want = _specs(Sdf.Layer.FindOrOpen(str(base)), Sdf.Path("/Human"))
    got = _specs(Sdf.Layer.FindOrOpen(str(out)), Sdf.Path("/Human"))
    assert got.keys() == want.keys()
    for key, value in want.items():
        if key == "/Human/pelvis.artbody:linkLength":
            assert got[key][:2] == value[:2] and abs(got[key][2] - 0.2) < 1e-7
        else:
            assert got[key] == value, key
    assert Body.find(Usd.Stage.Open(str(out))).joint("pelvis").link_length == pytest.approx(0.2)
