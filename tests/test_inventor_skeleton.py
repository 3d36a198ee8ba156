"""inventor_skeleton: the joint hierarchy of SGI's articulated robots (Debian inventor-data),
checked against values worked out by hand from ``ivcat``'s ASCII of each file.

cubeMan, cylMan and sphereMan share one hierarchy and one set of transforms (only the shapes
differ): a top ``Transform { scaleFactor 0.0208 0.0208 0.0208 }``, then ``"all motion"`` >
``"hips motion"`` > legs (thigh at (+-3.5, 0, 1.3), shin 24 below, foot 21 below), abdomen at
(0, 4.5, 1.3) > chest 6.5 up > neck and both shoulders 12 up > head 4.5 up, upper arms at
x +-9.75, lower arms 13 below, hands 12 below; every ``center`` is 0 0 0. kitMan is the same
robot as nested ShapeKits (no ``"all"`` level, no 0.0208 scale), named by DEF names.

If inventor-data is missing these tests fail (never skip) and say so.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from pxr import Usd

from usd_artbody.errors import InputError
from usd_artbody.formats.inventor.reader import InventorNode, load_inventor, traverse_inventor
from usd_artbody.formats.inventor.skeleton import InventorSkeleton, inventor_skeleton
from usd_artbody.kinematics.rig import Rig
from usd_artbody.model.body_build import build_body

ROBOTS = Path("/usr/share/inventor/data/models/robots")
S = 0.0208  # the robots' top scaleFactor (not in kitMan)

LABELLED_JOINTS = [  # (name, parent), file order; one per "<part> motion" Separator
    ("all", None),
    ("hips", "all"),
    ("lt_thigh", "hips"),
    ("lt_shin", "lt_thigh"),
    ("lt_foot", "lt_shin"),
    ("rt_thigh", "hips"),
    ("rt_shin", "rt_thigh"),
    ("rt_foot", "rt_shin"),
    ("abdomen", "hips"),
    ("chest", "abdomen"),
    ("neck", "chest"),
    ("head", "neck"),
    ("lt_shoulder", "chest"),
    ("lt_upper_arm", "lt_shoulder"),
    ("lt_lower_arm", "lt_upper_arm"),
    ("lt_hand", "lt_lower_arm"),
    ("rt_shoulder", "chest"),
    ("rt_upper_arm", "rt_shoulder"),
    ("rt_lower_arm", "rt_upper_arm"),
    ("rt_hand", "rt_lower_arm"),
]

KIT_JOINTS = [  # (name, parent), file order; one per ShapeKit, by DEF name
    ("ROBOT", None),
    ("LEFT_THIGH", "ROBOT"),
    ("LEFT_SHIN", "LEFT_THIGH"),
    ("LEFT_FOOT", "LEFT_SHIN"),
    ("RIGHT_THIGH", "ROBOT"),
    ("RIGHT_SHIN", "RIGHT_THIGH"),
    ("RIGHT_FOOT", "RIGHT_SHIN"),
    ("ABDOMEN", "ROBOT"),
    ("CHEST", "ABDOMEN"),
    ("NECK", "CHEST"),
    ("HEAD", "NECK"),
    ("LEFT_SHOULDER", "CHEST"),
    ("LEFT_UPPER_ARM", "LEFT_SHOULDER"),
    ("LEFT_LOWER_ARM", "LEFT_UPPER_ARM"),
    ("LEFT_HAND", "LEFT_LOWER_ARM"),
    ("RIGHT_SHOULDER", "CHEST"),
    ("RIGHT_UPPER_ARM", "RIGHT_SHOULDER"),
    ("RIGHT_LOWER_ARM", "RIGHT_UPPER_ARM"),
    ("RIGHT_HAND", "RIGHT_LOWER_ARM"),
]

# Positions in the file's units before the 0.0208 scale, summed by hand along each chain.
HAND_POSITIONS = {
    "hips": (0, 0, 0),
    "lt_thigh": (-3.5, 0, 1.3),
    "lt_shin": (-3.5, -24, 1.3),
    "lt_foot": (-3.5, -45, 1.3),
    "rt_foot": (3.5, -45, 1.3),
    "abdomen": (0, 4.5, 1.3),
    "chest": (0, 11, 1.3),
    "neck": (0, 23, 1.3),
    "head": (0, 27.5, 1.3),
    "lt_shoulder": (0, 23, 1.3),
    "rt_upper_arm": (9.75, 23, 1.3),
    "lt_lower_arm": (-9.75, 10, 1.3),
    "lt_hand": (-9.75, -2, 1.3),
}
KIT_NAMES = {
    "hips": "ROBOT",
    "lt_thigh": "LEFT_THIGH",
    "lt_shin": "LEFT_SHIN",
    "lt_foot": "LEFT_FOOT",
    "rt_foot": "RIGHT_FOOT",
    "abdomen": "ABDOMEN",
    "chest": "CHEST",
    "neck": "NECK",
    "head": "HEAD",
    "lt_shoulder": "LEFT_SHOULDER",
    "rt_upper_arm": "RIGHT_UPPER_ARM",
    "lt_lower_arm": "LEFT_LOWER_ARM",
    "lt_hand": "LEFT_HAND",
}
# Tails (unscaled): the trunk child for inner joints; for leaves the far end of their part,
# from the data Transforms: foot box z 6 +- 6, hand box y -1.8 +- 3.6, head box y 5 +- 5.
HAND_TAILS = {
    "hips": (0, 4.5, 1.3),  # the abdomen (9 joints) rather than a thigh (3)
    "lt_thigh": (-3.5, -24, 1.3),
    "chest": (0, 23, 1.3),
    "lt_shoulder": (-9.75, 23, 1.3),
    "lt_foot": (-3.5, -45, 13.3),
    "lt_hand": (-9.75, -7.4, 1.3),
    "head": (0, 37.5, 1.3),
}


@pytest.fixture(scope="module")
def robots() -> Path:
    if not (ROBOTS / "cubeMan.iv").is_file():
        pytest.fail(
            f"SGI's robots are missing from {ROBOTS}: install the Debian package inventor-data"
        )
    return ROBOTS


@pytest.fixture(scope="module")
def skeletons(robots: Path) -> dict[str, InventorSkeleton]:
    return {
        stem: inventor_skeleton(robots / f"{stem}.iv")
        for stem in ("cubeMan", "cylMan", "sphereMan", "kitMan")
    }


def _joints(sk: InventorSkeleton) -> list[tuple[str, str | None]]:
    return [(j.name, j.parent) for j in sk.spec.joints]


def _position(sk: InventorSkeleton, name: str) -> np.ndarray:
    return np.array(next(j.position for j in sk.spec.joints if j.name == name))


def _tail(sk: InventorSkeleton, name: str) -> np.ndarray:
    tail = next(j.tail for j in sk.spec.joints if j.name == name)
    assert tail is not None, name
    return np.array(tail)


@pytest.mark.parametrize("stem", ["cubeMan", "cylMan", "sphereMan"])
def test_labelled_robot_joints(skeletons: dict[str, InventorSkeleton], stem: str) -> None:
    sk = skeletons[stem]
    assert sk.spec.name == stem
    assert sk.spec.up_axis == "Y"
    assert _joints(sk) == LABELLED_JOINTS
    top = sk.spec.joints[0]
    assert (top.name, top.type) == ("all", "free")
    assert {j.type for j in sk.spec.joints[1:]} == {"ball"}
    assert all(j.limits is None for j in sk.spec.joints)
    assert sk.joint_paths["all"] == "Separator[0]/Group[0]/Group[0]/Separator[0]"
    assert sk.joint_paths["hips"] == "Separator[0]/Group[0]/Group[0]/Separator[0]/Separator[0]"


def test_kit_robot_joints(skeletons: dict[str, InventorSkeleton]) -> None:
    sk = skeletons["kitMan"]
    assert sk.spec.name == "kitMan"
    assert _joints(sk) == KIT_JOINTS
    top = sk.spec.joints[0]
    assert (top.name, top.type) == ("ROBOT", "free")
    assert sk.joint_paths["ROBOT"] == "Separator[0]/ShapeKit[0]"
    # the top kit's shape is the Cube DEF'd HIPS
    hips = [fs for fs in sk.facesets if sk.ground_truth[fs.node_path] == "ROBOT"]
    assert [(fs.name, fs.node_path) for fs in hips] == [
        ("HIPS", "Separator[0]/ShapeKit[0]/shape:Cube")
    ]


@pytest.mark.parametrize("stem", ["cubeMan", "cylMan", "sphereMan", "kitMan"])
def test_ground_truth_covers_every_faceset(
    robots: Path, skeletons: dict[str, InventorSkeleton], stem: str
) -> None:
    sk = skeletons[stem]
    loaded = load_inventor(robots / f"{stem}.iv")
    assert len(loaded) == 19
    assert [fs.node_path for fs in sk.facesets] == [fs.node_path for fs in loaded]
    assert set(sk.ground_truth) == {fs.node_path for fs in loaded}
    assert sk.unassigned == []
    names = [name for name, _ in (KIT_JOINTS if stem == "kitMan" else LABELLED_JOINTS)]
    # every joint but the geometry-less "all" carries exactly one part (in file order for
    # the labelled robots; a ShapeKit's shape comes after its child kits)
    carriers = [sk.ground_truth[fs.node_path] for fs in loaded]
    expected = [n for n in names if n != "all"]
    if stem == "kitMan":
        assert sorted(carriers) == sorted(expected)
    else:
        assert carriers == expected
    for fs in loaded:
        owner = sk.ground_truth[fs.node_path]
        assert fs.node_path.startswith(sk.joint_paths[owner] + "/")


def test_labelled_ground_truth_is_the_data_separator(
    skeletons: dict[str, InventorSkeleton],
) -> None:
    sk = skeletons["cubeMan"]
    by_joint = {joint: path for path, joint in sk.ground_truth.items()}
    # lt thigh motion = hips' 2nd Separator; its data Separator is its 1st, holding the Cube
    assert by_joint["lt_thigh"] == (
        "Separator[0]/Group[0]/Group[0]/Separator[0]/Separator[0]/Separator[1]/Separator[0]/Cube[0]"
    )
    assert by_joint["hips"] == (
        "Separator[0]/Group[0]/Group[0]/Separator[0]/Separator[0]/Separator[0]/Cube[0]"
    )
    groups = {fs.node_path: fs.group_path for fs in sk.facesets}
    assert groups[by_joint["lt_foot"]][-1] == "lt foot data"
    assert groups[by_joint["rt_hand"]][-1] == "rt hand data"


@pytest.mark.parametrize("stem", ["cubeMan", "cylMan", "sphereMan", "kitMan"])
def test_positions_by_hand(skeletons: dict[str, InventorSkeleton], stem: str) -> None:
    sk = skeletons[stem]
    kit = stem == "kitMan"
    scale = 1.0 if kit else S
    for part, unscaled in HAND_POSITIONS.items():
        name = KIT_NAMES[part] if kit else part
        expected = scale * np.array(unscaled, dtype=float)
        # rtol: the binary files hold float32 (1.3 is 1.2999999523)
        np.testing.assert_allclose(
            _position(sk, name), expected, rtol=1e-6, atol=1e-9, err_msg=name
        )
    if not kit:
        # the brief's example: 0.0208 * (-3.5, 0, 1.3)
        np.testing.assert_allclose(_position(sk, "lt_thigh"), (-0.0728, 0, 0.02704), rtol=1e-6)
        np.testing.assert_allclose(_position(sk, "all"), (0, 0, 0), atol=1e-12)


@pytest.mark.parametrize("stem", ["cubeMan", "cylMan", "sphereMan", "kitMan"])
def test_tails_by_hand(skeletons: dict[str, InventorSkeleton], stem: str) -> None:
    sk = skeletons[stem]
    kit = stem == "kitMan"
    scale = 1.0 if kit else S
    for part, unscaled in HAND_TAILS.items():
        name = KIT_NAMES[part] if kit else part
        expected = scale * np.array(unscaled, dtype=float)
        np.testing.assert_allclose(_tail(sk, name), expected, atol=1e-6 * scale, err_msg=name)
    if not kit:  # "all" has only hips, at its own position, and no geometry: no tail
        assert sk.spec.joints[0].tail is None
    _, _, length = sk.spec.rest_frames()
    assert np.all(length[1:] > 0)


@pytest.mark.parametrize(("stem", "count"), [("cubeMan", 20), ("sphereMan", 20), ("kitMan", 19)])
def test_build_body(skeletons: dict[str, InventorSkeleton], stem: str, count: int) -> None:
    sk = skeletons[stem]
    stage = Usd.Stage.CreateInMemory()
    body = build_body(stage, sk.spec)
    joints = body.joints()
    assert len(joints) == count
    assert [j.name for j in joints] == [j.name for j in sk.spec.joints]
    rig = Rig.from_body(body)
    _, world_t = rig.rest_body_space()
    expected = {j.name: j.position for j in sk.spec.joints}
    for i, name in enumerate(rig.names):
        np.testing.assert_allclose(world_t[i], expected[name], atol=1e-6, err_msg=name)


def test_two_dancers_and_a_stage(robots: Path) -> None:
    """scenes/stagedancers.iv: two robots (one with a hat, one included with File) and a stage
    outside them: two top joints, the stage's facesets reported apart."""
    path = robots.parent / "scenes" / "stagedancers.iv"
    sk = inventor_skeleton(path)
    names = [name for name, _ in LABELLED_JOINTS]
    hatted = [*names[:12], "hat", *names[12:]]
    assert [j.name for j in sk.spec.joints] == hatted + [f"{n}_1" for n in names]
    parents = {j.name: j.parent for j in sk.spec.joints}
    assert parents["hat"] == "neck"
    assert [j.name for j in sk.spec.joints if j.type == "free"] == ["all", "all_1"]
    assert [j.name for j in sk.spec.joints if j.parent is None] == ["all", "all_1"]
    loaded = load_inventor(path)
    paths = [fs.node_path for fs in loaded]
    assert sorted([*sk.ground_truth, *sk.unassigned]) == sorted(paths)
    assert len(sk.ground_truth) == 39  # 19 parts per robot and the hat
    assert len(sk.unassigned) == 15
    stage = Usd.Stage.CreateInMemory()
    assert len(build_body(stage, sk.spec).joints()) == 41


