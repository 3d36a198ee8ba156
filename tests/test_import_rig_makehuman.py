"""import-rig on a MakeHuman OBJ with its .mhskel and .mhw: the body's joints are the skeleton
file's, each vertex's stored weights are the .mhw's (read here with plain json), the skin is
the OBJ's own faces and points in its decimetres, Y up; Pixar's UsdSkel.BakeSkinning of the
export-skel form at a posed time equals our LBS; bad inputs give one line and exit 1."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from pxr import Gf, Tf, Usd, UsdGeom, UsdSkel

from tests.helpers import run_cli
from usd_artbody.binding.smooth_skin import posed_smooth_skins
from usd_artbody.formats.makehuman import obj_vertices, read_mhskel
from usd_artbody.kinematics.rig import Rig
from usd_artbody.model import schema as S
from usd_artbody.model.body import Body

MH = Path(__file__).resolve().parent / "data" / "makehuman"
OBJ, SKEL, MHW = MH / "makehuman_body.obj", MH / "default.mhskel", MH / "default_weights.mhw"


def _obj(path: Path) -> tuple[np.ndarray, list[list[int]]]:
    """The OBJ's vertices and faces (0-based), read here without the package."""
    v, faces = [], []
    for line in path.read_text().splitlines():
        if line.startswith("v "):
            v.append([float(x) for x in line.split()[1:4]])
        elif line.startswith("f "):
            faces.append([int(t.split("/")[0]) - 1 for t in line.split()[1:]])
    return np.array(v), faces


def _mhw_rows() -> list[dict[str, float]]:
    """The .mhw as one {joint name: weight} per base-mesh vertex, from the JSON."""
    rows: list[dict[str, float]] = [{} for _ in range(len(_obj(OBJ)[0]))]
    for bone, pairs in json.loads(MHW.read_text())["weights"].items():
        for v, w in pairs:
            name = Tf.MakeValidIdentifier(bone)
            rows[v][name] = rows[v].get(name, 0.0) + w
    return rows


@pytest.fixture(scope="module")
def imported(tmp_path_factory) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("mh")
    paths = {}
    for key, extra in {"all": (), "top4": ("--influences", "4")}.items():
        p = out / f"human_{key}.usda"
        r = run_cli("import-rig", OBJ, "--skeleton", SKEL, "--weights", MHW, *extra, "-o", p)
        assert r.code == 0, r.err
        paths[key] = p
    return paths


def _skin(stage: Usd.Stage):
    body = Body.find(stage)
    (prim,) = stage.GetPrimAtPath(body.path.AppendChild(S.SMOOTH_SKIN)).GetChildren()
    k = int(prim.GetAttribute(S.SKIN_INFLUENCES).Get())
    ji = np.asarray(prim.GetAttribute(S.SKIN_JOINT_INDICES).Get()).reshape(-1, k)
    jw = np.asarray(prim.GetAttribute(S.SKIN_JOINT_WEIGHTS).Get(), np.float64).reshape(-1, k)
    return body, UsdGeom.Mesh(prim), ji, jw


def test_joints_units_and_skin_geometry(imported) -> None:
    stage = Usd.Stage.Open(str(imported["all"]))
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.y
    assert UsdGeom.GetStageMetersPerUnit(stage) == pytest.approx(0.1)  # decimetres
    verts, faces = _obj(OBJ)
    spec = read_mhskel(SKEL, obj_vertices(OBJ))
    body, mesh, _, _ = _skin(stage)
    rig = Rig.from_body(body)
    assert sorted(rig.names) == sorted(j.name for j in spec.joints)
    parents = {j.name: j.parent for j in spec.joints}
    for i, n in enumerate(rig.names):
        p = rig.parents[i]
        assert (None if p < 0 else rig.names[p]) == parents[n]
    # Heads from the .mhskel's JSON: the mean of each head joint's listed vertices.
    doc = json.loads(SKEL.read_text())
    pos = dict(zip(rig.names, rig.fk()[:, :3, 3], strict=True))
    for bone, b in doc["bones"].items():
        head = verts[doc["joints"][b["head"]]].mean(axis=0)
        np.testing.assert_allclose(pos[Tf.MakeValidIdentifier(bone)], head, atol=1e-5)
    # The skin: the OBJ's used vertices, sorted, and its faces on them.
    used = np.unique(np.concatenate(faces))
    pts = np.asarray(mesh.GetPointsAttr().Get(), np.float64)
    np.testing.assert_allclose(pts, verts[used], atol=1e-5)
    idx = np.asarray(mesh.GetFaceVertexIndicesAttr().Get())
    np.testing.assert_array_equal(used[idx], np.concatenate(faces))
    assert list(mesh.GetFaceVertexCountsAttr().Get()) == [len(f) for f in faces]


