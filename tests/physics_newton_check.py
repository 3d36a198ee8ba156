"""Run inside the Newton venv (``newton==1.8.0`` on warp, CPU; not the package's environment):
load a UsdPhysics export with ``newton.ModelBuilder().add_usd`` and measure it against our
numbers.

    python physics_newton_check.py REQUEST.json [...]  ->  one JSON line per request

REQUEST: ``usda``; ``poses``: a list of ``{"dofs": {joint prim path: {physics DOF token
("rotX", "transY", ...): value (rad / stage units)}}, "free_world": {body path: 4x4 world
matrix},
"bodies": {body path: 4x4 world matrix, column convention}}``; ``size`` (for relative position
errors); optional ``simulate``: ``{"seconds": s, "dt": s, "pin_root": bool}`` runs Newton's
``SolverFeatherstone`` under gravity, contacts off; ``"limit_ke"`` sets the builder's default
limit stiffness first (Newton's limits are penalty springs; UsdPhysics carries no stiffness).

Reports what Newton built (bodies, joints with types, DOF axes and limits by prim path), the
largest ``eval_fk`` errors (position relative to size, angle in degrees) over the poses and,
over the simulation, the largest excursion of any limited DOF beyond its range. Timings:
``import_s``, ``load_s`` (add_usd + finalize), ``fk_s``, ``sim_s``.
"""

from __future__ import annotations

import json
import sys
import time

T0 = time.perf_counter()
import newton  # noqa: E402
import numpy as np  # noqa: E402
import warp as wp  # noqa: E402

IMPORT_S = time.perf_counter() - T0
UNLIMITED = 1e9  # Newton writes +-1e10 for a DOF without limits
AXES = {"X": 0, "Y": 1, "Z": 2}


def _quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Warp's (x, y, z, w) quaternion as a 3x3 matrix."""
    x, y, z, w = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _matrix_to_quat(m: np.ndarray) -> np.ndarray:
    """A 3x3 rotation as warp's (x, y, z, w) quaternion (Shepperd's method)."""
    t = np.trace(m)
    if t > 0:
        s = 2.0 * np.sqrt(t + 1.0)
        return np.array(
            [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, s / 4]
        )
    i = int(np.argmax(np.diag(m)))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = 2.0 * np.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k])
    q = np.zeros(4)
    q[i] = s / 4
    q[j] = (m[j, i] + m[i, j]) / s
    q[k] = (m[k, i] + m[i, k]) / s
    q[3] = (m[k, j] - m[j, k]) / s
    return q


def _tf(t: np.ndarray) -> np.ndarray:
    """A warp transform (p, q xyzw) as a 4x4 matrix."""
    m = np.eye(4)
    m[:3, :3] = _quat_to_matrix(np.asarray(t[3:7], dtype=np.float64))
    m[:3, 3] = t[:3]
    return m


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    r = a.T @ b
    c = np.clip((np.trace(r) - 1.0) / 2.0, -1.0, 1.0)
    return float(np.degrees(np.arccos(c)))


