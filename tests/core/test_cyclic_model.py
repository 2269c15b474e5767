"""RobotModel with a passive set: what it accepts, and every refused combination."""

from __future__ import annotations

import re

import numpy as np
import pytest

from pa_osc import Robot
from pa_osc.core.model import RobotModel
from pa_osc.errors import ConfigError, ModelError
from tests.support.cyclic_cases import (
    PLANAR_URDF,
    planar_space_robot,
    random_state,
    ur5_space_robot,
)

PLANAR = PLANAR_URDF.read_text()


def _vertical(urdf: str) -> str:
    """The planar arm with every joint axis horizontal (y): a vertical arm."""
    return urdf.replace('<axis xyz="0 0 1"/>', '<axis xyz="0 1 0"/>')


def _with_dynamics(urdf: str, joint: str, attributes: str) -> str:
    head = f'<joint name="{joint}" type="revolute">'
    return urdf.replace(head, f"{head}<dynamics {attributes}/>")


@pytest.mark.parametrize(
    ("kwargs", "urdf", "phrases"),
    [
        ({"base": "floating"}, PLANAR, ["is not one of", "fixed, planar, free"]),
        (
            {"base": "fixed", "passive_joints": []},
            PLANAR,
            ["nothing is passive", "name passive_joints"],
        ),
        (
            {"base": "fixed", "passive_joints": ["joint1"]},
            _vertical(PLANAR),
            ["gravity does work", "joint1", "parallel to gravity", "base: planar / free"],
        ),
        (
            {"base": "fixed", "passive_joints": ["joint2"]},
            PLANAR,
            ["not cyclic", "joint2", "first joint"],
        ),
        (
            {"base": "planar", "passive_joints": ["joint1"], "base_mass": 10.0},
            PLANAR,
            ["not cyclic", "joint1", "every joint actuated"],
        ),
        (
            {"base": "fixed", "passive_joints": ["joint1"]},
            _with_dynamics(PLANAR, "joint1", 'damping="0.5"'),
            ["joint1", "damping", "remove damping"],
        ),
        (
            {"base": "fixed", "passive_joints": ["joint1"]},
            _with_dynamics(PLANAR, "joint1", 'damping="0" spring_stiffness="3"'),
            ["joint1", "spring_stiffness"],
        ),
        ({"base": "planar"}, PLANAR, ["has no mass", "base_body"]),
        ({"base": "free", "passive_joints": ["elbow"]}, PLANAR, ["no joint 'elbow'", "joint1"]),
        (
            {"base": "fixed", "passive_joints": ["joint1"], "base_mass": 5.0},
            PLANAR,
            ["fixed base", "planar or free"],
        ),
        ({"base": "planar", "base_mass": -1.0}, PLANAR, ["mass must be > 0"]),
        ({"base": "planar", "base_mass": 1.0, "base_inertia": [1, -1, 1]}, PLANAR, ["positive"]),
        ({"base": "planar", "base_mass": 1.0, "ee_frame": "hand"}, PLANAR, ["no frame 'hand'"]),
        ({"base": "planar", "base_mass": 1.0}, "<robot", ["not well-formed"]),
        (
            {"base": "planar", "base_mass": 1.0},
            PLANAR.replace('effort="5.0"', 'effort="0"'),
            ["joint3", "effort", "torque limit"],
        ),
        (
            {"base": "fixed", "passive_joints": ["joint1", "joint2", "joint3"]},
            PLANAR,
            ["not cyclic"],
        ),
    ],
    ids=lambda value: None,
)
def test_bad_combinations_are_refused_with_cause_and_fix(
    kwargs: dict, urdf: str, phrases: list[str]
) -> None:
    with pytest.raises(ModelError) as info:
        RobotModel(urdf, source="arm.urdf", **kwargs)
    message = str(info.value)
    for phrase in phrases:
        assert phrase in message, message


def test_a_horizontal_arm_with_its_first_joint_passive_is_accepted_as_k1() -> None:
    robot = RobotModel(PLANAR, base="fixed", passive_joints=["joint1"], task_dim=2)
    assert (robot.k, robot.passive, robot.actuated) == (1, (0,), (1, 2))
    assert robot.B.shape == (3, 2) and not robot.B.flags.writeable


