"""Run inside the MuJoCo venv (``mujoco[usd]==4.0.0``; not the package's environment): load a
UsdPhysics export with MuJoCo's own USD importer and measure it against our numbers.

    python physics_mujoco_check.py REQUEST.json  ->  prints one JSON object

REQUEST: ``usda``; ``poses``: a list of ``{"qpos": {joint prim path: value (rad / stage
units)}, "free": {body path: [x, y, z, qw, qx, qy, qz]}, "bodies": {body path: 4x4 world
matrix, column convention}}``; ``size`` (for relative position errors); optional
``simulate``: ``{"seconds": s, "pin_root": bool, "contacts": bool, "timestep": s}``.

Reports what MuJoCo built (bodies, joints by type, joint ranges), the largest FK errors
(position relative to size, angle in degrees) over the poses, and over the simulation (from
the rest pose, at rest) the largest excursion of any limited joint beyond its range.
"""

from __future__ import annotations

import json
import sys
import time

T0 = time.perf_counter()
import mujoco  # noqa: E402
import numpy as np  # noqa: E402

IMPORT_S = time.perf_counter() - T0


def _joint_info(m: mujoco.MjModel) -> dict:
    out = {}
    for j in range(m.njnt):
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) or f"#{j}"
        out[name] = {
            "type": int(m.jnt_type[j]),
            "body": mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, int(m.jnt_bodyid[j])),
            "limited": bool(m.jnt_limited[j]),
            "range": m.jnt_range[j].tolist(),
        }
    return out


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    r = a.T @ b
    c = np.clip((np.trace(r) - 1.0) / 2.0, -1.0, 1.0)
    return float(np.degrees(np.arccos(c)))


def main(request_path: str) -> None:
    req = json.loads(open(request_path, encoding="utf-8").read())
    t = time.perf_counter()
    spec = mujoco.MjSpec.from_file(req["usda"])
    m = spec.compile()
    d = mujoco.MjData(m)
    out: dict = {
        "mujoco": mujoco.__version__,
        "import_s": IMPORT_S,
        "load_s": time.perf_counter() - t,
        "nbody": int(m.nbody),
        "njnt": int(m.njnt),
        "joints": _joint_info(m),
        "timestep": float(m.opt.timestep),
        "gravity": m.opt.gravity.tolist(),
        "body_mass": {
            mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b): float(m.body_mass[b])
            for b in range(1, m.nbody)
        },
    }
    size = float(req.get("size", 1.0))
    pos_err = ang_err = 0.0
    worst = ""
    for pose in req.get("poses", []):
        d.qpos[:] = m.qpos0
        for name, value in pose["qpos"].items():
            j = m.joint(name)
            d.qpos[m.jnt_qposadr[j.id]] = value
        for body, q in pose.get("free", {}).items():
            j = int(m.body_jntadr[m.body(body).id])
            d.qpos[m.jnt_qposadr[j] : m.jnt_qposadr[j] + 7] = q
        mujoco.mj_kinematics(m, d)
        for body, mat in pose["bodies"].items():
            mat = np.asarray(mat)
            b = m.body(body).id
            e = float(np.abs(d.xpos[b] - mat[:3, 3]).max()) / size
            a = _angle_deg(d.xmat[b].reshape(3, 3), mat[:3, :3])
            if e > pos_err or a > ang_err:
                worst = body
            pos_err, ang_err = max(pos_err, e), max(ang_err, a)
    out.update(fk_pos_err_rel=pos_err, fk_ang_err_deg=ang_err, fk_worst_body=worst)
    sim = req.get("simulate")
    if sim:
        if sim.get("pin_root"):
            for b in spec.bodies:
                for j in list(b.joints):
                    if j.type == mujoco.mjtJoint.mjJNT_FREE:
                        spec.delete(j)
            m = spec.compile()
            d = mujoco.MjData(m)
        mujoco.mj_resetData(m, d)  # from the rest pose, at rest (not the last FK pose)
        if not sim.get("contacts", False):
            m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
        limited = [j for j in range(m.njnt) if m.jnt_limited[j]]
        adr = m.jnt_qposadr[limited]
        lo, hi = m.jnt_range[limited, 0], m.jnt_range[limited, 1]
        hinge = m.jnt_type[limited] == mujoco.mjtJoint.mjJNT_HINGE
        rot_ex = trans_ex = 0.0
        worst_j = ""
        reached = False
        final_rot = final_trans = 0.0
        if sim.get("timestep"):
            m.opt.timestep = float(sim["timestep"])
        steps = round(sim["seconds"] / m.opt.timestep)
        t = time.perf_counter()
        for _ in range(steps):
            mujoco.mj_step(m, d)
            q = d.qpos[adr]
            ex = np.maximum(np.maximum(lo - q, q - hi), 0.0)
            if not ex.size:
                continue
            reached = reached or bool(np.min(np.minimum(q - lo, hi - q)) <= 0.0)
            final_rot = float(np.degrees(ex[hinge]).max()) if hinge.any() else 0.0
            final_trans = float(ex[~hinge].max() / size) if (~hinge).any() else 0.0
            if final_rot > rot_ex or final_trans > trans_ex:
                worst = int(limited[int(np.argmax(ex))])
                worst_j = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, worst)
            rot_ex, trans_ex = max(rot_ex, final_rot), max(trans_ex, final_trans)
        out.update(
            sim_s=time.perf_counter() - t,
            sim_dt=float(m.opt.timestep),
            sim_steps=steps,
            sim_limited_joints=len(limited),
            sim_limit_excess_deg=rot_ex,
            sim_limit_excess_rel=trans_ex,
            sim_worst_joint=worst_j,
            sim_reached_a_limit=bool(reached),
            sim_final_excess_deg=final_rot,
            sim_final_excess_rel=final_trans,
            sim_finite=bool(np.isfinite(d.qpos).all()),
        )
    print(json.dumps(out))


if __name__ == "__main__":
    main(sys.argv[1])
