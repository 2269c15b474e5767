"""Bad URDFs are refused with one library error that names the cause and the fix
(the generated ones edited, malformed files, third-party models)."""

from __future__ import annotations

import functools
import importlib.metadata
import xml.etree.ElementTree as ET
from collections.abc import Callable
from pathlib import Path

import pytest

from pa_osc import ConfigError, ModelError, PaOscError, Robot, RobotConfig
from pa_osc.config.urdf import render_urdf
from tests.support.erd_robots import erd_file


# ------------------------------------------------------------------------ URDFs
@functools.cache
def good_urdf(n: int = 3) -> str:
    return render_urdf(RobotConfig.uniform(n))


def edited(change: Callable[[ET.Element], None], n: int = 3) -> str:
    """The generated URDF for N = ``n`` with ``change`` applied to its XML tree."""
    root = ET.fromstring(good_urdf(n))
    change(root)
    return ET.tostring(root, encoding="unicode")


def joint(root: ET.Element, name: str) -> ET.Element:
    element = root.find(f"joint[@name='{name}']")
    assert element is not None
    return element


def set_axes(axis: str, names: tuple[str, ...] | None = None) -> Callable[[ET.Element], None]:
    def change(root: ET.Element) -> None:
        for element in root.findall("joint"):
            if element.get("type") == "revolute" and (
                names is None or element.get("name") in names
            ):
                axis_element = element.find("axis")
                assert axis_element is not None
                axis_element.set("xyz", axis)

    return change


def set_efforts(**efforts: str) -> Callable[[ET.Element], None]:
    def change(root: ET.Element) -> None:
        for name, effort in efforts.items():
            limit = joint(root, name).find("limit")
            assert limit is not None
            limit.set("effort", effort)

    return change


def set_type(name: str, kind: str) -> Callable[[ET.Element], None]:
    def change(root: ET.Element) -> None:
        joint(root, name).set("type", kind)

    return change


def drop_last_segment(root: ET.Element) -> None:
    """Turn the N = 3 arm into a 2-joint one: remove joint3/link3, hang the tip on link2."""
    for tag, name in (("joint", "joint3"), ("link", "link3"), ("transmission", "transmission3")):
        element = root.find(f"{tag}[@name='{name}']")
        assert element is not None
        root.remove(element)
    parent = joint(root, "ee_joint").find("parent")
    assert parent is not None
    parent.set("link", "link2")


def add_branch(root: ET.Element) -> None:
    """A second revolute joint on link1: a tree, not a chain."""
    branch = ET.SubElement(root, "joint", name="joint_branch", type="revolute")
    ET.SubElement(branch, "parent", link="link1")
    ET.SubElement(branch, "child", link="link_branch")
    ET.SubElement(branch, "origin", xyz="0.5 0 0", rpy="0 0 0")
    ET.SubElement(branch, "axis", xyz="0 0 1")
    ET.SubElement(branch, "limit", effort="1", velocity="1", lower="-1", upper="1")
    link = ET.SubElement(root, "link", name="link_branch")
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "mass", value="1")
    ET.SubElement(inertial, "inertia", ixx="1", ixy="0", ixz="0", iyy="1", iyz="0", izz="1")


def set_link_mass(name: str, mass: str | None) -> Callable[[ET.Element], None]:
    def change(root: ET.Element) -> None:
        link = root.find(f"link[@name='{name}']")
        assert link is not None
        inertial = link.find("inertial")
        assert inertial is not None
        if mass is None:
            link.remove(inertial)
        else:
            element = inertial.find("mass")
            assert element is not None
            element.set("value", mass)

    return change


def rename_parent_link(name: str, link: str) -> Callable[[ET.Element], None]:
    def change(root: ET.Element) -> None:
        parent = joint(root, name).find("parent")
        assert parent is not None
        parent.set("link", link)

    return change


def test_the_unedited_urdf_loads() -> None:
    robot = Robot.from_urdf(edited(lambda root: None))
    assert robot.n == 3
    assert robot.passive_joint == "joint1"


# (case, edit, message fragments that name the cause and the fix)
BAD_URDFS: list[tuple[str, Callable[[ET.Element], None], tuple[str, ...]]] = [
    ("two joints", drop_last_segment, ("N = 2 joints", "needs N ≥ 3")),
    (
        "one axis along y",
        set_axes("0 1 0", ("joint2",)),
        ("joint 'joint2' is not parallel", "not planar", "same (vertical) axis"),
    ),
    (
        "all axes along x",  # COMs on the axis: gravity does no work, yet not horizontal
        set_axes("1 0 0"),
        ("axes point along (1, 0, 0)", "not the horizontal (x, y) plane", "'0 0 ±1'"),
    ),
    (
        "all axes along y",  # a vertical plane: gravity does work
        set_axes("0 1 0"),
        ("axes point along (0, 1, 0)", "not the horizontal", "'0 0 ±1'"),
    ),
    (
        "branched tree",
        add_branch,
        ("'joint_branch' hangs off 'joint1'", "not serial", "one unbranched chain"),
    ),
    (
        "prismatic joint",
        set_type("joint2", "prismatic"),
        ("'joint2' is prismatic", "revolute joints only", "make it type='revolute'"),
    ),
    (
        "continuous joint",
        set_type("joint3", "continuous"),
        ("'joint3' is continuous", "cos/sin pair", "declare it type='revolute'"),
    ),
    (
        "no passive joint",
        set_efforts(joint1="5"),
        ("no passive joint", 'effort="0"', "passive_joint="),
    ),
    (
        "two passive joints",
        set_efforts(joint2="0"),
        ("2 joints have effort 0 (joint1, joint2)", "exactly one passive joint"),
    ),
    (
        "passive joint not first",
        set_efforts(joint1="5", joint2="0"),
        ("passive joint 'joint2' is not the first joint ('joint1')",),
    ),
    (
        "negative effort",
        set_efforts(joint3="-2"),
        ("joint 'joint3' has <limit effort='-2'>", "give a positive number"),
    ),
    (
        "negative mass",
        set_link_mass("link2", "-1"),
        ("joint 'joint2' has mass -1 kg", "<inertial><mass>"),
    ),
    (
        "massless tip link",
        set_link_mass("link3", None),
        ("not positive definite", "positive mass and izz"),
    ),
    (
        "joint naming a missing link",
        rename_parent_link("joint2", "ghost"),
        ("joint 'joint2' names parent link 'ghost', which is not defined",),
    ),
]