def test_the_pa_arm_is_the_fixed_base_with_joint_1_passive() -> None:
    arm = Robot.uniform(4)
    assert arm.planar_chain and (arm.base, arm.k, arm.passive, arm.actuated) == (
        "fixed",
        1,
        (0,),
        (1, 2, 3),
    )
    np.testing.assert_array_equal(arm.S, np.eye(4)[:1])
    np.testing.assert_array_equal(arm.B, np.eye(4)[:, 1:])
    # the same URDF under the general checks: the same model and terms, to the bit
    general = RobotModel(arm.urdf, passive_joints=["joint1"], task_dim=2)
    assert not general.planar_chain and general.passive == arm.passive
    np.testing.assert_array_equal(general.torque_limits, arm.torque_limits)
    rng = np.random.default_rng(4)
    q, dq = rng.uniform(-np.pi, np.pi, 4), rng.normal(size=4)
    a, b = arm.terms(q, dq), general.terms(q, dq)
    for name in ("M", "C", "x", "Jx", "dJx"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


def test_the_shipped_space_robots() -> None:
    planar, ur5 = planar_space_robot(), ur5_space_robot()
    assert (planar.nq, planar.nv, planar.k, planar.task_dim) == (7, 6, 3, 2)
    assert (ur5.nq, ur5.nv, ur5.k, ur5.task_dim) == (13, 12, 6, 3)
    assert ur5.ee_frame == "tool0"
    np.testing.assert_array_equal(ur5.torque_limits[1], [150, 150, 150, 28, 28, 28])
    assert ur5.model.inertias[1].mass == pytest.approx(204.0)  # satellite + the UR5's base link
    assert np.all(np.asarray(ur5.model.gravity.linear) == 0.0)
    np.testing.assert_array_equal(ur5.S @ ur5.B, np.zeros((6, 6)))
    assert "base free" in ur5.summary() and "k = 6" in ur5.summary()


def test_the_base_pose_and_momenta() -> None:
    robot = ur5_space_robot()
    q, v = random_state(robot, 2)
    pose = robot.base_pose(q)
    np.testing.assert_array_equal(pose, q[:7])
    assert np.linalg.norm(pose[3:]) == pytest.approx(1.0)
    assert robot.passive_momentum(q, v).shape == (6,)
    assert robot.centroidal_momentum(q, np.zeros(12)) == pytest.approx(np.zeros(6))
    with pytest.raises(ModelError, match=re.escape("shapes (13,) and (12,)")):
        robot.terms(q[:12], v)


def test_robot_from_urdf_keeps_returning_the_pa_robot_for_a_fixed_base(tmp_path) -> None:
    pa = Robot.uniform(3)
    path = tmp_path / "pa2.urdf"
    path.write_text(pa.urdf)
    for robot in (
        Robot.from_urdf(path),
        Robot.from_urdf(path, base="fixed", passive_joints=["joint1"]),
    ):
        assert type(robot) is Robot and robot.passive_joint == "joint1" and robot.planar_chain
    with pytest.raises(ModelError, match=r"horizontal|gravity|plane"):
        Robot.from_urdf(_vertical(pa.urdf))  # the PA checks, unchanged


def test_robot_from_urdf_gives_a_robot_for_a_floating_base() -> None:
    robot = Robot.from_urdf(PLANAR_URDF, base="planar", base_mass=10.0, base_inertia=[1, 1, 1.5])
    assert type(robot) is Robot and robot.k == 3 and not robot.planar_chain
    assert robot.urdf_path == str(PLANAR_URDF)
    assert robot.package_dirs == (str(PLANAR_URDF.parent),)
    with pytest.raises(ModelError, match="is not one of"):
        Robot.from_urdf(PLANAR_URDF, base="space")


def test_robot_configs_refuse_bad_keys(tmp_path) -> None:
    cases = {
        "both": ("urdf: a.urdf\nexample_robot_data: ur5\n", "exactly one of"),
        "neither": ("", "exactly one of"),
        "unknown_robot": ("example_robot_data: atlas\n", "'atlas' is not one of"),
        "bad_key": ("urdf: a.urdf\nbase_mass: 3\n", "unknown key 'base_mass'"),
        "missing_file": ("urdf: nowhere.urdf\n", "cannot read"),
        "massless": ("urdf: arm.urdf\nbase_body: {mass: 0}\n", "base_body.mass"),
    }
    (tmp_path / "arm.urdf").write_text(PLANAR)
    for name, (body, phrase) in cases.items():
        path = tmp_path / f"{name}.yaml"
        path.write_text(f"name: {name}\nbase: planar\n{body}")
        with pytest.raises(ConfigError) as info:
            Robot.from_config(path)
        assert phrase in str(info.value) and str(path) in str(info.value), (name, str(info.value))
