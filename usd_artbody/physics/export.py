"""Export a body as a UsdPhysics articulation that simulators load (``artbody export-physics``).

Layout (nested, like mujoco-usd-converter): the output's default prim is an Xform named after
the body, carrying its root transform; under it a ``PhysicsScene`` and the joint tree as
nested Xforms at their rest pose, each a rigid body (``PhysicsRigidBodyAPI`` +
``PhysicsMassAPI``), its bound meshes as collider children and the physics joint(s) that
attach it to its parent as children too (``PhysicsJoint`` or ``PhysicsJoint_<dof>`` when
stacked). The top body carries ``PhysicsArticulationRootAPI``. Nested rigid bodies under an
articulation root are valid UsdPhysics since OpenUSD 25.11. Joint axes and frames:
:mod:`usd_artbody.physics.joint_mapping`. Mass properties:
:mod:`usd_artbody.physics.mass_properties`.
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from pxr import Gf, Kind, Sdf, Usd, UsdGeom, UsdPhysics, Vt

from usd_artbody.errors import StageError
from usd_artbody.formats.names import prim_names
from usd_artbody.kinematics.rig import Rig
from usd_artbody.kinematics.rotations import matrix_to_quat, quat_mul
from usd_artbody.model.body import Body, Joint
from usd_artbody.model.faceset import fan_triangles
from usd_artbody.physics import mass_properties as mp
from usd_artbody.physics.joint_mapping import AlignedDof, aligned_dofs, q_align, stacked_order
from usd_artbody.stage.authoring import prepend_api_schema, prim_spec, save_layer, set_attr
from usd_artbody.stage.bound_pieces import bound_pieces

WATER_DENSITY = 1000.0  # kg/m³
DEFAULT_BODY_RADIUS_M = 0.03  # a joint without geometry: a water sphere of 3 cm radius
COLLISION_CHOICES = ("convexHull", "convexDecomposition", "none", "off")
STANDARD_GRAVITY = 9.80665  # m/s²
_VT = Sdf.ValueTypeNames


def _v3f(v) -> Gf.Vec3f:
    return Gf.Vec3f(*(float(x) for x in v))


def _v3d(v) -> Gf.Vec3d:
    return Gf.Vec3d(*(float(x) for x in v))


def _quatf(q) -> Gf.Quatf:
    return Gf.Quatf(*(float(x) for x in q))


class PhysicsExportError(StageError):
    """The body cannot become a physics articulation a simulator accepts."""


@dataclass
class PhysicsOptions:
    """What :func:`export_physics` writes.

    ``density`` kg/m³ (water); ``collision`` the ``PhysicsMeshCollisionAPI`` approximation of
    the bound meshes, or ``off`` for no colliders; ``stacked_joints`` writes a multi-DOF joint
    as one revolute/prismatic joint per DOF between the same two bodies (MuJoCo's importer
    welds generic D6 and spherical joints); ``drives`` adds ``PhysicsDriveAPI`` targets
    following the keyed motion, with ``drive_stiffness`` / ``drive_damping`` (stage units,
    per degree for rotations). ``align_frames=False`` leaves the axis frames out (every axis
    authored as X): a wrong export, kept only as the negative control of the tests.

    Consumer tuning, off by default (UsdPhysics itself has neither): ``armature`` (kg·m² for a
    joint with a rotational DOF, kg for a prismatic one; a rotor's inertia added to each DOF,
    which steadies light end links) as ``newton:armature`` (``NewtonJointAPI``; read by
    Newton and MuJoCo 4); ``limit_time_constant`` (s) makes MuJoCo's soft limits stiffer,
    ``mjc:solreflimit = [t, 1]`` (``MjcJointAPI``; MuJoCo's default is 0.02 s, and it needs
    ``t`` >= 2 timesteps); ``limit_stiffness`` (N·m/rad, N/m for a slide) as
    ``newton:limitStiffness``, the penalty spring of Newton's limits (its builder default,
    1e4 in stage units whatever the units, is 10⁴ times softer on a stage in centimetres).
    """

    density: float = WATER_DENSITY
    collision: str = "convexHull"
    stacked_joints: bool = False
    drives: bool = False
    drive_stiffness: float = 100.0
    drive_damping: float = 10.0
    body_path: str | None = None
    align_frames: bool = True
    armature: float | None = None
    limit_time_constant: float | None = None
    limit_stiffness: float | None = None


@dataclass
class PhysicsReport:
    """What was written: bodies with masses (kg) and how they were computed, joints, warnings.
    ``to_dict()`` is JSON-able."""

    output: str
    source: str
    body: str
    meters_per_unit: float
    kilograms_per_unit: float
    density: float
    bodies: list[dict[str, Any]] = field(default_factory=list)
    joints: list[dict[str, Any]] = field(default_factory=list)
    fallbacks: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)

    @property
    def total_mass(self) -> float:
        return float(sum(b["mass_kg"] for b in self.bodies))

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["total_mass_kg"] = self.total_mass
        return d


@dataclass
class _Piece:
    path: str
    name: str
    points: np.ndarray  # in the joint's frame
    counts: np.ndarray
    indices: np.ndarray
    color: Any


def _where(stage: Usd.Stage) -> str:
    layer = stage.GetRootLayer()
    return layer.realPath or layer.identifier


def _collect_pieces(stage: Usd.Stage, body: Body, rig: Rig) -> list[list[_Piece]]:
    """Every bound Gprim, grouped by the joint it hangs under, its points in that joint's
    frame (any transform between joint and mesh applied)."""
    out: list[list[_Piece]] = [[] for _ in range(rig.count)]
    for p in bound_pieces(body, rig):
        out[p.joint].append(_Piece(p.path, p.name, p.points, p.counts, p.indices, p.color))
    return out


def _effective_limits(
    rig: Rig, where: str, warnings: list[str]
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per joint, per DOF limits with ±inf for free DOFs. A rotation whose range spans 360°
    or more is free (said in *warnings*); any other rotational bound at or beyond ±180° is
    refused, since simulators reject or misread such limits."""
    out = []
    for i in range(rig.count):
        dofs = aligned_dofs(rig.types[i], rig.axes[i], rig.rotation_orders[i])
        lo, hi = rig.limits_min[i], rig.limits_max[i]
        n = len(dofs)
        if lo.size == 0:
            out.append((np.full(n, -np.inf), np.full(n, np.inf)))
            continue
        lo, hi = lo.astype(np.float64).copy(), hi.astype(np.float64).copy()
        for k, d in enumerate(dofs):
            if not d.rotational:
                continue
            if hi[k] - lo[k] >= 360.0:
                warnings.append(
                    f"{rig.paths[i]}: {d.source} limits [{lo[k]:g}, {hi[k]:g}] span a full "
                    "turn: exported as a free rotation"
                )
                lo[k], hi[k] = -np.inf, np.inf
            elif abs(lo[k]) >= 180.0 or abs(hi[k]) >= 180.0:
                raise PhysicsExportError(
                    f"{where}: {rig.paths[i]}: {d.source} limits [{lo[k]:g}, {hi[k]:g}] reach "
                    "±180°; physics joints need rotational limits strictly inside (-180°, 180°) "
                    "(or a span of 360° for a free rotation)"
                )
        out.append((lo, hi))
    return out


