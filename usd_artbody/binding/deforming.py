"""Which bones deform the skin: production rigs carry bones the skin must not follow (face
and eye bones inside a head, IK targets, twist helpers without geometry). Given weight, they
steal the faces of the bone whose volume they sit in.

Detected from the skin and the links (each bone's **depth**: signed distance of a point of its
link below the skin, from the nearest skin vertex and its outward normal). Two kinds of bone
are *suspect*:

- **outside the skin** — the link's midpoint lies outside the skin by more than 10 % of the
  link's length: an eye in its socket, a tongue or a jaw bone crossing the mouth cavity;
- **on the skin** — a non-root bone whose head lies on the skin (within 0.1 % of the skin's
  size) and whose link stays in a shell thinner than a quarter of its length: the facial
  "muscle" bones anchored at skin vertices, surface helpers.

A suspect alone may be a thin toe, so suspects are excluded only as a group or when clearly
apart from the skin:

- **a helper rig inside another bone's volume** — a bone with at least 8 descendants, at
  least half of them and half of its children suspect (a face rig under the head): its whole
  subtree is taken out, the bone itself kept (the head keeps the face);
- **wholly outside** — head, middle and end of the link all outside the skin by more than 1 %
  of the skin's size: an IK target or pole beside the limb;
- **no skin around its link** needs no rule: a bone that is no vertex's nearest visible bone
  gets no heat (:mod:`.bone_heat`), and is reported as such.

Then ``exclude`` patterns (``fnmatch`` on joint names) remove bones and ``include`` patterns
put bones back; ``include`` wins over both.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from fnmatch import fnmatchcase

import numpy as np

OUTSIDE = 0.1
"""A midpoint outside the skin by more than this x the link's length: outside."""

SURFACE = 1e-3
"""A head within this x the skin's bounding-box diagonal: on the skin."""

APART = 0.01
"""A link outside the skin by more than this x the skin's diagonal all along: wholly outside."""

SHELL = 0.25
"""A link on the skin whose midpoint is less than this x its length deep: a surface bone."""

RIG_DESCENDANTS = 8
"""At least this many descendants, half of them (and of the children) outside or on the skin: a
helper rig. Bones are visited parents first, so the highest such bone takes its subtree."""


@dataclass
class Deforming:
    """The deforming mask and why each excluded bone was excluded."""

    mask: np.ndarray  # (J,) bool
    reasons: dict[str, str] = field(default_factory=dict)  # joint name -> why not deforming

    def excluded(self) -> list[str]:
        return list(self.reasons)


def signed_depth(queries: np.ndarray, points: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Depth of query points below the skin (positive inside), by the nearest skin vertex."""
    from scipy.spatial import cKDTree

    d, i = cKDTree(points).query(queries)
    outside = np.einsum("ij,ij->i", queries - points[i], normals[i]) > 0
    return np.where(outside, -d, d)


def _descendants(parents: np.ndarray) -> list[list[int]]:
    children: list[list[int]] = [[] for _ in parents]
    for j, p in enumerate(parents):
        if p >= 0:
            children[int(p)].append(j)
    out: list[list[int]] = []
    for j in range(len(parents)):
        seen, stack = [], list(children[j])
        while stack:
            c = stack.pop()
            seen.append(c)
            stack.extend(children[c])
        out.append(seen)
    return out


def _helper_rigs(
    mask: np.ndarray,
    reasons: dict[str, str],
    parents: np.ndarray,
    names: list[str],
    suspect: dict[int, str],
) -> None:
    """Take out the subtree of a bone whose descendants are mostly suspect."""
    flagged = np.zeros(len(mask), dtype=bool)
    flagged[list(suspect)] = True
    for a, desc in enumerate(_descendants(parents)):
        if len(desc) < RIG_DESCENDANTS or not mask[a]:
            continue
        bad = int(flagged[desc].sum())
        kids = np.nonzero(parents == a)[0]
        if 2 * bad >= len(desc) and 2 * int(flagged[kids].sum()) >= len(kids):
            for c in desc:
                if mask[c]:
                    mask[c] = False
                    why = f"; {suspect[c]}" if c in suspect else ""
                    reasons[names[c]] = (
                        f"helper rig inside {names[a]}'s volume ({bad} of its {len(desc)} "
                        f"descendants outside or on the skin{why})"
                    )


def deforming_bones(
    points: np.ndarray,
    normals: np.ndarray,
    origins: np.ndarray,
    ends: np.ndarray,
    parents: np.ndarray,
    names: list[str],
    exclude: tuple[str, ...] = (),
    include: tuple[str, ...] = (),
    detect: bool = True,
) -> Deforming:
    """The bones that deform the skin (see the module docstring). *points* and *normals* are
    the welded skin's used vertices and outward normals."""
    n = len(names)
    mask = np.ones(n, dtype=bool)
    reasons: dict[str, str] = {}
    if detect and len(points) and n > 1:
        size = float(np.linalg.norm(points.max(axis=0) - points.min(axis=0))) or 1.0
        length = np.linalg.norm(ends - origins, axis=1)
        head = signed_depth(origins, points, normals)
        mid = signed_depth(0.5 * (origins + ends), points, normals)
        end = signed_depth(ends, points, normals)
        suspect: dict[int, str] = {}
        for j in range(n):
            if length[j] <= 0:
                continue
            if mid[j] < -OUTSIDE * length[j]:
                suspect[j] = f"link midpoint {-mid[j]:.3g} outside the skin"
            elif parents[j] >= 0 and abs(head[j]) <= SURFACE * size and mid[j] < SHELL * length[j]:
                suspect[j] = f"head on the skin, link {mid[j]:.3g} deep at its middle"
            if max(head[j], mid[j], end[j]) < -APART * size:
                mask[j] = False
                reasons[names[j]] = "wholly outside the skin"
        _helper_rigs(mask, reasons, np.asarray(parents), names, suspect)
    for j, name in enumerate(names):
        if any(fnmatchcase(name, p) for p in exclude):
            mask[j] = False
            reasons[name] = "excluded by pattern"
    for j, name in enumerate(names):
        if any(fnmatchcase(name, p) for p in include):
            mask[j] = True
            reasons.pop(name, None)
    if not mask.any():  # nothing left: every bone deforms rather than none
        return Deforming(np.ones(n, dtype=bool), {})
    return Deforming(mask, reasons)
