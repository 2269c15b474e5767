"""Scenario inputs a user gets wrong: a dt that does not divide the duration, a URDF robot,
an empty or folder path to Robot.from_urdf."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest
import yaml

from pa_osc.config.robot import Robot
from pa_osc.config.scenario import Scenario
from pa_osc.errors import ConfigError, ModelError


def scenario_file(tmp_path: Path, configs_dir: Path, **changes: object) -> Path:
    data = yaml.safe_load((configs_dir / "scenarios" / "pa2_stabilization.yaml").read_text())
    data["robot"] = str(configs_dir / "robots" / "pa2_y_cw.yaml")
    data.update(changes)
    path = tmp_path / "case.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_a_dt_that_does_not_divide_the_duration_is_refused_with_both_fixes(
    tmp_path: Path, configs_dir: Path
) -> None:
    path = scenario_file(tmp_path, configs_dir, dt=0.3, duration=1.0)
    with pytest.raises(ConfigError) as caught:
        Scenario.from_yaml(path)
    message = str(caught.value)
    assert str(path) in message and "dt" in message
    assert "dt = 0.3 s does not divide duration = 1.0 s (3.33333 periods)" in message
    assert "give dt = 0.333333 s (3 periods) or duration = 0.9 s" in message


@pytest.mark.parametrize(("dt", "duration", "steps"), [(0.002, 0.7, 350), (0.001, 20.0, 20000)])
def test_a_dt_that_divides_up_to_rounding_is_accepted(
    tmp_path: Path, configs_dir: Path, dt: float, duration: float, steps: int
) -> None:
    scenario = Scenario.from_yaml(scenario_file(tmp_path, configs_dir, dt=dt, duration=duration))
    assert scenario.steps == steps
    assert scenario.steps * scenario.dt == pytest.approx(scenario.duration, rel=1e-9)


def test_a_duration_override_is_checked_against_dt_too(
    reference_scenario: Callable[[str], Scenario],
) -> None:
    scenario = reference_scenario("pa2_stabilization")
    with pytest.raises(ConfigError, match=r"does not divide duration = 1\.0005 s"):
        scenario.with_overrides(duration=1.0005)


def test_a_scenario_robot_may_be_a_urdf_file(
    tmp_path: Path, configs_dir: Path, reference_robot: Callable[[str], Robot]
) -> None:
    robot = reference_robot("pa2_y_cw")
    (tmp_path / "arm.urdf").write_text(robot.urdf)
    from_urdf = Scenario.from_yaml(scenario_file(tmp_path, configs_dir, robot="arm.urdf"))
    from_yaml = Scenario.from_yaml(scenario_file(tmp_path, configs_dir))
    assert from_urdf.robot.urdf == robot.urdf
    assert from_urdf.robot.n == 3
    assert from_urdf.robot.model.names[1] == from_yaml.robot.model.names[1]  # passive joint
    for got, want in zip(from_urdf.torque_limits, from_yaml.torque_limits, strict=True):
        assert got.tolist() == want.tolist()


def test_a_broken_urdf_robot_names_the_file(tmp_path: Path, configs_dir: Path) -> None:
    (tmp_path / "arm.urdf").write_text("<robot name='empty'/>")
    with pytest.raises(ModelError, match=r"arm\.urdf: the URDF has no <link> elements"):
        Scenario.from_yaml(scenario_file(tmp_path, configs_dir, robot="arm.urdf"))
    with pytest.raises(ModelError, match=r"cannot read the file \(no such URDF file"):
        Scenario.from_yaml(scenario_file(tmp_path, configs_dir, robot="missing.urdf"))


@pytest.mark.parametrize("given", ["", "   ", "\n"])
def test_from_urdf_of_an_empty_string_says_what_to_give(given: str) -> None:
    with pytest.raises(ModelError, match="empty path or text: give a URDF file or its XML"):
        Robot.from_urdf(given)


def test_from_urdf_of_a_folder_or_a_binary_file_says_so(tmp_path: Path) -> None:
    with pytest.raises(ModelError, match="is a folder, not a URDF file"):
        Robot.from_urdf(tmp_path)
    binary = tmp_path / "arm.urdf"
    binary.write_bytes(b"\xff\xfe\x00binary")
    with pytest.raises(ModelError, match="is UTF-16LE text; save it as UTF-8"):
        Robot.from_urdf(binary)
