"""The paper's experiment on built-in data (section 5): load human geometry, define the
joints on it, bind, animate. ``artbody demo [-o DIR]`` writes:

- ``mannequin.usda`` — the built-in human geometry (separate parts, in centimetres, as a
  general modeller would make it; :func:`usd_artbody.templates.sample_data.procedural_human`);
- ``demo.usda`` — the 20-joint skeleton calibrated onto it (eq. 3), the bound skin under its
  joints, a keyed walk cycle and an IK reach;
- ``demo.usdz`` — the UsdSkel form, packaged, for DCCs;
- ``demo_physics.usda`` — the body as a UsdPhysics articulation (``export-physics
  --stacked-joints``: rigid bodies of water density, colliders, one limited joint per DOF);
- ``binding_report.txt`` / ``.json`` and ``candidate_table.png`` — the candidate table after
  every pass;
- ``demo.png`` and ``walk.gif`` — pictures (they need the ``render`` extra, matplotlib; without
  it the demo says in one line what to install and writes everything else);

``python examples/ragdoll/ragdoll.py DIR`` then drops ``demo_physics.usda`` as a ragdoll in
MuJoCo (its own venv; the package itself runs no programs) and writes ``ragdoll.gif`` with
:func:`ragdoll_gif`.

Every step goes through the command registry, as a user of the CLI or usdview would.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from pxr import Sdf, Usd, UsdGeom

from usd_artbody.commands import Editor
from usd_artbody.commands.export_commands import PICTURES_NEED
from usd_artbody.stage.authoring import save_layer
from usd_artbody.stage.mesh_authoring import author_facesets
from usd_artbody.templates.sample_data import procedural_human

FPS = 24.0
CYCLE = 24  # frames per walk cycle


def walk_keys(
    frames: int = 2 * CYCLE, step: int = 3, unit: float = 1.0
) -> dict[str, list[tuple[float, list]]]:
    """Keys of a simple walk: legs swing and bend, arms swing opposite, the pelvis moves
    forward and bobs. Values per joint type of the human20 template: degrees, and metres times
    *unit* (the calibration's scale: stage units per metre of the template)."""
    keys: dict[str, list[tuple[float, list]]] = {}

    def add(joint: str, t: float, values: list[float]) -> None:
        keys.setdefault(joint, []).append((t, values))

    stride = 0.7  # metres per cycle
    for f in range(0, frames + 1, step):
        ph = 2 * math.pi * f / CYCLE
        s, c = math.sin(ph), math.cos(ph)
        bob, ahead = (0.02 * abs(c) - 0.01) * unit, stride * f / CYCLE * unit
        add("pelvis", f, [bob, 0.0, ahead, 0.0, 4 * s, 0.0])
        add("l_hip", f, [0.0, -25 * s, 0.0])
        add("r_hip", f, [0.0, 25 * s, 0.0])
        add("l_knee", f, [max(0.0, 50 * math.sin(ph + math.pi / 2))])
        add("r_knee", f, [max(0.0, 50 * math.sin(ph - math.pi / 2))])
        add("l_ankle", f, [-10 * c, 0.0])
        add("r_ankle", f, [10 * c, 0.0])
        add("l_shoulder", f, [20 * s, 0.0, -75.0])
        add("r_shoulder", f, [20 * s, 0.0, 75.0])
        add("l_elbow", f, [-20 - 10 * s])
        add("r_elbow", f, [-20 + 10 * s])
        add("spine", f, [0.0, 0.0, 3 * s])
    return keys


def write_ragdoll_poses(physics: Path, sim: dict, out: Path) -> Path:
    """*physics* with the simulated body poses as time samples (frame k at time code k), one
    ``xformOp:transform`` per body prim, saved to *out*."""
    from usd_artbody.stage.matrices import from_gf, to_gf

    layer = Sdf.Layer.CreateAnonymous(".usda")
    layer.TransferContent(Sdf.Layer.FindOrOpen(str(physics)))
    stage = Usd.Stage.Open(layer)
    frames = sim["frames"]
    paths = sorted(frames[0], key=lambda p: p.count("/"))
    for path in paths:
        prim = stage.GetPrimAtPath(path)
        if not prim:
            continue
        parent = prim.GetParent()
        while parent and str(parent.GetPath()) not in frames[0]:
            parent = parent.GetParent()
        # Under no simulated body (the root): relative to its fixed parent (the body's Xform).
        fixed = (
            None
            if parent
            else from_gf(UsdGeom.XformCache().GetLocalToWorldTransform(prim.GetParent()))
        )
        xf = UsdGeom.Xformable(prim)
        xf.ClearXformOpOrder()
        op = xf.AddTransformOp()
        for k, frame in enumerate(frames):
            world = np.asarray(frame[path])
            above = np.asarray(frame[str(parent.GetPath())]) if fixed is None else fixed
            op.Set(to_gf(np.linalg.inv(above) @ world), Usd.TimeCode(k))
    stage.SetStartTimeCode(0)
    stage.SetEndTimeCode(len(frames) - 1)
    stage.SetTimeCodesPerSecond(FPS)
    return save_layer(layer, out)


def ragdoll_gif(physics: Path, sim: dict, out: Path) -> Path:
    """The ragdoll falling: the simulated poses *sim* (MuJoCo's, see
    ``examples/ragdoll/``) written back beside *out* as ``demo_ragdoll.usda`` and drawn by our
    renderer to the GIF *out*."""
    from usd_artbody.stage.render import render

    posed = write_ragdoll_poses(physics, sim, out.with_name("demo_ragdoll.usda"))
    stage = Usd.Stage.Open(str(posed))
    n = len(sim["frames"]) - 1
    return render(stage, out, frames=(0, n), view="three-quarter", skeleton=False, size=400)


def can_draw() -> bool:
    """Whether the pictures can be drawn: matplotlib (the ``render`` extra) imports."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return False
    return True


def _note(text: str) -> None:
    print(f"artbody: note: {text}", file=sys.stderr)


def run_demo(
    out_dir: str | Path = "artbody_demo",
    progress: Callable[[str], None] = print,
    pictures: bool = True,
    note: Callable[[str], None] = _note,
) -> dict[str, Path]:
    """Run the whole experiment into *out_dir*; returns the files written.

    Without matplotlib the pictures are skipped and *note* says once what to install.
    """
    if pictures and not can_draw():
        note(PICTURES_NEED)
        pictures = False
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()

    def step(msg: str) -> None:
        progress(f"[{time.perf_counter() - t0:5.1f}s] {msg}")

    files: dict[str, Path] = {}
    # (1) the geometry, as a modeller would hand it over
    step("writing the built-in human geometry (18 parts, centimetres)")
    geo_layer = Sdf.Layer.CreateAnonymous(".usda")
    geo = Usd.Stage.Open(geo_layer)
    UsdGeom.SetStageUpAxis(geo, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(geo, 0.01)
    author_facesets(geo, Sdf.Path("/Mannequin"), procedural_human())
    geo.SetDefaultPrim(geo.GetPrimAtPath("/Mannequin"))
    files["geometry"] = save_layer(geo_layer, out / "mannequin.usda")
    # (2) the joints: the paper's 20-joint human
    layer = Sdf.Layer.CreateAnonymous(".usda")
    stage = Usd.Stage.Open(layer)
    ed = Editor(stage)
    step("creating the 20-joint skeleton (human20)")
    ed.run("new-body", template="human20")
    # (3) skin-skeleton binding, calibrating the skeleton onto the geometry (eq. 3)
    step("binding: calibration, overlapping, grouping, connection tests, splits")
    r = ed.run(
        "bind",
        geometry=str(files["geometry"]),
        report=str(out / "binding_report.json"),
        report_text=str(out / "binding_report.txt"),
        report_picture=str(out / "candidate_table.png") if pictures else None,
    )
    step(r.message)
    files["report"] = out / "binding_report.txt"
    if pictures:
        files["table"] = out / "candidate_table.png"
    # (4) motion: a walk cycle, keyed
    step("keying a walk cycle (2 cycles, cubic keys every 3 frames)")
    for joint in ("l_shoulder", "r_shoulder"):
        ed.run("set", joint=joint, rotation_order="ZXY")  # lower the arm, then swing it
    unit = float(sum(r.data["calibration"]["scale"]) / 3)
    for joint, ks in walk_keys(unit=unit).items():
        for t, values in ks:
            ed.run("key", joint=joint, values=values, time=t, interpolation="cubic")
    # (5) and an IK reach: after the walk the right hand reaches for a point ahead, keyed.
    step("solving an IK reach for the right hand (keyed at frames 60 and 72)")
    from usd_artbody.kinematics.rig import Rig, read_local
    from usd_artbody.model.body import Body

    rig = Rig.from_body(Body.find(stage), 2 * CYCLE)
    q, translations = read_local(ed.body, rig, 2 * CYCLE)
    world = rig.world_matrices(q, translations)
    shoulder = world[rig.names.index("r_shoulder")][:3, 3]
    target = shoulder + np.array([-0.1, 0.05, 0.45]) * unit
    # The reach starts from the walk's end: key every joint of the chain there first, or a
    # joint the walk never keyed (the clavicle, the wrist) would hold its reach key from frame 0.
    for joint in ("r_clavicle", "r_shoulder", "r_elbow", "r_wrist"):
        ed.run("key", joint=joint, time=2 * CYCLE)
    r_ik = ed.run(
        "ik",
        effector="r_wrist",
        target=target.tolist(),
        root="r_clavicle",
        time=2 * CYCLE + 12,
        key=True,
    )
    ed.run(
        "ik",
        effector="r_wrist",
        target=target.tolist(),
        root="r_clavicle",
        time=2 * CYCLE + 24,
        key=True,
    )
    step(r_ik.message)
    ed.run("time-range", start=0, end=2 * CYCLE + 24, fps=FPS)
    files["stage"] = save_layer(layer, out / "demo.usda")
    step(f"wrote {files['stage']}")
    from usd_artbody.stage.usdskel import export_usdskel

    files["usdz"] = export_usdskel(stage, out / "demo.usdz")
    step(f"wrote {files['usdz']} (UsdSkel form)")
    # (6) the body as a UsdPhysics articulation (one joint per DOF, as MuJoCo reads it); the
    # stage is in the mannequin's centimetres, so the masses come out in kilograms.
    r_phys = ed.run("export-physics", output=str(out / "demo_physics.usda"), stacked_joints=True)
    files["physics"] = Path(r_phys.data["output"])
    step(f"{r_phys.message} ({r_phys.data['total_mass_kg']:.1f} kg at water density)")
    if pictures:
        from usd_artbody.stage.render import render

        files["picture"] = render(
            stage,
            out / "demo.png",
            time=0,
            view="three-quarter",
            title="human20 bound to the mannequin",
        )
        step(f"wrote {files['picture']}")
        files["animation"] = render(
            stage, out / "walk.gif", frames=(0, CYCLE - 1), view="side", size=400
        )
        step(f"wrote {files['animation']}")
    step("done")
    return files