def _unaligned_dofs(joint_type: str, axis: str, order: str) -> tuple[AlignedDof, ...]:
    """The negative control: every DOF read in the joint's own frame, axes X, Y, Z by position
    (what an exporter that ignores the axis frames writes)."""
    return tuple(
        AlignedDof(
            d.source,
            f"{'rot' if d.rotational else 'trans'}{'XYZ'[k % 3]}",
            "XYZ"[k % 3],
            d.rotational,
            1.0,
        )
        for k, d in enumerate(aligned_dofs(joint_type, axis, order))
    )


def export_physics(
    stage_or_path: Usd.Stage | str | os.PathLike[str],
    out_path: str | os.PathLike[str],
    options: PhysicsOptions | None = None,
) -> PhysicsReport:
    """Write the body of *stage_or_path* as a UsdPhysics articulation to *out_path*
    (atomically) and report what was written. Raises :class:`PhysicsExportError` (one line
    naming the file and prim) for a body a simulator would reject."""
    from usd_artbody.formats.usd.assets import open_stage

    opts = options or PhysicsOptions()
    stage = stage_or_path if isinstance(stage_or_path, Usd.Stage) else open_stage(stage_or_path)
    where = _where(stage)
    if opts.collision not in COLLISION_CHOICES:
        raise PhysicsExportError(
            f"--collision {opts.collision!r}: expected one of {', '.join(COLLISION_CHOICES)}"
        )
    if not (np.isfinite(opts.density) and opts.density > 0):
        raise PhysicsExportError(f"--density {opts.density:g}: must be a positive number")
    for name in ("armature", "limit_time_constant", "limit_stiffness"):
        value = getattr(opts, name)
        if value is not None and not (np.isfinite(value) and value >= 0):
            raise PhysicsExportError(f"{name} {value:g}: must be a non-negative number")
    body = Body.find(stage, opts.body_path)
    rig = Rig.from_body(body)
    if rig.count == 0:
        raise PhysicsExportError(f"{where}: {body.path}: the body has no joints to simulate")
    mpu = float(UsdGeom.GetStageMetersPerUnit(stage))
    kpu = float(UsdPhysics.GetStageKilogramsPerUnit(stage))
    up = str(UsdGeom.GetStageUpAxis(stage))
    report = PhysicsReport(
        output=str(out_path),
        source=where,
        body=str(body.path),
        meters_per_unit=mpu,
        kilograms_per_unit=kpu,
        density=float(opts.density),
    )
    limits = _effective_limits(rig, where, report.warnings)
    root = rig.root_matrix
    rs = np.linalg.svd(root[:3, :3], compute_uv=False)
    if np.abs(rs - 1.0).max() > 1e-6:
        report.warnings.append(
            f"{body.path}: the body's root transform scales by {rs.round(6).tolist()}; "
            "simulators treat rigid bodies as unscaled"
        )
    density = opts.density * mpu**3 / kpu  # mass units per cubic stage unit
    pieces = _collect_pieces(stage, body, rig)

    layer = Sdf.Layer.CreateAnonymous(".usda")
    out_root = Sdf.Path.absoluteRootPath.AppendChild(body.name)
    src_root = body.path

    def out_of(p: str) -> Sdf.Path:
        return Sdf.Path(p).ReplacePrefix(src_root, out_root)

    with Sdf.ChangeBlock():
        pseudo = layer.pseudoRoot
        pseudo.SetInfo("upAxis", up)
        pseudo.SetInfo("metersPerUnit", mpu)
        pseudo.SetInfo("kilogramsPerUnit", kpu)
        layer.defaultPrim = body.name
        spec = prim_spec(layer, out_root, "Xform")
        spec.SetInfo("kind", Kind.Tokens.component)
        set_attr(layer, out_root, "xformOp:transform", _VT.Matrix4d, Gf.Matrix4d(*root.T.ravel()))
        set_attr(
            layer, out_root, "xformOpOrder", _VT.TokenArray, ["xformOp:transform"], uniform=True
        )
        _author_scene(layer, out_root.AppendChild("PhysicsScene"), up, mpu)
        for i in range(rig.count):
            bpath = out_of(rig.paths[i])
            _author_body(layer, bpath, rig, i, pieces[i], density, mpu, kpu, opts, report)
            if rig.parents[i] < 0:
                prepend_api_schema(layer.GetPrimAtPath(bpath), "PhysicsArticulationRootAPI")
            if rig.parents[i] < 0 and rig.types[i] == "free":
                continue  # a floating root: no joint
            parent = None if rig.parents[i] < 0 else out_of(rig.paths[rig.parents[i]])
            first = len(report.joints)
            _author_joints(layer, stage, bpath, parent, rig, i, limits[i], opts, report)
            for j in report.joints[first:]:
                _tune_joint(layer, j, opts, mpu, kpu)
    save_layer(layer, out_path)
    return report


