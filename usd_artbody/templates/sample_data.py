"""Built-in sample geometry, written by the project (no external files).

:func:`procedural_human` makes a mannequin of separate parts — the kind of model a general
modeller produces and the paper binds: head, neck, upper body, hips, shoulder caps, upper arms,
forearms, hands, thighs, shins and feet, each a closed faceset, in centimetres (175 cm tall,
feet on y = 0, facing +Z). It is deliberately *not* aligned with the ``human20`` template
(metres, pelvis at 1 m), so binding must calibrate (eq. 3).

:func:`tube_mesh` puts a closed tube around every link of any skeleton, for tests and
benchmarks of a given size.
"""

from __future__ import annotations

import numpy as np

from usd_artbody.model.faceset import FaceSet

# Parts of the mannequin: (name, start, end, radius at start, radius at end), centimetres.
# Left is +X. Tubes overlap a little at the joints, as modelled parts do.
_HUMAN_PARTS = [
    ("head", (0, 152, 1), (0, 172, 1), 9.0, 8.0),
    ("neck", (0, 143, 0), (0, 154, 0), 5.0, 5.0),
    ("upper_body", (0, 103, 0), (0, 146, 0), 16.0, 18.0),
    ("hips", (0, 88, 0), (0, 106, 0), 16.5, 15.5),
    ("l_shoulder", (17, 142, 0), (24, 141, 0), 6.5, 6.0),
    ("r_shoulder", (-17, 142, 0), (-24, 141, 0), 6.5, 6.0),
    ("l_upper_arm", (22, 141, 0), (46, 141, 0), 5.0, 4.0),
    ("r_upper_arm", (-22, 141, 0), (-46, 141, 0), 5.0, 4.0),
    ("l_forearm", (46, 141, 0), (70, 141, 0), 4.0, 3.0),
    ("r_forearm", (-46, 141, 0), (-70, 141, 0), 4.0, 3.0),
    ("l_hand", (70, 141, 0), (86, 141, 0), 3.0, 2.0),
    ("r_hand", (-70, 141, 0), (-86, 141, 0), 3.0, 2.0),
    ("l_thigh", (9, 92, 0), (9, 51, 0), 8.0, 5.5),
    ("r_thigh", (-9, 92, 0), (-9, 51, 0), 8.0, 5.5),
    ("l_shin", (9, 51, 0), (9, 8, 0), 5.5, 4.0),
    ("r_shin", (-9, 51, 0), (-9, 8, 0), 5.5, 4.0),
    ("l_foot", (9, 5, -4), (9, 3, 19), 4.5, 3.0),
    ("r_foot", (-9, 5, -4), (-9, 3, 19), 4.5, 3.0),
]
_HUMAN_COLORS = {
    "head": (0.93, 0.76, 0.64),
    "neck": (0.93, 0.76, 0.64),
    "upper_body": (0.2, 0.35, 0.7),
    "hips": (0.25, 0.25, 0.3),
    "shoulder": (0.2, 0.35, 0.7),
    "upper_arm": (0.2, 0.35, 0.7),
    "forearm": (0.93, 0.76, 0.64),
    "hand": (0.93, 0.76, 0.64),
    "thigh": (0.25, 0.25, 0.3),
    "shin": (0.25, 0.25, 0.3),
    "foot": (0.4, 0.25, 0.15),
}


