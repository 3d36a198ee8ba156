"""Preprocessing (paper 3.2): the skeleton array and the faceset array.

The **skeleton array** holds one *skeleton element* per joint: the joint's rest position in
world space and its link segment (from the joint to the link's end, ``origin + linkLength *
X``), plus the overall size of the skeleton. The **faceset array** holds, per faceset, its
position and size (bounding box) and the per-face data the later tests need: face centres and
areas, computed once, vectorised over all faces.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from usd_artbody.errors import ModelError
from usd_artbody.model.faceset import FaceSet


@dataclass
class SkeletonArray:
    """Skeleton elements in world space: one per joint, its link as a segment."""

    names: list[str]
    ids: np.ndarray
    parents: np.ndarray
    origins: np.ndarray  # (n, 3) joint positions
    ends: np.ndarray  # (n, 3) link end points

    @property
    def count(self) -> int:
        return len(self.names)

    @property
    def lengths(self) -> np.ndarray:
        return np.linalg.norm(self.ends - self.origins, axis=1)

    @property
    def points(self) -> np.ndarray:
        """Every origin and end, (2n, 3)."""
        return np.concatenate([self.origins, self.ends])

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        pts = self.points
        return pts.min(axis=0), pts.max(axis=0)

    @property
    def size(self) -> float:
        """Diagonal of the skeleton's bounding box."""
        lo, hi = self.bounds()
        return float(np.linalg.norm(hi - lo))

    def children(self, i: int) -> np.ndarray:
        return np.nonzero(self.parents == i)[0]

    def neighbours(self) -> list[set[int]]:
        """For each element: its parent and children (for neighbour-tolerant scores)."""
        out: list[set[int]] = [set() for _ in range(self.count)]
        for i, p in enumerate(self.parents):
            if p >= 0:
                out[i].add(int(p))
                out[int(p)].add(i)
        return out


@dataclass
class FacesetArray:
    """The facesets with their boxes and per-face centres and areas."""

    facesets: list[FaceSet]
    mins: np.ndarray  # (F, 3)
    maxs: np.ndarray
    face_centres: list[np.ndarray]  # per faceset (f, 3)
    face_areas: list[np.ndarray]  # per faceset (f,)

    @property
    def count(self) -> int:
        return len(self.facesets)

    @property
    def names(self) -> list[str]:
        return [f.name for f in self.facesets]

    @property
    def centres(self) -> np.ndarray:
        return 0.5 * (self.mins + self.maxs)

    @property
    def sizes(self) -> np.ndarray:
        return self.maxs - self.mins

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return self.mins.min(axis=0), self.maxs.max(axis=0)


def face_centres_and_areas(fs: FaceSet) -> tuple[np.ndarray, np.ndarray]:
    """Centroid (mean of the corners) and area of every polygon of a faceset, vectorised."""
    counts = fs.face_vertex_counts.astype(np.int64)
    idx = fs.face_vertex_indices
    pts = fs.points
    if len(counts) == 0:
        return np.zeros((0, 3)), np.zeros(0)
    if counts.min() == counts.max() and counts[0] in (3, 4):
        # All triangles or all quads: plain reshapes (a quad's area from its diagonals).
        corners = pts[idx.reshape(-1, int(counts[0]))]
        centres = corners.mean(axis=1)
        if counts[0] == 3:
            cross = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
        else:
            cross = np.cross(corners[:, 2] - corners[:, 0], corners[:, 3] - corners[:, 1])
        return centres, 0.5 * np.sqrt(np.einsum("ij,ij->i", cross, cross))
    starts = np.concatenate(([0], np.cumsum(counts)[:-1]))
    corner_pts = pts[idx]
    sums = np.add.reduceat(corner_pts, starts, axis=0)
    centres = sums / counts[:, None]
    tris = fs.triangulated()
    cross = np.cross(pts[tris[:, 1]] - pts[tris[:, 0]], pts[tris[:, 2]] - pts[tris[:, 0]])
    tri_area = 0.5 * np.linalg.norm(cross, axis=1)
    face_of_tri = np.repeat(np.arange(len(counts)), counts - 2)
    areas = np.bincount(face_of_tri, weights=tri_area, minlength=len(counts))
    return centres, areas


def faceset_array(facesets: list[FaceSet]) -> FacesetArray:
    """Build the faceset array; empty facesets and non-finite points are refused by name."""
    if not facesets:
        raise ModelError("binding: no facesets to bind")
    mins, maxs, cents, areas = [], [], [], []
    for fs in facesets:
        if fs.face_count == 0:
            raise ModelError(f"binding: faceset {fs.name!r} ({fs.node_path}) has no faces")
        if not np.all(np.isfinite(fs.points)):
            raise ModelError(
                f"binding: faceset {fs.name!r} ({fs.node_path}) has non-finite points (NaN/inf)"
            )
        lo, hi = fs.bounds()
        c, a = face_centres_and_areas(fs)
        mins.append(lo)
        maxs.append(hi)
        cents.append(c)
        areas.append(a)
    return FacesetArray(list(facesets), np.array(mins), np.array(maxs), cents, areas)


def skeleton_array(rig, world: np.ndarray | None = None) -> SkeletonArray:
    """The skeleton array of a :class:`~usd_artbody.kinematics.rig.Rig` at rest (or given world
    matrices)."""
    if rig.count == 0:
        raise ModelError("binding: the skeleton has no joints")
    w = rig.fk(rig.rest_dofs()) if world is None else world
    origins, ends = rig.link_points(w)
    if not (np.all(np.isfinite(origins)) and np.all(np.isfinite(ends))):
        raise ModelError("binding: the skeleton has non-finite joint positions")
    return SkeletonArray(list(rig.names), rig.ids.copy(), rig.parents.copy(), origins, ends)
