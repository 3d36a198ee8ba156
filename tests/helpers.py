"""What several tests (and benchmarks/) build alike: the CLI run in-process, the reference
chains (the 7-DOF arm, the planar 3-link arm), the human20 rig and editor, and the stages on
disk made from the procedural human (the demo's mannequin, the bound and posed human).

Import from the repository root: ``from tests.helpers import ARM7, rig_from_spec``.
"""

from __future__ import annotations

import contextlib
import copy
import io
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

from pxr import Sdf, Usd, UsdGeom

import usd_artbody  # noqa: F401  (registers the schema plugin)
from usd_artbody.commands import Editor
from usd_artbody.frontends import cli
from usd_artbody.kinematics.rig import Rig
from usd_artbody.model.body_build import build_body
from usd_artbody.model.faceset import FaceSet
from usd_artbody.model.skeleton_spec import SkeletonSpec, from_json, load_template
from usd_artbody.stage.authoring import save_layer
from usd_artbody.stage.mesh_authoring import author_facesets
from usd_artbody.templates.sample_data import procedural_human

REPO = Path(__file__).resolve().parents[1]
DATA = Path(__file__).resolve().parent / "data"


# -- the CLI, in this process -------------------------------------------------------------------
class CliResult:
    """Exit code and captured standard output and error of one ``artbody`` run."""

    def __init__(self, code: int, out: str, err: str) -> None:
        self.code, self.out, self.err = code, out, err

    def __repr__(self) -> str:
        return f"CliResult({self.code}, out={self.out[:200]!r}, err={self.err[:200]!r})"


def run_cli(*args: str | Path) -> CliResult:
    """Run ``artbody ARGS`` in this process; returns exit code and captured output."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = cli.main([str(a) for a in args])
        except SystemExit as e:  # argparse usage errors and --help
            code = int(e.code or 0)
    return CliResult(code, out.getvalue(), err.getvalue())


# -- reference chains ---------------------------------------------------------------------------
# The 7-DOF arm: shoulder ball 3 + elbow revolute 1 + wrist universal 2 + hand revolute 1, every
# DOF limited. The upper arm is slightly bent at rest (the elbow sits off the shoulder's axis)
# so the rest frames are not all aligned. Metres; the hand's link ends at x = 0.75.
ARM7: dict[str, Any] = {
    "name": "Arm7",
    "joints": [
        {
            "name": "shoulder",
            "parent": None,
            "type": "ball",
            "position": [0, 0, 0],
            "limits": [[-90, 90], [-80, 80], [-90, 90]],
        },
        {
            "name": "elbow",
            "parent": "shoulder",
            "type": "revolute",
            "axis": "Y",
            "position": [0.3, 0, 0.02],
            "limits": [[-150, 0]],
        },
        {
            "name": "wrist",
            "parent": "elbow",
            "type": "universal",
            "axis": "Y",
            "position": [0.55, 0, 0],
            "limits": [[-70, 70], [-40, 40]],
        },
        {
            "name": "hand",
            "parent": "wrist",
            "type": "revolute",
            "axis": "Z",
            "position": [0.65, 0, 0],
            "tail": [0.75, 0, 0],
            "limits": [[-45, 45]],
        },
    ],
}
ARM7_HAND = 3  # the hand's joint index


def planar_arm(b_limits: list[list[float]] | None = None) -> dict[str, Any]:
    """The planar 3-link arm: revolute joints a, b, c about Z at x = 0, 1, 3, c's link ending at
    x = 6 (link lengths 1, 2, 3), unlimited unless *b_limits* limits joint b (degrees)."""
    spec: dict[str, Any] = {
        "name": "Arm",
        "joints": [
            {"name": "a", "parent": None, "type": "revolute", "axis": "Z", "position": [0, 0, 0]},
            {"name": "b", "parent": "a", "type": "revolute", "axis": "Z", "position": [1, 0, 0]},
            {
                "name": "c",
                "parent": "b",
                "type": "revolute",
                "axis": "Z",
                "position": [3, 0, 0],
                "tail": [6, 0, 0],
            },
        ],
    }
    if b_limits is not None:
        spec["joints"][1]["limits"] = copy.deepcopy(b_limits)
    return spec


def rig_from_spec(spec: dict[str, Any] | SkeletonSpec) -> Rig:
    """The rig (plain arrays, no tie to the stage) of the body of *spec* (a skeleton JSON dict
    or a spec) built on a fresh in-memory stage."""
    stage = Usd.Stage.CreateInMemory()
    if isinstance(spec, dict):
        spec = from_json(spec)
    return Rig.from_body(build_body(stage, spec))


def human_rig() -> Rig:
    """The rig of the human20 template's body."""
    return rig_from_spec(load_template("human20"))