def _author_scene(layer: Sdf.Layer, path: Sdf.Path, up: str, mpu: float) -> None:
    prim_spec(layer, path, "PhysicsScene")
    g = Gf.Vec3f(0, 0, -1) if up == "Z" else Gf.Vec3f(0, -1, 0)
    set_attr(layer, path, "physics:gravityDirection", _VT.Vector3f, g)
    set_attr(layer, path, "physics:gravityMagnitude", _VT.Float, STANDARD_GRAVITY / mpu)


def _author_body(
    layer: Sdf.Layer,
    path: Sdf.Path,
    rig: Rig,
    i: int,
    pieces: list[_Piece],
    density: float,
    mpu: float,
    kpu: float,
    opts: PhysicsOptions,
    report: PhysicsReport,
) -> None:
    spec = prim_spec(layer, path, "Xform")
    for api in ("PhysicsRigidBodyAPI", "PhysicsMassAPI"):
        prepend_api_schema(spec, api)
    set_attr(layer, path, "xformOp:translate", _VT.Double3, _v3d(rig.rest_translate[i]))
    set_attr(layer, path, "xformOp:orient", _VT.Quatf, _quatf(rig.rest_orient[i]))
    set_attr(
        layer,
        path,
        "xformOpOrder",
        _VT.TokenArray,
        ["xformOp:translate", "xformOp:orient"],
        uniform=True,
    )
    parts, described = [], []
    names = prim_names([p.name for p in pieces])
    for piece, name in zip(pieces, names, strict=True):
        tri = fan_triangles(piece.counts, piece.indices).astype(np.int64)
        size = float(np.ptp(piece.points, axis=0).max()) if len(piece.points) else 0.0
        res = mp.piece_properties(piece.points, tri, density, min_volume=1e-9 * size**3)
        described.append({"piece": piece.path, "method": res.method})
        if res.method == "convexHull":
            report.fallbacks.append(piece.path)
            report.warnings.append(f"{piece.path}: not a closed surface: mass from its convex hull")
        elif res.method == "zeroVolume":
            report.warnings.append(
                f"{piece.path}: encloses no volume: no mass and no collider from it"
            )
        parts.append(res.properties)
        _author_mesh(layer, path.AppendChild(name), piece, opts.collision, res.method)
    props = mp.combine(parts)
    default = props.mass <= 0
    if default:
        radius = DEFAULT_BODY_RADIUS_M / mpu
        props = mp.sphere_properties(radius, density, np.array([rig.link_lengths[i] / 2, 0, 0]))
        report.warnings.append(
            f"{rig.paths[i]}: no bound geometry with volume: a default body (a water-density "
            f"sphere of {DEFAULT_BODY_RADIUS_M * 100:g} cm radius, {props.mass * kpu:.4g} kg)"
        )
    diag, axes = props.principal()
    diag = np.maximum(diag, 1e-9 * max(float(diag.max()), 1e-30))  # a rod: keep it positive
    set_attr(layer, path, "physics:mass", _VT.Float, float(props.mass))
    set_attr(layer, path, "physics:centerOfMass", _VT.Point3f, _v3f(props.center))
    set_attr(layer, path, "physics:diagonalInertia", _VT.Float3, _v3f(diag))
    set_attr(layer, path, "physics:principalAxes", _VT.Quatf, _quatf(axes))
    report.bodies.append(
        {
            "name": rig.names[i],
            "path": str(path),
            "mass_kg": float(props.mass * kpu),
            "center_of_mass": props.center.tolist(),
            "diagonal_inertia": diag.tolist(),
            "default_body": default,
            "pieces": described,
        }
    )


