"""User errors in cyclic robot and scenario configs: ConfigError/ModelError naming key and fix."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pa_osc import Robot
from pa_osc.config.scenario import Scenario
from pa_osc.core.model import RobotModel
from pa_osc.errors import ConfigError, ModelError
from tests.support.cyclic_cases import PLANAR_URDF

_BODY = "base_body: {mass: 10.0, inertia: [1.0, 1.0, 1.5]}"
_SETPOINT = "{type: setpoint, target: [1.0, 1.2]}"


def _robot(tmp_path: Path, body: str = _BODY, extra: str = "", urdf: str | None = None) -> Path:
    (tmp_path / "arm.urdf").write_text(urdf or PLANAR_URDF.read_text())
    path = tmp_path / "robot.yaml"
    path.write_text(f"name: arm\nurdf: arm.urdf\nbase: planar\nee_frame: ee\n{body}\n{extra}\n")
    return path


def _scenario(tmp_path: Path, q0: str = "[0.3, 1.2, 0.9]", task: str = _SETPOINT) -> Path:
    path = tmp_path / "scenario.yaml"
    path.write_text(
        f"name: s\nrobot: robot.yaml\nq0: {q0}\nlaw: id\ngains: {{kp: 25, kd: 10}}\n"
        f"task: {task}\nduration: 0.01\ndt: 0.002\n"
    )
    return path


@pytest.mark.parametrize(
    ("com", "phrase"),
    [("[0.1, 0.2]", "expected 3 numbers, got 2"), ("[0, 0, x]", "base_body.com[2]")],
)
def test_a_base_com_of_the_wrong_length_or_type_names_the_key(tmp_path, com, phrase) -> None:
    path = _robot(tmp_path, f"base_body: {{mass: 10.0, com: {com}}}")
    with pytest.raises(ConfigError) as info:
        Robot.from_config(path)
    assert phrase in str(info.value) and str(path) in str(info.value), str(info.value)
    assert "base_body.com" in str(info.value)


@pytest.mark.parametrize(
    ("inertia", "phrase"),
    [
        ("heavy", "base_body.inertia: expected a number, got 'heavy'"),
        ("[1, 2, x]", "base_body.inertia[2]"),
        ("[1, 1]", "base_body.inertia: expected 3 numbers, got 2"),
        ("[[1, 0, 0], [0, 1, 0]]", "3×3 matrix needs 3 rows"),
        ("[[1, 0, 0], [0, 1, 0], [0, 0, z]]", "base_body.inertia[2][2]"),
        ("-1", "must be a finite number > 0"),
    ],
)
def test_a_non_numeric_base_inertia_names_the_key(tmp_path, inertia, phrase) -> None:
    path = _robot(tmp_path, f"base_body: {{mass: 10.0, inertia: {inertia}}}")
    with pytest.raises(ConfigError) as info:
        Robot.from_config(path)
    assert phrase in str(info.value) and str(path) in str(info.value), str(info.value)


def test_a_3x3_base_inertia_and_a_com_reach_the_model(tmp_path) -> None:
    matrix = "[[1, 0.1, 0], [0.1, 1, 0], [0, 0, 1.5]]"
    full = Robot.from_config(_robot(tmp_path, f"base_body: {{mass: 10, inertia: {matrix}}}"))
    diagonal = Robot.from_config(_robot(tmp_path, "base_body: {mass: 10, inertia: [1, 1, 1.5]}"))
    extra = full.model.inertias[1].inertia - diagonal.model.inertias[1].inertia
    np.testing.assert_allclose(extra, [[0, 0.1, 0], [0.1, 0, 0], [0, 0, 0]], atol=1e-12)
    shifted = Robot.from_config(_robot(tmp_path, "base_body: {mass: 10, com: [0.1, 0.2, 0]}"))
    bare = Robot.from_config(_robot(tmp_path, "base_body: {mass: 10}"))
    moment = shifted.model.inertias[1].lever * shifted.model.inertias[1].mass
    np.testing.assert_allclose(
        moment - bare.model.inertias[1].lever * bare.model.inertias[1].mass, [1.0, 2.0, 0.0]
    )


def test_the_model_refuses_a_malformed_base_body_with_model_errors() -> None:
    urdf = PLANAR_URDF.read_text()
    with pytest.raises(ModelError, match="base com must be 3 finite numbers"):
        RobotModel(urdf, base="planar", base_mass=1.0, base_com=[0.1, 0.2])
    with pytest.raises(ModelError, match="must be numbers"):
        RobotModel(urdf, base="planar", base_mass=1.0, base_inertia="heavy")


def test_a_config_torque_limit_rescues_a_urdf_without_effort_limits(tmp_path) -> None:
    urdf = PLANAR_URDF.read_text().replace('effort="5.0"', 'effort="0"')
    with pytest.raises(ModelError, match="torque_limit in the config"):
        Robot.from_config(_robot(tmp_path, urdf=urdf))
    robot = Robot.from_config(_robot(tmp_path, extra="torque_limit: 5", urdf=urdf))
    np.testing.assert_array_equal(robot.torque_limits[1], [5.0, 5.0, 5.0])
    np.testing.assert_array_equal(robot.torque_limits[0], [-5.0, -5.0, -5.0])
    robot = Robot.from_config(_robot(tmp_path, extra="torque_limit: [1, 2, 3]", urdf=urdf))
    np.testing.assert_array_equal(robot.torque_limits[1], [1.0, 2.0, 3.0])
    path = _robot(tmp_path, extra="torque_limit: [5, 6]", urdf=urdf)
    with pytest.raises(ModelError) as info:
        Robot.from_config(path)
    message = str(info.value)
    assert str(path) in message and "torque_limit" in message and "exactly 3" in message, message
    with pytest.raises(ConfigError, match="torque_limit: must be a finite number > 0"):
        Robot.from_config(_robot(tmp_path, extra="torque_limit: -1", urdf=urdf))


@pytest.mark.parametrize(
    ("axes", "phrase"),
    [
        ("[0]", "task.axes: expected two axis numbers, got [0]"),
        ("xy", "task.axes: expected two axis numbers, got 'xy'"),
        ("[0, 2]", "task.axes[1]: must lie in 0..1"),
        ("[1, 1]", "the two axes are the same"),
        ("[0, y]", "task.axes[1]: expected a whole number"),
    ],
)
def test_bad_circle_axes_name_the_key(tmp_path, axes, phrase) -> None:
    _robot(tmp_path)
    task = f"{{type: circle, center: [0.67, 1.35], radius: 0.2, omega: 1.0, axes: {axes}}}"
    path = _scenario(tmp_path, task=task)
    with pytest.raises(ConfigError) as info:
        Scenario.from_yaml(path)
    assert phrase in str(info.value) and str(path) in str(info.value), str(info.value)


def test_good_circle_axes_are_kept(tmp_path) -> None:
    _robot(tmp_path)
    task = "{type: circle, center: [0.67, 1.35], radius: 0.2, omega: 1.0, axes: [1, 0]}"
    scenario = Scenario.from_yaml(_scenario(tmp_path, task=task))
    start = scenario.task.reference(0.0)[0]  # starts at center + radius e_axes[0]
    np.testing.assert_allclose(start, [0.67, 1.35 + 0.2], atol=1e-12)


@pytest.mark.parametrize(
    ("q0", "phrase"),
    [
        ("[0.3, 1.2]", "q0: expected 3 joint angles"),
        ("[0.3, 1.2]", "or all 7 coordinates (x, y, cos θ, sin θ of the base"),
        ("[0, 0, 0, 0.3, 1.2, 0.9]", "got 6; give 3 numbers"),
        ("[0, 0, 2, 0, 0.3, 1.2, 0.9]", "not of unit length"),
    ],
)
def test_a_wrong_q0_names_the_scenario_and_the_expected_count(tmp_path, q0, phrase) -> None:
    robot = _robot(tmp_path)
    path = _scenario(tmp_path, q0=q0)
    with pytest.raises(ConfigError) as info:
        Scenario.from_yaml(path)
    message = str(info.value)
    assert phrase in message and message.startswith(f"{path}: q0"), message
    assert str(robot) not in message


def test_q0_in_full_or_after_the_base(tmp_path) -> None:
    _robot(tmp_path)
    short = Scenario.from_yaml(_scenario(tmp_path, q0="[0.3, 1.2, 0.9]"))
    np.testing.assert_allclose(short.q0, [0, 0, 1, 0, 0.3, 1.2, 0.9])
    angle = 0.4
    full = f"[0.1, 0.2, {float(np.cos(angle))!r}, {float(np.sin(angle))!r}, 0.3, 1.2, 0.9]"
    scenario = Scenario.from_yaml(_scenario(tmp_path, q0=full))
    np.testing.assert_allclose(scenario.q0[:4], [0.1, 0.2, np.cos(angle), np.sin(angle)])