@pytest.mark.parametrize("key", ["all", "top4"])
def test_weights_are_the_mhw(imported, key: str) -> None:
    stage = Usd.Stage.Open(str(imported[key]))
    body, _, ji, jw = _skin(stage)
    names = Rig.from_body(body).names
    rows = _mhw_rows()
    used = np.unique(np.concatenate(_obj(OBJ)[1]))
    most = max(len(rows[v]) for v in used)
    assert ji.shape[1] == (4 if key == "top4" else most) and most > 4
    checked = 0
    for n, v in enumerate(used):
        ref = sorted(rows[v].items(), key=lambda kv: -kv[1])
        if key == "top4":
            if len(ref) > 4 and np.isclose(ref[3][1], ref[4][1]):
                continue  # a tie at the cut: either bone is right
            ref = ref[:4]
        total = sum(w for _, w in ref)
        want = {b: w / total for b, w in ref}
        got: dict[str, float] = {}
        for j, w in zip(ji[n], jw[n], strict=True):
            if w > 0:
                got[names[j]] = got.get(names[j], 0.0) + float(w)
        assert got.keys() == want.keys(), v
        np.testing.assert_allclose([got[b] for b in want], list(want.values()), atol=1e-6)
        checked += 1
    assert checked > 0.99 * len(used)


def test_pixar_bake_of_export_skel_equals_our_lbs(imported, tmp_path: Path) -> None:
    src = tmp_path / "posed.usda"
    shutil.copy(imported["top4"], src)
    stage = Usd.Stage.Open(str(src))
    body = Body.find(stage)
    turns = {
        "upperarm01_L": (0.7, (0, 0, 1)),
        "spine03": (0.3, (1, 0, 0)),
        "thigh_R": (0.5, (1, 0, 0)),
    }
    for j in body.joints():
        if j.name not in turns:
            continue
        angle, axis = turns[j.name]
        orient = next(
            op
            for op in UsdGeom.Xformable(j.prim).GetOrderedXformOps()
            if "orient" in op.GetOpName()
        )
        q = orient.Get()
        turn = Gf.Quatf(
            float(np.cos(angle / 2)), Gf.Vec3f(*(float(np.sin(angle / 2)) * a for a in axis))
        )
        orient.Set(q, 0.0)
        orient.Set(q * turn, 1.0)
    stage.Save()
    rest = posed_smooth_skins(stage, 0.0)[0].points
    (posed,) = posed_smooth_skins(stage, 1.0)
    moved = np.linalg.norm(posed.points - rest, axis=1)
    assert moved.max() > 0.5 and np.mean(moved > 1e-4) < 0.9  # dm: chest up, one leg
    out = tmp_path / "skel.usda"
    r = run_cli("export-skel", src, "-o", out)
    assert r.code == 0, r.err
    b = Usd.Stage.Open(str(out))
    assert UsdSkel.BakeSkinning(UsdSkel.Root(b.GetDefaultPrim()), Gf.Interval.GetFullInterval())
    (mesh,) = [p for p in b.Traverse() if p.IsA(UsdGeom.Mesh)]
    scale = UsdGeom.GetStageMetersPerUnit(b) / UsdGeom.GetStageMetersPerUnit(stage)
    cache = UsdGeom.XformCache(Usd.TimeCode(1.0))
    pts = np.array(UsdGeom.Mesh(mesh).GetPointsAttr().Get(1.0), dtype=np.float64)
    w = np.array(cache.GetLocalToWorldTransform(mesh)).T
    np.testing.assert_allclose((pts @ w[:3, :3].T + w[:3, 3]) * scale, posed.points, atol=1e-4)


def test_bad_inputs(tmp_path: Path) -> None:
    verts, faces = _obj(OBJ)
    extra_bone = tmp_path / "extra.mhw"
    doc = json.loads(MHW.read_text())
    doc["weights"]["tail_bone"] = [[0, 0.5]]
    extra_bone.write_text(json.dumps(doc))
    short = tmp_path / "short.obj"  # the first 2000 vertices only
    keep = [f for f in faces if max(f) < 2000]
    short.write_text(
        "".join(f"v {x} {y} {z}\n" for x, y, z in verts[:2000])
        + "".join("f " + " ".join(str(i + 1) for i in f) + "\n" for f in keep)
    )
    longer = tmp_path / "longer.obj"  # one vertex more, used by a face
    longer.write_text(OBJ.read_text() + f"v 0 0 0\nf 1 2 {len(verts) + 1}\n")
    cases = {
        "no_skeleton": ((OBJ, "--weights", MHW), "makehuman_body.obj", "--skeleton"),
        "no_weights": ((OBJ, "--skeleton", SKEL), "makehuman_body.obj", "--weights"),
        "extra_bone": (
            (OBJ, "--skeleton", SKEL, "--weights", extra_bone),
            "extra.mhw",
            "tail_bone",
        ),
        "short": ((short, "--skeleton", SKEL, "--weights", MHW), "short.obj", "2000 vertices"),
        "longer": ((longer, "--skeleton", SKEL, "--weights", MHW), "longer.obj", "no weight"),
    }
    for name, (args, file, fragment) in cases.items():
        out = tmp_path / f"{name}.usda"
        r = run_cli("import-rig", *args, "-o", out)
        assert r.code == 1, (name, r.err)
        assert file in r.err and fragment in r.err, (name, r.err)
        assert len(r.err.strip().splitlines()) == 1 and "Traceback" not in r.err, (name, r.err)
        assert not out.exists()