def _author_mesh(
    layer: Sdf.Layer, path: Sdf.Path, piece: _Piece, collision: str, method: str
) -> None:
    spec = prim_spec(layer, path, "Mesh")
    pts = piece.points.astype(np.float32)
    set_attr(layer, path, "points", _VT.Point3fArray, Vt.Vec3fArray.FromNumpy(pts))
    set_attr(
        layer,
        path,
        "faceVertexCounts",
        _VT.IntArray,
        Vt.IntArray.FromNumpy(piece.counts.astype(np.int32)),
    )
    set_attr(
        layer,
        path,
        "faceVertexIndices",
        _VT.IntArray,
        Vt.IntArray.FromNumpy(piece.indices.astype(np.int32)),
    )
    if len(pts):
        ext = Vt.Vec3fArray([_v3f(pts.min(axis=0)), _v3f(pts.max(axis=0))])
        set_attr(layer, path, "extent", _VT.Float3Array, ext)
    set_attr(layer, path, "subdivisionScheme", _VT.Token, "none", uniform=True)
    if piece.color is not None and len(piece.color):
        set_attr(layer, path, "primvars:displayColor", _VT.Color3fArray, piece.color)
    if collision != "off" and method != "zeroVolume":
        prepend_api_schema(spec, "PhysicsCollisionAPI")
        prepend_api_schema(spec, "PhysicsMeshCollisionAPI")
        set_attr(layer, path, "physics:approximation", _VT.Token, collision, uniform=True)


