"""Pictures of a stage: headless, shaded, faces coloured by their joint or faceset, with the
skeleton drawn over. Uses matplotlib (Agg) for the drawing; we only project and shade.

Meshes and implicit Cubes, Spheres, Cylinders and Cones (tessellated by
:func:`usd_artbody.formats.usd.meshes.implicit_shape`, as the geometry readers do) are gathered
with their world transforms at the requested time, projected orthographically for a view
(``front``, ``side``, ``top`` or ``three-quarter``), shaded with a Lambert term from a light at
the camera, depth-sorted (painter's algorithm) and filled; joints are dots and links lines on
top. Frames of a range make an animated GIF.
"""

from __future__ import annotations

import colorsys
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pxr import Usd, UsdGeom

from usd_artbody.errors import ArtBodyError
from usd_artbody.formats.usd.meshes import implicit_shape
from usd_artbody.model import schema as S
from usd_artbody.stage.authoring import atomic_output, has_api

VIEWS = {  # azimuth about the up axis, elevation (degrees)
    "front": (0.0, 0.0),
    "side": (90.0, 0.0),
    "back": (180.0, 0.0),
    "top": (0.0, 89.0),
    "three-quarter": (35.0, 20.0),
}

_IMPLICIT = ("Cube", "Sphere", "Cylinder", "Cone")


def palette(key: str | int) -> tuple[float, float, float]:
    """A stable, distinct colour for a key (golden-ratio hues)."""
    k = key if isinstance(key, int) else zlib.crc32(str(key).encode())
    h = (k * 0.618033988749895) % 1.0
    return colorsys.hsv_to_rgb(h, 0.55, 0.95)


@dataclass
class _Geom:
    points: np.ndarray  # world (N, 3)
    counts: np.ndarray
    indices: np.ndarray
    color: tuple[float, float, float] | np.ndarray  # one colour, or (faces, 3)
    path: str = ""  # the prim drawn


def _joint_of(prim: Usd.Prim) -> Usd.Prim | None:
    p = prim.GetParent()
    while p and not p.IsPseudoRoot():
        if has_api(p, S.JOINT_API):
            return p
        p = p.GetParent()
    return None


def gather(
    stage: Usd.Stage, time: float | None, color_by: str, joint: str | None = None
) -> list[_Geom]:
    """Every visible Mesh and implicit Cube/Sphere/Cylinder/Cone prim (tessellated) in world
    space, with the colour asked for; smooth skins posed at *time* by their weights
    (``color_by="weights"``: *joint*'s weights as a heat map)."""
    tc = Usd.TimeCode.Default() if time is None else Usd.TimeCode(time)
    cache = UsdGeom.XformCache(tc)
    out = []
    for prim in stage.Traverse():
        if not prim.IsA(UsdGeom.Gprim) or _smooth_skin(prim):
            continue
        if UsdGeom.Imageable(prim).ComputeVisibility(tc) == UsdGeom.Tokens.invisible:
            continue
        m = np.array(cache.GetLocalToWorldTransform(prim), dtype=np.float64)  # row vectors
        if prim.IsA(UsdGeom.Mesh):
            mesh = UsdGeom.Mesh(prim)
            pts = mesh.GetPointsAttr().Get(tc)
            counts = mesh.GetFaceVertexCountsAttr().Get(tc)
            idx = mesh.GetFaceVertexIndicesAttr().Get(tc)
            if pts is None or counts is None or idx is None or len(counts) == 0:
                continue
            pts = np.asarray(pts, dtype=np.float64)
            counts, idx = np.asarray(counts), np.asarray(idx)
        elif prim.GetTypeName() in _IMPLICIT:
            # Tessellated in the prim's space as the geometry readers do (the same shapes).
            pts, counts, idx, params = implicit_shape(prim, tc)
            if not all(np.isfinite(v) for v in params.values() if isinstance(v, float)):
                continue
        else:
            continue
        world = pts @ m[:3, :3] + m[3, :3]
        if color_by == "joint":
            j = _joint_of(prim)
            color = (
                palette(int(j.GetAttribute(S.JOINT_ID).Get() or 0) * 7 + 3)
                if j
                else (0.7, 0.7, 0.7)
            )
        elif color_by == "faceset":
            src = prim.GetAttribute(S.SOURCE_FACESET)
            color = palette(src.Get() if src and src.Get() else prim.GetName())
        else:
            dc = UsdGeom.Gprim(prim).GetDisplayColorAttr().Get(tc)
            color = (float(dc[0][0]), float(dc[0][1]), float(dc[0][2])) if dc else (0.7, 0.7, 0.7)
        out.append(_Geom(world, counts, idx, color, str(prim.GetPath())))
    return out + _posed_skins(stage, time, color_by, joint)