def new_human(path: Path) -> Editor:
    """An editor on a new stage at *path* (not saved yet) holding the human20 body."""
    ed = Editor(Usd.Stage.CreateNew(str(path)))
    ed.run("new-body", template="human20")
    return ed


# -- stages on disk -----------------------------------------------------------------------------
def write_empty_layer(path: Path) -> Path:
    """An empty USD layer saved at *path* (a stage for a front end to open)."""
    Sdf.Layer.CreateNew(str(path)).Save()
    return path


def write_facesets(
    path: Path, facesets: list[FaceSet], root: str = "/Geom", meters_per_unit: float | None = None
) -> Path:
    """*facesets* as a plain Y-up USD stage at *path* (one Mesh each under *root*, world space),
    through the package's faceset authoring; *root* is the default prim. *meters_per_unit*
    (None: not authored) states the geometry's units, which binding onto it adopts."""
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    if meters_per_unit is not None:
        UsdGeom.SetStageMetersPerUnit(stage, meters_per_unit)
    author_facesets(stage, Sdf.Path(root), facesets)
    stage.SetDefaultPrim(stage.GetPrimAtPath(root))
    stage.Save()
    return path


def write_mannequin(folder: Path, name: str = "mannequin.usda", **shape: Any) -> Path:
    """The demo's geometry (18 closed parts of a standing human, centimetres, Y up) as a USD
    file in *folder*, as ``artbody demo`` writes it (through the tool's atomic writer).
    *shape* goes to :func:`procedural_human` (``around=8, along=4`` for fewer faces, ``merge``)."""
    layer = Sdf.Layer.CreateAnonymous(".usda")
    stage = Usd.Stage.Open(layer)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 0.01)
    author_facesets(stage, Sdf.Path("/Mannequin"), procedural_human(**shape))
    stage.SetDefaultPrim(stage.GetPrimAtPath("/Mannequin"))
    return save_layer(layer, folder / name)


# The bound human's poses: time code -> (l_elbow, l_shoulder Y and Z, spine X and Z), degrees.
BOUND_HUMAN_POSES = {1: (0, 0, 0), 2: (-60, 20, 10), 3: (-120, 45, -15)}


def write_bound_human(folder: Path) -> Path:
    """``folder/bound.usda``: human20 bound to the procedural human (left arm one faceset, so
    it splits), posed at time codes 1 (rest), 2 and 3 (:data:`BOUND_HUMAN_POSES`), its root
    moved and turned; the geometry it was bound from is ``folder/geo.usda``. The geometry is in
    centimetres and says so (metersPerUnit 0.01), so the bound stage is in centimetres too."""
    geo = write_facesets(
        folder / "geo.usda",
        procedural_human(merge={"l_arm": ["l_upper_arm", "l_forearm", "l_hand"]}),
        meters_per_unit=0.01,
    )
    path = folder / "bound.usda"
    ed = new_human(path)
    ed.run("bind", geometry=str(geo))
    for t, (elbow, shoulder, spine) in BOUND_HUMAN_POSES.items():
        ed.run("pose", joint="l_elbow", values=[elbow], time=t)
        ed.run("pose", joint="l_shoulder", values=[0, shoulder, shoulder], time=t)
        ed.run("pose", joint="spine", values=[spine, 0, spine], time=t)
    ed.run("set-root", translate=[0.5, 0, 0], rotate=[0, 30, 0])
    ed.stage.SetStartTimeCode(1)
    ed.stage.SetEndTimeCode(3)
    ed.stage.Save()
    return path


def run_blender_script(script: str, src: Path, frames: list[int], tmp_path: Path) -> dict:
    """Run a bpy *script* (argv: SRC OUT.json FRAMES) in a child Python, so Blender's process
    state never leaks into the tests; its JSON results."""
    out = tmp_path / (src.stem + "_blender.json")
    r = subprocess.run(
        [sys.executable, "-c", script, str(src), str(out), ",".join(map(str, frames))],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr[-4000:]
    return json.loads(out.read_text())