def _rel(layer: Sdf.Layer, path: Sdf.Path, name: str, target: Sdf.Path) -> None:
    spec = layer.GetPrimAtPath(path)
    rel = Sdf.RelationshipSpec(spec, name, custom=False)
    rel.targetPathList.explicitItems = [target]


def _author_joints(
    layer: Sdf.Layer,
    stage: Usd.Stage,
    child: Sdf.Path,
    parent: Sdf.Path | None,
    rig: Rig,
    i: int,
    limits: tuple[np.ndarray, np.ndarray],
    opts: PhysicsOptions,
    report: PhysicsReport,
) -> None:
    jtype, axis, order = rig.types[i], rig.axes[i], rig.rotation_orders[i]
    if opts.align_frames:
        qa, dofs = q_align(jtype, axis, order), aligned_dofs(jtype, axis, order)
    else:
        qa, dofs = np.array([1.0, 0, 0, 0]), _unaligned_dofs(jtype, axis, order)
    pos0, rot0 = rig.rest_translate[i], quat_mul(rig.rest_orient[i], qa)
    if parent is None:  # attached to the world: the frame in world space
        r = rig.root_matrix
        pos0 = r[:3, :3] @ pos0 + r[:3, 3]
        u, _, vt = np.linalg.svd(r[:3, :3])
        rot0 = quat_mul(matrix_to_quat(u @ vt), rot0)
    frames = (pos0, rot0, qa)
    taken = {p.name for p in (layer.GetPrimAtPath(child).nameChildren or [])}
    lo, hi = limits
    written = []
    if jtype == "fixed":
        written.append(
            _joint(
                layer, child.AppendChild("PhysicsJoint"), "PhysicsFixedJoint", parent, child, frames
            )
        )
    elif len(dofs) == 1 or opts.stacked_joints:
        order_ = stacked_order(dofs) if len(dofs) > 1 else list(dofs)
        for d in order_:
            k = dofs.index(d)
            name = "PhysicsJoint" if len(dofs) == 1 else f"PhysicsJoint_{d.token}"
            if name in taken:
                name = f"{name}_"
            kind = "PhysicsRevoluteJoint" if d.rotational else "PhysicsPrismaticJoint"
            jp = child.AppendChild(name)
            _joint(layer, jp, kind, parent, child, frames)
            set_attr(layer, jp, "physics:axis", _VT.Token, d.axis, uniform=True)
            low, high = d.limits(lo[k], hi[k])
            if np.isfinite(low):
                set_attr(layer, jp, "physics:lowerLimit", _VT.Float, float(low))
                set_attr(layer, jp, "physics:upperLimit", _VT.Float, float(high))
            if opts.drives:
                _drive(
                    layer, stage, jp, "angular" if d.rotational else "linear", rig, i, k, d, opts
                )
            written.append((str(jp), kind, d))
    else:
        jp = child.AppendChild("PhysicsJoint" if "PhysicsJoint" not in taken else "PhysicsJoint_")
        _joint(layer, jp, "PhysicsJoint", parent, child, frames)
        spec = layer.GetPrimAtPath(jp)
        used = {d.token: k for k, d in enumerate(dofs)}
        for token in ("transX", "transY", "transZ", "rotX", "rotY", "rotZ"):
            if token in used:
                k = used[token]
                low, high = dofs[k].limits(lo[k], hi[k])
                if not np.isfinite(low):
                    # A free DOF, said explicitly (-inf, inf: "not limited" by the schema):
                    # left unauthored, Newton 1.8's importer locks a generic joint's axis.
                    low, high = -np.inf, np.inf
            else:
                low, high = 1.0, -1.0  # low > high: locked
            prepend_api_schema(spec, f"PhysicsLimitAPI:{token}")
            set_attr(layer, jp, f"limit:{token}:physics:low", _VT.Float, float(low))
            set_attr(layer, jp, f"limit:{token}:physics:high", _VT.Float, float(high))
        if opts.drives:
            for k, d in enumerate(dofs):
                _drive(layer, stage, jp, d.token, rig, i, k, d, opts)
        written.append((str(jp), "PhysicsJoint", None))
    for path, kind, d in written:
        report.joints.append(
            {
                "name": rig.names[i],
                "path": path,
                "kind": kind,
                "type": jtype,
                "body0": None if parent is None else str(parent),
                "body1": str(child),
                "dofs": [
                    {"dof": x.source, "physics": x.token, "sign": x.sign}
                    for x in (dofs if d is None else (d,))
                ],
            }
        )


