"""The project's own validators, registered with ``pxr.UsdValidation`` so ``artbody check``
(and any UsdValidation client in this process) runs them beside core, UsdGeom and UsdSkel's:

- ``artbody:UniqueJointIds`` — joint ids are unique in their body, positive, and below the
  body's ``artbody:nextJointId`` (ids are never reused);
- ``artbody:JointLimits`` — per-DOF limits have one entry per DOF and min <= max;
- ``artbody:PoseWithinLimits`` — the authored pose (default and every time sample) lies within
  the limits;
- ``artbody:SkinTraceable`` — every bound skin prim says where its faces came from: one source
  face index per face, no index twice; smooth skins have consistent influences;
- ``artbody:UsdSkelTopology`` — Skeleton joint paths form a valid topology (parents first),
  animations name known joints, joint indices of skinned meshes are in range.
"""

from __future__ import annotations

import numpy as np
from pxr import Sdf, Usd, UsdGeom, UsdSkel, UsdValidation

from usd_artbody.model import joint_types as jt
from usd_artbody.model import schema as S
from usd_artbody.stage.authoring import has_api

_E = UsdValidation.ValidationErrorType.Error


def _err(name: str, stage: Usd.Stage, path, message: str) -> UsdValidation.ValidationError:
    site = UsdValidation.ValidationErrorSite(stage, Sdf.Path(str(path)))
    return UsdValidation.ValidationError(name, _E, [site], message)


def _bodies(stage: Usd.Stage):
    return [p for p in stage.Traverse() if has_api(p, S.BODY_ROOT_API)]


def _joints(body: Usd.Prim):
    return [p for p in Usd.PrimRange(body) if has_api(p, S.JOINT_API)]


def unique_joint_ids(stage: Usd.Stage, *_args) -> list:
    out = []
    for body in _bodies(stage):
        nxt = body.GetAttribute(S.NEXT_JOINT_ID).Get()
        seen: dict[int, str] = {}
        for j in _joints(body):
            jid = j.GetAttribute(S.JOINT_ID).Get()
            if jid is None or jid <= 0:
                out.append(
                    _err(
                        "JointIdMissing",
                        stage,
                        j.GetPath(),
                        f"joint {j.GetPath()} has no positive artbody:id",
                    )
                )
                continue
            if jid in seen:
                out.append(
                    _err(
                        "JointIdDuplicate",
                        stage,
                        j.GetPath(),
                        f"joint id {jid} is used by {seen[jid]} and {j.GetPath()}",
                    )
                )
            seen[jid] = str(j.GetPath())
            if nxt is not None and jid >= nxt:
                out.append(
                    _err(
                        "JointIdNotBelowNext",
                        stage,
                        j.GetPath(),
                        f"joint id {jid} is not below artbody:nextJointId {nxt}",
                    )
                )
    return out


def _limits(j: Usd.Prim):
    jtype = j.GetAttribute(S.JOINT_TYPE).Get() or "ball"
    axis = j.GetAttribute(S.AXIS).Get() or "X"
    lo = np.asarray(j.GetAttribute(S.LIMITS_MIN).Get() or [], dtype=np.float64)
    hi = np.asarray(j.GetAttribute(S.LIMITS_MAX).Get() or [], dtype=np.float64)
    return jtype, axis, lo, hi


def joint_limits(stage: Usd.Stage, *_args) -> list:
    out = []
    for body in _bodies(stage):
        for j in _joints(body):
            jtype, _axis, lo, hi = _limits(j)
            if jtype not in jt.JOINT_TYPES:
                out.append(
                    _err(
                        "JointTypeUnknown",
                        stage,
                        j.GetPath(),
                        f"unknown artbody:jointType {jtype!r}",
                    )
                )
                continue
            n = jt.dof_count(jtype)
            if (lo.size or hi.size) and (lo.size != n or hi.size != n):
                out.append(
                    _err(
                        "JointLimitsCount",
                        stage,
                        j.GetPath(),
                        f"a {jtype} joint has {n} DOF(s) but {lo.size} min / {hi.size} max limits",
                    )
                )
            elif lo.size and np.any(lo > hi):
                out.append(
                    _err(
                        "JointLimitsOrder",
                        stage,
                        j.GetPath(),
                        f"a limit min exceeds its max ({lo.tolist()} / {hi.tolist()})",
                    )
                )
    return out


def pose_within_limits(stage: Usd.Stage, *_args) -> list:
    from usd_artbody.model.body import Joint

    out = []
    for body in _bodies(stage):
        for prim in _joints(body):
            jtype, _axis, lo, hi = _limits(prim)
            if jtype not in jt.JOINT_TYPES or lo.size != jt.dof_count(jtype) or lo.size == 0:
                continue
            j = Joint(prim)
            times: set[float] = set()
            for op in ("xformOp:translate", "xformOp:orient"):
                a = prim.GetAttribute(op)
                if a:
                    times.update(a.GetTimeSamples())
            for t in [None, *sorted(times)]:
                v = j.dof_values(t)
                bad = (v < lo - 1e-3) | (v > hi + 1e-3)
                if np.any(bad):
                    k = int(np.nonzero(bad)[0][0])
                    when = "default" if t is None else f"time {t:g}"
                    out.append(
                        _err(
                            "PoseOutsideLimits",
                            stage,
                            prim.GetPath(),
                            f"{j.dofs[k].name} = {v[k]:.4g} at {when} is outside "
                            f"[{lo[k]:g}, {hi[k]:g}]",
                        )
                    )
                    break
    return out


