"""The editor's 3D view: what the stage holds, as viser scene nodes, updated cheaply.

Node layout (names are what the page's ``window.__viserMutable.nodeRefFromName`` holds)::

    /artbody                  the body prim's local-to-world transform (scale included)
    /artbody/j<ID>            one frame per joint, in body space (our FK), no axes drawn
    /artbody/j<ID>/ball       the joint's ball
    /artbody/j<ID>/m<K>       each bound piece under the joint, sent ONCE in the joint's frame
    /artbody/bones            line segments: joint to parent, joint to link end
    /artbody/skin/s<K>        smooth skins (points deformed by their weights each change)
    /artbody/geom/g<K>        geometry not bound to a joint (imported, before ``bind``)

:meth:`SceneView.refresh` compares the stage's *structure* (joints, gprims and the layer's
geometry edits) with what was sent: when it is the same, only the joint frames move (and
smooth skins are re-skinned); else the nodes are rebuilt. So a pose of a 500k-triangle body
sends a few hundred bytes per joint, not the mesh.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from pxr import Usd, UsdGeom

from usd_artbody.errors import ArtBodyError
from usd_artbody.kinematics.rig import Rig, read_local
from usd_artbody.kinematics.rotations import matrix_to_quat
from usd_artbody.model import schema as S
from usd_artbody.model.body import Body
from usd_artbody.stage.authoring import has_api
from usd_artbody.stage.render import palette

if TYPE_CHECKING:  # viser is an optional extra (usd-artbody[edit])
    import viser

BODY_NODE = "/artbody"
BALL_COLOR = (40, 40, 40)
SELECTED_COLOR = (255, 200, 0)


def joint_node(joint_id: int) -> str:
    """The scene node name of joint *joint_id*'s frame."""
    return f"{BODY_NODE}/j{joint_id}"


def _rgb(c) -> tuple[int, int, int]:
    r, g, b = (round(255 * min(max(float(v), 0.0), 1.0)) for v in c)
    return r, g, b


