"""Bone heat (Baran & Popovic 2007) on meshes whose answer is known by construction: a tube
on two bones (symmetry, rigid far from the joint, half and half at it), a seam split in two
(the same weights as without the seam), a loose piece and a stray point (weighted, on their
nearest bone), the per-face argmax against a brute-force sum, and the visibility rule."""

from __future__ import annotations

import numpy as np
import pytest

from usd_artbody.binding.bone_heat import (
    bone_heat,
    face_joints,
    nearest_visible_bone,
    weld,
)

TWO_BONES = (np.array([[0.0, 0, 0], [1.0, 0, 0]]), np.array([[1.0, 0, 0], [2.0, 0, 0]]))


def tube(rings: int = 41, around: int = 16, length: float = 2.0, radius: float = 0.2):
    """A closed-ring open tube along X: points (rings*around, 3) and triangles."""
    x = np.linspace(0.0, length, rings)
    a = np.linspace(0.0, 2 * np.pi, around, endpoint=False)
    pts = np.stack(
        [
            np.repeat(x, around),
            radius * np.tile(np.cos(a), rings),
            radius * np.tile(np.sin(a), rings),
        ],
        axis=1,
    )
    tris = []
    for r in range(rings - 1):
        for k in range(around):
            p, q = r * around + k, r * around + (k + 1) % around
            tris += [(p, q, q + around), (p, q + around, p + around)]
    return pts, np.array(tris)


def dense(hw, joints: int) -> np.ndarray:
    return hw.dense(joints)


def test_two_bone_tube_is_rigid_far_from_the_joint_and_even_at_it() -> None:
    pts, tris = tube()
    hw = bone_heat(pts, tris, *TWO_BONES, parents=np.array([-1, 0]))
    w = dense(hw, 2)
    np.testing.assert_allclose(w.sum(axis=1), 1.0, atol=1e-6)
    x = pts[:, 0]
    assert w[x < 0.6, 0].min() > 0.95
    assert w[x > 1.4, 1].min() > 0.95
    ring = np.isclose(x, 1.0)
    assert ring.sum() == 16
    np.testing.assert_allclose(w[ring, 0], 0.5, atol=0.05)
    # Mirror symmetry about the joint: w0(x) = w1(2 - x), ring by ring.
    xs = np.unique(x)
    w0 = np.array([w[x == v, 0].mean() for v in xs])
    w1 = np.array([w[x == v, 1].mean() for v in xs])
    np.testing.assert_allclose(w0, w1[::-1], atol=0.02)
    assert np.all(np.diff(w1) >= -1e-6)  # monotone along the tube
    # Every vertex is a heat source of its nearest visible bone; the joint ring, tied, counts
    # for one of the two (and heats both by half).
    side = int(np.sum(x < 1.0))
    assert sorted(hw.sources.tolist()) == sorted([side, side + 16])


def test_seam_duplicates_are_welded_and_share_weights() -> None:
    pts, tris = tube()
    around = 16
    # Split the tube along its k=0 generatrix: the faces on one side use copies.
    seam = np.arange(0, len(pts), around)
    copies = np.arange(len(pts), len(pts) + len(seam))
    split_pts = np.concatenate([pts, pts[seam]])
    split_tris = tris.copy()
    last = (tris % around == around - 1).any(axis=1)  # faces between k=15 and k=0
    lut = dict(zip(seam.tolist(), copies.tolist(), strict=True))
    for f in np.nonzero(last)[0]:
        split_tris[f] = [lut.get(int(v), int(v)) for v in tris[f]]
    rep, welded = weld(split_pts)
    assert len(welded) == len(pts)
    np.testing.assert_array_equal(rep[copies], rep[seam])
    a = dense(bone_heat(pts, tris, *TWO_BONES, parents=np.array([-1, 0])), 2)
    hw = bone_heat(split_pts, split_tris, *TWO_BONES, parents=np.array([-1, 0]))
    b = dense(hw, 2)
    assert hw.welded == len(seam)
    np.testing.assert_allclose(b[: len(pts)], a, atol=1e-6)
    np.testing.assert_array_equal(b[copies], b[seam])


def test_loose_piece_and_stray_point_are_weighted_on_their_nearest_bone() -> None:
    pts, tris = tube()
    # A small closed box far above bone 1, and a point no face uses, near bone 0.
    box = np.array(
        [[x, y, z] for x in (1.6, 1.8) for y in (3.0, 3.2) for z in (-0.1, 0.1)], dtype=float
    )
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    box_tris = np.array([t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))])
    stray = np.array([[0.3, 1.0, 0.0]])
    allp = np.concatenate([pts, box, stray])
    allt = np.concatenate([tris, box_tris + len(pts)])
    hw = bone_heat(allp, allt, *TWO_BONES, parents=np.array([-1, 0]))
    w = dense(hw, 2)
    np.testing.assert_allclose(w.sum(axis=1), 1.0, atol=1e-6)
    assert np.all(np.argmax(w[len(pts) : len(pts) + 8], axis=1) == 1)
    assert w[-1, 0] == pytest.approx(1.0)


def test_face_joints_is_the_argmax_of_summed_corner_weights() -> None:
    rng = np.random.default_rng(7)
    counts = rng.integers(3, 6, size=200)
    idx = rng.integers(0, 50, size=int(counts.sum()))
    joints = rng.integers(0, 9, size=(50, 4))
    weights = rng.random((50, 4))
    got = face_joints(counts, idx, joints, weights)
    start = 0
    for f, c in enumerate(counts):
        acc = np.zeros(9)
        for v in idx[start : start + c]:
            np.add.at(acc, joints[v], weights[v])
        start += c
        assert got[f] == int(np.argmax(acc)), f


def test_a_bone_in_front_of_the_surface_is_not_visible() -> None:
    p = np.array([[0.0, 0, 0]])
    n = np.array([[0.0, 0, 1]])  # outward normal +Z
    origins = np.array([[-1.0, 0, 0.1], [-1.0, 0, -0.5]])  # A just outside, B inside
    ends = origins + np.array([2.0, 0, 0])
    vis, vis_d, near, near_d, _ = nearest_visible_bone(p, n, origins, ends)
    assert near[0] == 0 and near_d[0] == pytest.approx(0.1)
    assert vis[0] == 1 and vis_d[0] == pytest.approx(0.5)
