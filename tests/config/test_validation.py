"""Bad robot configs are refused with one library error that names the cause and the fix
(the URDF refusals are in ``test_validation_urdf.py``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import yaml

from pa_osc import ConfigError, Robot, RobotConfig
from pa_osc.config.robot_params import LinkParams

ROD: dict[str, Any] = {"mass": 1.0, "length": 1.0, "com": 0.5, "inertia": 0.08}


# ---------------------------------------------------------------------- configs
def write_config(tmp_path: Path, **overrides: object) -> Path:
    """A valid 3-link robot config YAML with ``overrides`` applied (None deletes a key)."""
    data: dict[str, object] = {
        "name": "bad",
        "convention": "standard",
        "torque_limit": 10.0,
        "links": [dict(ROD) for _ in range(3)],
    }
    for key, value in overrides.items():
        if value is None:
            del data[key]
        else:
            data[key] = value
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_the_valid_base_config_loads(tmp_path: Path) -> None:
    assert Robot.from_config(write_config(tmp_path)).n == 3


def test_two_links_are_refused(tmp_path: Path) -> None:
    path = write_config(tmp_path, links=[dict(ROD), dict(ROD)])
    with pytest.raises(ConfigError, match=r"N ≥ 3") as info:
        RobotConfig.from_yaml(path)
    assert str(path) in str(info.value)
    with pytest.raises(ConfigError, match=r"N ≥ 3"):
        RobotConfig(
            name="x",
            convention="standard",
            links=(LinkParams.uniform_rod(),) * 2,
            torque_limits=(1,),
        )
    with pytest.raises(ConfigError, match=r"uniform: n: .*N ≥ 3"):
        RobotConfig.uniform(2)


def test_unknown_key_names_file_key_and_allowed_keys(tmp_path: Path) -> None:
    path = write_config(tmp_path, torque_limits=5.0)
    with pytest.raises(ConfigError) as info:
        RobotConfig.from_yaml(path)
    message = str(info.value)
    assert str(path) in message
    assert "unknown key 'torque_limits'" in message
    assert "torque_limit" in message.split("allowed keys are")[1]


def test_missing_key_names_file_and_key(tmp_path: Path) -> None:
    path = write_config(tmp_path, convention=None)
    with pytest.raises(ConfigError, match=r"missing required key 'convention'") as info:
        RobotConfig.from_yaml(path)
    assert str(path) in str(info.value)


def test_link_with_unknown_or_missing_key(tmp_path: Path) -> None:
    links: list[dict[str, Any]] = [
        dict(ROD),
        dict(ROD),
        {"mass": 1.0, "length": 1.0, "com": 0.5},
    ]
    with pytest.raises(ConfigError, match=r"links\[2\]: missing required key 'inertia'"):
        RobotConfig.from_yaml(write_config(tmp_path, links=links))
    links[2] = {**ROD, "colour": "red"}
    with pytest.raises(ConfigError, match=r"links\[2\]: unknown key 'colour'"):
        RobotConfig.from_yaml(write_config(tmp_path, links=links))


@pytest.mark.parametrize("key", ["mass", "length", "inertia"])
@pytest.mark.parametrize("value", [0.0, -1.0])
def test_non_positive_link_parameters(tmp_path: Path, key: str, value: float) -> None:
    links = [dict(ROD), {**ROD, key: value}, dict(ROD)]
    path = write_config(tmp_path, links=links)
    with pytest.raises(ConfigError, match=rf"links\[1\]\.{key}: must be a finite number > 0"):
        RobotConfig.from_yaml(path)
    with pytest.raises(ConfigError, match=rf"^link: {key}: must be a finite number > 0"):
        LinkParams(**{**ROD, key: value})


def test_non_numeric_link_parameter(tmp_path: Path) -> None:
    links = [dict(ROD), {**ROD, "mass": "heavy"}, dict(ROD)]
    with pytest.raises(ConfigError, match=r"links\[1\]\.mass: expected a number, got 'heavy'"):
        RobotConfig.from_yaml(write_config(tmp_path, links=links))


@pytest.mark.parametrize("limit", [0.0, -3.0, [10.0, -1.0], [10.0, 0.0]])
def test_non_positive_torque_limits(tmp_path: Path, limit: object) -> None:
    path = write_config(tmp_path, torque_limit=limit)
    with pytest.raises(ConfigError, match=r"torque_limit.*> 0") as info:
        RobotConfig.from_yaml(path)
    assert str(path) in str(info.value)


def test_torque_limits_of_the_wrong_length(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"exactly 2 \(one per active joint\), got 3"):
        RobotConfig.from_yaml(write_config(tmp_path, torque_limit=[1.0, 2.0, 3.0]))
    with pytest.raises(ConfigError, match=r"torque_limit: .*2 \(one per active joint\), got 1"):
        RobotConfig(
            name="x",
            convention="standard",
            links=(LinkParams.uniform_rod(),) * 3,
            torque_limits=(1,),
        )


def test_negative_direct_torque_limit_names_the_joint() -> None:
    with pytest.raises(
        ConfigError, match=r"torque_limit\[1\] \(joint 3\): must be a finite number > 0.*got -2\.0"
    ):
        RobotConfig(
            name="x",
            convention="standard",
            links=(LinkParams.uniform_rod(),) * 3,
            torque_limits=(1.0, -2.0),
        )


def test_unknown_convention(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"convention: 'x_up' is not one of standard, y_cw"):
        RobotConfig.from_yaml(write_config(tmp_path, convention="x_up"))


def test_missing_and_malformed_yaml(tmp_path: Path) -> None:
    missing = tmp_path / "nope.yaml"
    with pytest.raises(ConfigError, match=r"nope\.yaml: cannot read the file .*check the path"):
        Robot.from_config(missing)
    broken = tmp_path / "broken.yaml"
    broken.write_text("name: [unclosed\n")
    with pytest.raises(ConfigError, match=r"broken\.yaml: not valid YAML"):
        RobotConfig.from_yaml(broken)
    listing = tmp_path / "list.yaml"
    listing.write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match=r"list\.yaml: the top level must be a mapping"):
        RobotConfig.from_yaml(listing)
