"""Bodies for the physics export tests: a "zoo" with every joint type (odd axes, rotation
orders and rest orients, boxes as skin), the demo human and quadruped bound to geometry,
robotcop and cubeMan from Debian's inventor-data; plus random in-limit poses."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh
from pxr import Gf, Sdf, Usd, UsdGeom, Vt

INVENTOR = Path("/usr/share/inventor/data/models/robots")
EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _box(stage: Usd.Stage, path: Sdf.Path, size, center) -> None:
    m = trimesh.creation.box(extents=size)
    m.apply_translation(center)
    mesh = UsdGeom.Mesh.Define(stage, path)
    mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(m.vertices.astype(np.float32)))
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray([3] * len(m.faces)))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(m.faces.reshape(-1).astype(np.int32)))


def write_zoo(folder: Path, *, fixed_base: bool = True, up: str = "Z") -> Path:
    """A chain with every joint type: a root (revolute about Y attached to the world, or free),
    then prismatic Z, cylindrical Y, universal Z, ball ZXY, ball XYZ, fixed, revolute Z;
    tilted rest orients; a 0.4 x 0.1 x 0.1 m box along each link (the last joint has none:
    it gets the default body)."""
    from usd_artbody.model.body import Body

    stage = Usd.Stage.CreateInMemory()
    body = Body.create(stage, "Zoo", up_axis=up, meters_per_unit=1.0)
    tilt = Gf.Rotation(Gf.Vec3d(1, 2, 3).GetNormalized(), 25).GetQuat()
    tq = (tilt.GetReal(), *tilt.GetImaginary())
    chain = [
        ("root", "revolute", "Y", "XYZ", (0, 0, 1.5), [[-60], [60]]),
        ("slide", "prismatic", "Z", "XYZ", (0.4, 0, 0), [[-0.1], [0.2]]),
        ("cyl", "cylindrical", "Y", "XYZ", (0.4, 0, 0), [[-40, -0.05], [30, 0.1]]),
        ("uni", "universal", "Z", "XYZ", (0.4, 0, 0), [[-50, -20], [40, 35]]),
        ("ballz", "ball", "X", "ZXY", (0.4, 0, 0), [[-30, -40, -50], [35, 45, 25]]),
        ("ballx", "ball", "X", "XYZ", (0.4, 0, 0), [[-20, -25, -30], [30, 35, 40]]),
        ("weld", "fixed", "X", "XYZ", (0.4, 0, 0), None),
        ("tip", "revolute", "Z", "XYZ", (0.4, 0, 0), [[-45], [45]]),
    ]
    if not fixed_base:
        chain[0] = ("root", "free", "X", "XYZ", (0, 0, 1.5), None)
    parent = None
    for k, (name, jtype, axis, order, pos, lim) in enumerate(chain):
        j = body.add_joint(
            parent,
            name,
            joint_type=jtype,
            axis=axis,
            rotation_order=order,
            rest_translate=pos,
            rest_orient=tq if k % 2 else (1, 0, 0, 0),
            link_length=0.4,
            limits=(lim[0], lim[1]) if lim else None,
        )
        if name != "tip":
            _box(stage, j.path.AppendChild("skin"), (0.4, 0.1, 0.1), (0.2, 0, 0))
        parent = j
    path = folder / ("zoo.usda" if fixed_base else "zoo_free.usda")
    stage.GetRootLayer().Export(str(path))
    return path


def write_template(folder: Path, template: str) -> Path:
    """human20 bound to the demo mannequin (centimetres), or a bare template body."""
    from tests.conftest import write_mannequin
    from usd_artbody.commands import Editor

    layer = Sdf.Layer.CreateAnonymous(".usda")
    stage = Usd.Stage.Open(layer)
    ed = Editor(stage)
    ed.run("new-body", template=template)
    if template == "human20":
        # The mannequin is in centimetres and says so: binding adopts its metersPerUnit.
        ed.run("bind", geometry=str(write_mannequin(folder)))
    path = folder / f"{template}.usda"
    layer.Export(str(path))
    return path


def write_inventor(folder: Path, which: str) -> Path:
    """robotcop (its skeleton JSON) or cubeMan (its own hierarchy), bound as the examples do."""
    from usd_artbody.commands import Editor

    layer = Sdf.Layer.CreateAnonymous(".usda")
    stage = Usd.Stage.Open(layer)
    ed = Editor(stage)
    if which == "robotcop":
        ed.run("new-body", from_file=str(EXAMPLES / "robotcop" / "robotcop_skeleton.json"))
        ed.run("bind", geometry=str(INVENTOR / "robotcop.iv"), no_calibrate=True)
    else:
        model = INVENTOR / "cubeMan.iv"
        ed.run("new-body", from_file=str(model))
        ed.run("bind", geometry=str(model), no_calibrate=True)
    path = folder / f"{which}.usda"
    layer.Export(str(path))
    return path


def random_poses(rig, n: int, seed: int = 0, margin: float = 0.05) -> np.ndarray:
    """*n* random flat DOF vectors inside every joint's limits (a *margin* fraction away from
    the bounds); unlimited rotations in ±120°, unlimited translations in ±0.3 of the body's
    size; a free root moved and turned."""
    rng = np.random.default_rng(seed)
    off = rig.dof_offsets
    out = np.zeros((n, int(off[-1])))
    size = float(np.ptp(rig.rest_body_space()[1], axis=0).max()) or 1.0
    from usd_artbody.model import joint_types as jt

    for i in range(rig.count):
        dofs = jt.dofs_of(rig.types[i], rig.axes[i])
        lo, hi = rig.limits_min[i], rig.limits_max[i]
        for k, d in enumerate(dofs):
            if lo.size:
                a, b = lo[k], hi[k]
                a, b = a + margin * (b - a), b - margin * (b - a)
            elif d.rotational:
                a, b = -120.0, 120.0
            else:
                a, b = -0.3 * size, 0.3 * size
            out[:, off[i] + k] = rng.uniform(a, b, n)
    return out


def one_dof_only(rig, poses: np.ndarray) -> np.ndarray:
    """*poses* with every multi-DOF joint (except a free root) held at 0: what a consumer that
    welds generic and spherical joints can still follow."""
    out = poses.copy()
    off = rig.dof_offsets
    for i in range(rig.count):
        n = off[i + 1] - off[i]
        if n > 1 and not (rig.parents[i] < 0 and rig.types[i] == "free"):
            out[:, off[i] : off[i + 1]] = 0.0
    return out


def consumer_poses(rig, report: dict, poses: np.ndarray) -> list[dict]:
    """Per pose: ``qpos``, the 1-DOF physics joints' values (radians / stage units) by joint
    prim path; ``dofs``, every physics joint's values by prim path and physics DOF token
    (``{"rotX": v, ...}``, multi-DOF generic joints too); a free root's world pose as
    ``free`` (x, y, z, qw, qx, qy, qz) and ``free_world`` (4x4); and every body's world
    matrix by our FK (column convention)."""
    from usd_artbody.kinematics.rotations import matrix_to_quat
    from usd_artbody.model import joint_types as jt

    off = rig.dof_offsets
    index = {n: i for i, n in enumerate(rig.names)}
    out = []
    world = rig.fk(poses)
    for p, values in enumerate(poses):
        qpos: dict[str, float] = {}
        dofs: dict[str, dict[str, float]] = {}
        for j in report["joints"]:
            if not j["dofs"]:
                continue
            i = index[j["name"]]
            names = [d.name for d in jt.dofs_of(rig.types[i], rig.axes[i])]
            per: dict[str, float] = {}
            for dof in j["dofs"]:
                v = dof["sign"] * values[off[i] + names.index(dof["dof"])]
                per[dof["physics"]] = float(np.radians(v) if dof["dof"].startswith("rot") else v)
            dofs[j["path"]] = per
            if len(j["dofs"]) == 1 and j["kind"] != "PhysicsJoint":
                qpos[j["path"]] = next(iter(per.values()))
        free = {}
        free_world = {}
        for i in range(rig.count):
            if rig.parents[i] < 0 and rig.types[i] == "free":
                m = world[p, i]
                free[report["bodies"][i]["path"]] = [*m[:3, 3], *matrix_to_quat(m[:3, :3])]
                free_world[report["bodies"][i]["path"]] = m.tolist()
        bodies = {b["path"]: world[p, i].tolist() for i, b in enumerate(report["bodies"])}
        out.append(
            {"qpos": qpos, "dofs": dofs, "free": free, "free_world": free_world, "bodies": bodies}
        )
    return out


def body_size(rig) -> float:
    """The extent of the rest skeleton (for relative position errors)."""
    pts = rig.fk(rig.rest_dofs())[:, :3, 3]
    return float(np.ptp(pts, axis=0).max()) or 1.0


def write_pendulum(folder: Path) -> Path:
    """A 0.5 m arm (0.5 x 0.05 x 0.05 m box) on a revolute joint about Y, attached to the
    world, horizontal at rest, Z up: gravity turns it towards +Y rotation, limits [-30, 50]."""
    from usd_artbody.model.body import Body

    stage = Usd.Stage.CreateInMemory()
    body = Body.create(stage, "Pendulum", up_axis="Z", meters_per_unit=1.0)
    j = body.add_joint(
        None,
        "arm",
        joint_type="revolute",
        axis="Y",
        rest_translate=(0, 0, 1),
        link_length=0.5,
        limits=([-30.0], [50.0]),
    )
    _box(stage, j.path.AppendChild("skin"), (0.5, 0.05, 0.05), (0.25, 0, 0))
    path = folder / "pendulum.usda"
    stage.GetRootLayer().Export(str(path))
    return path