class Loaded:
    """A Newton model of the export and where each joint prim's DOFs sit in ``joint_q``."""

    def __init__(self, usda: str, *, pin_root: bool = False, limit_ke: float | None = None) -> None:
        t = time.perf_counter()
        builder = newton.ModelBuilder()
        if limit_ke is not None:  # the builder's default limit penalty (UsdPhysics has none)
            builder.default_joint_cfg.limit_ke = limit_ke
        self.result = builder.add_usd(usda, floating=False if pin_root else None)
        self.model = builder.finalize(device="cpu")
        self.load_s = time.perf_counter() - t
        m = self.model
        self.types = m.joint_type.numpy()
        self.q_start = m.joint_q_start.numpy()
        self.qd_start = m.joint_qd_start.numpy()
        self.dof_dim = m.joint_dof_dim.numpy()
        self.axis = m.joint_axis.numpy().astype(np.float64)
        self.lower = m.joint_limit_lower.numpy().astype(np.float64)
        self.upper = m.joint_limit_upper.numpy().astype(np.float64)
        self.parent_x = m.joint_X_p.numpy().astype(np.float64)
        self.child_x = m.joint_X_c.numpy().astype(np.float64)
        self.child = m.joint_child.numpy()
        self.bodies: dict[str, int] = dict(self.result["path_body_map"])
        self.joints: dict[str, int] = dict(self.result["path_joint_map"])

    def dof_index(self, joint: int, token: str) -> int:
        """The ``joint_qd`` index of the physics DOF *token* of Newton joint *joint*: the
        linear (``trans``) or angular (``rot``) DOF along that axis of the joint frame."""
        lin, ang = (int(x) for x in self.dof_dim[joint])
        start = int(self.qd_start[joint])
        rot = token.startswith("rot")
        want = np.eye(3)[AXES[token[-1]]]
        span = range(start + lin, start + lin + ang) if rot else range(start, start + lin)
        for k in span:
            if np.abs(np.abs(self.axis[k]) - want).max() < 1e-5:
                if self.axis[k] @ want < 0:
                    raise ValueError(f"joint {joint} DOF {token} reversed")
                return k
        raise KeyError(f"joint {joint} has no DOF {token}")

    def q_of_qd(self, joint: int, k: int) -> int:
        """For 1-coordinate-per-DOF joints, the ``joint_q`` index of ``joint_qd`` index *k*."""
        return int(self.q_start[joint]) + k - int(self.qd_start[joint])

    def free_joint_of(self, body: int) -> int:
        (j,) = np.nonzero(self.child == body)[0]
        if int(self.types[j]) != int(newton.JointType.FREE):
            raise ValueError(f"body {body} has no free joint")
        return int(j)

    def describe(self) -> dict:
        out = {}
        for path, j in self.joints.items():
            lin, ang = (int(x) for x in self.dof_dim[j])
            s = int(self.qd_start[j])
            out[path] = {
                "index": int(j),
                "type": int(self.types[j]),
                "type_name": newton.JointType(int(self.types[j])).name,
                "dof_dim": [lin, ang],
                "axes": self.axis[s : s + lin + ang].tolist(),
                "lower": self.lower[s : s + lin + ang].tolist(),
                "upper": self.upper[s : s + lin + ang].tolist(),
            }
        return out


def measure_fk(ld: Loaded, poses: list[dict], size: float) -> dict:
    m = ld.model
    state = m.state()
    q0 = m.joint_q.numpy().astype(np.float64)
    pos_err = ang_err = 0.0
    worst = ""
    t = time.perf_counter()
    for pose in poses:
        q = q0.copy()
        for path, values in pose["dofs"].items():
            j = ld.joints[path]
            for token, v in values.items():
                q[ld.q_of_qd(j, ld.dof_index(j, token))] = v
        for body, mat in pose.get("free_world", {}).items():
            j = ld.free_joint_of(ld.bodies[body])
            # body world = X_p * X_j(q) * inv(X_c): solve for the joint's own transform
            xj = np.linalg.inv(_tf(ld.parent_x[j])) @ np.asarray(mat) @ _tf(ld.child_x[j])
            s = int(ld.q_start[j])
            q[s : s + 3] = xj[:3, 3]
            q[s + 3 : s + 7] = _matrix_to_quat(xj[:3, :3])
        newton.eval_fk(m, wp.array(q, dtype=wp.float32, device="cpu"), m.joint_qd, state)
        body_q = state.body_q.numpy().astype(np.float64)
        for body, mat in pose["bodies"].items():
            mat = np.asarray(mat)
            got = _tf(body_q[ld.bodies[body]])
            e = float(np.abs(got[:3, 3] - mat[:3, 3]).max()) / size
            a = _angle_deg(got[:3, :3], mat[:3, :3])
            if e > pos_err or a > ang_err:
                worst = body
            pos_err, ang_err = max(pos_err, e), max(ang_err, a)
    return {
        "fk_pos_err_rel": pos_err,
        "fk_ang_err_deg": ang_err,
        "fk_worst_body": worst,
        "fk_s": time.perf_counter() - t,
    }