def test_traverse_inventor_hook(robots: Path) -> None:
    """The hook inventor_skeleton walks: every node once per path, parents first, with the
    world matrix in effect there (at a primitive: the FaceSet's own matrix)."""
    seen: list[tuple[str, str, np.ndarray]] = []

    def visit(node: InventorNode, path: str, matrix: np.ndarray) -> None:
        seen.append((node.type, path, matrix))

    facesets = traverse_inventor(robots / "cubeMan.iv", visit)
    loaded = load_inventor(robots / "cubeMan.iv")
    assert [fs.node_path for fs in facesets] == [fs.node_path for fs in loaded]
    paths = [path for _, path, _ in seen]
    assert len(paths) == len(set(paths))
    assert paths[:3] == ["Separator[0]", "Separator[0]/Info[0]", "Separator[0]/Material[0]"]
    for k, path in enumerate(paths):
        parent = path.rpartition("/")[0]
        assert not parent or parent in paths[:k]
    at = {path: matrix for _, path, matrix in seen}
    np.testing.assert_array_equal(at["Separator[0]/Transform[0]"], np.eye(4))
    np.testing.assert_allclose(at["Separator[0]/Group[0]"], np.diag([S, S, S, 1.0]))
    for fs in loaded:
        assert fs.primitive is not None
        np.testing.assert_array_equal(at[fs.node_path], fs.primitive["matrix"])


