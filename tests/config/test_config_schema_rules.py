"""The scenario, rig and sweep schemas: each rule refused with a ConfigError naming the key."""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any

import pytest
import yaml

from pa_osc import RobotConfig, Scenario
from pa_osc.config.rig import (
    BusSpec,
    ControllerSpec,
    EmulatorSpec,
    EncoderSpec,
    MotorSpec,
    SafetySpec,
    load_rig,
)
from pa_osc.config.robot_params import LinkParams
from pa_osc.config.sweep import SweepSpec
from pa_osc.core.tasks import SetPoint
from tests.config.test_config_robot_rules import robot_config, robot_data
from tests.support.config_rules import PA2_STAB, PA3_STAB, RIG, ROBOTS, ROD, refused


# ---------------------------------------------------------------- scenario schema
def scenario_data() -> dict[str, Any]:
    data = yaml.safe_load(PA3_STAB.read_text())
    data["robot"] = str((PA3_STAB.parent / data["robot"]).resolve())
    return data


def change(data: dict[str, Any], dotted: str, value: Any) -> dict[str, Any]:
    data = copy.deepcopy(data)
    *parents, last = dotted.split(".")
    node = data
    for key in parents:
        node = node[key]
    node[last] = value
    return data


SCENARIO_CASES: list[tuple[str, Any, tuple[str, ...]]] = [
    ("gains.kp", "lots", ("gains.kp: ", "'lots'")),
    ("gains.kp", [[1, 2], [3]], ("gains.kp: ", "2×2 matrix")),
    ("gains.kp", [[1, 2], [3, 4], [5, 6]], ("gains.kp: ", "2×2 matrix")),
    ("gains.kd", True, ("gains.kd: ", "expected a number")),
    ("gains.kd", -1, ("gains.kd: ", "≥ 0")),
    ("gains.kp", 1e300, ("gains.kp: ", "≤ 1e+06")),
    ("gains.kp", [[1, 0], [0, -5]], ("gains.kp: ", "semi-definite")),
    ("torque_limit", True, ("torque_limit: ", "a boolean is not a number")),
    ("torque_limit", 1e300, ("torque_limit: ", "≤ 1e+06 [N·m]")),
    ("torque_limit", "10", ("torque_limit: ", "a string is not a number")),
    ("duration", True, ("duration: ", "expected a number")),
    ("duration", 1e300, ("duration: ", "≤ 1e+06 [s]")),
    ("dt", "pi/0", ("dt: ", "no finite value")),
    ("substeps", 2.0, ("substeps: ", "whole number")),
    ("substeps", True, ("substeps: ", "a boolean")),
    ("q0", [0, 0, 0, 1e300], ("q0[3]: ", "≤ 10000 [rad]")),
    ("q0", "pi", ("q0: ", "expected a list")),
    ("qp.r", 0, ("qp.r: ", "> 0")),
    ("qp.warm_start", 1, ("qp.warm_start: ", "true or false")),
    ("qp.max_iter", True, ("qp.max_iter: ", "a boolean")),
    ("qp.eps_abs", 0, ("qp.eps_abs: ", "> 0")),
    ("secondary.k0", -1, ("secondary.k0: ", "≥ 0")),
    ("secondary.k0", 1e300, ("secondary.k0: ", "≤ 1e+06")),
    ("secondary.kv", -1, ("secondary.kv: ", "≥ 0")),
    ("null_space", "off", ("null_space: ", "is not one of none")),
    ("null_space", True, ("null_space: ", "is not one of none")),
    ("null_space_damping", 2.0, ("null_space: ", "not both")),
    ("sigma0", -1, ("sigma0: ", "≥ 0")),
    ("sigma0", True, ("sigma0: ", "expected a number")),
    ("sigma0", 1e300, ("sigma0: ", "≤ 1000 [m/rad]")),
    ("secondary.joints", [1, True], ("secondary.joints[1]: ", "a boolean")),
    ("secondary.lower", [0, 0], ("secondary.lower: ", "exactly 3")),
    ("task.target", [1.0, "x"], ("task.target[1]: ", "'x'")),
    ("task.target", [1.0], ("task.target: ", "expected 2 numbers")),
    ("law", True, ("law: ", "is not one of pd, id")),
    ("name", 3, ("name: ", "non-empty text")),
]


@pytest.mark.parametrize(
    ("key", "value", "fragments"),
    [pytest.param(k, v, f, id=f"{k}={v!r}"[:40]) for k, v, f in SCENARIO_CASES],
)
def test_scenario_schema_table(tmp_path: Path, key: str, value: Any, fragments: tuple[str, ...]):
    path = tmp_path / "case.yaml"
    path.write_text(yaml.safe_dump(change(scenario_data(), key, value)))
    message = refused(lambda: Scenario.from_yaml(path), f"{path}: ", *fragments)
    assert "Traceback" not in message