def _smooth_skin(prim: Usd.Prim) -> bool:
    """A mesh of a body's smooth skin (drawn posed by :func:`_posed_skins`)."""
    parent = prim.GetParent()
    return parent.GetName() == S.SMOOTH_SKIN and bool(parent.GetAttribute(S.SKIN_BIND_TRANSFORMS))


def _posed_skins(stage: Usd.Stage, time: float | None, color_by: str, joint: str | None):
    """Smooth skins deformed by their weights at *time*, coloured per face."""
    from usd_artbody.binding.smooth_skin import heat_colors, posed_smooth_skins

    out = []
    for s in posed_smooth_skins(stage, time):
        if color_by == "weights":
            color = heat_colors(s.face_values(s.joint_weight(joint or "")))
        elif color_by == "joint":
            color = np.array([palette(int(i) * 7 + 3) for i in s.joint_ids])[s.dominant_joints()]
        else:
            color = np.array([0.7, 0.7, 0.7])
        out.append(_Geom(s.points, s.counts, s.indices, color, s.path))
    return out


def _skeleton_lines(stage: Usd.Stage, time: float | None) -> list[tuple[np.ndarray, np.ndarray]]:
    from usd_artbody.kinematics.rig import Rig, read_local
    from usd_artbody.model.body import Body

    try:
        body = Body.find(stage)
    except ArtBodyError:
        return []
    rig = Rig.from_body(body, time)
    if rig.count == 0:
        return []
    q, t = read_local(body, rig, time)
    origin, end = rig.link_points(rig.world_matrices(q, t))
    lines = [(origin[i], end[i]) for i in range(rig.count)]
    lines += [
        (origin[rig.parents[i]] if rig.parents[i] >= 0 else origin[i], origin[i])
        for i in range(rig.count)
    ]
    return lines


def _basis(view: str, up_axis: str) -> np.ndarray:
    az, el = VIEWS[view]
    a, e = np.radians(az), np.radians(el)
    # Camera looks along -forward; Y-up world (Z-up is turned to Y-up first).
    right = np.array([np.cos(a), 0.0, -np.sin(a)])
    fwd = np.array([np.sin(a) * np.cos(e), np.sin(e), np.cos(a) * np.cos(e)])
    up = np.cross(fwd, right)
    m = np.stack([right, up, fwd])  # rows: screen x, screen y, depth (towards camera)
    if up_axis == "Z":
        m = m @ np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]])
    return m


def draw(
    stage: Usd.Stage,
    ax,
    time: float | None,
    view: str,
    color_by: str,
    skeleton: bool,
    limits=None,
    joint: str | None = None,
):
    """Draw the stage at *time* on a matplotlib axes; returns the 2D limits used."""
    from matplotlib.collections import LineCollection, PolyCollection

    up = "Z" if UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z else "Y"
    basis = _basis(view, up)
    polys, colors, depth = [], [], []
    light = np.array([0.3, 0.5, 1.0])
    light /= np.linalg.norm(light)
    for g in gather(stage, time, color_by, joint):
        p = g.points @ basis.T
        starts = np.concatenate(([0], np.cumsum(g.counts)[:-1]))
        # Face normals from the first three corners (screen space, towards the camera +z).
        i0 = g.indices[starts]
        i1 = g.indices[starts + 1]
        i2 = g.indices[starts + 2]
        n = np.cross(p[i1] - p[i0], p[i2] - p[i0])
        nn = np.linalg.norm(n, axis=1)
        n = n / np.where(nn > 0, nn, 1)[:, None]
        shade = 0.25 + 0.75 * np.abs(n @ light)
        corner = p[g.indices]
        splits = np.split(corner[:, :2], np.cumsum(g.counts)[:-1])
        polys.extend(splits)
        base = np.array(g.color, dtype=np.float64).reshape(-1, 3)  # one colour or one per face
        colors.append(np.clip(base * shade[:, None], 0, 1))
        depth.append(np.add.reduceat(corner[:, 2], starts) / g.counts)
    if polys:
        d = np.concatenate(depth)
        order = np.argsort(d)
        cols = np.concatenate(colors)[order]
        pc = PolyCollection(
            [polys[i] for i in order], facecolors=cols, edgecolors=cols, linewidths=0.2
        )
        ax.add_collection(pc)
    pts2 = [np.concatenate(polys)] if polys else []
    if skeleton:
        lines = _skeleton_lines(stage, time)
        if lines:
            seg = np.array([[a @ basis.T, b @ basis.T] for a, b in lines])[:, :, :2]
            ax.add_collection(LineCollection(list(seg), colors="black", linewidths=1.6, zorder=5))
            joints = seg.reshape(-1, 2)
            ax.scatter(joints[:, 0], joints[:, 1], s=9, c="crimson", zorder=6)
            pts2.append(joints)
    if limits is None:
        allp = np.concatenate(pts2) if pts2 else np.zeros((1, 2))
        lo, hi = allp.min(axis=0), allp.max(axis=0)
        pad = 0.05 * float(max(hi - lo)) + 1e-9
        limits = (lo - pad, hi + pad)
    lo, hi = limits
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.axis("off")
    return limits


