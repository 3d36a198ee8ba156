"""Forward kinematics by matrix propagation (paper section 2.2.2, fig. 5).

The root builds a matrix from the body's position, rotation and scale and passes it down; each
node multiplies its own joint matrix (rest offset on the parent's link, then its rotation) onto
the matrix passed to it; a link's end point is the node's matrix times ``(linkLength, 0, 0)``.

Everything here is vectorised over joints and frames. The tree is given as parent indices in
topological order (parents before children, ``-1`` for a joint directly under the body);
:func:`levels` groups joints by depth so that one numpy operation handles a whole depth level
of the tree for every frame at once.

Two equivalent implementations:

- :func:`propagate_matrices` — 4x4 matrices ``(F, n, 4, 4)``, column-vector convention; the
  reference the tests compare with USD's own ``UsdGeom.XformCache``.
- :func:`propagate_rigid` — (quaternion, translation) pairs in structure-of-arrays layout
  ``(4, n, F)`` / ``(3, n, F)``, float32 or float64: the fast path for many frames. Joints are
  rigid; the body root may carry a uniform scale.
"""

from __future__ import annotations

import numpy as np


def levels(parents: np.ndarray) -> list[np.ndarray]:
    """Joint indices grouped by depth (depth 0: joints with parent -1)."""
    parents = np.asarray(parents)
    depth = np.zeros(len(parents), dtype=np.int64)
    for i, p in enumerate(parents):
        if p >= i:
            raise ValueError("parents must come before their children")
        depth[i] = 0 if p < 0 else depth[p] + 1
    return [np.nonzero(depth == d)[0] for d in range(int(depth.max(initial=-1)) + 1)]


def propagate_matrices(
    parents: np.ndarray, local: np.ndarray, root: np.ndarray | None = None
) -> np.ndarray:
    """World matrices ``(F, n, 4, 4)`` from local matrices ``(F, n, 4, 4)`` (or ``(n, 4, 4)``).

    ``world[j] = world[parent[j]] @ local[j]``; joints with parent -1 use *root* (4x4, the
    body's own local-to-world matrix; identity when None).
    """
    local = np.asarray(local, dtype=np.float64)
    single = local.ndim == 3
    if single:
        local = local[None]
    world = np.empty_like(local)
    root = np.eye(4) if root is None else np.asarray(root, dtype=np.float64)
    parents = np.asarray(parents)
    for lvl in levels(parents):
        p = parents[lvl]
        if p[0] < 0:
            world[:, lvl] = root @ local[:, lvl]
        else:
            world[:, lvl] = world[:, p] @ local[:, lvl]
    return world[0] if single else world