def test_scenario_constructor_checks_what_the_loader_checks() -> None:
    base = Scenario.from_yaml(PA2_STAB)
    fields = {
        "name": "direct",
        "robot": base.robot,
        "q0": base.q0,
        "law": "pd",
        "kp": 50.0,
        "kd": 50.0,
        "task": SetPoint([1.7, -1.2]),
        "duration": 1.0,
        "dt": 1e-3,
    }
    assert Scenario(**fields).kp.tolist() == [[50.0, 0.0], [0.0, 50.0]]
    for key, value, fragment in [
        ("kp", "lots", "gains.kp: expected a number"),
        ("kp", [[1, 2], [3]], "2×2 matrix"),
        ("kd", True, "gains.kd: "),
        ("dt", True, "dt: "),
        ("duration", math.inf, "duration: "),
        ("substeps", 1.5, "substeps: "),
        ("q0", [0.0, 0.0, "x"], "q0[2]: "),
        ("null_space_damping", -1.0, "null_space_damping: "),
        ("null_space_damping", "lots", "null_space_damping: "),
        ("sigma0", math.nan, "sigma0: "),
        ("torque_limits", ([-1.0, -1.0], [1.0, 1e300]), "torque_limit (u_max)[1]: "),
        ("torque_limits", ([1.0, -1.0], [2.0, 1.0]), "torque_limit (u_min)[0]: "),
    ]:
        refused(lambda k=key, v=value: Scenario(**{**fields, k: v}), "direct: ", fragment)


# --------------------------------------------------------------------- rig schema
def rig_data() -> dict[str, Any]:
    data = yaml.safe_load(RIG.read_text())
    data["robot"] = str(ROBOTS / "pa2_rig.yaml")
    return data


RIG_CASES: list[tuple[str, Any, tuple[str, ...]]] = [
    ("loop_rate", True, ("loop_rate: ", "a boolean")),
    ("loop_rate", "500", ("loop_rate: ", "a string")),
    ("loop_rate", 1e300, ("loop_rate: ", "≤ 100000 [Hz]")),
    ("staleness_timeout", 0.0001, ("staleness_timeout: ", "shorter than one control period")),
    ("controller.kp", ["lots", 1], ("controller.kp[0]: ", "a string is not a number")),
    ("controller.kp", 1e300, ("controller.kp[0]: ", "≤ 1e+06")),
    ("controller.kd", [1, 2, 3], ("controller.kd: ", "expected 2 numbers")),
    ("controller.r", 0, ("controller.r: ", "> 0")),
    ("controller.qp_mode", "magic", ("controller.qp_mode: ", "not one of paper, exact")),
    ("controller.null_space_damping", -1, ("controller.null_space_damping: ", "≥ 0")),
    ("controller.null_space", "off", ("controller.null_space: ", "not one of none")),
    ("controller.sigma0", -1, ("controller.sigma0: ", "≥ 0")),
    ("controller.sigma0", "lots", ("controller.sigma0: ", "a string is not a number")),
    ("joints.joint2.motor.torque_constant", True, ("motor.torque_constant: ", "a boolean")),
    ("joints.joint2.motor.current_limit", 1e300, ("motor.current_limit: ", "≤ 10000 [A]")),
    ("joints.joint2.motor.reduction", -2.0, ("motor.reduction: ", "> 0")),
    ("joints.joint2.motor.pole_pairs", 2.5, ("motor.pole_pairs: ", "whole number")),
    ("joints.joint1.encoder.channel", True, ("encoder.channel: ", "a boolean")),
    ("joints.joint1.encoder.direction", True, ("encoder.direction: ", "not one of 1, -1")),
    ("safety.velocity_limit.joint2", 0, ("safety.velocity_limit[1]: ", "> 0")),
    ("safety.max_torque.joint2", True, ("safety.max_torque[0]: ", "a boolean")),
    ("safety.position_limit.joint2", [2.0, 1.0], ("safety.position_limit[1]: ", "below upper")),
    ("safety.position_limit.joint3", "lots", ("safety.position_limit.joint3: ", "a string")),
    ("emulator.friction.viscous", -1.0, ("emulator.friction.viscous[0]: ", "≥ 0")),
    ("emulator.physics_dt", 0, ("emulator.physics_dt: ", "> 0")),
    ("emulator.q0", [0.0, 0.0], ("emulator.q0: ", "3 joint angles")),
    ("emulator.status_period", 0.5, ("emulator.status_period: ", "not below staleness")),
    ("bus.interface", "serial", ("bus.interface: ", "not one of socketcan")),
    ("bus.bitrate", 1.0e6, ("bus.bitrate: ", "whole number")),
]