@pytest.mark.parametrize(
    ("change", "fragments"),
    [pytest.param(change, fragments, id=case) for case, change, fragments in BAD_URDFS],
)
def test_bad_urdfs_are_refused(
    change: Callable[[ET.Element], None], fragments: tuple[str, ...]
) -> None:
    with pytest.raises(ModelError) as info:
        Robot.from_urdf(edited(change))
    for fragment in fragments:
        assert fragment in str(info.value)


def test_passive_joint_named_explicitly() -> None:
    robot = Robot.from_urdf(edited(set_efforts(joint1="5")), passive_joint="joint1")
    assert robot.passive_joint == "joint1"
    with pytest.raises(ModelError, match=r"passive joint 'joint9' does not exist; joints are"):
        Robot.from_urdf(good_urdf(), passive_joint="joint9")
    with pytest.raises(ModelError, match=r"'joint2' is not the first joint"):
        Robot.from_urdf(edited(set_efforts(joint1="5")), passive_joint="joint2")


def test_unknown_ee_frame_lists_the_frames() -> None:
    with pytest.raises(ModelError, match=r"frame 'tool' does not exist; frames are .*ee"):
        Robot.from_urdf(good_urdf(), ee_frame="tool")
    assert Robot.from_urdf(good_urdf(), ee_frame="link3").ee_frame == "link3"


def test_malformed_xml() -> None:
    with pytest.raises(ModelError, match=r"not well-formed XML .*fix the URDF text"):
        Robot.from_urdf(good_urdf()[:-30])
    with pytest.raises(ModelError, match=r"root element is <sdf>, a URDF needs <robot>"):
        Robot.from_urdf("<sdf version='1.6'/>")
    with pytest.raises(ModelError, match=r"no <link> elements"):
        Robot.from_urdf("<robot name='empty'/>")


def test_missing_urdf_file(tmp_path: Path) -> None:
    missing = tmp_path / "absent.urdf"
    with pytest.raises(ModelError, match=r"absent\.urdf: cannot read the file .*check the path"):
        Robot.from_urdf(missing)


def test_bad_urdf_file_names_the_file(tmp_path: Path) -> None:
    path = tmp_path / "branched.urdf"
    path.write_text(edited(add_branch))
    with pytest.raises(ModelError, match=rf"^{path}: joint 'joint_branch'"):
        Robot.from_urdf(path)


def test_every_library_error_has_one_root() -> None:
    for error in (ConfigError, ModelError):
        assert issubclass(error, PaOscError)
        assert issubclass(error, ValueError)  # callers may also catch ValueError


# ------------------------------------------------------ third-party URDF models
def example_robot_data(relative: str) -> Path:
    """A URDF shipped by the example-robot-data wheel (installed with the dev extras)."""
    return erd_file(relative)


@pytest.mark.parametrize(
    ("relative", "fragments"),
    [
        ("ur_description/urdf/ur5_robot.urdf", ("'shoulder_lift_joint' is not parallel",)),
        ("double_pendulum_description/urdf/double_pendulum.urdf", ("N = 2 joints",)),
        ("double_pendulum_description/urdf/double_pendulum_simple.urdf", ("N = 2 joints",)),
        (
            "double_pendulum_description/urdf/double_pendulum_continuous.urdf",
            ("is continuous", "declare it type='revolute'"),
        ),
    ],
)
def test_third_party_models_are_refused_clearly(relative: str, fragments: tuple[str, ...]) -> None:
    path = example_robot_data(relative)
    with pytest.raises(ModelError) as info:
        Robot.from_urdf(path)
    assert str(info.value).startswith(f"{path}: ")
    for fragment in fragments:
        assert fragment in str(info.value)


def test_no_shipped_third_party_urdf_escapes_as_a_raw_error() -> None:
    # none of these is a horizontal PA^(N-1) chain: each must be refused by our checks,
    # with the file named, and never by an exception from inside Pinocchio or urdfdom
    example_robot_data("ur5_robot.urdf")  # skips when the wheel is missing
    paths = [
        Path(str(file.locate()))
        for file in importlib.metadata.files("example-robot-data") or []
        if str(file).endswith(".urdf")
    ]
    assert len(paths) > 10
    for path in paths:
        with pytest.raises(ModelError) as info:
            Robot.from_urdf(path)
        assert str(info.value).startswith(f"{path}: ")