def link_points(world: np.ndarray, link_lengths: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Joint origins and link end points ``(..., n, 3)`` of world matrices ``(..., n, 4, 4)``:
    the end is ``M @ (linkLength, 0, 0, 1)``."""
    origin = world[..., :3, 3]
    end = origin + world[..., :3, 0] * np.asarray(link_lengths)[..., :, None]
    return origin, end


def _qmul_into(
    aw, ax, ay, az, bw, bx, by, bz, out: np.ndarray, tmp: np.ndarray
) -> None:  # pragma: no cover - exercised through propagate_rigid
    """out[0..3] = a * b, component arrays, with one scratch buffer (no allocations)."""
    np.multiply(aw, bw, out=out[0])
    np.multiply(ax, bx, out=tmp)
    out[0] -= tmp
    np.multiply(ay, by, out=tmp)
    out[0] -= tmp
    np.multiply(az, bz, out=tmp)
    out[0] -= tmp
    np.multiply(aw, bx, out=out[1])
    np.multiply(ax, bw, out=tmp)
    out[1] += tmp
    np.multiply(ay, bz, out=tmp)
    out[1] += tmp
    np.multiply(az, by, out=tmp)
    out[1] -= tmp
    np.multiply(aw, by, out=out[2])
    np.multiply(ax, bz, out=tmp)
    out[2] -= tmp
    np.multiply(ay, bw, out=tmp)
    out[2] += tmp
    np.multiply(az, bx, out=tmp)
    out[2] += tmp
    np.multiply(aw, bz, out=out[3])
    np.multiply(ax, by, out=tmp)
    out[3] += tmp
    np.multiply(ay, bx, out=tmp)
    out[3] -= tmp
    np.multiply(az, bw, out=tmp)
    out[3] += tmp


# propagate_rigid: below this many frames one step per tree level (fewer numpy calls), else one
# step per joint in frame blocks of about this many bytes per row.
_MIN_JOINTWISE_FRAMES = 64
_BLOCK_BYTES = 40_000


def propagate_rigid(
    parents: np.ndarray,
    q: np.ndarray,
    t: np.ndarray,
    root_q: np.ndarray | None = None,
    root_t: np.ndarray | None = None,
    root_scale: float = 1.0,
    level_index: list[np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """World (quaternion, translation) of every joint and frame, structure-of-arrays layout.

    Parameters
    ----------
    parents
        ``(n,)`` parent indices, topological order, -1 for joints under the body.
    q, t
        Local rotations ``(4, n, F)`` as (w, x, y, z) and translations ``(3, n, F)``; float32
        or float64 (the result has the same dtype).
    root_q, root_t, root_scale
        The body's own transform: rotation (w, x, y, z), translation, uniform scale.
    level_index
        ``levels(parents)``, to reuse between calls.

    Returns
    -------
    (Q, T)
        World rotations ``(4, n, F)`` and translations ``(3, n, F)``; a point ``p`` in joint
        ``j``'s frame is at ``T[:, j] + root_scale * rotate(Q[:, j], p)`` in the world.
    """
    dtype = q.dtype
    n, frames = q.shape[1], q.shape[2]
    parents = np.asarray(parents)
    wq = np.empty((4, n, frames), dtype=dtype)
    wt = np.empty((3, n, frames), dtype=dtype)
    rq = np.array([1, 0, 0, 0] if root_q is None else root_q, dtype=dtype)
    rt = np.zeros(3, dtype=dtype) if root_t is None else np.asarray(root_t, dtype=dtype)
    s = dtype.type(root_scale)
    if frames < _MIN_JOINTWISE_FRAMES:
        lv = level_index if level_index is not None else levels(parents)
        _propagate_levels(parents, lv, q, t, rq, rt, s, wq, wt)
        return wq, wt
    if len(parents) and (parents >= np.arange(len(parents))).any():
        raise ValueError("parents must come before their children")
    step = _block_frames(frames, dtype)
    pl = parents.tolist()
    for a in range(0, frames, step):
        f = slice(a, a + step)
        _propagate_joints(pl, q[:, :, f], t[:, :, f], rq, rt, s, wq[:, :, f], wt[:, :, f])
    return wq, wt


def _propagate_levels(parents, lv, q, t, rq, rt, s, wq, wt) -> None:
    """One depth level of the tree per step (fewer numpy calls: the fast path for few frames)."""
    dtype = q.dtype
    frames = q.shape[2]
    for lvl in lv:
        k = len(lvl)
        tmp = np.empty((k, frames), dtype=dtype)
        lq = q[:, lvl]
        lt = t[:, lvl]
        if s != 1:
            lt = lt * s
        if parents[lvl[0]] < 0:
            pw, px, py, pz = (np.full((k, frames), c, dtype=dtype) for c in rq)
            ptx, pty, ptz = (np.full((k, frames), c, dtype=dtype) for c in rt)
        else:
            p = parents[lvl]
            pw, px, py, pz = wq[:, p]
            ptx, pty, ptz = wt[:, p]
        outq = np.empty((4, k, frames), dtype=dtype)
        _qmul_into(pw, px, py, pz, lq[0], lq[1], lq[2], lq[3], outq, tmp)
        # rotate lt by parent rotation: v + 2 w (u x v) + 2 u x (u x v)
        vx, vy, vz = lt
        cx = py * vz - pz * vy
        cy = pz * vx - px * vz
        cz = px * vy - py * vx
        ex = py * cz - pz * cy
        ey = pz * cx - px * cz
        ez = px * cy - py * cx
        wq[:, lvl] = outq
        wt[0, lvl] = ptx + vx + 2 * (pw * cx + ex)
        wt[1, lvl] = pty + vy + 2 * (pw * cy + ey)
        wt[2, lvl] = ptz + vz + 2 * (pw * cz + ez)


def _propagate_joints(parents, q, t, rq, rt, s, wq, wt, w_row: int = 0) -> None:
    """One joint per step, in topological order (the fast path for many frames).

    Every operand is a row block of a few ``(F,)`` rows that stays in cache, and there is no
    gather or scatter. Vector parts are kept as ``(x, y, z, x, y)`` so that the cyclically
    shifted components a cross product needs are plain views (``[1:4]``, ``[2:5]``).
    ``w_row``: the row of ``q[:, j]`` holding the scalar part, 0 (w, x, y, z) or 3
    (x, y, z, w); the vector part is the other three rows in order.
    """
    v_rows = slice(1, 4) if w_row == 0 else slice(0, 3)
    dtype = q.dtype
    frames = q.shape[2]
    A = np.empty((6, frames), dtype=dtype)  # parent world rotation (w, x, y, z, x, y)
    W = np.empty((6, frames), dtype=dtype)  # this joint's world rotation, same layout
    B = np.empty((5, frames), dtype=dtype)  # local rotation vector part (x, y, z, x, y)
    V = B  # then: 2 * scale * local translation (x, y, z, x, y)
    C = np.empty((5, frames), dtype=dtype)
    E = np.empty((3, frames), dtype=dtype)
    tmp = np.empty((3, frames), dtype=dtype)
    vs = np.empty((3, frames), dtype=dtype) if s != 1 else None
    s2 = dtype.type(2) * s
    root = np.empty((6, 1), dtype=dtype)
    root[:4, 0] = rq
    root[4:, 0] = rq[1:3]
    root_t = rt.reshape(3, 1)
    mul, sub, add = np.multiply, np.subtract, np.add
    prev = -2
    for j, p in enumerate(parents):
        if p < 0:
            a = root
            pt = root_t
        else:
            if p == prev:  # parent computed in the previous step: reuse its extended rows
                A, W = W, A
            else:
                A[:4] = wq[:, p]
                A[4:] = A[1:3]
            a = A
            pt = wt[:, p]
        aw, avec, ayzx, azxy = a[0], a[1:4], a[2:5], a[3:6]
        # rotation a * b: w = aw bw - a.b, vector = a x b + aw b + bw a
        qj = q[:, j]
        bw = qj[w_row]
        B[:3] = qj[v_rows]
        B[3:] = B[:2]
        Wv = W[1:4]
        mul(ayzx, B[2:5], out=Wv)
        mul(azxy, B[1:4], out=tmp)
        sub(Wv, tmp, out=Wv)
        mul(aw, B[:3], out=tmp)
        add(Wv, tmp, out=Wv)
        mul(avec, bw, out=tmp)
        add(Wv, tmp, out=Wv)
        mul(avec, B[:3], out=tmp)
        w0 = W[0]
        mul(aw, bw, out=w0)
        sub(w0, tmp[0], out=w0)
        sub(w0, tmp[1], out=w0)
        sub(w0, tmp[2], out=w0)
        W[4:] = W[1:3]
        wq[:, j] = W[:4]
        # translation: pt + v + 2 (aw c + u x c) with c = u x v, as pt + v + aw c' + u x c'
        # with c' = u x 2v (doubling is exact)
        tj = t[:, j]
        mul(tj, s2, out=V[:3])
        V[3:] = V[:2]
        if vs is not None:
            mul(tj, s, out=vs)
            tj = vs
        c = C[:3]
        mul(ayzx, V[2:5], out=c)
        mul(azxy, V[1:4], out=tmp)
        sub(c, tmp, out=c)
        C[3:] = C[:2]
        mul(ayzx, C[2:5], out=E)
        mul(azxy, C[1:4], out=tmp)
        sub(E, tmp, out=E)
        mul(aw, c, out=tmp)
        add(tmp, E, out=tmp)
        add(tmp, tj, out=tmp)
        add(tmp, pt, out=wt[:, j])
        prev = j


def propagate_rigid_frames(
    parents: np.ndarray,
    q: np.ndarray,
    t: np.ndarray,
    *,
    scalar_first: bool = True,
    root_q: np.ndarray | None = None,
    root_t: np.ndarray | None = None,
    root_scale: float = 1.0,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`propagate_rigid` from the frame-major layout clients hold: local rotations
    ``(F, n, 4)`` — (w, x, y, z), or (x, y, z, w) as UsdSkel and ``Vt.QuatfArray`` store them
    when ``scalar_first`` is False — and translations ``(F, n, 3)``, float32 or float64.

    Returns the world ``(Q (4, n, F), T (3, n, F))`` of :func:`propagate_rigid` (rotations
    (w, x, y, z)).
    """
    q = np.asarray(q)
    t = np.asarray(t, dtype=q.dtype)
    frames, n = q.shape[0], q.shape[1]
    if frames < _MIN_JOINTWISE_FRAMES:
        order = [0, 1, 2, 3] if scalar_first else [3, 0, 1, 2]
        qs = np.ascontiguousarray(q.transpose(2, 1, 0)[order])
        ts = np.ascontiguousarray(t.transpose(2, 1, 0))
        return propagate_rigid(parents, qs, ts, root_q, root_t, root_scale)
    parents = np.asarray(parents)
    if n and (parents >= np.arange(n)).any():
        raise ValueError("parents must come before their children")
    # One 2-D transpose each makes joint-major (n, 4, F) / (n, 3, F) arrays: every joint's
    # rows are one contiguous block, all the joint-by-joint pass reads; the quaternion order
    # is handled there (w_row), not by another copy.
    qj = np.ascontiguousarray(q.reshape(frames, n * 4).T).reshape(n, 4, frames)
    tj = np.ascontiguousarray(t.reshape(frames, n * 3).T).reshape(n, 3, frames)
    dtype = q.dtype
    wq = np.empty((4, n, frames), dtype=dtype)
    wt = np.empty((3, n, frames), dtype=dtype)
    rq = np.array([1, 0, 0, 0] if root_q is None else root_q, dtype=dtype)
    rt = np.zeros(3, dtype=dtype) if root_t is None else np.asarray(root_t, dtype=dtype)
    step = _block_frames(frames, dtype)
    args = (dtype.type(root_scale),)
    pl = parents.tolist()
    qv, tv = qj.transpose(1, 0, 2), tj.transpose(1, 0, 2)
    for a in range(0, frames, step):
        f = slice(a, a + step)
        _propagate_joints(
            pl,
            qv[:, :, f],
            tv[:, :, f],
            rq,
            rt,
            *args,
            wq[:, :, f],
            wt[:, :, f],
            w_row=0 if scalar_first else 3,
        )
    return wq, wt


def _block_frames(frames: int, dtype: np.dtype) -> int:
    """Frames per block: about _BLOCK_BYTES per row, a multiple of 16 frames, so that the
    per-joint scratch rows stay in cache."""
    blocks = -(-frames * dtype.itemsize // _BLOCK_BYTES)
    step = -(-frames // blocks)
    return -(-step // 16) * 16


def rigid_to_matrices(wq: np.ndarray, wt: np.ndarray) -> np.ndarray:
    """Column-vector 4x4 matrices ``(F, n, 4, 4)`` of world ``(Q (4, n, F), T (3, n, F))`` (a
    strided view of a ``(4, 4, n, F)`` array)."""
    w, x, y, z = wq
    m = np.zeros((4, 4, *wq.shape[1:]), dtype=wq.dtype)
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz, wx, wy, wz = x * y, x * z, y * z, w * x, w * y, w * z
    m[0, 0] = 1 - 2 * (yy + zz)
    m[0, 1] = 2 * (xy - wz)
    m[0, 2] = 2 * (xz + wy)
    m[1, 0] = 2 * (xy + wz)
    m[1, 1] = 1 - 2 * (xx + zz)
    m[1, 2] = 2 * (yz - wx)
    m[2, 0] = 2 * (xz - wy)
    m[2, 1] = 2 * (yz + wx)
    m[2, 2] = 1 - 2 * (xx + yy)
    m[:3, 3] = wt
    m[3, 3] = 1
    return m.transpose(3, 2, 0, 1)
