"""The command core: registry, id-based joint references and multi-level undo/redo."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from pxr import Sdf, Usd, UsdGeom

from tests.helpers import new_human
from usd_artbody.commands import Editor, all_commands
from usd_artbody.errors import ArtBodyError, CommandError, JointNotFound, LimitError, ModelError
from usd_artbody.model import joint_types as jt
from usd_artbody.model.body import Body
from usd_artbody.stage.validation import validate

pytest.importorskip("hypothesis", reason="hypothesis is a test dependency: pip install -e .[test]")
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st


def _human(tmp_path: Path) -> Editor:
    return new_human(tmp_path / "h.usda")


def _text(ed: Editor) -> str:
    return ed.layer.ExportToString()


def test_registry_lists_the_foundation_commands() -> None:
    names = {c.name for c in all_commands()}
    assert {
        "new-body",
        "add-joint",
        "delete",
        "rename",
        "reparent",
        "set",
        "set-root",
        "pose",
    } <= names
    for c in all_commands():
        assert c.help and all(p.help for p in c.params)


def test_papers_case_change_delete_undo_undo(tmp_path: Path) -> None:
    """Paper 2.2.2: change a node, delete it, undo twice; the id still finds it."""
    ed = _human(tmp_path)
    elbow = ed.body.joint("l_elbow")
    jid, path = elbow.id, elbow.path
    ed.run("set", joint=f"#{jid}", link_length=0.3, limits=[(-120, 0)])  # (1) change
    ed.run("pose", joint=f"#{jid}", values=[-60])
    ed.run("delete", joint=f"#{jid}")  # (2) delete: wrist goes too
    with pytest.raises(JointNotFound):
        ed.body.joint(f"#{jid}")
    ed.undo()  # the node is re-created...
    ed.undo()  # ...and its change before the pose stays
    j = ed.body.joint(f"#{jid}")
    assert j.path == path and j.name == "l_elbow"
    assert j.link_length == pytest.approx(0.3)
    lo, hi = j.limits
    assert list(lo) == [-120] and list(hi) == [0]
    assert j.dof_values() == pytest.approx([0.0])
    assert ed.body.joint("l_wrist").parent == j
    # Further commands naming that id work.
    ed.run("pose", joint=f"#{jid}", values=[-30])
    assert ed.body.joint(f"#{jid}").dof_values() == pytest.approx([-30], abs=1e-4)
    ed.undo()
    ed.undo()
    assert ed.body.joint(f"#{jid}").link_length == pytest.approx(0.25)


def test_ids_are_never_reused(tmp_path: Path) -> None:
    ed = _human(tmp_path)
    r = ed.run("add-joint", parent="l_wrist", name="finger")
    assert r.data["id"] == 21
    ed.run("delete", joint="#21")
    r = ed.run("add-joint", parent="l_wrist", name="finger2")
    assert r.data["id"] == 22
    ed.run("delete", joint="l_elbow")  # ids 7, 8, 22
    r = ed.run("add-joint", parent="l_shoulder", name="elbow_new")
    assert r.data["id"] == 23
    ids = [j.id for j in ed.body.joints()]
    assert len(ids) == len(set(ids))


def test_lookups_by_id_name_path_and_id_path(tmp_path: Path) -> None:
    ed = _human(tmp_path)
    b = ed.body
    k = b.joint("l_knee")
    assert b.joint(f"#{k.id}") == k == b.joint(str(k.path)) == b.by_id(k.id)
    assert b.id_path(k) == [1, 13, 14]
    assert b.by_id_path([1, 13, 14]) == k
    with pytest.raises(JointNotFound, match="no joint named 'knee'"):
        b.joint("knee")
    with pytest.raises(JointNotFound):
        b.by_id_path([1, 14])


def test_unlimited_ordered_children(tmp_path: Path) -> None:
    ed = _human(tmp_path)
    names = [f"c{i}" for i in range(40)]
    for n in names:
        ed.run("add-joint", parent="chest", name=n)
    kids = [j.name for j in ed.body.joint("chest").children]
    assert kids[-40:] == names


def test_add_joint_at_world_position(tmp_path: Path) -> None:
    ed = _human(tmp_path)
    ed.run("pose", joint="l_shoulder", values=[0, 0, 30])
    ed.run("set-root", translate=[1, 0, 0], scale=[2])
    ed.run("add-joint", parent="l_elbow", name="marker", at=[1.5, 2.5, 0.25])
    prim = ed.body.joint("marker").prim
    world = np.array(UsdGeom.XformCache().GetLocalToWorldTransform(prim)).T
    np.testing.assert_allclose(world[:3, 3], [1.5, 2.5, 0.25], atol=1e-5)


def test_reparent_keeps_rest_world_place_and_pose(tmp_path: Path) -> None:
    ed = _human(tmp_path)
    ed.run("pose", joint="l_wrist", values=[20, 10], time=5)
    before = UsdGeom.XformCache(5).GetLocalToWorldTransform(ed.body.joint("l_wrist").prim)
    ed.run("pose", joint="l_elbow", values=[0])
    ed.run("reparent", joint="l_wrist", parent="l_shoulder")
    w = ed.body.joint("l_wrist")
    assert w.parent.name == "l_shoulder"
    np.testing.assert_allclose(w.dof_values(5), [20, 10], atol=1e-4)
    after = UsdGeom.XformCache(5).GetLocalToWorldTransform(w.prim)
    np.testing.assert_allclose(np.array(after), np.array(before), atol=1e-5)
    with pytest.raises(CommandError, match="cycle"):
        ed.run("reparent", joint="l_shoulder", parent="l_wrist")


def test_set_type_resets_pose_and_limits_validate(tmp_path: Path) -> None:
    ed = _human(tmp_path)
    ed.run("pose", joint="spine", values=[10, 20, 5])
    ed.run("set", joint="spine", type="revolute", axis="Z")
    j = ed.body.joint("spine")
    assert j.joint_type == "revolute" and j.limits[0].size == 0
    assert j.dof_values() == pytest.approx([0])
    with pytest.raises(ModelError, match="min 10 > max 5"):
        ed.run("set", joint="spine", limits=[(10, 5)])
    with pytest.raises(ModelError, match="needs 1 limit"):
        ed.run("set", joint="spine", limits=[(1, 5), (1, 2)])
    ed.run("pose", joint="spine", values=[40])
    r = ed.run("set", joint="spine", limits=[(-20, 20)])
    assert r.data["clamped"] == 1
    assert ed.body.joint("spine").dof_values() == pytest.approx([20], abs=1e-4)


def test_pose_clamps_or_raises_never_exceeds(tmp_path: Path) -> None:
    ed = _human(tmp_path)
    r = ed.run("pose", joint="l_knee", values=[200])
    assert r.data["values"] == [150] and "clamped" in r.message
    before = _text(ed)
    with pytest.raises(LimitError, match="outside its limits"):
        ed.run("pose", joint="l_knee", values=[-5], strict=True)
    assert _text(ed) == before  # a failed command changes nothing
    with pytest.raises(ModelError, match="takes 1 value"):
        ed.run("pose", joint="l_knee", values=[1, 2])
    assert len(ed.journal.undo_stack) == 2


def test_every_written_stage_validates(tmp_path: Path) -> None:
    ed = _human(tmp_path)
    ed.run("add-joint", parent="head", name="jaw", type="revolute", axis="Y", limits=[(-30, 0)])
    ed.run("pose", joint="jaw", values=[-10], time=3)
    ed.run("reparent", joint="jaw", parent="chest")
    ed.stage.Save()
    stage = Usd.Stage.Open(str(tmp_path / "h.usda"))
    assert [str(i) for i in validate(stage)] == []


def test_narrower_limits_clamp_the_keys_too(tmp_path: Path) -> None:
    # Found by the random sequences below: keys outside new limits came back when a later key
    # re-baked the curve from them.
    ed = _human(tmp_path)
    ed.run("add-joint", parent="head", name="jaw", type="revolute", axis="Y", limits=[(-45, 45)])
    ed.run("pose", joint="jaw", values=[41], time=2.5)
    r = ed.run("set", joint="jaw", limits=[(-30, 30)])
    assert r.data["clamped"] >= 1
    ed.run("pose", joint="jaw", values=[5], time=10)
    jaw = ed.body.joint("jaw")
    from usd_artbody.animation.keys import read_keys

    keys = read_keys(jaw)
    assert keys.times.tolist() == [2.5, 10.0]
    assert keys.values[:, 0].tolist() == [30.0, 5.0]
    for t in (2.5, 4.0, 10.0):
        assert -30 - 1e-4 <= jaw.dof_values(t)[0] <= 30 + 1e-4
    np.testing.assert_allclose(jaw.dof_values(2.5), [30.0], atol=1e-4)
    ed.stage.Save()
    assert [str(i) for i in validate(Usd.Stage.Open(str(tmp_path / "h.usda")))] == []


# -- random sequences: undo all gives the start, redo all gives the end -----------------------
_TYPES = st.sampled_from(jt.JOINT_TYPES)
_AXES = st.sampled_from(["X", "Y", "Z"])


def _random_command(data, ed: Editor, counter: list[int]) -> tuple[str, dict]:
    joints = ed.body.joints()
    pick = lambda: data.draw(st.sampled_from(joints)) if joints else None  # noqa: E731
    kind = data.draw(
        st.sampled_from(
            [
                "add",
                "add",
                "add",
                "delete",
                "rename",
                "reparent",
                "set",
                "root",
                "pose",
                "pose",
                "pose",
                "undo",
                "redo",
            ]
        )
    )
    if kind in ("undo", "redo"):
        return kind, {}
    if kind == "add" or not joints:
        counter[0] += 1
        jtype = data.draw(_TYPES)
        params = {
            "parent": f"#{pick().id}" if joints else None,
            "name": f"n{counter[0]}",
            "type": jtype,
            "axis": data.draw(_AXES),
        }
        if data.draw(st.booleans()):
            params["offset"] = data.draw(st.lists(st.floats(-2, 2), min_size=3, max_size=3))
        if data.draw(st.booleans()) and jt.dof_count(jtype):
            params["limits"] = [(-45.0, 45.0)] * jt.dof_count(jtype)
        return "add-joint", params
    j = pick()
    ref = data.draw(st.sampled_from([f"#{j.id}", j.name, str(j.path)]))
    if kind == "delete":
        return "delete", {"joint": ref}
    if kind == "rename":
        counter[0] += 1
        return "rename", {"joint": ref, "new_name": f"r{counter[0]}"}
    if kind == "reparent":
        other = pick()
        return "reparent", {
            "joint": ref,
            "parent": data.draw(st.sampled_from([f"#{other.id}", "/"])),
        }
    if kind == "set":
        params: dict = {"joint": ref}
        if data.draw(st.booleans()):
            params["type"] = data.draw(_TYPES)
        if data.draw(st.booleans()):
            params["link_length"] = data.draw(st.floats(0, 3))
        if data.draw(st.booleans()):
            n = jt.dof_count(params.get("type", j.joint_type))
            params["limits"] = [(-30.0, 30.0)] * n if n else None
        return "set", params
    if kind == "root":
        return "set-root", {
            "translate": data.draw(st.lists(st.floats(-5, 5), min_size=3, max_size=3)),
            "rotate": [0.0, data.draw(st.floats(-180, 180)), 0.0],
        }
    n = jt.dof_count(j.joint_type) + data.draw(st.sampled_from([0, 0, 0, 1]))
    values = data.draw(st.lists(st.floats(-100, 100), min_size=n, max_size=n))
    time = data.draw(st.sampled_from([None, None, 1.0, 2.5, 10.0]))
    return "pose", {"joint": ref, "values": values, "time": time}


_START: list[str] = []


@pytest.mark.slow
@settings(
    max_examples=60,
    deadline=None,
    phases=[Phase.explicit, Phase.generate],
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(data=st.data())
def test_random_command_sequences_undo_redo(data) -> None:
    if not _START:
        seed = Usd.Stage.CreateInMemory()
        Editor(seed).run("new-body", template="human20")
        _START.append(seed.GetRootLayer().ExportToString())
    layer = Sdf.Layer.CreateAnonymous(".usda")
    layer.ImportFromString(_START[0])
    stage = Usd.Stage.Open(layer)
    ed = Editor(stage)
    start = _text(ed)
    counter = [0]
    wanted = data.draw(st.integers(50, 70))  # commands that land (undo/redo and failures aside)
    landed = steps = 0
    while landed < wanted and steps < 400:
        steps += 1
        name, params = _random_command(data, ed, counter)
        if name == "undo":
            ed.undo()
            continue
        if name == "redo":
            ed.redo()
            continue
        before = _text(ed)
        try:
            ed.run(name, **params)
            landed += 1
        except ArtBodyError as exc:
            if _text(ed) != before:
                pytest.fail(f"failed {name} {params} changed the layer: {exc}")
    assert landed == wanted, (landed, steps)
    while ed.redo():  # the head of the history
        pass
    end = _text(ed)
    while ed.undo():
        pass
    assert _text(ed) == start
    while ed.redo():
        pass
    assert _text(ed) == end
    # The end state is a well-formed stage.
    assert [str(i) for i in validate(stage)] == []
    body = Body.find(stage)
    ids = [j.id for j in body.joints()]
    assert len(ids) == len(set(ids))
