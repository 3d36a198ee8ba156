"""Smooth skin weights by **bone heat** (Baran & Popović, *Automatic Rigging and Animation of
3D Characters*, SIGGRAPH 2007 — Blender's "automatic weights").

Each bone *i* is a heat source; its weight over the surface is the steady state of

    (-Δ + H) w_i = H p_i,

where ``H_jj = 1 / d_j²`` with ``d_j`` the distance from vertex *j* to its **nearest visible
bone** (0 when no bone is visible from it, so the vertex takes what heat diffuses to it), and
``p_i[j] = 1`` when that bone is *i*. Discretised with the intrinsic-Delaunay cotangent
Laplacian of Sharp & Crane (*A Laplacian for Nonmanifold Triangle Meshes*, SGP 2020; the
``robust-laplacian`` package), which stays positive and well conditioned on the non-manifold,
multi-piece, badly triangulated meshes production skins are: the weak form is
``(L + M H) w_i = M H p_i`` with ``L`` the stiffness and ``M`` the lumped mass matrix.

Choices and their cost
----------------------
- **One factorisation for all bones.** ``A = L + M H`` does not depend on the bone, so it is
  factorised once (``scipy.sparse.linalg.splu``, minimum-degree ordering of ``A + Aᵀ``) and
  every bone is a pair of triangular solves; only bones that are some vertex's nearest visible
  bone have a right-hand side (the others' heat is zero everywhere). Bones are solved in
  blocks and only each vertex's best *k* (joint, weight) pairs are kept while streaming, so
  memory is O(vertices · (k + block)), never vertices × joints.
- **Visibility** by a cheap, local test: bone point *c* (the closest point of the bone's
  segment) is visible from vertex *v* with outward normal *n* when it lies behind the surface
  there, ``(c - v) · n < 0.1 |c - v|`` — the segment to it enters the skin instead of leaving
  it. This is what keeps the torso's bones off the inner side of an arm and a thigh's bone off
  the other thigh (the cases Pinocchio's ray test is for); it does not see a segment that
  enters and then crosses a second wall. Normals are area-weighted vertex normals of the
  welded mesh, oriented outward per connected piece (a piece whose normals point mostly
  toward its own bones is flipped).
- **Welding.** Seam duplicates (UV and normal seams split a glTF mesh into islands) are merged
  by position (``scipy.spatial.cKDTree.query_pairs`` within 1e-6 of the mesh's size) before
  the Laplacian and given back equal weights.
- **Nobody unweighted.** A connected piece from which no bone is visible (a loose eyeball, a
  prop) takes every vertex's nearest bone as its source; a vertex no face uses takes its
  nearest bone; a vertex whose heat underflows takes its nearest bone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

VISIBLE_COS = 0.1
"""Bone point c is visible from vertex v (outward normal n) when (c - v)·n < VISIBLE_COS·|c - v|."""

HEAT_SCALE = 3.0
"""c in H_jj = c / d_j² (Baran & Popović use 1; 3 measured best on CesiumMan and MakeHuman
against artist weights, see docs/binding.md)."""

TIE = 0.01
"""A vertex whose second-nearest visible bone is within this (relative) of the nearest heats
from both equally (Pinocchio's rule for equidistant bones: a ring of vertices at a joint)."""

WELD_TOLERANCE = 1e-6
"""Points closer than this times the mesh's bounding-box diagonal are one vertex."""


@dataclass
class HeatWeights:
    """Per-point influences and what the solve met."""

    indices: np.ndarray  # (N, k) int32 joint indices
    weights: np.ndarray  # (N, k) float32, rows sum to 1
    welded: int  # points merged into another by position
    no_visible_bone: int  # vertices from which no bone is visible (heat diffuses to them)
    fallback_pieces: int  # connected pieces with no visible bone (nearest-bone sources)
    sources: np.ndarray  # (J,) vertices whose nearest visible bone is each joint

    def dense(self, joints: int) -> np.ndarray:
        """The (N, joints) weight matrix (for scoring; not used by the binding)."""
        out = np.zeros((len(self.indices), joints), dtype=np.float32)
        rows = np.repeat(np.arange(len(self.indices)), self.indices.shape[1])
        np.add.at(out, (rows, self.indices.reshape(-1)), self.weights.reshape(-1))
        return out


@dataclass
class SkinMesh:
    """The skin as the solve sees it: welded, degenerate triangles dropped, unused points out."""

    rep: np.ndarray  # (N,) input point -> welded point
    welded: np.ndarray  # (W, 3)
    used: np.ndarray  # (W,) bool: welded points some triangle uses
    points: np.ndarray  # (V, 3) the used welded points
    triangles: np.ndarray  # (T, 3) into points
    pieces: np.ndarray  # (V,) connected piece of each point
    normals: np.ndarray  # (V, 3) outward vertex normals


def skin_mesh(
    points: np.ndarray, triangles: np.ndarray, origins: np.ndarray, ends: np.ndarray
) -> SkinMesh:
    """Weld *points*, drop degenerate triangles and unused points, orient normals outward."""
    pts = np.asarray(points, dtype=np.float64)
    tris = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    rep, welded = weld(pts)
    t = rep[tris]
    t = t[(t[:, 0] != t[:, 1]) & (t[:, 1] != t[:, 2]) & (t[:, 0] != t[:, 2])]
    used = np.zeros(len(welded), dtype=bool)
    used[t.reshape(-1)] = True
    compact = np.cumsum(used) - 1
    v = welded[used]
    t = compact[t]
    comp = _components(len(v), t) if len(v) else np.zeros(0, dtype=np.int64)
    normals = (
        outward_normals(v, t, np.asarray(origins, float), np.asarray(ends, float), comp)
        if len(v)
        else np.zeros((0, 3))
    )
    return SkinMesh(rep, welded, used, v, t, comp, normals)


def weld(points: np.ndarray, tolerance: float = WELD_TOLERANCE) -> tuple[np.ndarray, np.ndarray]:
    """Merge points closer than ``tolerance`` x the bounding-box diagonal.

    Returns ``(representative (N,) into the welded points, welded points (M, 3))``; each welded
    point is the first of its group.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    p = np.asarray(points, dtype=np.float64)
    n = len(p)
    if n == 0:
        return np.zeros(0, dtype=np.int64), p.reshape(0, 3)
    diag = float(np.linalg.norm(p.max(axis=0) - p.min(axis=0))) or 1.0
    pairs = cKDTree(p).query_pairs(tolerance * diag, output_type="ndarray")
    if len(pairs) == 0:
        return np.arange(n), p
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    # Number groups by their first point, so welded point g is the first point of group g.
    first = np.full(label.max() + 1, n, dtype=np.int64)
    np.minimum.at(first, label, np.arange(n))
    order = np.argsort(first)
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    rep = rank[label]
    return rep, p[np.sort(first)]


PAIRS_PER_CHUNK = 262_144
"""Point x bone pairs handled at once: memory stays ~ 25 MiB per (points, bones, 3) array,
whatever the number of faces and joints."""


def _chunk(bones: int) -> int:
    return max(64, PAIRS_PER_CHUNK // max(bones, 1))


def segment_closest(
    points: np.ndarray, origins: np.ndarray, ends: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Closest points (m, k, 3) and distances (m, k) of points (m, 3) to segments (k)."""
    d = ends - origins
    len2 = np.einsum("kj,kj->k", d, d)
    rel = points[:, None, :] - origins[None]
    t = np.einsum("mkj,kj->mk", rel, d) / np.where(len2 > 0, len2, 1.0)
    t = np.clip(np.where(len2 > 0, t, 0.0), 0.0, 1.0)
    closest = origins[None] + t[..., None] * d[None]
    return closest, np.linalg.norm(closest - points[:, None, :], axis=-1)


def vertex_normals(points: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Area-weighted vertex normals (unit; zero for unused points)."""
    a, b, c = (points[triangles[:, i]] for i in range(3))
    fn = np.cross(b - a, c - a)
    out = np.zeros_like(points)
    for i in range(3):
        np.add.at(out, triangles[:, i], fn)
    norm = np.linalg.norm(out, axis=1, keepdims=True)
    return np.divide(out, norm, out=np.zeros_like(out), where=norm > 0)


def _components(n: int, triangles: np.ndarray) -> np.ndarray:
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    e = np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]]])
    graph = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n))
    return connected_components(graph, directed=False)[1]


def nearest_visible_bone(
    points: np.ndarray,
    normals: np.ndarray,
    origins: np.ndarray,
    ends: np.ndarray,
    guard_start: np.ndarray | None = None,
    guard_end: np.ndarray | None = None,
    chunk: int | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per point: its nearest visible bone (-1: none) and distance, its nearest bone and
    distance regardless of visibility (see the module docstring for the test), and a visible
    bone tied with the nearest (score within :data:`TIE`; -1: none). "Nearest" is
    :func:`~usd_artbody.binding.nearest_bone.element_scores`' distance with joint boundaries
    respected (*guard_start*/*guard_end*: a point past a joint plane shared with the parent or
    a child is penalised), the returned distances plain distances."""
    from usd_artbody.binding.nearest_bone import element_scores

    gs = np.zeros(len(origins), bool) if guard_start is None else guard_start
    ge = np.zeros(len(origins), bool) if guard_end is None else guard_end
    n = len(points)
    chunk = chunk or _chunk(len(origins))
    vis_j = np.full(n, -1, dtype=np.int64)
    vis_d = np.full(n, np.inf)
    near_j = np.zeros(n, dtype=np.int64)
    near_d = np.zeros(n)
    tie_j = np.full(n, -1, dtype=np.int64)
    for s in range(0, n, chunk):
        p = points[s : s + chunk]
        closest, dist = segment_closest(p, origins, ends)
        toward = np.einsum("mkj,mj->mk", closest - p[:, None, :], normals[s : s + chunk])
        visible = toward < VISIBLE_COS * dist
        score = element_scores(p, origins, ends, gs, ge)
        r = np.arange(len(p))
        near_j[s : s + chunk] = np.argmin(score, axis=1)
        near_d[s : s + chunk] = dist[r, near_j[s : s + chunk]]
        sv = np.where(visible, score, np.inf)
        j = np.argmin(sv, axis=1)
        ok = np.isfinite(sv[r, j])
        vis_j[s : s + chunk] = np.where(ok, j, -1)
        vis_d[s : s + chunk] = np.where(ok, dist[r, j], np.inf)
        if sv.shape[1] > 1:
            two = np.argpartition(sv, 1, axis=1)[:, :2]
            second = np.where(two[:, 0] == j, two[:, 1], two[:, 0])
            tied = ok & (sv[r, second] <= (1.0 + TIE) * sv[r, j])
            tie_j[s : s + chunk] = np.where(tied, second, -1)
    return vis_j, vis_d, near_j, near_d, tie_j


def _orient_outward(
    normals: np.ndarray, points: np.ndarray, comp: np.ndarray, near_closest: np.ndarray
) -> np.ndarray:
    """Flip the normals of a piece whose normals point mostly toward its nearest bones."""
    toward = np.einsum("ij,ij->i", near_closest - points, normals)
    votes = np.bincount(comp, weights=np.sign(toward), minlength=comp.max() + 1)
    flip = votes[comp] > 0
    return np.where(flip[:, None], -normals, normals)


def outward_normals(
    points: np.ndarray,
    triangles: np.ndarray,
    origins: np.ndarray,
    ends: np.ndarray,
    comp: np.ndarray | None = None,
) -> np.ndarray:
    """Vertex normals turned outward: per connected piece, flipped when they point mostly toward
    the piece's nearest bones (a mesh wound the other way, an inside-out export)."""
    comp = _components(len(points), triangles) if comp is None else comp
    normals = vertex_normals(points, triangles)
    closest, _ = segment_closest_nearest(points, origins, ends)
    return _orient_outward(normals, points, comp, closest)


def segment_closest_nearest(
    points: np.ndarray, origins: np.ndarray, ends: np.ndarray, chunk: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Each point's closest point on its nearest segment, and the distance, in chunks."""
    closest = np.zeros_like(points)
    dist = np.zeros(len(points))
    chunk = chunk or _chunk(len(origins))
    for s in range(0, len(points), chunk):
        c, d = segment_closest(points[s : s + chunk], origins, ends)
        j = np.argmin(d, axis=1)
        r = np.arange(len(j))
        closest[s : s + chunk], dist[s : s + chunk] = c[r, j], d[r, j]
    return closest, dist


def bone_heat(
    points: np.ndarray,
    triangles: np.ndarray,
    origins: np.ndarray,
    ends: np.ndarray,
    active: np.ndarray | None = None,
    influences: int = 4,
    block: int = 16,
    skin: SkinMesh | None = None,
    parents: np.ndarray | None = None,
) -> HeatWeights:
    """Bone-heat weights of every point (see the module docstring).

    Parameters
    ----------
    points, triangles
        The skin: (N, 3) points and (T, 3) triangles (any number of pieces, seams allowed).
    origins, ends
        (J, 3) bone segments, in the points' space.
    active
        (J,) bool: bones that deform the skin (the others get no weight); default all.
    influences
        Influences kept per point (the largest, normalised).
    skin
        :func:`skin_mesh` of the same points, triangles and bones, when already built.
    parents
        (J,) parent of each bone (-1 for a root): joint planes between a deforming bone and its
        deforming parent or child bound each bone's heat source (a point just past the elbow is
        the forearm's), as in :mod:`.nearest_bone`.
    """
    import robust_laplacian
    from scipy.sparse import diags
    from scipy.sparse.linalg import splu

    pts = np.asarray(points, dtype=np.float64)
    n_joints = len(origins)
    act = np.ones(n_joints, dtype=bool) if active is None else np.asarray(active, dtype=bool)
    if not act.any():
        act = np.ones(n_joints, dtype=bool)
    bones = np.nonzero(act)[0]
    o, e = np.asarray(origins, float)[bones], np.asarray(ends, float)[bones]
    k = min(influences, len(bones))
    gs = ge = None
    if parents is not None:
        from usd_artbody.binding.nearest_bone import guards

        gs, ge = guards(np.asarray(parents), bones)
    sk = skin if skin is not None else skin_mesh(pts, triangles, origins, ends)
    rep, welded, used, v, t = sk.rep, sk.welded, sk.used, sk.points, sk.triangles
    nv = len(v)
    size = float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0))) if len(pts) else 1.0
    out_j = np.zeros((nv, k), dtype=np.int64)
    out_w = np.zeros((nv, k))
    no_vis, fallback = 0, 0
    sources = np.zeros(n_joints, dtype=np.int64)
    if nv:
        comp, normals = sk.pieces, sk.normals
        vis_j, vis_d, near_j, near_d, tie_j = nearest_visible_bone(v, normals, o, e, gs, ge)
        # Pieces from which no bone is visible: nearest bones are their sources.
        seen = np.bincount(comp, weights=(vis_j >= 0), minlength=comp.max() + 1)
        blind = seen[comp] == 0
        fallback = int(np.sum(seen == 0))
        src_j = np.where(blind, near_j, vis_j)
        src_d = np.where(blind, near_d, vis_d)
        no_vis = int(np.sum((vis_j < 0) & ~blind))
        has = src_j >= 0
        h = np.zeros(nv)
        h[has] = HEAT_SCALE / np.maximum(src_d[has], 1e-4 * size) ** 2
        lap, mass = robust_laplacian.mesh_laplacian(v, t.astype(np.int64))
        mh = mass.diagonal() * h
        lu = splu((lap + diags(mh)).tocsc(), permc_spec="MMD_AT_PLUS_A")
        tie_j = np.where(blind | ~has, -1, tie_j)
        share = np.where(tie_j >= 0, 0.5, 1.0)
        count = np.bincount(src_j[has], minlength=len(bones))
        sources[bones] = count
        solve = np.nonzero(count + np.bincount(tie_j[tie_j >= 0], minlength=len(bones)))[0]
        for s in range(0, len(solve), block):
            cols = solve[s : s + block]
            rhs = np.zeros((nv, len(cols)))
            sel = has & np.isin(src_j, cols)
            rhs[sel, np.searchsorted(cols, src_j[sel])] = mh[sel] * share[sel]
            sel = (tie_j >= 0) & np.isin(tie_j, cols)
            rhs[sel, np.searchsorted(cols, tie_j[sel])] += 0.5 * mh[sel]
            x = np.clip(lu.solve(rhs), 0.0, None)
            cand_w = np.concatenate([out_w, x], axis=1)
            cand_j = np.concatenate([out_j, np.broadcast_to(cols, (nv, len(cols)))], axis=1)
            top = np.argpartition(-cand_w, k - 1, axis=1)[:, :k]
            out_w = np.take_along_axis(cand_w, top, axis=1)
            out_j = np.take_along_axis(cand_j, top, axis=1)
        total = out_w.sum(axis=1)
        dead = total <= 1e-12
        out_w[dead] = 0.0
        out_w[dead, 0] = 1.0
        out_j[dead, 0] = near_j[dead]
        out_w /= out_w.sum(axis=1, keepdims=True)
    # Back to the input points: welded copies share weights; unused points take their nearest.
    full_j = np.zeros((len(welded), k), dtype=np.int64)
    full_w = np.zeros((len(welded), k))
    full_j[used], full_w[used] = out_j, out_w
    if (~used).any():
        _, dist = segment_closest(welded[~used], o, e)
        full_j[~used, 0] = np.argmin(dist, axis=1)
        full_w[~used, 0] = 1.0
    order = np.argsort(-full_w, axis=1, kind="stable")
    full_j = np.take_along_axis(full_j, order, axis=1)
    full_w = np.take_along_axis(full_w, order, axis=1)
    return HeatWeights(
        bones[full_j[rep]].astype(np.int32),
        full_w[rep].astype(np.float32),
        int(len(pts) - len(welded)),
        no_vis,
        fallback,
        sources,
    )