@pytest.mark.parametrize(
    ("key", "value", "fragments"),
    [pytest.param(k, v, f, id=f"{k}={v!r}"[:50]) for k, v, f in RIG_CASES],
)
def test_rig_schema_table(tmp_path: Path, key: str, value: Any, fragments: tuple[str, ...]):
    path = tmp_path / "rig.yaml"
    path.write_text(yaml.safe_dump(change(rig_data(), key, value)))
    refused(lambda: load_rig(path), f"{path}: ", *fragments)


@pytest.mark.parametrize(
    ("make", "fragment"),
    [
        (lambda: EncoderSpec(channel=True), "encoder: channel: "),
        (lambda: EncoderSpec(counts_per_turn=1), "encoder: counts_per_turn: must lie in"),
        (lambda: EncoderSpec(zero_offset=-1), "encoder: zero_offset: "),
        (lambda: EncoderSpec(source="usb"), "encoder: source: 'usb' is not one of spi"),
        (lambda: MotorSpec(can_id=254, torque_constant=0.02, current_limit=1.0), "can_id: "),
        (lambda: MotorSpec(can_id=1, torque_constant=True, current_limit=1.0), "a boolean"),
        (lambda: MotorSpec(1, 0.02, 1.0, reduction=-2.0), "motor: reduction: "),
        (lambda: MotorSpec(1, 0.02, 1.0, direction=0), "motor: direction: "),
        (lambda: SafetySpec((-1.0,) * 3, (1.0,) * 2, (1.0,) * 3, (1.0,) * 2), "expected 3"),
        (lambda: SafetySpec((-1.0,) * 3, (1.0,) * 3, (1.0,) * 3, (1.0,) * 3), "expected 2"),
        (lambda: ControllerSpec(kp=(1.0, True)), "controller: kp[1]: "),  # type: ignore[arg-type]
        (lambda: ControllerSpec(qp_mode="fast"), "controller: qp_mode: "),
        (lambda: EmulatorSpec(viscous=(0.0,), coulomb=(0.0, 0.0)), "friction.coulomb: "),
        (lambda: EmulatorSpec(viscous=(), coulomb=(), bus_voltage=0), "bus_voltage: "),
        (lambda: BusSpec(bitrate=True), "bus: bitrate: "),  # type: ignore[arg-type]
    ],
)
def test_rig_spec_constructors_table(make: Any, fragment: str) -> None:
    refused(make, fragment)


def test_rig_config_constructor_cross_checks_like_the_loader() -> None:
    import dataclasses

    config = load_rig(RIG)
    joints = list(config.joints)
    refused(
        lambda: dataclasses.replace(config, joints=tuple(joints[:2])),
        f"{RIG}: joints: URDF joint 'joint3' has no entry",
    )
    refused(lambda: dataclasses.replace(config, loop_rate=True), f"{RIG}: loop_rate: ", "a boolean")
    swapped = dataclasses.replace(config, joints=tuple(reversed(joints)))
    assert [j.name for j in swapped.joints] == ["joint1", "joint2", "joint3"]


# ------------------------------------------------------------------- sweep schema
def load_spec(tmp_path: Path, body: str) -> SweepSpec:
    path = tmp_path / "spec.yaml"
    path.write_text(f"name: s\nbase: {PA2_STAB}\n{body}")
    return SweepSpec.from_yaml(path)


SWEEP_CASES: list[tuple[str, tuple[str, ...]]] = [
    ("seed: true\n", ("seed: ", "a boolean")),
    ("seed: -1\n", ("seed: must be ≥ 0",)),
    ("tolerance: 0\n", ("tolerance: ", "> 0")),
    ("tolerance: lots\n", ("tolerance: ", "'lots'")),
    ("grid: {kp: [lots]}\n", ("grid.kp[0]: ", "'lots'")),
    ("grid: {kp: [[[1, 2], [3]]]}\n", ("grid.kp[0]: ", "2×2 matrix")),
    ("grid: {kp: [1.0e300]}\n", ("grid.kp[0]: ", "≤ 1e+06")),
    ("grid: {kd: [true]}\n", ("grid.kd[0]: ", "expected a number")),
    ("grid: {torque_limit: [true]}\n", ("grid.torque_limit[0]: ", "a boolean")),
    ("grid: {torque_limit: [[1, 2, 3]]}\n", ("grid.torque_limit[0]: ", "exactly 2")),
    ("grid: {r: [0]}\n", ("grid.r[0]: ", "> 0")),
    ("grid: {viscous: [-1]}\n", ("grid.viscous[0]: ", "≥ 0")),
    ("grid: {mode: [fast]}\n", ("grid.mode[0]: ", "not one of paper, exact")),
    ("grid: {q0: [[0, 0, 1e300]]}\n", ("grid.q0[0][2]: ", "≤ 10000 [rad]")),
    ("overrides: {substeps: 2.5}\n", ("overrides.substeps: ", "whole number")),
    ("overrides: {dt: 0}\n", ("overrides.dt: ", "> 0")),
    ("random: {count: true}\n", ("count must be a whole number ≥ 1",)),
    ("grid: {target: {annulus_grid: {spacing: 0}}}\n", ("spacing: ", "> 0")),
]


