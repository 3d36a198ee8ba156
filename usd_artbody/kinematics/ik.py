"""Inverse kinematics: effector targets -> DOF values, within the joints' limits.

An :class:`Effector` asks for a point fixed in a joint's frame (the joint origin, any offset, or
``"end"``: the link end ``(linkLength, 0, 0)``) to reach a world position and, optionally, for
the joint frame to reach a world orientation. :func:`solve_ik` moves the DOFs of the joints from
a *root* joint down to each effector (by default each effector's whole chain up to its top
joint), never those of *pinned* joints, and never beyond a limit. Several effectors are solved
at once: effectors of one *priority* level share one weighted least-squares problem (their
*weight*); a higher level is solved first and a lower one only in its null space (Phillips,
Zhao & Badler, "Interactive real-time articulated figure manipulation using multiple kinematic
constraints", 1990, the paper's ref. 8; Siciliano & Slotine, 1991).

Methods
-------
``"dls"`` (default)
    Damped least squares with an analytic Jacobian read off the world frames (a rotation DOF
    contributes ``axis x (p - origin)``, a translation DOF its axis) and Levenberg-Marquardt
    adaptive damping ``lambda = mu * E + w``: ``E`` is half the squared residual of the level
    (Sugihara 2011, robust near singularities and for unreachable targets), ``w = damping *
    L**2`` (``L`` the chain length) a floor, and ``mu`` falls after each step that improved
    the pose and rises after a rejected one. Joint limits: DOFs the step would push through a
    limit are held at it and the step re-solved for the others (a clamping loop), and every
    step ends projected onto the limit box, so no limit is ever exceeded. DOFs starting on a
    limit start a few degrees inside it. A target within reach but not reached from the
    start pose (a local minimum against the limits) is retried from the middle of the limit
    box, then from pseudo-random in-limit poses (*restarts*, deterministic by *seed*).
    Priority levels join one at a time, each once the levels above it are within tolerance
    (or can improve no further); a step that disturbs a higher level through second-order
    effects of null-space motion is corrected by re-solving the higher levels at the trial
    pose. Steps are accepted lexicographically: a higher level never gets worse for a lower
    one (beyond its tolerance).
``"ccd"``
    Cyclic coordinate descent: one DOF at a time from the effectors up to the root, each set
    to the angle (or slide) that best moves the effector points toward their targets
    (weighted; an orientation target adds three points along the frame axes; priority levels
    become weight ratios of 1000), clamped to its limits. Simple and robust, but it converges
    linearly: use it with loose tolerances.

Units follow :mod:`usd_artbody.model.joint_types`: degrees and stage units. Target positions and
orientations are in world space (through the body prim's transform, which may carry a uniform
scale). Orientations are quaternions ``(w, x, y, z)``. Orientation residuals (radians) are
weighted by the chain length so that they compare with position residuals.

The per-chain set-up (which DOFs move which effector, the constant factors of every DOF's local
matrix, the propagation tables) is compiled once in an :class:`IKSolver`; :func:`solve_ik`
caches solvers per rig, so it can be called in a loop (build a new
:class:`~usd_artbody.kinematics.rig.Rig`
after editing a body, as for :meth:`Rig.fk`). :func:`solve_trajectory` solves many frames,
each warm-started from the previous one.
"""

from __future__ import annotations

import math
import weakref
from collections import OrderedDict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from usd_artbody.errors import ModelError
from usd_artbody.kinematics.dof_map import jump_pointers
from usd_artbody.kinematics.rotations import AXIS_INDEX, quat_to_matrix

if TYPE_CHECKING:  # pragma: no cover
    from usd_artbody.kinematics.rig import Rig

_DEG = math.pi / 180.0
_METHODS = ("dls", "ccd")
_MU0 = 0.1  # initial Levenberg-Marquardt factor
_CORRECTIONS = 3  # second-order corrections tried for a rejected multi-level step
_CLAMP_PASSES = 1  # re-solves of the clamping loop
_NUDGE_DEGREES = 20.0  # a DOF starting on a limit starts this far inside (or a quarter range)
_NUDGE_LENGTHS = 0.05  # the same for slides, in chain lengths
_STEP_DEGREES = 45.0  # largest rotation of one DOF in one DLS step
_STEP_LENGTHS = 0.3  # largest slide of one DOF in one DLS step, in chain lengths

# A rotation about coordinate axis a as a 4x4 matrix: B + cos(g) C + sin(g) S.
_B4 = np.zeros((3, 4, 4))
_C4 = np.zeros((3, 4, 4))
_S4 = np.zeros((3, 4, 4))
for _a in range(3):
    _b, _c = (_a + 1) % 3, (_a + 2) % 3
    _B4[_a, _a, _a] = _B4[_a, 3, 3] = 1.0
    _C4[_a, _b, _b] = _C4[_a, _c, _c] = 1.0
    _S4[_a, _c, _b] = 1.0
    _S4[_a, _b, _c] = -1.0


# -- public data ---------------------------------------------------------------------------------
@dataclass
class Effector:
    """One IK target: a point of joint *joint*'s frame should reach *position* (world space).

    Parameters
    ----------
    joint
        Index of the joint (in the rig's depth-first order) or its name.
    position
        Target position ``(3,)``, world space.
    orientation
        Optional target orientation of the joint frame: a quaternion ``(w, x, y, z)``, world
        space (need not be normalised). None: position only.
    weight
        Relative weight (> 0) among the effectors of one priority level.
    priority
        Levels with a higher number are solved first; lower levels only use the freedom left
        (the null space of the higher ones). Default 0.
    point
        The effector point in the joint frame: ``(x, y, z)``, or ``"end"`` for the link end
        ``(linkLength, 0, 0)``. Default: the joint origin.
    """

    joint: int | str
    position: np.ndarray
    orientation: np.ndarray | None = None
    weight: float = 1.0
    priority: int = 0
    point: np.ndarray | str = field(default_factory=lambda: np.zeros(3))


@dataclass
class IKResult:
    """The outcome of :func:`solve_ik`.

    Attributes
    ----------
    values
        The flat DOF vector ``(ndof,)`` of the pose found, within every limit; the closest
        pose found when the targets were not reached.
    reached
        Whether every effector is within the position (and orientation) tolerance.
    error
        ``(E, 2)``, per effector in the order given: position error (stage units) and
        orientation error (degrees; 0 without an orientation target).
    iterations
        DLS steps tried (or CCD sweeps), summed over restarts.
    message
        ``"reached"``, or what stands in the way, e.g. ``"target is 0.123 beyond reach of
        joints shoulder..hand (chain length 1.5)"``.
    restarts
        DLS restarts from pseudo-random poses used.
    """

    values: np.ndarray
    reached: bool
    error: np.ndarray
    iterations: int
    message: str
    restarts: int = 0

    @property
    def position_error(self) -> np.ndarray:
        """Position error of each effector (stage units)."""
        return self.error[:, 0]

    @property
    def orientation_error(self) -> np.ndarray:
        """Orientation error of each effector (degrees)."""
        return self.error[:, 1]