def _tune_joint(
    layer: Sdf.Layer, joint: dict[str, Any], opts: PhysicsOptions, mpu: float, kpu: float
) -> None:
    """The consumer tuning of :class:`PhysicsOptions` on one written joint prim, in stage
    units (armature: kg·m² -> kg/kpu · (m/mpu)² for rotations, kg -> kg/kpu for slides; limit
    stiffness the same way, the seconds being the same)."""
    if not joint["dofs"] or joint["kind"] == "PhysicsFixedJoint":
        return
    path = Sdf.Path(joint["path"])
    spec = layer.GetPrimAtPath(path)
    rot = any(d["physics"].startswith("rot") for d in joint["dofs"])
    per_rad = 1.0 / kpu / (mpu * mpu if rot else 1.0)  # kg·m² (or kg) -> stage units
    if opts.armature is not None:
        prepend_api_schema(spec, "NewtonJointAPI")
        set_attr(layer, path, "newton:armature", _VT.Float, float(opts.armature * per_rad))
    if opts.limit_stiffness is not None:
        # N·m/rad = kg·m²/s² (N/m = kg/s²): the same factor; the schema's angular unit is
        # effort per degree, and it broadcasts one value to all the joint's DOFs
        prepend_api_schema(spec, "NewtonJointAPI")
        value = float(opts.limit_stiffness * per_rad * (np.pi / 180.0 if rot else 1.0))
        set_attr(layer, path, "newton:limitStiffness", _VT.Float, value)
    if opts.limit_time_constant is not None:
        prepend_api_schema(spec, "MjcJointAPI")
        solref = Vt.DoubleArray([float(opts.limit_time_constant), 1.0])
        set_attr(layer, path, "mjc:solreflimit", _VT.DoubleArray, solref, uniform=True)


def _joint(layer, path, kind, parent, child, frames):
    pos0, rot0, rot1 = frames
    prim_spec(layer, path, kind)
    if parent is not None:
        _rel(layer, path, "physics:body0", parent)
    _rel(layer, path, "physics:body1", child)
    set_attr(layer, path, "physics:localPos0", _VT.Point3f, _v3f(pos0))
    set_attr(layer, path, "physics:localRot0", _VT.Quatf, _quatf(rot0))
    set_attr(layer, path, "physics:localPos1", _VT.Point3f, Gf.Vec3f(0, 0, 0))
    set_attr(layer, path, "physics:localRot1", _VT.Quatf, _quatf(rot1))
    return (str(path), kind, None)


def _drive(layer, stage, path, instance, rig, i, k, dof, opts) -> None:
    """``PhysicsDriveAPI:<instance>`` whose target follows DOF *k* of joint *i* at every time
    the joint's transform is sampled (the keyed motion)."""
    prepend_api_schema(layer.GetPrimAtPath(path), f"PhysicsDriveAPI:{instance}")
    base = f"drive:{instance}:physics:"
    set_attr(layer, path, base + "type", _VT.Token, "force", uniform=True)
    set_attr(layer, path, base + "stiffness", _VT.Float, float(opts.drive_stiffness))
    set_attr(layer, path, base + "damping", _VT.Float, float(opts.drive_damping))
    joint = Joint(stage.GetPrimAtPath(rig.paths[i]))
    times: set[float] = set()
    for op in ("xformOp:translate", "xformOp:orient"):
        attr = joint.prim.GetAttribute(op)
        if attr:
            times.update(attr.GetTimeSamples())
    attr = base + "targetPosition"
    set_attr(layer, path, attr, _VT.Float, float(dof.sign * joint.dof_values()[k]))
    for t in sorted(times):
        set_attr(layer, path, attr, _VT.Float, float(dof.sign * joint.dof_values(t)[k]), time=t)


def joint_frames(rig: Rig, i: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(localPos0, localRot0, localRot1)`` of joint *i*'s aligned frames in its parent."""
    qa = q_align(rig.types[i], rig.axes[i], rig.rotation_orders[i])
    return rig.rest_translate[i], quat_mul(rig.rest_orient[i], qa), qa