def face_joints(
    counts: np.ndarray, indices: np.ndarray, joints: np.ndarray, weights: np.ndarray
) -> np.ndarray:
    """Each face's joint: the argmax of its corners' weights summed per joint, so the rigid
    pieces agree with the smooth skin. Memory O(corners x k), not faces x joints."""
    counts = np.asarray(counts, dtype=np.int64)
    face = np.repeat(np.arange(len(counts)), counts)
    cj = joints[indices].reshape(-1).astype(np.int64)
    cw = weights[indices].reshape(-1).astype(np.float64)
    cf = np.repeat(face, joints.shape[1])
    # Sum duplicates (face, joint) by sorting the pairs: one key per pair.
    key = cf * (int(cj.max(initial=0)) + 1) + cj
    uniq, inv = np.unique(key, return_inverse=True)
    total = np.bincount(inv, weights=cw)
    f_of = uniq // (int(cj.max(initial=0)) + 1)
    j_of = uniq % (int(cj.max(initial=0)) + 1)
    # Per face the pair of largest total (ties: the lower joint index, deterministic).
    order = np.lexsort((j_of, -total, f_of))
    first = np.ones(len(order), dtype=bool)
    first[1:] = f_of[order][1:] != f_of[order][:-1]
    out = np.full(len(counts), -1, dtype=np.int64)
    out[f_of[order][first]] = j_of[order][first]
    return out