# -- compiled chain ------------------------------------------------------------------------------
def _joint_elements(jtype: str, axis: str, order: str, k: int) -> list[tuple[str, int, int]]:
    """The elementary factors of a joint's local matrix after its rest transform, in product
    order, as (kind, coordinate axis, DOF index); mirrors :class:`~.dof_map.DofMap`."""
    a = AXIS_INDEX[axis]
    ball = [("rot", AXIS_INDEX[ch], AXIS_INDEX[ch]) for ch in reversed(order)]
    if jtype == "revolute":
        return [("rot", a, k)]
    if jtype == "prismatic":
        return [("trans", a, k)]
    if jtype == "cylindrical":
        return [("trans", a, k + 1), ("rot", a, k)]
    if jtype == "universal":
        return [("rot", a, k), ("rot", (a + 1) % 3, k + 1)]
    if jtype == "ball":
        return [(kind, ax, k + d) for kind, ax, d in ball]
    if jtype == "free":
        trans = [("trans", i, k + i) for i in range(3)]
        return trans + [(kind, ax, k + 3 + d) for kind, ax, d in ball]
    return [("fixed", 0, -1)]


def _point(point: np.ndarray | Sequence[float] | str) -> np.ndarray | str:
    """An effector point as :class:`Effector` takes it: ``"end"``/``"origin"`` or an array."""
    return point if isinstance(point, str) else np.asarray(point, dtype=np.float64)


def _joint_index(rig: Rig, joint: int | str, what: str) -> int:
    if isinstance(joint, str):
        if joint in rig.names:
            return rig.names.index(joint)
        raise ModelError(f"{what}: no joint named {joint!r}")
    if isinstance(joint, (int, np.integer)) and not isinstance(joint, bool):
        j = int(joint)
        if 0 <= j < rig.count:
            return j
        raise ModelError(f"{what}: joint index {j} out of range (0..{rig.count - 1})")
    raise ModelError(f"{what}: expected a joint index or name, got {joint!r}")


