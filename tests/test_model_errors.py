"""Issue 11, layers: the model (body, joint types, kinematics, animation) raises ModelError and
never the command layer's CommandError; the Body's own edits (rename, re-parent, delete) keep
ids and rest places; the commands built on them print the same one-line messages as before."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest
from pxr import Sdf, Usd, UsdGeom

from tests.conftest import run_cli
from usd_artbody.animation.bvh_motion import apply_motion
from usd_artbody.animation.interpolation import JointKeys
from usd_artbody.errors import (
    ArtBodyError,
    CommandError,
    InputError,
    JointNotFound,
    LimitError,
    ModelError,
    StageError,
)
from usd_artbody.kinematics.ik import Effector, solve_ik
from usd_artbody.kinematics.rig import Rig
from usd_artbody.model import joint_types as jt
from usd_artbody.model.body import Body
from usd_artbody.model.body_build import build_body
from usd_artbody.model.skeleton_spec import from_json, load_template

DATA = Path(__file__).parent / "data"


@pytest.fixture
def human() -> Iterator[Body]:
    stage = Usd.Stage.CreateInMemory()
    yield build_body(stage, load_template("human20"))
    del stage  # held until the test ends: a Body holds its prim, not its stage


def _refused(call: Callable[[], object], match: str, kind: type[ModelError] = ModelError) -> None:
    """*call* raises *kind* (a ModelError) matching *match*, and not a CommandError."""
    with pytest.raises(kind, match=match) as info:
        call()
    assert not isinstance(info.value, CommandError), type(info.value).__mro__


def _world(body: Body, name: str) -> np.ndarray:
    prim = body.joint(name).prim
    return np.array(UsdGeom.XformCache().GetLocalToWorldTransform(prim), dtype=np.float64)


# -- the hierarchy -----------------------------------------------------------------------------
def test_one_error_type_per_layer() -> None:
    for layer_error in (InputError, ModelError, StageError, CommandError):
        assert issubclass(layer_error, ArtBodyError)
    assert issubclass(JointNotFound, ModelError) and issubclass(LimitError, ModelError)
    # A command's refusal is not a statement about the body, nor the other way round.
    assert not issubclass(CommandError, ModelError) and not issubclass(ModelError, CommandError)
    assert not issubclass(StageError, ModelError) and not issubclass(InputError, ModelError)


# -- Body ----------------------------------------------------------------------------------------
def test_body_refuses_with_model_errors(human: Body) -> None:
    _refused(lambda: human.add_joint(None, "l_knee"), "a joint named 'l_knee' already exists")
    _refused(lambda: human.add_joint(None, "9x"), "'9x' is not a valid joint name")
    _refused(lambda: human.add_joint("spine", "fin", link_length=-1.0), "link length")
    _refused(lambda: human.add_joint("spine", "fin", rotation_order="XYX"), "rotation order")
    _refused(lambda: human.add_joint("spine", "fin", joint_type="hinge"), "hinge")
    _refused(lambda: Body.create(human.stage, "Human"), "a prim /Human already exists")
    knee = human.joint("l_knee")
    _refused(lambda: knee.checked_values([1.0, 2.0]), r"takes 1 value\(s\) \(rotY\), got 2")
    _refused(lambda: knee.set_dof_values([-5.0], limit_mode="raise"), "outside", LimitError)
    _refused(lambda: human.joint("nobody"), "no joint named 'nobody'", JointNotFound)
    _refused(lambda: human.rename_joint("l_knee", "l_elbow"), "'l_elbow' already exists")
    _refused(lambda: human.rename_joint("l_knee", "a b"), "'a b' is not a valid joint name")
    _refused(
        lambda: human.reparent_joint("spine", "l_wrist"),
        r"l_wrist \(#8\) is spine \(#2\) or below it: that would make a cycle",
    )
    _refused(lambda: human.reparent_joint("spine", "spine"), "cycle")


def test_body_edits_refuse_prims_in_the_way(human: Body) -> None:
    stage = human.stage
    knee = human.joint("l_knee").path
    stage.DefinePrim(knee.GetParentPath().AppendChild("cap"), "Xform")  # not a joint
    _refused(lambda: human.rename_joint("l_knee", "cap"), "a prim .*/l_hip/cap already exists")
    stage.DefinePrim(human.joint("spine").path.AppendChild("l_toe"), "Xform")
    _refused(lambda: human.reparent_joint("l_toe", "spine"), "a prim .*/spine/l_toe already")
    # Nothing moved.
    assert human.joint("l_knee").path == knee
    assert human.joint("l_toe").parent == human.joint("l_ankle")


def test_delete_refuses_a_joint_the_edit_layer_does_not_define(human: Body) -> None:
    stage = human.stage
    stage.SetEditTarget(stage.GetSessionLayer())
    _refused(lambda: human.delete_joint("l_hip"), "l_hip is not defined in the edit layer")
    assert len(human.joints()) == 20


# -- joint types, kinematics, animation, specs --------------------------------------------------
def test_joint_types_refuse_with_model_errors() -> None:
    _refused(lambda: jt.dofs_of("hinge", "X"), "hinge")
    _refused(lambda: jt.dofs_of("revolute", "W"), "unknown axis 'W'")
    _refused(lambda: jt.check_limits("revolute", [10.0], [5.0], "elbow"), "min 10 > max 5")
    _refused(lambda: jt.check_limits("ball", [0.0], [1.0], "hip"), "needs 3 limit pair")
    _refused(
        lambda: jt.apply_limits(np.zeros(1), np.zeros(1), np.ones(1), "wrap", "j", ("rotX",)),
        "unknown limit mode 'wrap'",
    )
    _refused(
        lambda: jt.local_from_dofs(
            "revolute", "X", "XYZ", np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(2)
        ),
        r"a revolute joint takes 1 value\(s\), got 2",
    )


def test_ik_refuses_with_model_errors(human: Body) -> None:
    rig = Rig.from_body(human)
    target = Effector("l_wrist", [0.5, 1.0, 0.0])
    _refused(lambda: solve_ik(rig, None, target, method="fabrik"), "unknown IK method")  # type: ignore[arg-type]
    _refused(lambda: solve_ik(rig, None, Effector("nose", [0, 0, 0])), "no joint named 'nose'")
    _refused(lambda: solve_ik(rig, None, target, root="r_elbow"), "not an ancestor")
    _refused(lambda: solve_ik(rig, None, []), "at least one effector")


def test_animation_and_templates_refuse_with_model_errors(human: Body) -> None:
    keys = JointKeys().with_key(0.0, [1.0])
    _refused(lambda: keys.with_key(1.0, [2.0], "bogus"), "unknown interpolation 'bogus'")
    _refused(lambda: keys.without_key(7.0), "no key at time 7")
    clip = DATA / "bvh" / "bvhio_example.bvh"
    _refused(lambda: apply_motion(human, clip, scale=-1.0), "scale must be a number > 0")
    _refused(lambda: load_template("octopus"), "unknown template 'octopus'")
    # A malformed spec is bad input (the formats' error), not a model refusal.
    with pytest.raises(InputError, match="'joints' must be a non-empty list"):
        from_json({"joints": []}, "s.json")


# -- the Body's edits keep ids and rest places ------------------------------------------------
def test_rename_keeps_id_pose_and_subtree(human: Body) -> None:
    human.joint("l_knee").set_dof_values([30.0])
    renamed = human.rename_joint("l_knee", "knee_l")
    assert renamed.path == Sdf.Path("/Human/pelvis/l_hip/knee_l")
    assert renamed.id == 14 and human.by_id(14) == renamed
    np.testing.assert_allclose(renamed.dof_values(), [30.0], atol=1e-4)
    assert [c.name for c in renamed.children] == ["l_ankle"]
    assert human.rename_joint("knee_l", "knee_l") == renamed  # same name: nothing to do


def test_reparent_keeps_rest_place_pose_and_id(human: Body) -> None:
    wrist = human.joint("l_wrist")
    wrist.set_dof_values([20.0, 10.0])
    before = {n: _world(human, n) for n in ("l_wrist", "l_elbow")}
    moved = human.reparent_joint("l_wrist", "chest")
    assert moved.path == Sdf.Path("/Human/pelvis/spine/chest/l_wrist")
    assert moved.id == 8 and moved.parent == human.joint("chest")
    # Its ancestors are at rest, so its world transform (reference: UsdGeom) is unchanged,
    # and so is its pose relative to rest.
    np.testing.assert_allclose(_world(human, "l_wrist"), before["l_wrist"], atol=1e-5)
    np.testing.assert_allclose(_world(human, "l_elbow"), before["l_elbow"], atol=1e-12)
    np.testing.assert_allclose(moved.dof_values(), [20.0, 10.0], atol=1e-3)
    # Its body-space rest frame equals the one the Rig's forward kinematics computes.
    rig = Rig.from_body(human)
    rq, rt = rig.rest_body_space()
    q, t = moved.rest_in_body()
    i = rig.paths.index(str(moved.path))
    np.testing.assert_allclose(t, rt[i], atol=1e-6)
    assert abs(abs(float(np.dot(q, rq[i]))) - 1.0) < 1e-6
    top = human.reparent_joint("l_wrist", None)
    assert top.path == Sdf.Path("/Human/l_wrist") and top.id == 8
    np.testing.assert_allclose(_world(human, "l_wrist"), before["l_wrist"], atol=1e-5)


def test_delete_returns_the_ids_and_never_reuses_them(human: Body) -> None:
    assert human.delete_joint("l_hip") == [13, 14, 15, 16]
    assert len(human.joints()) == 16 and human.next_id == 21
    assert human.add_joint("pelvis", "l_hip").id == 21


# -- the commands print the same one-line messages --------------------------------------------
# The messages the commands printed before the model got its own error type (issue 11).
BEFORE = [
    (("rename", "l_knee", "l_elbow"), "rename: a joint named 'l_elbow' already exists"),
    (("rename", "l_knee", "9x"), "rename: '9x' is not a valid joint name"),
    (("rename", "nobody", "x"), "/Human: no joint named 'nobody'"),
    (
        ("reparent", "spine", "l_wrist"),
        "reparent: l_wrist (#8) is spine (#2) or below it: that would make a cycle",
    ),
    (("pose", "l_knee", "1", "2"), "joint l_knee (#14) is revolute: it takes 1 value(s) (rotY), "),
    (("set", "spine", "--limits", "10:5"), "set spine: a ball joint needs 3 limit pair(s)"),
    (("add-joint", "--name", "l_knee"), "/Human: a joint named 'l_knee' already exists"),
    (("unkey", "l_elbow", "--time", "7"), ": no key at time 7"),
    (
        ("ik", "--effector", "l_wrist", "--root", "l_knee", "--target", "0", "1", "0"),
        "root joint 'l_knee' is not an ancestor of effector joint 'l_wrist'",
    ),
]


@pytest.mark.parametrize(("args", "message"), BEFORE, ids=[a[0][0] for a in BEFORE])
def test_commands_print_the_same_one_line_messages(
    human_stage: Path, tmp_path: Path, args: tuple[str, ...], message: str
) -> None:
    before = human_stage.read_bytes()
    r = run_cli(args[0], human_stage, *args[1:], "-o", tmp_path / "out.usda")
    assert r.code == 1, r
    line = r.err.strip()
    assert len(line.splitlines()) == 1 and "Traceback" not in line, r.err
    assert line.startswith(f"artbody {args[0]}: error: {human_stage}"), line
    assert message in line, line
    assert human_stage.read_bytes() == before and not (tmp_path / "out.usda").exists()
