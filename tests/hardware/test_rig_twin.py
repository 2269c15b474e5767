"""The twin's true plant can differ from the controller's model (``emulator.plant``).

The twin rig (``configs/rigs/pa2_rig_twin.yaml``) drives the estimate
``configs/robots/pa2_rig.yaml`` while its twin simulates ``pa2_rig_true.yaml``; friction
comes key by key from ``emulator.friction``, else the plant's ``friction:``; the twin's
logs carry the truth in their metadata.
"""

from __future__ import annotations

import copy
import uuid
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from pa_osc import ConfigError, JointFriction, RobotConfig, Rollout
from pa_osc.config.rig import load_rig
from pa_osc.simulation import Friction, Plant

can = pytest.importorskip("can")

ROOT = Path(__file__).resolve().parents[2]
TWIN = ROOT / "configs" / "rigs" / "pa2_rig_twin.yaml"
RIG = ROOT / "configs" / "rigs" / "pa2_rig.yaml"
TRUE = ROOT / "configs" / "robots" / "pa2_rig_true.yaml"
ESTIMATE = ROOT / "configs" / "robots" / "pa2_rig.yaml"


def _rig(tmp_path: Path, **emulator: Any) -> Path:
    """The twin rig with absolute robot/plant paths and ``emulator`` keys changed."""
    data = yaml.safe_load(TWIN.read_text())
    data["robot"] = str(ESTIMATE)
    data["emulator"] = {**copy.deepcopy(data["emulator"]), "plant": str(TRUE), **emulator}
    path = tmp_path / "rig.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_the_shipped_true_plant_is_off_by_up_to_twenty_percent_with_friction() -> None:
    estimate, true = RobotConfig.from_yaml(ESTIMATE), RobotConfig.from_yaml(TRUE)
    assert true.n == estimate.n
    for a, b in zip(estimate.links, true.links, strict=True):
        assert a.length == b.length
        for key in ("mass", "com", "inertia"):
            off = abs(getattr(b, key) / getattr(a, key) - 1.0)
            assert 0.05 <= off <= 0.20 + 1e-12, (key, off)
    assert true.friction is not None and not true.friction.is_zero()


def test_twin_rig_binds_the_true_plant_and_its_friction() -> None:
    config = load_rig(TWIN)
    truth = RobotConfig.from_yaml(TRUE)
    assert config.plant is not None and config.twin_robot is config.plant
    assert config.robot.config is not None and config.robot.config.name == "pa2_rig"
    assert config.twin_robot.config is not None
    assert config.twin_robot.config.links == truth.links
    assert config.emulator.friction == truth.friction  # no viscous/coulomb in the rig
    assert config.emulator.friction_smoothing == 0.02
    assert config.model_friction() == JointFriction.zero(3)  # the model does not know


def test_without_a_plant_the_twin_is_the_robot_and_the_model_knows_its_friction() -> None:
    config = load_rig(RIG)
    assert config.plant is None and config.twin_robot is config.robot
    assert config.model_friction() == config.emulator.friction  # the fallback


def test_emulator_friction_wins_key_by_key_over_the_plant(tmp_path: Path) -> None:
    config = load_rig(_rig(tmp_path, friction={"viscous": 0.01, "smoothing": 0.05}))
    truth = RobotConfig.from_yaml(TRUE).friction
    assert truth is not None
    assert config.emulator.viscous == (0.01,) * 3
    assert config.emulator.coulomb == truth.coulomb
    assert config.emulator.friction_smoothing == 0.05


@pytest.mark.parametrize(
    ("plant", "fragments"),
    [
        (5, ("emulator.plant: expected the path of a robot config",)),
        ("", ("emulator.plant: expected the path",)),
        ("missing.yaml", ("emulator.plant = 'missing.yaml'", "cannot read the file")),
        (str(ROOT / "configs" / "robots" / "pa3.yaml"), ("has joints", "the same arm")),
    ],
)
def test_a_bad_plant_is_refused_naming_the_key(
    tmp_path: Path, plant: Any, fragments: tuple[str, ...]
) -> None:
    path = _rig(tmp_path, plant=plant)
    with pytest.raises(ConfigError) as info:
        load_rig(path)
    message = str(info.value)
    assert message.startswith(str(path))
    for fragment in fragments:
        assert fragment in message, message


