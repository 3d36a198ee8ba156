"""Scoring a binding against artist weights (ground truth nobody here wrote).

Per face, the truth is the joint with the largest summed artist weight over the face's
vertices. Three figures: **face accuracy** (share of faces bound to their truth),
**area-weighted accuracy** (the same weighted by face area), and **neighbour-tolerant
accuracy** (the truth's parent or child also counts: the faces along a joint are where artists
and algorithms disagree most and where either bone is a defensible choice).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from usd_artbody.binding.preprocessing import face_centres_and_areas
from usd_artbody.model.faceset import FaceSet


def face_truth(fs: FaceSet, joints: np.ndarray, weights: np.ndarray, n_joints: int) -> np.ndarray:
    """The joint with the largest summed weight over each face's vertices."""
    counts = fs.face_vertex_counts.astype(np.int64)
    face_of_corner = np.repeat(np.arange(len(counts)), counts)
    vj = joints[fs.face_vertex_indices]  # (corners, k)
    vw = weights[fs.face_vertex_indices]
    acc = np.zeros((len(counts), n_joints))
    np.add.at(acc, (np.repeat(face_of_corner, vj.shape[1]), vj.reshape(-1)), vw.reshape(-1))
    return np.argmax(acc, axis=1)


@dataclass(frozen=True)
class Score:
    faces: int
    face_accuracy: float
    area_accuracy: float
    neighbour_accuracy: float

    def __str__(self) -> str:
        return (
            f"{self.faces} faces: face accuracy {100 * self.face_accuracy:.1f}%, area-weighted "
            f"{100 * self.area_accuracy:.1f}%, neighbour-tolerant "
            f"{100 * self.neighbour_accuracy:.1f}%"
        )


def score(fs: FaceSet, predicted: np.ndarray, truth: np.ndarray, parents: np.ndarray) -> Score:
    """Compare predicted joints per face with the truth (joint indices of one skeleton)."""
    parents = np.asarray(parents)
    _, area = face_centres_and_areas(fs)
    hit = predicted == truth
    near = hit | (parents[truth] == predicted) | (parents[predicted] == truth)
    return Score(
        len(truth),
        float(hit.mean()),
        float((area * hit).sum() / max(area.sum(), 1e-300)),
        float(near.mean()),
    )
