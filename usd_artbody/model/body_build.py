"""A body from a skeleton description, and a body described as one.

:mod:`usd_artbody.model.skeleton_spec` holds the description as data; this module is where a
:class:`~usd_artbody.model.skeleton_spec.SkeletonSpec` meets a stage: :func:`build_body` authors
a new body from one, :func:`author_skeleton` puts a spec's joints into an existing, jointless
body, and :func:`spec_from_body` reads a body's rest skeleton back as a spec.
"""

from __future__ import annotations

import numpy as np
from pxr import Sdf, Usd, UsdGeom

from usd_artbody.kinematics.rig import Rig
from usd_artbody.kinematics.rotations import quat_conj, quat_mul, quat_rotate
from usd_artbody.model import schema as S
from usd_artbody.model.body import Body, author_joint
from usd_artbody.model.skeleton_spec import JointSpec, SkeletonSpec
from usd_artbody.stage.authoring import set_attr


def build_body(stage: Usd.Stage, spec: SkeletonSpec, name: str | None = None) -> Body:
    """Author a body with *spec*'s joints on *stage* (its edit layer) and return the Body.

    Joint ids are 1..n in the spec's order. *spec* must be valid (as
    :func:`~usd_artbody.model.skeleton_spec.from_json` makes it).
    """
    body = Body.create(
        stage, name or spec.name, up_axis=spec.up_axis, meters_per_unit=spec.meters_per_unit
    )
    author_skeleton(body, spec)
    return body


def author_skeleton(body: Body, spec: SkeletonSpec) -> None:
    """Author *spec*'s joints in *body*, which has none yet, on the stage's edit layer (positions
    as the spec gives them: see :meth:`SkeletonSpec.converted` for other units)."""
    pos, orient, length = spec.rest_frames()
    index = {j.name: i for i, j in enumerate(spec.joints)}
    paths: list[Sdf.Path] = []
    layer = body.layer
    with Sdf.ChangeBlock():
        for i, j in enumerate(spec.joints):
            if j.parent is None:
                pq, pp, ppath = np.array([1.0, 0, 0, 0]), np.zeros(3), body.path
            else:
                k = index[j.parent]
                pq, pp, ppath = orient[k], pos[k], paths[k]
            paths.append(ppath.AppendChild(j.name))
            inv = quat_conj(pq)
            ro = quat_mul(inv, orient[i])
            lo, hi = ([a for a, _ in j.limits], [b for _, b in j.limits]) if j.limits else ([], [])
            author_joint(
                layer,
                paths[i],
                i + 1,
                j.type,
                j.axis,
                j.rotation_order,
                lo,
                hi,
                float(length[i]),
                np.round(quat_rotate(inv, pos[i] - pp), 12) + 0.0,
                ro / np.linalg.norm(ro),
            )
        set_attr(layer, body.path, S.NEXT_JOINT_ID, Sdf.ValueTypeNames.Int, len(spec.joints) + 1)


def spec_from_body(body: Body) -> SkeletonSpec:
    """Describe a body's skeleton at rest as a :class:`SkeletonSpec` (explicit orients)."""
    rig = Rig.from_body(body)
    world_q, world_t = rig.rest_body_space()
    stage = body.stage
    up = "Z" if UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z else "Y"
    spec = SkeletonSpec(body.name, [], up, float(UsdGeom.GetStageMetersPerUnit(stage)))
    for i in range(rig.count):
        lo, hi = rig.limits_min[i], rig.limits_max[i]
        p = rig.parents[i]
        t = world_t[i]
        q = world_q[i]
        spec.joints.append(
            JointSpec(
                rig.names[i],
                None if p < 0 else rig.names[p],
                (float(t[0]), float(t[1]), float(t[2])),
                rig.types[i],
                rig.axes[i],
                rig.rotation_orders[i],
                [(float(a), float(b)) for a, b in zip(lo, hi, strict=True)] or None,
                None,
                (float(q[0]), float(q[1]), float(q[2]), float(q[3])),
                float(rig.link_lengths[i]),
            )
        )
    return spec


__all__ = ["author_skeleton", "build_body", "spec_from_body"]