def test_the_twin_integrates_the_true_plant_not_the_model() -> None:
    """The twin's step equals a Plant of the true robot config, and not the model's."""
    from pa_osc.config.robot import Robot
    from pa_osc.hardware.emulator import RigTwin

    config = load_rig(TWIN)
    channel = f"test-twin-plant-{uuid.uuid4().hex}"
    bus = can.Bus(interface="virtual", channel=channel)
    try:
        q0 = np.array([0.3, -1.2, 0.9])
        twin = RigTwin(config, bus, q0=q0)
        twin.dq = np.array([0.5, -1.0, 2.0])
        twin.advance_to(0.01)
    finally:
        bus.shutdown()
    spec = config.emulator
    friction = Friction(spec.viscous, spec.coulomb, spec.friction_smoothing)
    expected = [np.array([0.3, -1.2, 0.9]), np.array([0.5, -1.0, 2.0])]
    model = [expected[0].copy(), expected[1].copy()]
    true_plant = Plant(Robot.from_config(TRUE), friction)
    model_plant = Plant(config.robot, friction)
    for _ in range(20):  # physics_dt 0.5 ms, no torque (no command yet)
        expected = list(true_plant.step(*expected, np.zeros(2), spec.physics_dt))
        model = list(model_plant.step(*model, np.zeros(2), spec.physics_dt))
    np.testing.assert_allclose(twin.q, expected[0], atol=1e-12)
    assert np.max(np.abs(model[1] - expected[1])) > 1e-3  # the model would move otherwise


def test_twin_logs_record_the_true_parameters(tmp_path: Path) -> None:
    from pa_osc.hardware.session import open_session

    config = load_rig(TWIN)
    log = tmp_path / "run.npz"
    with open_session(config, emulate=True, stepped=True) as session:
        result = session.runner.run([-0.25, -0.2], 0.05, log_path=log)
    assert result.fault is None
    meta = Rollout.load(log).meta
    twin = meta["twin"]
    assert twin["differs_from_model"] is True
    truth = RobotConfig.from_yaml(TRUE)
    assert RobotConfig.from_mapping(twin["robot"]) == truth  # friction included
    # the links as Pinocchio holds them: an independent read of the same numbers
    for link, params in zip(twin["links"], truth.links, strict=True):
        assert link["mass"] == pytest.approx(params.mass, rel=1e-12)
        assert link["com"] == pytest.approx(params.com, rel=1e-12)
        assert link["inertia"] == pytest.approx(params.inertia, rel=1e-12)
        assert link["length"] == pytest.approx(params.length, rel=1e-12)  # the plant's own
    assert twin["friction"]["smoothing"] == config.emulator.friction_smoothing
    assert meta["robot_urdf"] == config.robot.urdf  # the model, as before


def test_a_twin_with_off_axis_coms_records_them_and_the_truth_reads_back(tmp_path: Path) -> None:
    """A true plant whose COMs sit behind the joint and beside the axis: the twin's
    metadata holds both coordinates, read from Pinocchio, and the identification's truth
    (the 10 N dynamic parameters) is the true links' own."""
    from pa_osc.hardware.emulator import RigTwin
    from pa_osc.identification.logs import truth_parameters
    from pa_osc.identification.physical import link_parameters

    data = yaml.safe_load(TRUE.read_text())
    data["links"][0]["com"] = -0.02
    data["links"][1]["com"] = [data["links"][1]["com"], 0.03]
    data["links"][2]["com"] = [1.1 * data["links"][2]["length"], -0.01]
    plant = tmp_path / "plant.yaml"
    plant.write_text(yaml.safe_dump(data))
    truth = RobotConfig.from_yaml(plant)
    config = load_rig(_rig(tmp_path, plant=str(plant)))
    bus = can.Bus(interface="virtual", channel=f"test-twin-com-{uuid.uuid4().hex}")
    try:
        meta = RigTwin(config, bus, q0=np.zeros(3)).truth_meta()
    finally:
        bus.shutdown()
    links = meta["twin"]["links"]
    assert [link["com_y"] for link in links] == pytest.approx([0.0, 0.03, -0.01], abs=1e-15)
    assert [link["com"] for link in links] == pytest.approx([lk.com for lk in truth.links])
    assert RobotConfig.from_mapping(meta["twin"]["robot"]).links == truth.links
    lengths = [lk.length for lk in truth.links]
    theta = truth_parameters(meta, lengths)
    assert theta is not None
    expected = link_parameters(truth.links)
    np.testing.assert_allclose(theta[: expected.size], expected, rtol=0, atol=1e-15)