def skin_traceable(stage: Usd.Stage, *_args) -> list:
    out = []
    for prim in stage.Traverse():
        if not has_api(prim, S.SKIN_API) or not prim.IsA(UsdGeom.Mesh):
            continue
        mesh = UsdGeom.Mesh(prim)
        faces = len(mesh.GetFaceVertexCountsAttr().Get() or [])
        k = int(prim.GetAttribute(S.SKIN_INFLUENCES).Get() or 0)
        if k:
            n = len(mesh.GetPointsAttr().Get() or [])
            ji = prim.GetAttribute(S.SKIN_JOINT_INDICES).Get() or []
            jw = prim.GetAttribute(S.SKIN_JOINT_WEIGHTS).Get() or []
            if len(ji) != n * k or len(jw) != n * k:
                out.append(
                    _err(
                        "SkinInfluencesCount",
                        stage,
                        prim.GetPath(),
                        f"{n} points x {k} influences, but {len(ji)} indices and {len(jw)} weights",
                    )
                )
            continue
        attr = prim.GetAttribute(S.SOURCE_FACE_INDICES)
        idx = np.asarray(attr.Get() if attr else [], dtype=np.int64)
        if len(idx) != faces:
            out.append(
                _err(
                    "SkinNotTraceable",
                    stage,
                    prim.GetPath(),
                    f"{faces} faces but {len(idx)} artbody:sourceFaceIndices",
                )
            )
        elif len(np.unique(idx)) != len(idx):
            out.append(
                _err("SkinFaceTwice", stage, prim.GetPath(), "a source face index appears twice")
            )
    return out


def usdskel_topology(stage: Usd.Stage, *_args) -> list:
    out = []
    for prim in stage.Traverse():
        if prim.IsA(UsdSkel.Skeleton):
            joints = list(UsdSkel.Skeleton(prim).GetJointsAttr().Get() or [])
            ok, why = UsdSkel.Topology(joints).Validate()
            if not ok:
                out.append(_err("SkelTopology", stage, prim.GetPath(), why))
            for child in Usd.PrimRange(prim):
                if child.IsA(UsdSkel.Animation):
                    anim = list(UsdSkel.Animation(child).GetJointsAttr().Get() or [])
                    unknown = sorted(set(anim) - set(joints))
                    if unknown:
                        out.append(
                            _err(
                                "SkelAnimationJoints",
                                stage,
                                child.GetPath(),
                                f"animates unknown joints {unknown[:3]}",
                            )
                        )
        elif prim.IsA(UsdGeom.Mesh) and prim.HasAPI(UsdSkel.BindingAPI):
            b = UsdSkel.BindingAPI(prim)
            targets = b.GetSkeletonRel().GetTargets()
            skel = stage.GetPrimAtPath(targets[0]) if targets else None
            ji = b.GetJointIndicesPrimvar().Get() if b.GetJointIndicesPrimvar() else None
            if skel and ji is not None and len(ji):
                order = b.GetJointsAttr().Get() or UsdSkel.Skeleton(skel).GetJointsAttr().Get()
                if max(ji) >= len(order or []) or min(ji) < 0:
                    out.append(
                        _err(
                            "SkelJointIndexRange",
                            stage,
                            prim.GetPath(),
                            f"joint index {max(ji)} out of range ({len(order or [])} joints)",
                        )
                    )
    return out


VALIDATORS = {
    "artbody:UniqueJointIds": (unique_joint_ids, "joint ids unique, positive, below nextJointId"),
    "artbody:JointLimits": (joint_limits, "per-DOF limits: one per DOF, min <= max"),
    "artbody:PoseWithinLimits": (pose_within_limits, "authored poses within the limits"),
    "artbody:SkinTraceable": (skin_traceable, "every bound skin face traceable to its source"),
    "artbody:UsdSkelTopology": (usdskel_topology, "UsdSkel topology and joint indices valid"),
}
_registered = False


def register() -> list:
    """Register the validators with UsdValidation (once); returns them."""
    global _registered
    reg = UsdValidation.ValidationRegistry()
    if not _registered:
        for name, (fn, doc) in VALIDATORS.items():
            md = UsdValidation.ValidatorMetadata(
                name=name, doc=doc, keywords=["ArtBody"], schemaTypes=[], isSuite=False
            )
            reg.RegisterStageValidator(md, fn, [])
        _registered = True
    return [reg.GetOrLoadValidatorByName(n) for n in VALIDATORS]