def simulate(ld: Loaded, seconds: float, dt: float, size: float) -> dict:
    """Featherstone under gravity from the rest pose, contacts off: the largest excursion of
    any limited DOF beyond its range (degrees for angular DOFs, fraction of *size* for
    linear ones), at any step and at the end."""
    m = ld.model
    solver = newton.solvers.SolverFeatherstone(m)
    s0, s1 = m.state(), m.state()
    control = m.control()
    newton.eval_fk(m, m.joint_q, m.joint_qd, s0)
    limited = np.nonzero((ld.lower > -UNLIMITED) & (ld.upper < UNLIMITED))[0]
    one_q = [  # qd index -> q index for joints with one coordinate per DOF
        (k, ld.q_of_qd(j, k))
        for j in range(m.joint_count)
        if int(ld.types[j]) not in (int(newton.JointType.FREE), int(newton.JointType.BALL))
        for k in range(int(ld.qd_start[j]), int(ld.qd_start[j + 1]))
        if k in set(limited.tolist())
    ]
    kd = np.array([k for k, _ in one_q], dtype=np.int64)
    kq = np.array([q for _, q in one_q], dtype=np.int64)
    rot = np.zeros(len(kd), dtype=bool)
    for n, k in enumerate(kd):
        j = int(np.searchsorted(ld.qd_start, k, side="right") - 1)
        rot[n] = k - ld.qd_start[j] >= ld.dof_dim[j][0]
    lo, hi = ld.lower[kd], ld.upper[kd]
    steps = round(seconds / dt)
    rot_ex = trans_ex = final_rot = final_trans = 0.0
    reached = False
    worst = ""
    names = {j: p for p, j in ld.joints.items()}
    t = time.perf_counter()
    for _ in range(steps):
        s0.clear_forces()
        solver.step(s0, s1, control, None, dt)
        s0, s1 = s1, s0
        q = s0.joint_q.numpy().astype(np.float64)[kq]
        ex = np.maximum(np.maximum(lo - q, q - hi), 0.0)
        if not ex.size:
            continue
        reached = reached or bool(np.min(np.minimum(q - lo, hi - q)) <= 0.0)
        final_rot = float(np.degrees(ex[rot]).max()) if rot.any() else 0.0
        final_trans = float(ex[~rot].max() / size) if (~rot).any() else 0.0
        if final_rot > rot_ex or final_trans > trans_ex:
            k = int(kd[int(np.argmax(np.where(rot, np.degrees(ex), ex / size)))])
            j = int(np.searchsorted(ld.qd_start, k, side="right") - 1)
            worst = f"{names.get(j, j)}[{k - int(ld.qd_start[j])}]"
        rot_ex, trans_ex = max(rot_ex, final_rot), max(trans_ex, final_trans)
    q_all = s0.joint_q.numpy()
    return {
        "sim_steps": steps,
        "sim_dt": dt,
        "sim_limited_dofs": len(kd),
        "sim_limit_excess_deg": rot_ex,
        "sim_limit_excess_rel": trans_ex,
        "sim_worst_joint": worst,
        "sim_reached_a_limit": reached,
        "sim_final_excess_deg": final_rot,
        "sim_final_excess_rel": final_trans,
        "sim_finite": bool(np.isfinite(q_all).all()),
        "sim_s": time.perf_counter() - t,
    }


def limits_by_token(ld: Loaded, dofs: dict[str, dict[str, float]]) -> dict:
    """Newton's ``[lower, upper]`` of every DOF named in *dofs* (prim path -> tokens)."""
    out: dict[str, dict[str, list[float]]] = {}
    for path, values in dofs.items():
        j = ld.joints[path]
        out[path] = {}
        for token in values:
            k = ld.dof_index(j, token)
            out[path][token] = [float(ld.lower[k]), float(ld.upper[k])]
    return out


def check(req: dict) -> dict:
    """Load, pose and (optionally) simulate one export; the measurements."""
    size = float(req.get("size", 1.0))
    ld = Loaded(req["usda"])
    m = ld.model
    poses = req.get("poses", [])
    out: dict = {
        "newton": newton.__version__,
        "warp": wp.__version__,
        "import_s": IMPORT_S,
        "load_s": ld.load_s,
        "nbody": int(m.body_count),
        "njoint": int(m.joint_count),
        "bodies": ld.bodies,
        "joints": ld.describe(),
        "limits": limits_by_token(ld, poses[0]["dofs"]) if poses else {},
        "gravity": m.gravity.numpy().reshape(-1, 3)[0].tolist(),
        "up_axis": str(ld.result.get("up_axis")),
        "body_mass": {p: float(m.body_mass.numpy()[b]) for p, b in ld.bodies.items()},
    }
    out.update(measure_fk(ld, poses, size))
    sim = req.get("simulate")
    if sim:
        ke = sim.get("limit_ke")
        run = (
            Loaded(req["usda"], pin_root=bool(sim.get("pin_root")), limit_ke=ke)
            if sim.get("pin_root") or ke is not None
            else ld
        )
        out["sim_limit_ke"] = float(run.model.joint_limit_ke.numpy().max(initial=0.0))
        out.update(simulate(run, float(sim["seconds"]), float(sim.get("dt", 1e-3)), size))
    return out


def main(request_paths: list[str]) -> None:
    """One JSON line per request file, in order (one interpreter start for all of them)."""
    wp.config.quiet = True
    for path in request_paths:
        with open(path, encoding="utf-8") as f:
            req = json.load(f)
        print(json.dumps(check(req)), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