def _frame(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a = axis / np.linalg.norm(axis)
    ref = np.array([0.0, 0.0, 1.0]) if abs(a[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    u = np.cross(a, ref)
    u /= np.linalg.norm(u)
    return u, np.cross(a, u)


def capsule(
    p0,
    p1,
    r0: float,
    r1: float,
    around: int = 16,
    along: int = 8,
    caps: int = 4,
    cap_depth: float = 0.35,
) -> tuple[np.ndarray, list[np.ndarray]]:
    """A closed tube from p0 to p1 with rounded caps reaching *cap_depth* x radius beyond its
    ends: points and quad/triangle faces.

    Returns ``(points (N, 3), faces)`` where faces is a list of index arrays (quads in the
    body, triangles at the poles), in counter-clockwise order seen from outside.
    """
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    axis = p1 - p0
    length = float(np.linalg.norm(axis))
    a = axis / length
    u, v = _frame(axis)
    theta = np.linspace(0, 2 * np.pi, around, endpoint=False)
    ring_dir = np.cos(theta)[:, None] * u + np.sin(theta)[:, None] * v  # (around, 3)
    rings = []
    # cap at p0: angles from pole to equator
    for k in range(1, caps + 1):
        phi = (np.pi / 2) * k / (caps + 1)
        rings.append(p0 - a * cap_depth * r0 * np.cos(phi) + ring_dir * (r0 * np.sin(phi)))
    for k in range(along + 1):
        s = k / along
        r = r0 + (r1 - r0) * s
        rings.append(p0 + axis * s + ring_dir * r)
    for k in range(caps, 0, -1):
        phi = (np.pi / 2) * k / (caps + 1)
        rings.append(p1 + a * cap_depth * r1 * np.cos(phi) + ring_dir * (r1 * np.sin(phi)))
    body = np.concatenate(rings)
    south = p0 - a * cap_depth * r0
    north = p1 + a * cap_depth * r1
    pts = np.concatenate([body, south[None], north[None]])
    n_rings = len(rings)
    s_idx, n_idx = len(body), len(body) + 1
    faces: list[np.ndarray] = []
    j = np.arange(around)
    jn = (j + 1) % around
    for i in range(n_rings - 1):
        a0, a1 = i * around, (i + 1) * around
        faces.extend(np.stack([a0 + j, a0 + jn, a1 + jn, a1 + j], axis=1))
    faces.extend(np.stack([np.full(around, s_idx), jn, j], axis=1))
    last = (n_rings - 1) * around
    faces.extend(np.stack([np.full(around, n_idx), last + j, last + jn], axis=1))
    # The ring order runs from p0 to p1 and u x v = a: quads (i,j),(i,j+1),(i+1,j+1),(i+1,j)
    # wind counter-clockwise seen from outside.
    return pts, faces


def _faceset(
    name: str, parts: list[tuple[np.ndarray, list[np.ndarray]]], color, source: str
) -> FaceSet:
    points, counts, indices = [], [], []
    base = 0
    for pts, faces in parts:
        points.append(pts)
        for f in faces:
            counts.append(len(f))
            indices.append(np.asarray(f) + base)
        base += len(pts)
    return FaceSet(
        name=name,
        points=np.concatenate(points),
        face_vertex_counts=np.array(counts),
        face_vertex_indices=np.concatenate(indices),
        color=color,
        source_file=source,
        node_path=name,
        group_path=(name,),
    )


def procedural_human(
    around: int = 16, along: int = 8, merge: dict[str, list[str]] | None = None
) -> list[FaceSet]:
    """The built-in mannequin, one faceset per part (see the module docstring).

    ``merge`` joins parts into one faceset, e.g. ``{"l_arm": ["l_upper_arm", "l_forearm"]}``
    (so binding has a faceset to split).
    """
    parts = {}
    for name, p0, p1, r0, r1 in _HUMAN_PARTS:
        parts[name] = capsule(p0, p1, r0, r1, around, along)
    groups = merge or {}
    merged = {m for members in groups.values() for m in members}
    out = []
    for name, *_ in _HUMAN_PARTS:
        if name in merged:
            continue
        key = name.split("_", 1)[-1] if name[:2] in ("l_", "r_") else name
        out.append(_faceset(name, [parts[name]], _HUMAN_COLORS.get(key), "procedural_human"))
    for gname, members in groups.items():
        key = members[0].split("_", 1)[-1] if members[0][:2] in ("l_", "r_") else members[0]
        out.append(
            _faceset(gname, [parts[m] for m in members], _HUMAN_COLORS.get(key), "procedural_human")
        )
    return out


def tube_mesh(
    origins: np.ndarray,
    ends: np.ndarray,
    groups: list[list[int]],
    triangles: int,
    radius: float = 0.15,
) -> list[FaceSet]:
    """Closed tubes (radius x link length) around every link, grouped into facesets, with
    about *triangles* triangles in all (quads count as two). Links of zero length get none."""
    lengths = np.linalg.norm(ends - origins, axis=1)
    live = lengths > 0
    n = int(live.sum())
    # A capsule with 2-ring caps has 2 * around * (along + 5) triangles; along = around / 2,
    # so around**2 + 10 * around per capsule.
    per = triangles / max(n, 1)
    around = max(6, int(np.round((-10 + np.sqrt(100 + 4 * per)) / 2)))
    along = max(2, around // 2)
    out = []
    for g, members in enumerate(groups):
        parts = [
            capsule(
                origins[i],
                ends[i],
                radius * lengths[i],
                0.8 * radius * lengths[i],
                around,
                along,
                caps=2,
            )
            for i in members
            if live[i]
        ]
        if parts:
            out.append(_faceset(f"part{g}", parts, None, "tube_mesh"))
    return out