def test_no_motion_separators_is_an_input_error(tmp_path: Path) -> None:
    path = tmp_path / "plain.iv"
    path.write_text(
        "#Inventor V2.1 ascii\n"
        'Separator { Label { label "box data" } Transform { translation 1 0 0 } Cube { } }\n'
        "DEF LONE ShapeKit { shape Sphere { } }\n"
    )
    with pytest.raises(InputError) as info:
        inventor_skeleton(path)
    message = str(info.value)
    assert str(path) in message
    assert "no '... motion' Separators: not an articulated Inventor model" in message


def test_pivot_names_and_unassigned(tmp_path: Path) -> None:
    """A Transform's center is the pivot; names are made identifiers and unique; facesets
    outside every motion Separator are reported apart, those outside a data Separator go to
    their motion Separator's joint."""
    path = tmp_path / "2 arms.iv"
    path.write_text(
        """#Inventor V2.1 ascii
Separator {
  Cube { }
  Scale { scaleFactor 2 2 2 }
  Separator {
    Label { label "Arm (upper) motion" }
    Transform { translation 1 0 0 rotation 0 0 1 1.5707963 center 0 3 0 }
    Sphere { }
    Separator {
      Label { label "arm (upper) motion" }
      Translation { translation 0 0 5 }
      Transform { translation 0 1 0 }
      Separator { Label { label "2nd data" } Cone { } }
    }
    Separator { Label { label "Geom motion" } }
  }
}
"""
    )
    sk = inventor_skeleton(path)
    assert sk.spec.name == "_2_arms"
    assert _joints(sk) == [
        ("Arm_upper", None),
        ("arm_upper", "Arm_upper"),
        ("Geom_1", "Arm_upper"),
    ]
    # pivot: (center + translation) * 2 = (1, 3, 0) * 2, whatever the rotation
    np.testing.assert_allclose(_position(sk, "Arm_upper"), (2, 6, 0), atol=1e-9)
    # child: the Translation (0, 0, 5) then its Transform (0, 1, 0) put it at q = (0, 1, 5) in
    # the parent's frame; the parent maps q to R (q - c) + c + t, R +90 deg about z:
    # R (0, -2, 5) = (2, 0, 5), + (0, 3, 0) + (1, 0, 0) = (3, 3, 5); times 2 -> (6, 6, 10)
    np.testing.assert_allclose(_position(sk, "arm_upper"), (6, 6, 10), atol=1e-6)
    assert sk.unassigned == ["Separator[0]/Cube[0]"]
    assert sk.ground_truth == {
        "Separator[0]/Separator[0]/Sphere[0]": "Arm_upper",
        "Separator[0]/Separator[0]/Separator[0]/Separator[0]/Cone[0]": "arm_upper",
    }
    stage = Usd.Stage.CreateInMemory()
    body = build_body(stage, sk.spec)
    assert len(body.joints()) == 3