def render(
    stage: Usd.Stage,
    out: str | Path,
    *,
    time: float | None = None,
    frames: tuple[int, int] | None = None,
    view: str = "front",
    color_by: str = "joint",
    skeleton: bool = True,
    size: int = 640,
    title: str | None = None,
    joint: str | None = None,
) -> Path:
    """Render *stage* to a PNG (one time) or an animated GIF (``frames=(a, b)``).

    Smooth skins are drawn deformed by their weights at the time; ``color_by="weights"``
    paints *joint*'s weights on them as a heat map (blue 0 .. red 1)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if view not in VIEWS:
        raise ArtBodyError(f"unknown view {view!r} (one of {', '.join(VIEWS)})")
    if color_by not in ("joint", "faceset", "display", "weights"):
        raise ArtBodyError(f"unknown --color-by {color_by!r} (joint, faceset, display or weights)")
    if color_by == "weights" and not joint:
        raise ArtBodyError("--color weights needs --joint JOINT (whose weights to paint)")
    out = Path(out)
    ext = out.suffix.lower()
    if ext not in (".png", ".gif"):
        raise ArtBodyError(f"{out}: render writes .png or .gif")
    dpi = 100
    fig = plt.figure(figsize=(size / dpi, size / dpi), dpi=dpi)
    ax = fig.add_axes((0.0, 0.0, 1.0, 0.94 if title else 1.0))
    if title:
        fig.suptitle(title, fontsize=10)
    try:
        if ext == ".png" or frames is None:
            draw(stage, ax, time, view, color_by, skeleton, joint=joint)
            with atomic_output(out) as tmp:
                fig.savefig(tmp, format="png", dpi=dpi)
            return out
        from matplotlib.animation import FuncAnimation, PillowWriter

        a, b = frames
        if b < a:
            raise ArtBodyError(f"bad frame range {a}:{b}")
        limits = draw(stage, ax, float(a), view, color_by, skeleton, joint=joint)

        def update(f):
            ax.clear()
            draw(stage, ax, float(f), view, color_by, skeleton, limits, joint)

        anim = FuncAnimation(fig, update, frames=range(a, b + 1))
        fps = stage.GetFramesPerSecond() or 24
        with atomic_output(out) as tmp:
            anim.save(str(tmp), writer=PillowWriter(fps=min(fps, 25)))
        return out
    finally:
        plt.close(fig)


def render_candidate_table(table, out: str | Path, max_rows: int = 60) -> Path:
    """A picture of the binding's candidate table after each pass: facesets down, skeleton
    elements across, a filled cell for each '1' (one panel per pass)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    passes = table.history
    elements = table.elements
    out = Path(out)
    cols = len(passes)
    rows_max = min(max(len(p.rows) for p in passes), max_rows)
    fig_w = max(6.0, 0.16 * len(elements) * cols + 2.5 * cols)
    fig_h = max(4.0, 0.14 * rows_max + 2.5)
    fig, axes = plt.subplots(1, cols, figsize=(fig_w, fig_h), squeeze=False)
    for ax, p in zip(axes[0], passes, strict=True):
        data = p.table[:max_rows]
        ax.imshow(data, cmap="Blues", vmin=0, vmax=1.3, aspect="auto", interpolation="nearest")
        ax.set_title(f"{p.name}\n{int(p.table.sum())} links", fontsize=8)
        ax.set_xticks(range(len(elements)))
        ax.set_xticklabels(elements, rotation=90, fontsize=5)
        ax.set_yticks(range(len(data)))
        ax.set_yticklabels(p.rows[:max_rows], fontsize=5)
        ax.set_xticks(np.arange(-0.5, len(elements), 1), minor=True)
        ax.set_yticks(np.arange(-0.5, len(data), 1), minor=True)
        ax.grid(which="minor", color="#dddddd", linewidth=0.3)
        ax.tick_params(which="minor", length=0)
    fig.suptitle("Candidate table after each pass (facesets x skeleton elements)", fontsize=10)
    fig.tight_layout()
    with atomic_output(out) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)
    return out