class IKSolver:
    """IK for a fixed set of effector joints on a rig: compile once, solve many times.

    Parameters
    ----------
    rig
        The body's :class:`~usd_artbody.kinematics.rig.Rig`.
    joints
        The effector joints (indices or names), in the order effectors will be given to
        :meth:`solve`; a joint may appear more than once (several points on one joint).
    root
        Only joints from *root* (inclusive) down to each effector move; *root* must be an
        ancestor of (or equal to) every effector joint. None: each effector's whole chain up
        to its top joint.
    pinned
        Joints (indices or names) whose DOFs never change.

    Every DOF is one factor ``F0 + cos(v) Fc + sin(v) Fs + v Ft`` of its joint's local matrix
    (constant 4x4 matrices; the joint's rest transform folded into its first factor), so the
    factors of all moving DOFs are one batched product and their world frames a few
    pointer-jumping rounds. Joints that never move are evaluated once per solve.
    """

    def __init__(
        self,
        rig: Rig,
        joints: Sequence[int | str],
        *,
        root: int | str | None = None,
        pinned: Iterable[int | str] = (),
    ) -> None:
        self.rig = rig
        parents = np.asarray(rig.parents)
        self.joints = tuple(_joint_index(rig, j, "effector joint") for j in joints)
        if not self.joints:
            raise ModelError("IK needs at least one effector")
        self.root = None if root is None else _joint_index(rig, root, "root")
        self.pinned = frozenset(_joint_index(rig, j, "pinned joint") for j in pinned)
        off = rig.dof_offsets
        self.ndof = int(off[-1])

        # The joints moving each effector (root .. effector), and the joints FK needs.
        paths: list[list[int]] = []
        for j in self.joints:
            path = [j]
            while parents[path[-1]] >= 0:
                path.append(int(parents[path[-1]]))
            path.reverse()
            if self.root is not None:
                if self.root not in path:
                    raise ModelError(
                        f"root joint {rig.names[self.root]!r} is not an ancestor of effector "
                        f"joint {rig.names[j]!r}"
                    )
                path = path[path.index(self.root) :]
            paths.append(path)
        self.paths = paths
        moving = [[i for i in p if i not in self.pinned and off[i + 1] > off[i]] for p in paths]
        for j, movers in zip(self.joints, moving, strict=True):
            if not movers:
                raise ModelError(f"no joint can move effector joint {rig.names[j]!r}")
        moving_all = sorted(set().union(*map(set, moving)))
        needed: set[int] = set()
        for j in self.joints:
            i = j
            while i >= 0:
                needed.add(i)
                i = int(parents[i])
        dynamic: dict[int, bool] = {}  # the joint or an ancestor moves
        for i in sorted(needed):
            p = int(parents[i])
            dynamic[i] = i in moving_all or (p >= 0 and dynamic[p])
        dyn_joints = [i for i in sorted(needed) if dynamic[i]]
        anchors = sorted(
            {int(parents[i]) for i in dyn_joints if parents[i] >= 0 and not dynamic[parents[i]]}
        )
        self._anchor_joints = np.array(anchors, dtype=np.int64)

        # Elements: one per DOF (one for a DOF-less joint) of the dynamic joints, then the
        # anchors (static parents, their world frames written once per solve), then identity.
        rest_r = quat_to_matrix(rig.rest_orient)
        elems_of = {
            i: _joint_elements(rig.types[i], rig.axes[i], rig.rotation_orders[i], int(off[i]))
            for i in dyn_joints
        }
        m = sum(len(v) for v in elems_of.values())
        anchor_row = {a: m + k for k, a in enumerate(anchors)}
        last_elem: dict[int, int] = {}
        elem_parent: list[int] = []
        elem_dof: list[int] = []
        elem_axis: list[int] = []
        elem_rot: list[bool] = []
        elem_joint: list[int] = []
        factors: list[np.ndarray] = []
        dof_elem: dict[int, int] = {}
        for i in dyn_joints:
            fixed = np.eye(4)
            fixed[:3, :3] = rest_r[i]
            fixed[:3, 3] = rig.rest_translate[i]
            p = int(parents[i])
            parent = -1 if p < 0 else (last_elem[p] if dynamic[p] else anchor_row[p])
            for e, (kind, ax, dof) in enumerate(elems_of[i]):
                pre = fixed if e == 0 else np.eye(4)
                f = np.zeros((4, 4, 4))
                if kind == "rot":
                    f[0], f[1], f[2] = pre @ _B4[ax], pre @ _C4[ax], pre @ _S4[ax]
                else:
                    f[0] = pre
                    if kind == "trans":
                        f[3, :3, 3] = pre[:3, ax]
                idx = len(elem_dof)
                elem_parent.append(parent)
                parent = idx
                elem_dof.append(dof if dof >= 0 else self.ndof)
                elem_axis.append(ax)
                elem_rot.append(kind == "rot")
                elem_joint.append(i)
                factors.append(f.reshape(4, 16))
                if dof >= 0:
                    dof_elem[dof] = idx
            last_elem[i] = parent
        self._m = m
        self._factors = np.array(factors).reshape(m, 4, 16)
        self._elem_dof = np.array(elem_dof, dtype=np.int64)
        self._rounds = jump_pointers(np.array(elem_parent + [-1] * len(anchors), dtype=np.int64))
        self._rows = m + len(anchors) + 1
        self._anchor_rows = np.array([anchor_row[a] for a in anchors], dtype=np.int64)
        eff_elem = np.array([last_elem[j] for j in self.joints], dtype=np.int64)

        # Columns: the moving DOFs, in element order (parents first).
        cols = sorted(
            (dof_elem[d], d) for i in moving_all for d in range(int(off[i]), int(off[i + 1]))
        )
        self.cols = np.array([d for _, d in cols], dtype=np.int64)
        """Flat DOF indices of the moving DOFs (the solver's columns), parents first."""
        col_elem = np.array([e for e, _ in cols], dtype=np.int64)
        self._col_elem = col_elem
        self._col_rot = np.array([elem_rot[e] for e in col_elem], dtype=bool)
        self._has_trans = bool((~self._col_rot).any())
        col_joint = np.array([elem_joint[e] for e in col_elem], dtype=np.int64)
        self._mask = np.array([np.isin(col_joint, mv) for mv in moving]).reshape(
            len(self.joints), len(cols)
        )  # [e, k]: column k moves effector e
        # Gather indices into the flat frame buffer: each column's axis (a_k) and its
        # components permuted by 1 and 2, and its origin permuted by 1 and 2, for axis x (p - o).
        col_axis = np.array([elem_axis[e] for e in col_elem], dtype=np.int64)
        self._col_axis = col_axis
        base = col_elem * 16
        i3 = np.arange(3)[:, None]
        self._gather = np.stack(
            [
                base + 4 * i3 + col_axis,
                base + 4 * ((i3 + 1) % 3) + col_axis,
                base + 4 * ((i3 + 2) % 3) + col_axis,
                base + 4 * ((i3 + 1) % 3) + 3,
                base + 4 * ((i3 + 2) % 3) + 3,
            ]
        )  # (5, 3, K)
        # Effector frames: rows of the 3x4 block permuted by 0, 1, 2; and the 3x3 rotation.
        rows3 = np.arange(3)
        perm = (rows3[:, None] + rows3[None, :]) % 3  # [shift, i]
        self._eff_gather = (
            eff_elem[:, None, None, None] * 16 + 4 * perm[None, :, :, None] + np.arange(4)
        )  # (E, 3, 3, 4)
        self._eff_rot_gather = eff_elem[:, None, None] * 16 + 4 * rows3[:, None] + rows3

        # Limits (inf: unlimited).
        lo = np.full(self.ndof, -np.inf)
        hi = np.full(self.ndof, np.inf)
        for i in range(rig.count):
            if rig.limits_min[i].size:
                lo[off[i] : off[i + 1]] = rig.limits_min[i]
                hi[off[i] : off[i + 1]] = rig.limits_max[i]
        self.lo_all, self.hi_all = lo, hi
        self.lo, self.hi = lo[self.cols], hi[self.cols]

        # Reach of each chain (without the effector point): rigid lengths and slide ranges.
        from usd_artbody.model import joint_types as jt

        self._reach_rigid = np.array(
            [sum(float(np.linalg.norm(rig.rest_translate[i])) for i in p[1:]) for p in paths]
        )
        slide = np.zeros(len(paths))
        for e, chain in enumerate(paths):
            for i in chain:
                dofs = jt.dofs_of(rig.types[i], rig.axes[i])
                for d, dof_kind in zip(range(int(off[i]), int(off[i + 1])), dofs, strict=True):
                    if not dof_kind.rotational:
                        slide[e] += max(abs(lo[d]), abs(hi[d]))
        self._reach_slide = slide
        # Chain bases: the root joint's origin (its slides at zero), constant during a solve.
        self._base_local = np.array([rig.rest_translate[p[0]] for p in paths])
        self._base_parent = [int(parents[p[0]]) for p in paths]

        # The body transform (uniform scale only): targets go to body space.
        root_m = np.asarray(rig.root_matrix, dtype=np.float64)
        r3 = root_m[:3, :3]
        norms = np.linalg.norm(r3, axis=0)
        scale = float(norms.mean())
        if not (scale > 0 and np.allclose(norms, scale, rtol=1e-6)):
            raise ModelError("IK needs a body transform with a uniform scale")
        self.scale = scale
        self._root_rot = r3 / scale
        self._root_t = root_m[:3, 3].copy()
        self._layouts: dict[tuple, _Layout] = {}

    @property
    def dof_count(self) -> int:
        """Number of DOFs the solver moves."""
        return len(self.cols)

    # -- evaluation --------------------------------------------------------------------------
    def _world(self, full: np.ndarray, buf: np.ndarray, coef: np.ndarray) -> np.ndarray:
        """Body-space frames ``(rows, 4, 4)`` of the elements, from padded DOF values."""
        x = full[self._elem_dof]
        ang = x * _DEG
        np.cos(ang, out=coef[:, 0, 1])
        np.sin(ang, out=coef[:, 0, 2])
        coef[:, 0, 3] = x
        np.matmul(coef, self._factors, out=buf[: self._m].reshape(self._m, 1, 16))
        a = buf
        for anc in self._rounds:
            a = a[anc] @ a
        return a

    def _layout(self, effectors: Sequence[Effector]) -> _Layout:
        """The per-effector-set arrays (points, weights, priorities, orientation rows),
        cached by their values."""
        rig = self.rig
        if len(effectors) != len(self.joints):
            raise ModelError(
                f"this solver was compiled for {len(self.joints)} effector(s), got {len(effectors)}"
            )
        key_parts = []
        for e, (eff, j) in enumerate(zip(effectors, self.joints, strict=True)):
            if eff.joint != j and _joint_index(rig, eff.joint, "effector joint") != j:
                raise ModelError(
                    f"effector {e} is on joint {eff.joint!r}; the solver expects {rig.names[j]!r}"
                )
            pt = eff.point
            if isinstance(pt, str):
                if pt != "end":
                    raise ModelError(f"effector point must be (x, y, z) or 'end', not {pt!r}")
                ptk: tuple = (float(rig.link_lengths[j]), 0.0, 0.0)
            else:
                ptk = tuple(np.asarray(pt, dtype=np.float64).reshape(-1).tolist())
                if len(ptk) != 3 or not all(math.isfinite(v) for v in ptk):
                    raise ModelError(f"effector point must be 3 finite numbers, got {pt!r}")
            w = eff.weight
            if not (isinstance(w, (int, float, np.number)) and w > 0 and math.isfinite(w)):
                raise ModelError(f"effector weight must be a positive number, got {w!r}")
            key_parts.append((ptk, float(w), int(eff.priority), eff.orientation is not None))
        key = tuple(key_parts)
        lay = self._layouts.get(key)
        if lay is None:
            if len(self._layouts) > 64:
                self._layouts.clear()
            lay = self._layouts[key] = _Layout(self, key)
        return lay

    def _bases(self, buf: np.ndarray, values0: np.ndarray) -> np.ndarray:
        """World positions ``(E, 3)`` of the chain bases (root origins, slides at zero)."""
        out = np.empty((len(self.joints), 3))
        world = None
        for e, p in enumerate(self._base_parent):
            if p < 0:
                out[e] = self._base_local[e]
                continue
            hit = np.nonzero(self._anchor_joints == p)[0]
            if hit.size:
                frame = buf[self._anchor_rows[hit[0]]]
            else:  # a pinned root's parent
                if world is None:
                    world = self.rig.fk(values0, space="body")
                frame = world[p]
            out[e] = frame[:3, :3] @ self._base_local[e] + frame[:3, 3]
        return (out @ self._root_rot.T) * self.scale + self._root_t

    # -- solving -----------------------------------------------------------------------------
    def solve(
        self,
        values0: np.ndarray | None,
        effectors: Sequence[Effector],
        *,
        method: Literal["dls", "ccd"] = "dls",
        tolerance: float | None = None,
        orientation_tolerance: float = 1e-3,
        max_iterations: int | None = None,
        damping: float = 1e-4,
        restarts: int = 3,
        seed: int = 0,
    ) -> IKResult:
        """Solve for *effectors* (on the compiled joints, same order) from pose *values0*.

        See :func:`solve_ik` for the parameters.
        """
        if method not in _METHODS:
            raise ModelError(f"unknown IK method {method!r} (expected 'dls' or 'ccd')")
        if max_iterations is None:
            max_iterations = 100 if method == "dls" else 500
        if max_iterations < 1:
            raise ModelError("max_iterations must be at least 1")
        prob = _Problem(self, values0, effectors, tolerance, orientation_tolerance, damping)
        theta0 = prob.full[self.cols]
        run = prob.run_ccd if method == "ccd" else prob.run_dls
        theta, st, iters = run(theta0, max_iterations, nudge=True)
        used = 0
        # Restart when the highest priority level (within reach) is not reached: lower
        # levels may simply conflict with it.
        if st.level_costs[0] != 0.0 and not prob.beyond.any() and restarts > 0:
            rng = np.random.default_rng(seed)
            for attempt in range(restarts):
                used += 1
                start = prob.random_pose(rng, theta0, centre=attempt == 0)
                t2, s2, it2 = run(start, max_iterations)
                iters += it2
                if s2.reached or _better(s2.level_costs, st.level_costs, prob.eq_slack):
                    theta, st = t2, s2
                if st.level_costs[0] == 0.0:
                    break
        return prob.result(theta, st, iters, used)

    def trajectory(
        self,
        values0: np.ndarray | None,
        frames: Sequence[Sequence[Effector]] | None = None,
        *,
        positions: np.ndarray | None = None,
        points: Sequence[np.ndarray | str] | None = None,
        tolerance: float | None = None,
        orientation_tolerance: float = 1e-3,
        max_iterations: int = 30,
        damping: float = 1e-4,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Solve frame after frame by DLS, each from the previous frame's solution.

        Give either *frames* (per frame, effectors on the compiled joints) or *positions*
        ``(F, E, 3)`` (``(F, 3)`` for one effector): position targets for the compiled joints'
        *points* (default: the joint origins). Returns the poses ``(F, ndof)`` and whether each
        frame reached its targets ``(F,)``.
        """
        ne = len(self.joints)
        if positions is not None:
            pos = np.asarray(positions, dtype=np.float64)
            if pos.ndim == 2:
                pos = pos[:, None, :]
            if pos.ndim != 3 or pos.shape[1:] != (ne, 3):
                raise ModelError(
                    f"trajectory targets must have shape (F, {ne}, 3), got {np.shape(positions)}"
                )
            pts = list(points) if points is not None else [np.zeros(3)] * ne
            if len(pts) != ne:
                raise ModelError(f"trajectory needs {ne} effector point(s), got {len(pts)}")
            count = pos.shape[0]
            first = [Effector(j, pos[0, e], point=pts[e]) for e, j in enumerate(self.joints)]
        elif frames is not None:
            frame_lists = [list(f) for f in frames]
            count = len(frame_lists)
            first = frame_lists[0] if count else []
        else:
            raise ModelError("a trajectory needs frames or positions")
        out = np.empty((count, self.ndof))
        ok = np.zeros(count, dtype=bool)
        if count == 0:
            return out, ok
        prob = _Problem(self, values0, first, tolerance, orientation_tolerance, damping)
        theta = prob.full[self.cols]
        out[:] = prob.full[:-1]
        thetas = np.empty((count, len(self.cols)))
        kin = None
        for f in range(count):
            if f:
                if positions is not None:
                    prob.set_positions(pos[f])
                else:
                    prob.set_targets(frame_lists[f])
            theta, st, _ = prob.run_dls(theta, max_iterations, kin=kin)
            kin = st.kin
            thetas[f] = theta
            ok[f] = st.reached
        out[:, self.cols] = thetas
        return out, ok


class _Layout:
    """Arrays of one effector set on a solver: points, row weights, Jacobian scalings and
    the priority levels."""

    def __init__(self, s: IKSolver, key: tuple) -> None:
        ne = len(key)
        pts = np.zeros((ne, 4, 1))
        pts[:, 3] = 1.0
        pts[:, :3, 0] = [k[0] for k in key]
        weights = np.array([k[1] for k in key])
        prios = np.array([k[2] for k in key], dtype=np.int64)
        has_ori = np.array([k[3] for k in key], dtype=bool)
        self.pts4 = pts[:, None]  # (E, 1, 4, 1)
        self.weights, self.prios, self.has_ori = weights, prios, has_ori
        self.ori_idx = np.nonzero(has_ori)[0]
        point_len = np.linalg.norm(pts[:, :3, 0], axis=1)
        rigid = s._reach_rigid + point_len
        self.length_b = float(rigid.max()) if rigid.max() > 0 else 1.0  # body units
        self.length = self.length_b * s.scale
        self.reach = (rigid + s._reach_slide) * s.scale
        sw = np.sqrt(weights)
        lb = self.length_b
        self.row_w = np.concatenate([np.repeat(sw, 3), np.repeat(sw[self.ori_idx] * lb, 3)])
        mask = s._mask.astype(np.float64)
        rot = s._col_rot
        # The Jacobian is per radian (rotations) and per unit (slides).
        self.rs = (mask * rot)[:, None, :] * sw[:, None, None]  # (E, 1, K)
        self.ts = (mask * ~rot)[:, None, :] * sw[:, None, None]
        self.ro = (mask[self.ori_idx] * rot)[:, None, :] * (sw[self.ori_idx] * lb)[:, None, None]
        self.col_unit = np.where(rot, 1.0 / _DEG, 1.0)
        self.nudge = np.where(rot, _NUDGE_DEGREES, _NUDGE_LENGTHS * lb)
        self.cap = np.where(rot, 1.0 / _STEP_DEGREES, 1.0 / (_STEP_LENGTHS * lb))
        # Priority levels, highest first: their effectors, and their residual rows, which
        # the multi-level solve reorders (perm) into contiguous slices.
        self.level_effs: list[np.ndarray] = []
        order: list[int] = []
        self.levels: list[slice] = []
        for lv in sorted(set(prios.tolist()), reverse=True):
            effs = np.nonzero(prios == lv)[0]
            rows = [3 * e + i for e in effs for i in range(3)]
            for e in effs:
                if has_ori[e]:
                    o = int(np.searchsorted(self.ori_idx, e))
                    rows += [3 * ne + 3 * o + i for i in range(3)]
            self.levels.append(slice(len(order), len(order) + len(rows)))
            order += sorted(rows)
            self.level_effs.append(effs)
        self.perm = None if order == sorted(order) else np.array(order, dtype=np.int64)
        if self.perm is not None:
            self.row_w = self.row_w[self.perm]
        self.level_eyes = [np.eye(sl.stop - sl.start) for sl in self.levels]
        self.eye_k = np.eye(len(s.cols))
        self.single = len(self.levels) == 1
        self.n_rows = len(self.row_w)


# -- one solve: targets, residuals, iterations ---------------------------------------------------
@dataclass
class _Kin:
    """What one pose gives: effector points, frames and the weighted Jacobian."""

    points: np.ndarray  # (E, 3) body space
    frames: np.ndarray | None  # (Eo, 3, 3) rotations of the effectors with orientation
    jac: np.ndarray  # (R, K), per radian / unit


@dataclass
class _State:
    kin: _Kin
    resid: np.ndarray  # (R,) weighted
    pos_err: np.ndarray  # (E,) world units
    ori_err: np.ndarray  # (E,) degrees
    level_costs: list[float]  # per level, 0 for a level within tolerance
    raw_costs: list[float]
    reached: bool


def _better(new: Sequence[float], old: Sequence[float], slack: float) -> bool:
    """Lexicographic comparison of level costs, highest priority first."""
    for a, b in zip(new, old, strict=True):
        if abs(a - b) <= slack + 1e-9 * max(a, b):
            continue
        return a < b
    return False


def _improved(new: Sequence[float], old: Sequence[float], rel: float) -> bool:
    """Whether level costs *new* improve on *old* by more than the fraction *rel* at the
    first level where they differ (levels within tolerance count as 0)."""
    for a, b in zip(new, old, strict=True):
        if a == b == 0.0:
            continue
        return a < b * (1.0 - rel)
    return False


class _Problem:
    """Targets and buffers of one solve (or one trajectory) on an :class:`IKSolver`."""

    def __init__(
        self,
        solver: IKSolver,
        values0: np.ndarray | None,
        effectors: Sequence[Effector],
        tolerance: float | None,
        orientation_tolerance: float,
        damping: float,
    ) -> None:
        self.s = s = solver
        effectors = list(effectors)
        self.lay = lay = s._layout(effectors)
        if values0 is None:
            v0 = np.zeros(s.ndof)
        else:
            v0 = np.asarray(values0, dtype=np.float64)
            if v0.shape != (s.ndof,):
                raise ModelError(f"values0 must have shape ({s.ndof},), got {v0.shape}")
            if not np.isfinite(v0).all():
                raise ModelError("values0 must be finite numbers")
        self.full = np.append(np.minimum(np.maximum(v0, s.lo_all), s.hi_all), 0.0)
        self.buf = np.zeros((s._rows, 4, 4))
        self.buf[-1] = np.eye(4)
        if s._anchor_joints.size:
            self.buf[s._anchor_rows] = s.rig.fk(self.full[:-1], space="body")[s._anchor_joints]
        self.coef = np.ones((s._m, 1, 4))
        self.tol = 1e-5 * lay.length if tolerance is None else float(tolerance)
        self.otol = float(orientation_tolerance)
        if not (self.tol > 0 and self.otol > 0):
            raise ModelError("tolerances must be positive")
        damping = float(damping)
        if not damping >= 0:
            raise ModelError("damping must be >= 0")
        self.tol_body = self.tol / s.scale
        self.w_bias = damping * lay.length_b**2
        self.eq_slack = 1e-3 * self.tol_body**2
        self.bases = s._bases(self.buf, self.full[:-1])  # fixed while solving
        self.set_targets(effectors)

    # -- targets ----------------------------------------------------------------------------
    def set_targets(self, effectors: Sequence[Effector]) -> None:
        """New targets for the same effector set."""
        lay = self.lay
        if len(effectors) != len(lay.has_ori):
            raise ModelError("every frame needs the same effectors")
        try:
            pos = np.array([e.position for e in effectors], dtype=np.float64)
        except (TypeError, ValueError):
            raise ModelError("effector positions must be 3 numbers each") from None
        if pos.shape != (len(effectors), 3) or not np.isfinite(pos).all():
            raise ModelError("effector positions must be 3 finite numbers each")
        self.set_positions(pos)
        ori = [e.orientation for e in effectors]
        if [o is not None for o in ori] != lay.has_ori.tolist():
            raise ModelError("every frame needs the same orientation targets")
        if lay.ori_idx.size:
            try:
                q = np.array([ori[e] for e in lay.ori_idx], dtype=np.float64)
            except (TypeError, ValueError):
                raise ModelError("an orientation must be a quaternion (w, x, y, z)") from None
            if q.shape != (len(lay.ori_idx), 4) or not np.isfinite(q).all():
                raise ModelError("an orientation must be a quaternion (w, x, y, z)")
            norm = np.linalg.norm(q, axis=1)
            if np.any(norm < 1e-9):
                raise ModelError("an orientation must not be a zero quaternion")
            self.rot_t = self.s._root_rot.T @ quat_to_matrix(q / norm[:, None])
        else:
            self.rot_t = np.zeros((0, 3, 3))

    def set_positions(self, pos: np.ndarray) -> None:
        """New target positions ``(E, 3)`` (world space), and which lie beyond reach."""
        s = self.s
        self.targets_world = pos
        self.targets = ((pos - s._root_t) @ s._root_rot) / s.scale
        self.dist = np.sqrt(((pos - self.bases) ** 2).sum(axis=1))
        self.beyond = self.dist > self.lay.reach + self.tol

    # -- kinematics -------------------------------------------------------------------------
    def kin(self, theta: np.ndarray) -> _Kin:
        s, lay = self.s, self.lay
        full = self.full
        full[s.cols] = theta
        wf = s._world(full, self.buf, self.coef).reshape(-1)
        g = wf[s._gather]  # (5, 3, K)
        pp = wf[s._eff_gather] @ lay.pts4  # (E, 3 shifts, 3, 1): p, p[i + 1], p[i + 2]
        # axis x (p - o), component i: a[i+1] (p - o)[i+2] - a[i+2] (p - o)[i+1]
        prod = g[1:3] * (pp[:, 2:0:-1] - g[4:2:-1])  # (E, 2, 3, K)
        jp = prod[:, 0] - prod[:, 1]
        jp *= lay.rs
        if s._has_trans:
            jp += g[0] * lay.ts
        jac = jp.reshape(-1, jp.shape[-1])
        frames = None
        if lay.ori_idx.size:
            frames = wf[s._eff_rot_gather[lay.ori_idx]]
            jac = np.concatenate([jac, (g[0] * lay.ro).reshape(-1, jp.shape[-1])])
        if lay.perm is not None:
            jac = jac[lay.perm]
        return _Kin(pp[:, 0, :, 0], frames, jac)

    def state(self, kin: _Kin) -> _State:
        lay = self.lay
        d = self.targets - kin.points
        pos_err = np.sqrt((d * d).sum(axis=1)) * self.s.scale
        ori_err = np.zeros(len(d))
        ok = pos_err <= self.tol
        if kin.frames is not None:
            rv, ang = _rotvec(self.rot_t @ np.swapaxes(kin.frames, 1, 2))
            resid = np.concatenate([d.reshape(-1), rv.reshape(-1)])
            ori_err[lay.ori_idx] = np.degrees(ang)
            ok[lay.ori_idx] &= ori_err[lay.ori_idx] <= self.otol
        else:
            resid = d.reshape(-1)
        if lay.perm is not None:
            resid = resid[lay.perm]
        resid *= lay.row_w
        reached = bool(ok.all())
        if lay.single:
            raw = [float(resid @ resid)]
            level = [0.0 if reached else raw[0]]
        else:
            raw = [float(resid[sl] @ resid[sl]) for sl in lay.levels]
            level = [
                0.0 if ok[effs].all() else c for c, effs in zip(raw, lay.level_effs, strict=True)
            ]
        return _State(kin, resid, pos_err, ori_err, level, raw, reached)

    # -- DLS --------------------------------------------------------------------------------
    def _solve_levels(
        self,
        jac: np.ndarray,
        r: np.ndarray,
        free: np.ndarray | None,
        mu: list[float],
        raw: list,
        depth: int,
    ) -> np.ndarray:
        """The damped least-squares step (radians / units) of the first *depth* levels, each
        lower level in the null space of the higher ones; ``free == 0`` columns stay."""
        lay = self.lay
        jf = jac if free is None else jac * free
        if lay.single:
            return jf.T @ _solve_damped(jf @ jf.T, r, mu[0] * 0.5 * raw[0] + self.w_bias)
        delta = None
        proj = lay.eye_k if free is None else np.diag(free)
        eps = 1e-10 * lay.length_b**2  # the projectors are (nearly) undamped
        for lv, sl in enumerate(lay.levels[:depth]):
            jr = jac[sl]
            if delta is None:
                jl, e = jf[sl], r[sl]
            else:
                jl, e = jr @ proj, r[sl] - jr @ delta
            a = jl @ jl.T
            eye = lay.level_eyes[lv]
            step = jl.T @ _solve_damped(a, e, mu[lv] * 0.5 * raw[lv] + self.w_bias)
            delta = step if delta is None else delta + step
            if lv + 1 < depth:
                proj = proj - jl.T @ np.linalg.solve(a + eps * eye, jl)
        assert delta is not None  # depth >= 1: at least one level ran
        return delta

    def _step(self, theta: np.ndarray, st: _State, mu: list[float], depth: int) -> np.ndarray:
        """One clamped DLS step from *theta* for the first *depth* priority levels."""
        s, lay = self.s, self.lay
        jac, r = st.kin.jac, st.resid
        unit = lay.col_unit
        delta = self._solve_levels(jac, r, None, mu, st.raw_costs, depth) * unit
        new = theta + delta
        over = (new > s.hi) | (new < s.lo)
        passes = 0
        held_mask = over
        while over.any() and passes < _CLAMP_PASSES:
            # Clamping loop: hold the DOFs that would cross a limit at it, re-solve the rest.
            passes += 1
            held = np.where(held_mask, np.minimum(np.maximum(new, s.lo), s.hi) - theta, 0.0)
            r2 = r - jac @ (held / unit)
            free = (~held_mask).astype(np.float64)
            delta = self._solve_levels(jac, r2, free, mu, st.raw_costs, depth) * unit + held
            new = theta + delta
            over = ((new > s.hi) | (new < s.lo)) & ~held_mask
            held_mask = held_mask | over
        worst = float((np.abs(delta) * lay.cap).max())
        if worst > 1.0:
            delta = delta / worst
        return np.minimum(np.maximum(theta + delta, s.lo), s.hi)

    def _nudge(self, theta: np.ndarray, st: _State) -> tuple[np.ndarray, _State]:
        """Move DOFs starting on (or within a few degrees of) a limit a little inside it,
        unless the start pose already reaches the targets: a limit that is also a singularity
        (a straight elbow) would otherwise hold them there, every step pushing outward."""
        if st.reached:
            return theta, st
        s = self.s
        at_lo, at_hi = theta <= s.lo, theta >= s.hi
        if not (at_lo.any() or at_hi.any()):
            return theta, st
        margin = np.minimum(self.lay.nudge, 0.25 * (s.hi - s.lo))
        inside = np.where(at_lo, s.lo + margin, np.where(at_hi, s.hi - margin, theta))
        return inside, self.state(self.kin(inside))

    def run_dls(
        self,
        theta: np.ndarray,
        max_iterations: int,
        kin: _Kin | None = None,
        nudge: bool = False,
    ) -> tuple[np.ndarray, _State, int]:
        """Levenberg-Marquardt iterations from *theta* (with *nudge*, see :meth:`_nudge`;
        *kin*: the start pose's kinematics, if known); returns (theta, state, iterations)."""
        st = self.state(self.kin(theta) if kin is None else kin)
        if nudge:
            theta, st = self._nudge(theta, st)
        levels = len(self.lay.levels)
        mu = [_MU0] * levels  # Levenberg-Marquardt factor of each level
        it = 0
        # Stop on stagnation: a local minimum (then restart) or the closest reachable pose.
        rel = 1e-9 if self.beyond.any() else 1e-5
        history = [st.level_costs]
        slack = self.eq_slack
        floor = 1
        while it < max_iterations and not st.reached:
            # Levels join one by one: the next lower level once those above it are within
            # tolerance (or can improve no further).
            lead = 0
            while lead < levels and st.level_costs[lead] == 0.0:
                lead += 1
            top = min(levels, max(floor, lead + 1))
            # A rejected step is retried with the higher levels re-solved at the trial pose
            # (a second-order correction of the drift that null-space motion causes), then
            # without its lowest level, whose damping rises.
            accepted = False
            tried = top
            for depth in range(top, 0, -1):
                if depth < top and not any(st.level_costs[:depth]):
                    break  # the levels left are all within tolerance: nothing to gain
                tried = depth
                it += 1
                new = self._step(theta, st, mu, depth)
                nst = self.state(self.kin(new))
                if _better(nst.level_costs, st.level_costs, slack):
                    accepted = True
                    break
                for _ in range(_CORRECTIONS if depth > 1 else 0):
                    before = nst.level_costs[: depth - 1]
                    new = self._step(new, nst, mu, depth - 1)
                    nst = self.state(self.kin(new))
                    it += 1
                    if _better(nst.level_costs, st.level_costs, slack):
                        accepted = True
                        break
                    if not _better(nst.level_costs[: depth - 1], before, slack):
                        break
                if accepted:
                    break
                mu[depth - 1] = min(mu[depth - 1] * 5.0, 1e9)
                if it >= max_iterations:
                    break
            if accepted:
                moved = float(np.abs(new - theta).max())
                theta, st = new, nst
                for lv in range(tried):
                    mu[lv] = max(mu[lv] * 0.3, 1e-6)
                history.append(st.level_costs)
                # Lower levels left unreached conflict with higher ones: a looser test.
                rel_now = rel if top == 1 else 1e-3
                stalled = moved < 1e-10 or (
                    len(history) > 6 and not _improved(history[-1], history[-7], rel_now)
                )
            else:
                stalled = mu[tried - 1] >= 1e8  # no step of these levels improves the pose
            if stalled:
                if top == levels:
                    break
                floor = top + 1
                history = [st.level_costs]
        return theta, st, it

    def random_pose(
        self, rng: np.random.Generator, theta0: np.ndarray, centre: bool = False
    ) -> np.ndarray:
        """A pseudo-random in-limit pose (unlimited rotations anywhere, unlimited slides
        kept); with *centre*, the middle of the limit box (a well-bent pose) instead."""
        s = self.s
        rot = s._col_rot
        lo = np.where(np.isfinite(s.lo), s.lo, np.where(rot, -180.0, theta0))
        hi = np.where(np.isfinite(s.hi), s.hi, np.where(rot, 180.0, theta0))
        if centre:
            return np.where(np.isfinite(s.lo) & np.isfinite(s.hi), 0.5 * (lo + hi), theta0)
        return rng.uniform(lo, hi)

    # -- CCD --------------------------------------------------------------------------------
    def run_ccd(
        self, theta: np.ndarray, sweeps: int, nudge: bool = False
    ) -> tuple[np.ndarray, _State, int]:
        """Cyclic coordinate descent sweeps, effectors up; returns (theta, state, sweeps)."""
        s, lay = self.s, self.lay
        st = self.state(self.kin(theta))
        if nudge:
            theta, st = self._nudge(theta, st)
        theta = theta.copy()
        rank = {p: i for i, p in enumerate(sorted(set(lay.prios.tolist())))}
        pw = lay.weights * np.array([1e3 ** rank[p] for p in lay.prios.tolist()])
        owner = np.concatenate([np.arange(len(pw)), np.repeat(lay.ori_idx, 3)]).astype(np.int64)
        wts = pw[owner]
        sel_of = [np.nonzero(s._mask[owner, k])[0] for k in range(len(theta))]
        lb = 0.5 * lay.length_b  # orientation: three points this far along the frame axes
        it = 0
        history = [sum(st.raw_costs)]
        while it < sweeps and not st.reached:
            it += 1
            full = self.full
            full[s.cols] = theta
            w = s._world(full, self.buf, self.coef)
            q = st.kin.points.copy()
            t = self.targets
            if lay.ori_idx.size:
                fr = st.kin.frames
                assert fr is not None  # frames are computed whenever orientations are targets
                q = np.concatenate(
                    [q, (q[lay.ori_idx, None, :] + lb * np.swapaxes(fr, 1, 2)).reshape(-1, 3)]
                )
                t = np.concatenate(
                    [
                        t,
                        (t[lay.ori_idx, None, :] + lb * np.swapaxes(self.rot_t, 1, 2)).reshape(
                            -1, 3
                        ),
                    ]
                )
            for k in range(len(theta) - 1, -1, -1):
                sel = sel_of[k]
                frame = w[s._col_elem[k]]
                u = frame[:3, s._col_axis[k]]
                ws = wts[sel]
                if s._col_rot[k]:
                    o = frame[:3, 3]
                    a = q[sel] - o
                    b = t[sel] - o
                    a -= np.outer(a @ u, u)
                    b -= np.outer(b @ u, u)
                    num = float(ws @ (np.cross(a, b) @ u))
                    den = float(ws @ (a * b).sum(axis=1))
                    new = theta[k] + math.degrees(math.atan2(num, den))
                    new = min(max(new, s.lo[k]), s.hi[k])
                    delta = math.radians(new - theta[k])
                    theta[k] = new
                    if delta:
                        v = q[sel] - o
                        c, sn = math.cos(delta), math.sin(delta)
                        q[sel] = o + v * c + np.cross(u, v) * sn + np.outer(v @ u, u) * (1 - c)
                else:
                    new = theta[k] + float(ws @ ((t[sel] - q[sel]) @ u)) / float(ws.sum())
                    new = min(max(new, s.lo[k]), s.hi[k])
                    q[sel] += u * (new - theta[k])
                    theta[k] = new
            st = self.state(self.kin(theta))
            history.append(sum(st.raw_costs))
            if len(history) > 6 and history[-1] > history[-7] * (1.0 - 1e-9):
                break
        return theta, st, it

    # -- report -----------------------------------------------------------------------------
    def result(self, theta: np.ndarray, st: _State, iters: int, restarts: int) -> IKResult:
        s, lay = self.s, self.lay
        names = s.rig.names
        values = self.full[:-1].copy()
        values[s.cols] = theta
        err = np.stack([st.pos_err, st.ori_err], axis=1)
        if st.reached:
            return IKResult(values, True, err, iters, "reached", restarts)
        parts = []
        for e in range(len(s.joints)):
            path = s.paths[e]
            if self.beyond[e]:
                parts.append(
                    f"target is {self.dist[e] - lay.reach[e]:.6g} beyond reach of joints "
                    f"{names[path[0]]}..{names[path[-1]]} (chain length {lay.reach[e]:.6g})"
                )
            elif st.pos_err[e] > self.tol:
                parts.append(
                    f"{names[path[-1]]}: position error {st.pos_err[e]:.3g} > tolerance "
                    f"{self.tol:.3g} (limits, pinned joints or other effectors in the way)"
                )
            elif lay.has_ori[e] and st.ori_err[e] > self.otol:
                parts.append(
                    f"{names[path[-1]]}: orientation error {st.ori_err[e]:.3g} deg > "
                    f"tolerance {self.otol:.3g} deg"
                )
        msg = "; ".join(parts) + "; returned the closest pose found"
        return IKResult(values, False, err, iters, msg, restarts)


def _solve_damped(a: np.ndarray, r: np.ndarray, lam: float) -> np.ndarray:
    """``(a + lam I)^-1 r`` for a symmetric positive semi-definite *a*; 3x3 systems (one
    position target) in closed form, which is several times faster than a LAPACK call."""
    if a.shape[0] == 3:
        (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = a.tolist()
        a00 += lam
        a11 += lam
        a22 += lam
        c00 = a11 * a22 - a12 * a21
        c10 = a12 * a20 - a10 * a22
        c20 = a10 * a21 - a11 * a20
        det = a00 * c00 + a01 * c10 + a02 * c20
        scale = max(abs(a00), abs(a11), abs(a22))
        if det > 1e-12 * scale**3:
            r0, r1, r2 = r.tolist()
            c01 = a02 * a21 - a01 * a22
            c02 = a01 * a12 - a02 * a11
            c11 = a00 * a22 - a02 * a20
            c12 = a02 * a10 - a00 * a12
            c21 = a01 * a20 - a00 * a21
            c22 = a00 * a11 - a01 * a10
            return np.array(
                [
                    (c00 * r0 + c01 * r1 + c02 * r2) / det,
                    (c10 * r0 + c11 * r1 + c12 * r2) / det,
                    (c20 * r0 + c21 * r1 + c22 * r2) / det,
                ]
            )
    m = a + lam * np.eye(a.shape[0])
    try:
        return np.linalg.solve(m, r)
    except np.linalg.LinAlgError:  # singular without damping
        return np.linalg.lstsq(m, r, rcond=None)[0]


def _rotvec(r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation vectors ``(n, 3)`` (radians) and angles ``(n,)`` of rotation matrices."""
    f = r.reshape(-1, 9)
    v = 0.5 * (f[:, [7, 2, 3]] - f[:, [5, 6, 1]])
    c = 0.5 * (f[:, 0] + f[:, 4] + f[:, 8] - 1.0)
    sn = np.sqrt((v * v).sum(axis=1))
    ang = np.arctan2(sn, c)
    small = sn < 1e-9
    out = v * np.where(small, 1.0, ang / np.where(small, 1.0, sn))[:, None]
    for i in np.nonzero(small & (c < 0))[0]:  # half turns: the axis from R + I
        m = r[i] + np.eye(3)
        col = m[:, int(np.argmax(np.linalg.norm(m, axis=0)))]
        out[i] = col / np.linalg.norm(col) * math.pi
        ang[i] = math.pi
    return out, ang


# -- front ends ----------------------------------------------------------------------------------
_CACHE: OrderedDict[tuple, tuple[weakref.ref, IKSolver]] = OrderedDict()
_CACHE_SIZE = 32


def _solver_for(
    rig: Rig, joints: tuple, root: int | str | None, pinned: Iterable[int | str]
) -> IKSolver:
    """A cached :class:`IKSolver` (per rig object, effector joints, root and pinned set)."""
    key = (id(rig), joints, root, frozenset(pinned))
    hit = _CACHE.get(key)
    if hit is not None and hit[0]() is rig:
        _CACHE.move_to_end(key)
        return hit[1]
    solver = IKSolver(rig, joints, root=root, pinned=key[3])
    _CACHE[key] = (weakref.ref(rig), solver)
    while len(_CACHE) > _CACHE_SIZE:
        _CACHE.popitem(last=False)
    return solver


def _effector_list(effectors: Effector | Sequence[Effector]) -> list[Effector]:
    effs = [effectors] if isinstance(effectors, Effector) else list(effectors)
    if not effs:
        raise ModelError("IK needs at least one effector")
    for e in effs:
        if not isinstance(e, Effector):
            raise ModelError(f"expected Effector objects, got {type(e).__name__}")
    return effs


def solve_ik(
    rig: Rig,
    values0: np.ndarray | None,
    effectors: Effector | Sequence[Effector],
    *,
    root: int | str | None = None,
    pinned: Iterable[int | str] = (),
    method: Literal["dls", "ccd"] = "dls",
    tolerance: float | None = None,
    orientation_tolerance: float = 1e-3,
    max_iterations: int | None = None,
    damping: float = 1e-4,
    restarts: int = 3,
    seed: int = 0,
) -> IKResult:
    """Solve inverse kinematics for one or several effectors.

    Parameters
    ----------
    rig
        The body's :class:`~usd_artbody.kinematics.rig.Rig`.
    values0
        Start pose, a flat DOF vector ``(ndof,)`` (None: the rest pose). Values outside their
        limits are clamped first; DOFs that do not move keep their values.
    effectors
        One :class:`Effector` or a sequence of them.
    root
        Only joints from *root* down to each effector move (None: each whole chain).
    pinned
        Joints whose DOFs never change.
    method
        ``"dls"`` (damped least squares, the default) or ``"ccd"``; see the module docstring.
    tolerance
        Position tolerance, world units (default: 1e-5 of the longest chain's length).
    orientation_tolerance
        Orientation tolerance, degrees.
    max_iterations
        DLS steps per attempt (default 100), or CCD sweeps (default 500).
    damping
        The floor of the DLS damping, relative to the squared chain length.
    restarts
        DLS only: retries from pseudo-random in-limit poses when targets within reach were
        not reached from *values0* (seeded by *seed*, so results are reproducible).

    Returns
    -------
    IKResult
        The pose (the closest one found when the targets are not reached), whether it reached
        them, per-effector errors, and a message naming what stood in the way.

    Raises
    ------
    ModelError
        For a bad request: unknown joints, a root that is not an ancestor of an effector,
        an effector no joint can move, malformed targets, a bad method or tolerance.
    """
    effs = _effector_list(effectors)
    joints = tuple(
        e.joint if isinstance(e.joint, str) else _joint_index(rig, e.joint, "effector joint")
        for e in effs
    )
    solver = _solver_for(rig, joints, root, pinned)
    return solver.solve(
        values0,
        effs,
        method=method,
        tolerance=tolerance,
        orientation_tolerance=orientation_tolerance,
        max_iterations=max_iterations,
        damping=damping,
        restarts=restarts,
        seed=seed,
    )


def solve_trajectory(
    rig: Rig,
    values0: np.ndarray | None,
    targets: np.ndarray | Sequence[Sequence[Effector]],
    *,
    joint: int | str | None = None,
    point: np.ndarray | Sequence[float] | str = (0.0, 0.0, 0.0),
    root: int | str | None = None,
    pinned: Iterable[int | str] = (),
    tolerance: float | None = None,
    orientation_tolerance: float = 1e-3,
    max_iterations: int = 30,
    damping: float = 1e-4,
    return_reached: bool = False,
) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """Solve a sequence of frames by DLS, each warm-started from the previous solution.

    Parameters
    ----------
    values0
        The pose the first frame starts from (None: the rest pose).
    targets
        Positions ``(F, 3)`` for one effector on *joint* at *point*, or a sequence of F
        effector lists (the same joints, points, weights and priorities in every frame).
    joint, point
        The effector of position targets (see :class:`Effector`).
    return_reached
        Also return a ``(F,)`` bool array: whether each frame reached its targets.

    Other parameters are as for :func:`solve_ik`; there are no restarts (a frame that is not
    reached keeps the closest pose found, and the next frame starts from it).

    Returns
    -------
    np.ndarray
        Poses ``(F, ndof)`` (and the reached flags with *return_reached*).
    """
    opts: dict[str, Any] = {
        "tolerance": tolerance,
        "orientation_tolerance": orientation_tolerance,
        "max_iterations": max_iterations,
        "damping": damping,
    }
    if isinstance(targets, np.ndarray) and targets.dtype != object:
        if joint is None:
            raise ModelError("position targets need the effector joint (joint=...)")
        if targets.ndim != 2 or targets.shape[1] != 3:
            raise ModelError(f"position targets must have shape (F, 3), got {targets.shape}")
        j = joint if isinstance(joint, str) else _joint_index(rig, joint, "effector joint")
        solver = _solver_for(rig, (j,), root, pinned)
        values, ok = solver.trajectory(values0, positions=targets, points=[_point(point)], **opts)
    else:
        frames = [_effector_list(f) for f in targets]
        if not frames:
            raise ModelError("no frames to solve")
        joints = tuple(
            e.joint if isinstance(e.joint, str) else _joint_index(rig, e.joint, "effector joint")
            for e in frames[0]
        )
        solver = _solver_for(rig, joints, root, pinned)
        values, ok = solver.trajectory(values0, frames, **opts)
    return (values, ok) if return_reached else values


__all__ = ["Effector", "IKResult", "IKSolver", "solve_ik", "solve_trajectory"]