@pytest.mark.parametrize(("body", "fragments"), SWEEP_CASES)
def test_sweep_schema_table(tmp_path: Path, body: str, fragments: tuple[str, ...]) -> None:
    refused(lambda: load_spec(tmp_path, body), "spec.yaml: ", *fragments)


def test_sweep_payload_is_validated_again_on_the_worker(tmp_path: Path) -> None:
    spec = load_spec(tmp_path, "grid: {kp: [10, 20]}\n")
    assert SweepSpec.from_payload(spec.to_payload()).key == spec.key
    for key, value, fragment in [
        ("tolerance", -1.0, "tolerance: "),
        ("seed", True, "seed: "),
        ("grid", {"kp": ["lots"]}, "grid.kp[0]: "),
        ("overrides", {"duration": 0}, "overrides.duration: "),
        ("n", 2, "N ≥ 3"),
    ]:
        payload = {**spec.to_payload(), key: value}
        refused(lambda p=payload: SweepSpec.from_payload(p), fragment)


@pytest.mark.parametrize(
    "name",
    [
        "coerce",
        "friction",
        "rules",
        "io",
        "robot",
        "scenario",
        "scenario_sections",
        "rig",
        "rig_specs",
        "rig_config",
        "sweep",
        "sweep_axes",
    ],
)
def test_every_name_in_all_exists(name: str) -> None:
    import importlib

    module = importlib.import_module(f"pa_osc.config.{name}")
    assert module.__all__
    for item in module.__all__:
        assert hasattr(module, item), f"pa_osc.config.{name}.__all__ names missing {item!r}"


def test_rig_controller_null_space_keys(tmp_path: Path) -> None:
    from pa_osc.config.rig import load_rig

    data = rig_data()
    data["controller"].update(null_space="none", sigma0=0.002)
    path = tmp_path / "rig.yaml"
    path.write_text(yaml.safe_dump(data))
    spec = load_rig(path).controller
    assert (spec.null_space_damping, spec.sigma0) == (0.0, 0.002)
    data["controller"]["null_space_damping"] = 1.0
    path.write_text(yaml.safe_dump(data))
    refused(lambda: load_rig(path), f"{path}: ", "not both")


# ----------------------------------------------------- one rule across the schemas
def test_n_at_least_three_is_one_rule_for_all_three_paths(tmp_path: Path) -> None:
    path = tmp_path / "r.yaml"
    path.write_text(yaml.safe_dump(robot_data(links=[dict(ROD)] * 2)))
    phrase = "a PA^(N-1) arm needs N ≥ 3 links, got N = 2"
    refused(lambda: RobotConfig.from_yaml(path), str(path), "links: ", phrase)
    refused(lambda: robot_config(links=(LinkParams.uniform_rod(),) * 2), phrase)
    refused(lambda: RobotConfig.uniform(2), "n: ", phrase)


def test_robot_friction_is_one_rule_for_robot_and_rig(tmp_path: Path) -> None:
    robot = tmp_path / "robot.yaml"
    robot.write_text(yaml.safe_dump(robot_data(friction={"coulomb": [0.1, -1, 0.1]})))
    from_robot = refused(lambda: RobotConfig.from_yaml(robot), "friction.coulomb[1]: ")
    rig = tmp_path / "rig.yaml"
    rig.write_text(yaml.safe_dump(change(rig_data(), "emulator.friction.coulomb", [0.1, -1, 0.1])))
    from_rig = refused(lambda: load_rig(rig), "emulator.friction.coulomb[1]: ")
    assert from_robot.split("coulomb[1]: ")[1] == from_rig.split("coulomb[1]: ")[1]
    short = tmp_path / "short.yaml"
    short.write_text(yaml.safe_dump(change(rig_data(), "emulator.friction.viscous", [0.1, 0.1])))
    refused(lambda: load_rig(short), "emulator.friction.viscous: ", "exactly 3")


def test_torque_limit_is_one_rule_for_robot_scenario_sweep_and_rig(tmp_path: Path) -> None:
    problem = "must be a finite number > 0 and ≤ 1e+06 [N·m], got 0"
    refused(lambda: robot_config(torque_limits=0), problem)
    scenario = Scenario.from_yaml(PA2_STAB)
    refused(lambda: scenario.with_overrides(torque_limit=0), "override.torque_limit: ", problem)
    refused(lambda: load_spec(tmp_path, "grid: {torque_limit: [0]}\n"), problem)
    refused(lambda: SafetySpec((-1.0,) * 3, (1.0,) * 3, (1.0,) * 3, (1.0, 0)), problem)