def decompose(m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(wxyz, position, scale) of a column-vector 4x4 (rotation, per-axis scale, translation)."""
    lin = m[:3, :3]
    scale = np.linalg.norm(lin, axis=0)
    rot = lin / np.where(scale > 0, scale, 1.0)
    return matrix_to_quat(rot), m[:3, 3].copy(), scale


def triangles(counts: np.ndarray, indices: np.ndarray) -> np.ndarray:
    """Fan-triangulate USD faces (counts, flat indices) into (T, 3) vertex indices."""
    counts = np.asarray(counts, dtype=np.int64)
    indices = np.asarray(indices, dtype=np.int64)
    if counts.size and np.all(counts == 3):
        return indices.reshape(-1, 3)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    tris = []
    for k in range(3, int(counts.max(initial=3)) + 1):
        sel = starts[counts == k]
        for i in range(1, k - 1):
            tris.append(np.stack([sel, sel + i, sel + i + 1], axis=1))
    if not tris:
        return np.zeros((0, 3), dtype=np.int64)
    return indices[np.concatenate(tris)]


@dataclass
class Piece:
    """A mesh sent to the page: its node, the joint it follows, its triangles in its frame."""

    node: str
    prim_path: str
    joint_id: int | None  # None: not bound (geometry under Geom) or a smooth skin
    vertices: np.ndarray  # in the node's parent frame
    faces: np.ndarray
    color: tuple[int, int, int]
    handle: viser.MeshHandle | None = None


@dataclass
class _Skin:
    node: str
    rest: np.ndarray
    faces: np.ndarray
    joint_indices: np.ndarray
    weights: np.ndarray
    color: tuple[int, int, int]
    handle: viser.MeshHandle | None = None


@dataclass
class Snapshot:
    """What the page shows: the rig and the world (body-space) matrices at a time."""

    rig: Rig | None
    body_space: np.ndarray  # (n, 4, 4) joint frames below the body prim
    root: np.ndarray  # (4, 4) the body prim's local-to-world
    time: float | None
    up_axis: str
    meters_per_unit: float
    keyed: dict[int, list[float]] = field(default_factory=dict)  # joint id -> key times


def _mesh_arrays(prim: Usd.Prim, tc: Usd.TimeCode) -> tuple[np.ndarray, np.ndarray] | None:
    from usd_artbody.formats.usd.meshes import implicit_shape

    if prim.IsA(UsdGeom.Mesh):
        mesh = UsdGeom.Mesh(prim)
        pts, counts, idx = (
            mesh.GetPointsAttr().Get(tc),
            mesh.GetFaceVertexCountsAttr().Get(tc),
            mesh.GetFaceVertexIndicesAttr().Get(tc),
        )
        if pts is None or counts is None or idx is None or len(counts) == 0:
            return None
        return np.asarray(pts, np.float64), triangles(np.asarray(counts), np.asarray(idx))
    if prim.GetTypeName() in ("Cube", "Sphere", "Cylinder", "Cone"):
        pts, counts, idx, _ = implicit_shape(prim, tc)
        return np.asarray(pts, np.float64), triangles(counts, idx)
    return None


def _joint_of(prim: Usd.Prim) -> Usd.Prim | None:
    p = prim.GetParent()
    while p and not p.IsPseudoRoot():
        if has_api(p, S.JOINT_API):
            return p
        p = p.GetParent()
    return None


def snapshot(stage: Usd.Stage, time: float | None) -> Snapshot:
    """The rig and its body-space frames at *time* (our FK from the authored values)."""
    up = "Z" if UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z else "Y"
    mpu = float(UsdGeom.GetStageMetersPerUnit(stage))
    try:
        body = Body.find(stage)
    except ArtBodyError:
        return Snapshot(None, np.zeros((0, 4, 4)), np.eye(4), time, up, mpu)
    rig = Rig.from_body(body, time)
    q, t = read_local(body, rig, time)
    world = rig.world_matrices(q, t, space="body") if rig.count else np.zeros((0, 4, 4))
    keyed: dict[int, list[float]] = {}
    for i, path in enumerate(rig.paths):
        times: set[float] = set()
        for attr in stage.GetPrimAtPath(path).GetAttributes():
            times.update(attr.GetTimeSamples())
        if times:
            keyed[int(rig.ids[i])] = sorted(times)
    return Snapshot(rig, world, rig.root_matrix, time, up, mpu, keyed=keyed)


class SceneView:
    """Mirrors a stage into a viser scene (see the module docstring).

    ``on_piece_click(piece, event)`` is called (on viser's thread) when a mesh is clicked.
    """

    def __init__(self, server, on_piece_click: Callable[[Piece, object], None] | None = None):
        self.server = server
        self.on_piece_click = on_piece_click
        self.color_by = "joint"  # or "display": the skin's own display colours
        self.pieces: list[Piece] = []
        self._skins: list[_Skin] = []
        self._frames: dict[int, viser.FrameHandle] = {}
        self._balls: dict[int, viser.IcosphereHandle] = {}
        self._structure: tuple | None = None
        self._root: viser.FrameHandle | None = None
        self._bones: viser.LineSegmentsHandle | None = None
        self.selected: int | None = None
        self.last: Snapshot | None = None
        self.rebuilds = 0
        self.extent = 1.0  # the size of what is shown, in stage units
        self.centre = np.zeros(3)  # and roughly where it is (world)
        self._bind: np.ndarray | None = None

    # -- reading the stage -----------------------------------------------------------------------
    def _structure_of(self, stage: Usd.Stage, snap: Snapshot) -> tuple:
        gprims = []
        for prim in stage.Traverse():
            if prim.IsA(UsdGeom.Gprim):
                pts = prim.GetAttribute("points")
                n = len(pts.Get()) if pts and pts.HasAuthoredValue() else -1
                gprims.append((str(prim.GetPath()), n, prim.GetTypeName()))
        joints = tuple(snap.rig.paths) if snap.rig else ()
        lens = tuple(np.round(snap.rig.link_lengths, 9)) if snap.rig else ()
        return (joints, lens, tuple(gprims), self.color_by, snap.up_axis)

    def _gather(self, stage: Usd.Stage, snap: Snapshot) -> None:
        tc = Usd.TimeCode.Default() if snap.time is None else Usd.TimeCode(snap.time)
        cache = UsdGeom.XformCache(tc)
        rig = snap.rig
        index = {p: i for i, p in enumerate(rig.paths)} if rig else {}
        self.pieces, self._skins = [], []
        for prim in stage.Traverse():
            if not prim.IsA(UsdGeom.Gprim):
                continue
            if UsdGeom.Imageable(prim).ComputeVisibility(tc) == UsdGeom.Tokens.invisible:
                continue
            if prim.GetParent().GetName() == S.SMOOTH_SKIN and rig is not None:
                self._add_skin(prim, rig)
                continue
            arrays = _mesh_arrays(prim, tc)
            if arrays is None:
                continue
            pts, faces = arrays
            joint = _joint_of(prim)
            dc = UsdGeom.Gprim(prim).GetDisplayColorAttr().Get(tc)
            own = _rgb(dc[0]) if dc else (178, 178, 178)
            m = np.array(cache.GetLocalToWorldTransform(prim)).T  # column vectors
            if joint is not None and str(joint.GetPath()) in index:
                jid = int(joint.GetAttribute(S.JOINT_ID).Get() or 0)
                ref = np.array(cache.GetLocalToWorldTransform(joint)).T
                node = f"{joint_node(jid)}/m{len(self.pieces)}"
                color = _rgb(palette(jid * 7 + 3)) if self.color_by == "joint" else own
            else:
                jid, ref = None, snap.root
                node = f"{BODY_NODE}/geom/g{len(self.pieces)}"
                color = own
            rel = np.linalg.solve(ref, m)
            verts = pts @ rel[:3, :3].T + rel[:3, 3]
            self.pieces.append(Piece(node, str(prim.GetPath()), jid, verts, faces, color))

    def _add_skin(self, prim: Usd.Prim, rig: Rig) -> None:
        arrays = _mesh_arrays(prim, Usd.TimeCode.Default())
        if arrays is None:
            return
        pts, faces = arrays
        k = int(prim.GetAttribute(S.SKIN_INFLUENCES).Get() or 1)
        ji = np.asarray(prim.GetAttribute(S.SKIN_JOINT_INDICES).Get(), np.int64).reshape(-1, k)
        jw = np.asarray(prim.GetAttribute(S.SKIN_JOINT_WEIGHTS).Get(), np.float64).reshape(-1, k)
        dc = UsdGeom.Gprim(prim).GetDisplayColorAttr().Get()
        color = _rgb(dc[0]) if dc else (200, 170, 150)
        node = f"{BODY_NODE}/skin/s{len(self._skins)}"
        self._skins.append(_Skin(node, pts, faces, ji, jw, color))

    def _bind_matrices(self, stage: Usd.Stage, snap: Snapshot) -> np.ndarray:
        rig = snap.rig
        assert rig is not None
        scope = stage.GetPrimAtPath(rig.body_path).GetChild(S.SMOOTH_SKIN)
        stored = scope.GetAttribute(S.SKIN_BIND_TRANSFORMS).Get() if scope else None
        if stored is not None and len(stored) == rig.count:
            return np.array([np.array(m).T for m in stored])
        return rig.fk(rig.rest_dofs(), space="body")

    # -- sending --------------------------------------------------------------------------------
    def refresh(self, stage: Usd.Stage, time: float | None) -> bool:
        """Show *stage* at *time*: transforms only when the structure is unchanged (returns
        False), else a rebuild (returns True). Call it on the stage thread."""
        snap = snapshot(stage, time)
        structure = self._structure_of(stage, snap)
        rebuilt = structure != self._structure
        with self.server.atomic():
            if rebuilt:
                self._rebuild(stage, snap)
                self._structure = structure
            self._move(stage, snap)
        self.last = snap
        return rebuilt

    def _rebuild(self, stage: Usd.Stage, snap: Snapshot) -> None:
        self.rebuilds += 1
        scene = self.server.scene
        scene.reset()
        scene.set_up_direction("+z" if snap.up_axis == "Z" else "+y")
        self._frames, self._balls = {}, {}
        self._gather(stage, snap)
        wxyz, pos, _ = decompose(snap.root)
        self._root = scene.add_frame(BODY_NODE, show_axes=False, wxyz=wxyz, position=pos)
        rig = snap.rig
        self.extent = self._extent(snap)
        radius = 0.012 * self.extent
        if rig is not None:
            for i, jid in enumerate(rig.ids):
                jid = int(jid)
                w, p, _ = decompose(snap.body_space[i])
                self._frames[jid] = scene.add_frame(
                    joint_node(jid), show_axes=False, wxyz=w, position=p
                )
                color = SELECTED_COLOR if jid == self.selected else BALL_COLOR
                self._balls[jid] = scene.add_icosphere(
                    f"{joint_node(jid)}/ball", radius=radius, color=color, subdivisions=2
                )
        for piece in self.pieces:
            piece.handle = scene.add_mesh_simple(
                piece.node,
                piece.vertices.astype(np.float32),
                piece.faces.astype(np.uint32),
                color=piece.color,
                side="double",
            )
            self._clickable(piece)
        for skin in self._skins:
            skin.handle = scene.add_mesh_simple(
                skin.node,
                skin.rest.astype(np.float32),
                skin.faces.astype(np.uint32),
                color=skin.color,
                side="double",
            )
        self._bones = None
        self._bind = self._bind_matrices(stage, snap) if self._skins else None

    def _clickable(self, piece: Piece) -> None:
        handle = piece.handle
        assert handle is not None  # _rebuild sends the mesh before making it clickable

        @handle.on_click
        def _(event) -> None:
            if self.on_piece_click is not None:
                self.on_piece_click(piece, event)

    def _extent(self, snap: Snapshot) -> float:
        pts = [p.vertices for p in self.pieces if p.joint_id is None] + [
            s.rest for s in self._skins
        ]
        if snap.rig is not None and snap.rig.count:
            pts.append(snap.body_space[:, :3, 3])
            for p in self.pieces:
                if p.joint_id is not None and len(p.vertices):
                    pts.append(p.vertices[:: max(1, len(p.vertices) // 64)] + 0.0)
        if not pts:
            return 1.0
        allp = np.concatenate([p.reshape(-1, 3) for p in pts])
        if not len(allp):
            return 1.0
        # (joint-frame pieces are only sampled for the size, not placed: the centre is rough)
        mid = 0.5 * (allp.min(axis=0) + allp.max(axis=0))
        self.centre = snap.root[:3, :3] @ mid + snap.root[:3, 3]
        ext = float(np.max(np.ptp(allp, axis=0)))
        return ext if ext > 0 else 1.0

    def _move(self, stage: Usd.Stage, snap: Snapshot) -> None:
        rig = snap.rig
        wxyz, pos, _ = decompose(snap.root)
        if self._root is not None:
            self._root.wxyz, self._root.position = wxyz, pos
        if rig is None or rig.count == 0:
            return
        for i, jid in enumerate(rig.ids):
            frame = self._frames.get(int(jid))
            if frame is None:
                continue
            w, p, _ = decompose(snap.body_space[i])
            frame.wxyz, frame.position = w, p
        origin, end = rig.link_points(snap.body_space)
        segs = [np.stack([origin, end], axis=1)]
        has_parent = rig.parents >= 0
        if np.any(has_parent):
            segs.append(np.stack([origin[rig.parents[has_parent]], origin[has_parent]], axis=1))
        points = np.concatenate(segs).astype(np.float32)
        if self._bones is None or len(self._bones.points) != len(points):
            self._bones = self.server.scene.add_line_segments(
                f"{BODY_NODE}/bones", points, (20, 20, 20), thickness=3.0, thickness_units="screen"
            )
        else:
            self._bones.points = points
        if self._skins and self._bind is not None:
            from usd_artbody.binding.skinning import lbs, skinning_matrices

            skin = skinning_matrices(snap.body_space, self._bind)
            for s in self._skins:
                assert s.handle is not None  # _rebuild sent every skin's mesh
                s.handle.vertices = lbs(s.rest, s.joint_indices, s.weights, skin).astype(np.float32)

    def select(self, joint_id: int | None) -> None:
        """Highlight joint *joint_id*'s ball (view state: not a command)."""
        if self.selected == joint_id:
            return
        old, self.selected = self.selected, joint_id
        for jid, color in ((old, BALL_COLOR), (joint_id, SELECTED_COLOR)):
            ball = self._balls.get(jid) if jid is not None else None
            if ball is not None:
                ball.color = color
