"""The robot-config schema: each rule refused through the loader and the constructor alike."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pytest
import yaml

from pa_osc import ConfigError, RobotConfig
from pa_osc.config import io
from pa_osc.config.coerce import FieldError
from pa_osc.config.robot_params import LinkParams
from tests.support.config_rules import ROBOTS, ROD, refused


# ------------------------------------------------------------------- robot schema
def robot_data(**changes: Any) -> dict[str, Any]:
    data: dict[str, Any] = {
        "name": "r",
        "convention": "standard",
        "torque_limit": 10.0,
        "links": [dict(ROD) for _ in range(3)],
    }
    data.update(changes)
    return data


def robot_config(**changes: Any) -> RobotConfig:
    fields: dict[str, Any] = {
        "name": "r",
        "convention": "standard",
        "links": (LinkParams.uniform_rod(),) * 3,
        "torque_limits": (1.0, 1.0),
    }
    fields.update(changes)
    return RobotConfig(**fields)


def with_link(key: str, value: Any) -> dict[str, Any]:
    return robot_data(links=[dict(ROD), {**ROD, key: value}, dict(ROD)])


# (case, YAML mapping, fragments the message must contain)
ROBOT_CASES: list[tuple[str, dict[str, Any], tuple[str, ...]]] = [
    ("mass true", with_link("mass", True), ("links[1].mass: ", "a boolean is not a number")),
    ("mass string", with_link("mass", "1.0"), ("links[1].mass: ", "a string is not a number")),
    ("mass 1e300", with_link("mass", 1e300), ("links[1].mass: ", "≤ 1e+06 [kg]", "got 1e+300")),
    ("length 1e300", with_link("length", 1e300), ("links[1].length: ", "≤ 1000 [m]")),
    ("inertia 1e300", with_link("inertia", 1e300), ("links[1].inertia: ", "≤ 1e+12 [kg·m²]")),
    ("inertia nan", with_link("inertia", math.nan), ("links[1].inertia: ", "finite")),
    ("com 1e300", with_link("com", 1e300), ("links[1].com: ", "≤ 1000 [m]", "link frame")),
    ("com nan", with_link("com", math.nan), ("links[1].com: ", "finite")),
    ("com three", with_link("com", [0.1, 0.2, 0.3]), ("links[1].com: ", "expected 2 numbers")),
    ("com y inf", with_link("com", [0.1, math.inf]), ("links[1].com[1]: ", "finite")),
    ("com string", with_link("com", "0.5"), ("links[1].com: ", "a string is not a number")),
    ("torque true", robot_data(torque_limit=True), ("torque_limit: ", "a boolean is not")),
    ("torque 1e300", robot_data(torque_limit=1e300), ("torque_limit: ", "≤ 1e+06 [N·m]")),
    (
        "torque one bad",
        robot_data(torque_limit=[1.0, 0.0]),
        ("torque_limit[1] (joint 3): ", "> 0", "bounds |u|"),
    ),
    ("reduction < 0", robot_data(reduction=[-2, 1]), ("reduction[0] (joint 2): ", "> 0")),
    ("reduction true", robot_data(reduction=True), ("reduction: ", "a boolean")),
    ("width 0", robot_data(width=0), ("width: ", "> 0")),
    ("limit string", robot_data(velocity_limit="fast"), ("velocity_limit: ", "a string")),
    ("name number", robot_data(name=5), ("name: ", "expected a non-empty text")),
    ("convention", robot_data(convention="x_up"), ("convention: 'x_up' is not one of",)),
    ("links not a list", robot_data(links={"a": 1}), ("links: expected a list",)),
    ("friction < 0", robot_data(friction={"viscous": -1}), ("friction.viscous[0]: ", "≥ 0")),
    (
        "friction one bad",
        robot_data(friction={"coulomb": [0.1, -0.1, 0.1]}),
        ("friction.coulomb[1]: ", "≥ 0", "friction coefficient"),
    ),
    (
        "friction count",
        robot_data(friction={"coulomb": [0.1, 0.1]}),
        ("friction.coulomb: ", "exactly 3 (one per joint, base to tip", "got 2"),
    ),
    ("friction string", robot_data(friction={"viscous": "0.1"}), ("viscous[0]: ", "a string")),
    ("friction bool", robot_data(friction={"coulomb": True}), ("coulomb[0]: ", "a boolean")),
    ("friction 1e300", robot_data(friction={"viscous": 1e300}), ("viscous[0]: ", "≤ 1e+06")),
    ("friction nan", robot_data(friction={"viscous": math.nan}), ("viscous[0]: ", "finite")),
    (
        "friction unknown key",
        robot_data(friction={"stiction": 0.1}),
        ("friction: unknown key 'stiction'", "viscous, coulomb"),
    ),
    ("friction number", robot_data(friction=0.1), ("friction: expected a mapping",)),
]


@pytest.mark.parametrize(
    ("data", "fragments"), [pytest.param(d, f, id=case) for case, d, f in ROBOT_CASES]
)
def test_robot_schema_table(tmp_path: Path, data: dict[str, Any], fragments: tuple[str, ...]):
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump(data))
    refused(lambda: RobotConfig.from_yaml(path), f"{path}: ", *fragments)


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("mass", True),
        ("mass", "1.0"),
        ("mass", 1e300),
        ("mass", 0.0),
        ("length", 1e300),
        ("com", 5e3),
        ("com", [0.1, -2e3]),
        ("inertia", -1.0),
    ],
)
def test_link_constructor_and_yaml_give_the_same_problem(key: str, value: Any) -> None:
    with pytest.raises(FieldError) as direct:
        LinkParams(**{**ROD, key: value})
    with pytest.raises(FieldError) as loaded:
        RobotConfig.from_mapping(with_link(key, value), source="r.yaml")
    assert direct.value.problem == loaded.value.problem
    where = f"{key}[1]" if isinstance(value, list) else key  # the entry of a pair
    assert direct.value.path == where and loaded.value.path == f"links[1].{where}"
    assert str(loaded.value).startswith(f"r.yaml: links[1].{where}: ")


def test_robot_friction_constructor_and_yaml_give_the_same_rule() -> None:
    from pa_osc.config.friction import JointFriction

    with pytest.raises(FieldError) as direct:
        robot_config(friction=JointFriction((0.0, -1.0, 0.0), (0.0,) * 3))
    with pytest.raises(FieldError) as loaded:
        RobotConfig.from_mapping(
            robot_data(friction={"viscous": [0.0, -1.0, 0.0]}), source="r.yaml"
        )
    assert direct.value.problem == loaded.value.problem
    assert loaded.value.path == "friction.viscous[1]"
    refused(
        lambda: robot_config(friction=JointFriction.zero(4)),
        "friction: ",
        "with 3 joints (one per link)",
    )
    refused(lambda: robot_config(friction={"viscous": 0.1}), "friction: ", "JointFriction")
    assert robot_config().friction == JointFriction.zero(3)
    one = RobotConfig.from_mapping(robot_data(friction={"coulomb": 0.02}))
    assert one.friction == JointFriction((0.0,) * 3, (0.02,) * 3)


@pytest.mark.parametrize(
    "changes",
    [
        {},
        {"friction": {"viscous": [0.001, 0.002, 0.003], "coulomb": 0.005}},
        {"reduction": [2.0, 3.0], "description": "measured", "torque_limit": [0.3, 0.1]},
        {"convention": "y_ccw", "width": 0.02, "friction": {"viscous": 0.01}},
    ],
)
def test_robot_config_round_trip(tmp_path: Path, changes: dict[str, Any]) -> None:
    config = RobotConfig.from_mapping(robot_data(**changes), source="r.yaml")
    assert RobotConfig.from_mapping(config.to_mapping()) == config
    path = config.to_yaml(tmp_path / "out" / "robot.yaml", header="identified\nfrom logs")
    text = path.read_text()
    assert text.startswith("# identified\n# from logs\n")
    again = RobotConfig.from_yaml(path)
    assert again == config
    assert again.friction == config.friction
    assert ("friction" in text) == ("friction" in changes)


def test_shipped_robot_configs_round_trip() -> None:
    for path in sorted(ROBOTS.glob("*.yaml")):
        if "base" in io.load_yaml_mapping(path):
            continue  # a floating-base config (pa_osc.Robot.from_config), refused below
        config = RobotConfig.from_yaml(path)
        assert RobotConfig.from_mapping(config.to_mapping()) == config, path


def test_a_floating_base_config_is_refused_as_a_pa_config_with_its_loader_named() -> None:
    with pytest.raises(ConfigError, match=r"floating-base robot config.*Robot.from_config"):
        RobotConfig.from_yaml(ROBOTS / "space_ur5.yaml")


def test_robot_constructor_and_yaml_give_the_same_reduction_rule() -> None:
    # the bug: RobotConfig(...) accepted reductions=(-2, 1) that the loader refused
    with pytest.raises(FieldError) as direct:
        robot_config(reductions=(-2, 1))
    with pytest.raises(FieldError) as loaded:
        RobotConfig.from_mapping(robot_data(reduction=[-2, 1]), source="r.yaml")
    assert direct.value.problem == loaded.value.problem
    assert direct.value.path == loaded.value.path == "reduction[0] (joint 2)"
    assert robot_config(reductions=3.0).reductions == (3.0, 3.0)
    assert robot_config().reductions == (1.0, 1.0)


@pytest.mark.parametrize(
    ("changes", "fragment"),
    [
        ({"torque_limits": (True, 1.0)}, "torque_limit[0] (joint 2): "),
        ({"torque_limits": ("1.0", 1.0)}, "a string is not a number"),
        ({"torque_limits": 1e300}, "≤ 1e+06 [N·m]"),
        ({"position_limit": -1.0}, "position_limit: "),
        ({"links": (ROD, ROD, ROD)}, "expected LinkParams"),
    ],
)
def test_robot_constructor_table(changes: dict[str, Any], fragment: str) -> None:
    refused(lambda: robot_config(**changes), "robot config: ", fragment)
