"""Rig config validation: the shipped config loads; broken ones are refused by name."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from pa_osc.config.rig import load_rig
from pa_osc.errors import ConfigError

ROOT = Path(__file__).resolve().parents[2]
RIG = ROOT / "configs" / "rigs" / "pa2_rig.yaml"


def _base() -> dict[str, Any]:
    data = yaml.safe_load(RIG.read_text())
    data["robot"] = str(ROOT / "configs" / "robots" / "pa2_rig.yaml")
    return data


def _write(tmp_path: Path, data: dict[str, Any]) -> Path:
    path = tmp_path / "rig.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_shipped_rig_config_loads() -> None:
    config = load_rig(RIG)
    assert config.n == 3
    assert [j.name for j in config.joints] == ["joint1", "joint2", "joint3"]
    assert config.joints[0].motor is None  # the passive joint
    assert [m.can_id for m in config.motors] == [23, 24]
    lower, upper = config.torque_limits()
    np.testing.assert_allclose(upper, [0.3, 0.1])  # the paper's limits
    np.testing.assert_allclose(lower, [-0.3, -0.1])
    assert config.controller.kp == (45.0, 60.0)
    assert config.controller.kd == (30.0, 30.0)
    assert config.period == pytest.approx(1 / config.loop_rate)


def test_reduction_defaults_to_the_urdf_transmission() -> None:
    config = load_rig(RIG)
    by_joint = {t.joint: t.reduction for t in config.robot.transmissions}
    for joint in config.joints[1:]:
        assert joint.motor is not None
        assert joint.motor.reduction == by_joint[joint.name]


def test_explicit_reduction_overrides(tmp_path: Path) -> None:
    data = _base()
    data["joints"]["joint3"]["motor"]["reduction"] = 4.0
    config = load_rig(_write(tmp_path, data))
    assert config.motors[1].reduction == 4.0
    # torque box is capped by what the motor reaches: k_t · I_max · n
    assert config.torque_limits()[1][1] == pytest.approx(0.1)


def test_motor_on_the_passive_joint_is_refused(tmp_path: Path) -> None:
    data = _base()
    data["joints"]["joint1"]["motor"] = copy.deepcopy(data["joints"]["joint2"]["motor"])
    data["joints"]["joint1"]["motor"]["can_id"] = 30
    path = _write(tmp_path, data)
    with pytest.raises(ConfigError) as info:
        load_rig(path)
    text = str(info.value)
    assert str(path) in text
    assert "joints.joint1.motor" in text
    assert "passive joint" in text
    assert "Remove the 'motor' entry" in text


def test_duplicate_can_id_is_refused(tmp_path: Path) -> None:
    data = _base()
    data["joints"]["joint3"]["motor"]["can_id"] = data["joints"]["joint2"]["motor"]["can_id"]
    path = _write(tmp_path, data)
    with pytest.raises(ConfigError) as info:
        load_rig(path)
    text = str(info.value)
    assert str(path) in text
    assert "joints.joint3.motor.can_id" in text
    assert "already used by 'joint2'" in text
    assert "Controller ID" in text


def test_unknown_key_is_refused_with_the_allowed_keys(tmp_path: Path) -> None:
    data = _base()
    data["loop_rat"] = 100
    path = _write(tmp_path, data)
    with pytest.raises(ConfigError, match=r"unknown key 'loop_rat'; allowed keys are .*loop_rate"):
        load_rig(path)


def test_unknown_nested_key_is_refused(tmp_path: Path) -> None:
    data = _base()
    data["joints"]["joint2"]["motor"]["kt"] = 0.02
    with pytest.raises(ConfigError, match=r"joints\.joint2\.motor: unknown key 'kt'"):
        load_rig(_write(tmp_path, data))


def test_active_joint_without_motor_is_refused(tmp_path: Path) -> None:
    data = _base()
    del data["joints"]["joint3"]["motor"]
    with pytest.raises(ConfigError, match="active joint 'joint3' has no 'motor'"):
        load_rig(_write(tmp_path, data))


def test_unknown_joint_name_is_refused(tmp_path: Path) -> None:
    data = _base()
    data["joints"]["joint4"] = copy.deepcopy(data["joints"]["joint1"])
    with pytest.raises(ConfigError, match="'joint4' is not a joint of the URDF"):
        load_rig(_write(tmp_path, data))


def test_duplicate_encoder_channel_is_refused(tmp_path: Path) -> None:
    data = _base()
    data["joints"]["joint2"]["encoder"]["channel"] = 0
    with pytest.raises(ConfigError, match="spi channel 0 is already used by 'joint1'"):
        load_rig(_write(tmp_path, data))


@pytest.mark.parametrize(
    ("path", "value", "message"),
    [
        (("joints", "joint2", "motor", "direction"), 2, "direction: 2 is not one of 1, -1"),
        (
            ("joints", "joint2", "motor", "torque_constant"),
            -0.1,
            "motor.torque_constant: must be a finite number > 0",
        ),
        (("joints", "joint1", "encoder", "zero_offset"), 16384, "zero_offset: must lie in"),
        (("joints", "joint2", "motor", "can_id"), 255, "can_id: must lie in 0..253"),
        (("staleness_timeout",), 0.0001, "shorter than one control period"),
        (
            ("safety", "max_torque", "joint3"),
            0,
            r"safety\.max_torque\[1\]: must be a finite number > 0",
        ),
    ],
)
def test_bad_values_are_refused(
    tmp_path: Path, path: tuple[str, ...], value: Any, message: str
) -> None:
    data = _base()
    node = data
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    with pytest.raises(ConfigError, match=message):
        load_rig(_write(tmp_path, data))


def test_max_torque_for_the_passive_joint_is_refused(tmp_path: Path) -> None:
    data = _base()
    data["safety"]["max_torque"]["joint1"] = 0.2
    with pytest.raises(ConfigError, match="unknown joint 'joint1'; the URDF's active joints"):
        load_rig(_write(tmp_path, data))


def test_asymmetric_position_limit(tmp_path: Path) -> None:
    data = _base()
    data["safety"]["position_limit"]["joint2"] = [-1.0, 2.0]
    config = load_rig(_write(tmp_path, data))
    assert config.safety.position_lower[1] == -1.0
    assert config.safety.position_upper[1] == 2.0


def test_robot_and_urdf_are_exclusive(tmp_path: Path) -> None:
    data = _base()
    data["urdf"] = "robot.urdf"
    with pytest.raises(ConfigError, match="exactly one of 'robot'"):
        load_rig(_write(tmp_path, data))


def test_rig_config_from_a_urdf(tmp_path: Path) -> None:
    config = load_rig(RIG)
    urdf = tmp_path / "rig.urdf"
    urdf.write_text(config.robot.urdf)
    data = _base()
    del data["robot"]
    data["urdf"] = "rig.urdf"  # relative to the rig config
    loaded = load_rig(_write(tmp_path, data))
    assert loaded.robot.joint_names == config.robot.joint_names


def test_rig_config_is_frozen() -> None:
    import dataclasses

    config = load_rig(RIG)
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.loop_rate = 1000.0  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.motors[0].current_limit = 100.0  # type: ignore[misc]


@pytest.mark.parametrize(
    "name",
    ["mapping", "vesc", "transport", "encoders", "emulator", "session", "loop", "clock", "errors"],
)
def test_every_name_in_all_exists(name: str) -> None:
    import importlib

    module = importlib.import_module(f"pa_osc.hardware.{name}")
    assert module.__all__
    for item in module.__all__:
        assert hasattr(module, item), f"pa_osc.hardware.{name}.__all__ names missing {item!r}"
