"""Run inside the MuJoCo venv (``mujoco[usd]``, not the package's environment; this file imports
neither ``usd_artbody`` nor ``pxr``): drop the demo's UsdPhysics export as a ragdoll.

    python mujoco_side.py REQUEST.json  ->  prints one JSON object

REQUEST: ``usda`` (a UsdPhysics export with a free root), ``seconds``, ``fps``, ``spin``
(rad/s about the root's first axis, to tip it over), ``timestep`` (s). MuJoCo's own USD importer
loads it; a floor plane is added normal to gravity at the lowest corner of the geoms' boxes;
the body's geoms collide with the floor only (its convex hulls overlap at the joints). Prints
``{"gravity", "floor", "finite", "warnings", "frames": [{body prim path: 4x4 world matrix,
column convention}]}``, one frame per 1/fps s (frame 0 before any step).
"""

from __future__ import annotations

import json
import sys

import mujoco
import numpy as np


def _quat_z_to(up: np.ndarray) -> list[float]:
    """The (w, x, y, z) rotation taking +Z to *up*."""
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(z, up)
    s, c = float(np.linalg.norm(axis)), float(np.dot(z, up))
    if s < 1e-12:
        return [1.0, 0.0, 0.0, 0.0] if c > 0 else [0.0, 1.0, 0.0, 0.0]
    half = np.arctan2(s, c) / 2
    return [float(np.cos(half)), *(np.sin(half) * axis / s).tolist()]


def _lowest(m: mujoco.MjModel, d: mujoco.MjData, up: np.ndarray) -> float:
    """The lowest corner (along *up*) of every geom's box, in world space."""
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    low = np.inf
    for g in range(m.ngeom):
        centre, half = m.geom_aabb[g, :3], m.geom_aabb[g, 3:]
        corners = (centre + signs * half) @ d.geom_xmat[g].reshape(3, 3).T + d.geom_xpos[g]
        low = min(low, float((corners @ up).min()))
    return 0.0 if not np.isfinite(low) else low


def _frame(m: mujoco.MjModel, d: mujoco.MjData) -> dict[str, list]:
    out = {}
    for b in range(1, m.nbody):
        mat = np.eye(4)
        mat[:3, :3] = d.xmat[b].reshape(3, 3)
        mat[:3, 3] = d.xpos[b]
        out[mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b)] = mat.tolist()
    return out


def main(request_path: str) -> None:
    req = json.loads(open(request_path, encoding="utf-8").read())
    spec = mujoco.MjSpec.from_file(req["usda"])
    for body in spec.bodies:
        for geom in body.geoms:
            geom.contype, geom.conaffinity = 1, 0  # the floor only
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    g = np.asarray(m.opt.gravity, dtype=float)
    up = -g / (np.linalg.norm(g) or 1.0)
    low = _lowest(m, d, up)
    floor = spec.worldbody.add_geom()
    floor.type = mujoco.mjtGeom.mjGEOM_PLANE
    floor.size = [1e4, 1e4, 1.0]
    floor.pos = (up * low).tolist()
    floor.quat = _quat_z_to(up)
    floor.contype, floor.conaffinity = 0, 1
    spec.option.timestep = float(req.get("timestep", 0.0005))
    m = spec.compile()
    d = mujoco.MjData(m)
    if m.njnt and m.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE:
        d.qvel[m.jnt_dofadr[0] + 3] = float(req.get("spin", 1.5))
    mujoco.mj_kinematics(m, d)
    frames = [_frame(m, d)]
    per_frame = max(1, round(1.0 / (float(req["fps"]) * m.opt.timestep)))
    for _ in range(round(float(req["seconds"]) * float(req["fps"]))):
        for _ in range(per_frame):
            mujoco.mj_step(m, d)
        frames.append(_frame(m, d))
    unstable = int(d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number)
    ok = unstable == 0 and all(np.isfinite(np.asarray(list(f.values()))).all() for f in frames)
    print(json.dumps({"gravity": g.tolist(), "floor": low, "finite": ok, "frames": frames}))


if __name__ == "__main__":
    main(sys.argv[1])
