"""Friction feed-forward: the model's friction added after the QP, clipped to the box.

In simulation (exact velocities) a compensated run against a plant with friction on
every joint is the run against a plant with friction on the passive joint only, up to
the zero-order hold (the difference shrinks with dt). On the twin with its true friction
known, compensation lowers the PD law's final error.
"""

from __future__ import annotations

import copy
import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from pa_osc import ConfigError, Scenario, simulate
from pa_osc.config.rig import ControllerSpec, load_rig
from pa_osc.core.controller import OperationalSpaceController
from pa_osc.core.tasks import SetPoint
from pa_osc.hardware.preflight_model import rig_controller
from pa_osc.simulation import Friction, Plant
from pa_osc.simulation.compensation import COMPENSATION_SMOOTHING, FrictionFeedForward

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = ROOT / "configs"
VISCOUS, COULOMB = 0.05, 0.3


def _scenario(tmp_path: Path, dt: float = 0.002, **changes: Any) -> Scenario:
    robot = yaml.safe_load((CONFIGS / "robots" / "pa2_y_cw.yaml").read_text())
    robot["friction"] = {"viscous": VISCOUS, "coulomb": COULOMB}
    path = tmp_path / "pa2_friction.yaml"
    path.write_text(yaml.safe_dump(robot))
    data = yaml.safe_load((CONFIGS / "scenarios" / "pa2_stabilization.yaml").read_text())
    data.update(robot=str(path), duration=5.0, dt=dt, substeps=1, **changes)
    return Scenario.from_mapping(data, source="test")


def _plant(scenario: Scenario, passive_only: bool = False) -> Plant:
    mask = np.array([1.0, 0.0, 0.0]) if passive_only else np.ones(3)
    return Plant(
        scenario.robot,
        Friction(tuple(VISCOUS * mask), tuple(COULOMB * mask), COMPENSATION_SMOOTHING),
    )


def test_feed_forward_is_the_friction_on_the_active_joints_clipped(tmp_path: Path) -> None:
    scenario = _scenario(tmp_path)
    inner = scenario.make_controller()
    friction = Friction(VISCOUS, COULOMB, COMPENSATION_SMOOTHING)
    box = (np.array([-1.0, -0.5]), np.array([1.0, 0.5]))
    wrapped = FrictionFeedForward(scenario.make_controller(), friction, box)
    q = scenario.q0
    for dq in (np.array([0.3, -0.2, 0.01]), np.array([0.0, 40.0, -40.0])):
        u_law = inner.torques(0.0, q, dq)
        u = wrapped.torques(0.0, q, dq)
        expected = u_law + VISCOUS * dq[1:] + COULOMB * np.tanh(dq[1:] / COMPENSATION_SMOOTHING)
        np.testing.assert_allclose(u, np.clip(expected, *box), atol=1e-12)
        d = wrapped.diagnostics()
        np.testing.assert_allclose(d.u, u)
        np.testing.assert_allclose(d.tau_osc, inner.diagnostics().tau_osc)  # the law's
        clipped = (np.abs(expected) >= box[1]) | inner.diagnostics().saturated
        assert d.saturated.tolist() == clipped.tolist()
        step = wrapped.step(0.0, q, dq)
        np.testing.assert_allclose(step.u, u)
        assert step.qp.saturated.tolist() == d.saturated.tolist()
    assert d.saturated.all()  # the fast case is clipped on both motors
    assert wrapped.robot is inner.robot  # the wrapped controller's attributes


def test_compensated_run_is_the_passive_only_friction_run_up_to_the_hold(tmp_path: Path) -> None:
    gaps = []
    for dt in (0.002, 0.0005):
        on = _scenario(tmp_path, dt, friction_compensation=True, friction_compensation_error=None)
        off = _scenario(tmp_path, dt)
        compensated = simulate(on, plant=_plant(on))
        passive_only = simulate(off, plant=_plant(off, passive_only=True))
        assert not compensated.saturated.any()
        gaps.append(float(np.max(np.abs(compensated.q - passive_only.q))))
    assert 3.0 < gaps[0] / gaps[1] < 5.0  # first order in dt: the torque is held a period


def test_compensation_lowers_the_final_error_in_simulation(tmp_path: Path) -> None:
    # this plant's friction leaves 14 mm, beyond the default gate (in full below 1 cm): the
    # gate is widened to none (always in full)
    on = _scenario(tmp_path, friction_compensation=True, friction_compensation_error=None)
    off = _scenario(tmp_path)
    with_ff = simulate(on, plant=_plant(on)).err[-1]
    without = simulate(off, plant=_plant(off)).err[-1]
    assert with_ff < 0.5 * without


def test_scenario_key_is_a_boolean(tmp_path: Path) -> None:
    with pytest.raises(ConfigError) as info:
        _scenario(tmp_path, friction_compensation=1)
    assert "friction_compensation: expected true or false" in str(info.value)
    assert _scenario(tmp_path).friction_compensation is False


def test_rig_key_wraps_the_controller_only_when_on() -> None:
    config = load_rig(CONFIGS / "rigs" / "pa2_rig.yaml")
    plain = rig_controller(config, SetPoint(np.array([-0.25, -0.19])))
    assert type(plain) is OperationalSpaceController  # the hot path, unchanged
    assert ControllerSpec().friction_compensation is False
    with pytest.raises(ConfigError) as info:
        ControllerSpec(friction_compensation="yes")  # type: ignore[arg-type]
    assert "controller: friction_compensation: expected true or false" in str(info.value)


def _known_friction_rig(tmp_path: Path, compensate: bool) -> Path:
    """The twin rig whose model knows the true friction (not the true links)."""
    robot = yaml.safe_load((CONFIGS / "robots" / "pa2_rig.yaml").read_text())
    true = yaml.safe_load((CONFIGS / "robots" / "pa2_rig_true.yaml").read_text())
    robot["friction"] = true["friction"]
    (tmp_path / "robot.yaml").write_text(yaml.safe_dump(robot))
    rig = copy.deepcopy(yaml.safe_load((CONFIGS / "rigs" / "pa2_rig_twin.yaml").read_text()))
    rig["robot"] = str(tmp_path / "robot.yaml")
    rig["emulator"]["plant"] = str(CONFIGS / "robots" / "pa2_rig_true.yaml")
    rig["controller"]["friction_compensation"] = compensate
    path = tmp_path / f"rig-{compensate}.yaml"
    path.write_text(yaml.safe_dump(rig))
    return path


@pytest.mark.parametrize(
    ("q0", "target"),
    [([1.542, 2.089, 0.906], [-0.3754, 0.1227]), ([0.35, 1.96, 0.553], [0.0542, 0.2562])],
)
def test_compensation_lowers_the_pd_final_error_on_the_twin(
    tmp_path: Path, q0: list[float], target: list[float]
) -> None:
    """Trials 1 and 11 of the convergence table (tests/hardware/test_hardware_convergence.py)."""
    pytest.importorskip("can")
    from pa_osc.hardware.session import open_session

    errors = {}
    for compensate in (False, True):
        config = load_rig(_known_friction_rig(tmp_path, compensate))
        assert config.model_friction() == config.emulator.friction  # the truth, known
        with open_session(config, emulate=True, stepped=True, q0=q0) as session:
            result = session.runner.run(target, 5.0)
            errors[compensate] = float(np.linalg.norm(session.twin.ee_position() - target))
        assert result.fault is None
    assert errors[True] < 0.6 * errors[False], errors
    assert errors[True] < 3e-3  # the paper's rig: ~3 mm


def test_the_feed_forward_fades_out_beyond_the_error_threshold(tmp_path: Path) -> None:
    scenario = _scenario(tmp_path)
    friction = Friction(VISCOUS, COULOMB, COMPENSATION_SMOOTHING)
    box = (np.array([-10.0, -10.0]), np.array([10.0, 10.0]))
    gated = FrictionFeedForward(scenario.make_controller(), friction, box, error_threshold=0.02)
    assert [gated.weight(e) for e in (0.0, 0.02, 0.03, 0.04, 1.0)] == [1.0, 1.0, 0.5, 0.0, 0.0]
    assert FrictionFeedForward(scenario.make_controller(), friction, box).weight(5.0) == 1.0
    inner = scenario.make_controller()
    q, dq = scenario.q0, np.array([0.1, 0.4, -0.3])
    u_law = inner.torques(0.0, q, dq)
    err = inner.diagnostics().err
    full = VISCOUS * dq[1:] + COULOMB * np.tanh(dq[1:] / COMPENSATION_SMOOTHING)
    np.testing.assert_allclose(gated.torques(0.0, q, dq), u_law + gated.weight(err) * full)
    np.testing.assert_allclose(gated.step(0.0, q, dq).u, u_law + gated.weight(err) * full)
    for bad in (0.0, -1.0, float("inf")):
        with pytest.raises(ValueError, match="error_threshold must be positive"):
            FrictionFeedForward(inner, friction, box, error_threshold=bad)


def test_rig_key_friction_compensation_error() -> None:
    assert ControllerSpec().friction_compensation_error == 0.01
    assert ControllerSpec(friction_compensation_error=None).friction_compensation_error is None
    with pytest.raises(ConfigError) as info:
        ControllerSpec(friction_compensation_error=0.0)
    assert "controller: friction_compensation_error" in str(info.value)
    config = load_rig(CONFIGS / "rigs" / "pa2_rig.yaml")
    on = dataclasses.replace(config.controller, friction_compensation=True)
    with pytest.raises(ConfigError) as info:  # pa2_rig.yaml's robot config has no friction:
        dataclasses.replace(config, controller=on)
    assert "controller.friction_compensation" in str(info.value)


def test_rig_compensation_feeds_the_robot_configs_friction_only(tmp_path: Path) -> None:
    """The emulator's friction (the twin's) is never fed forward: on hardware it
    describes no real arm. Without the robot config's ``friction:`` the rig is refused."""
    rig = yaml.safe_load((CONFIGS / "rigs" / "pa2_rig.yaml").read_text())
    rig["robot"] = str(CONFIGS / "robots" / "pa2_rig.yaml")
    rig["controller"]["friction_compensation"] = True
    (tmp_path / "rig.yaml").write_text(yaml.safe_dump(rig))
    with pytest.raises(ConfigError) as info:
        load_rig(tmp_path / "rig.yaml")
    message = str(info.value)
    assert "controller.friction_compensation" in message and "no friction: key" in message
    assert "pa-osc rig identify" in message  # the fix
    # with the robot config's friction: that one, not emulator.friction, is fed forward
    path = _known_friction_rig(tmp_path, True)
    data = yaml.safe_load(path.read_text())
    data["emulator"]["friction"] = {"viscous": 0.5, "coulomb": 0.5, "smoothing": 0.02}
    path.write_text(yaml.safe_dump(data))
    config = load_rig(path)
    true = yaml.safe_load((CONFIGS / "robots" / "pa2_rig_true.yaml").read_text())["friction"]
    wrapped = rig_controller(config, SetPoint(np.array([-0.25, -0.19])))
    assert isinstance(wrapped, FrictionFeedForward)
    assert wrapped.error_threshold == 0.01
    np.testing.assert_allclose(wrapped.friction.viscous, true["viscous"])
    np.testing.assert_allclose(wrapped.friction.coulomb, true["coulomb"])
    assert config.compensation_friction() != config.emulator.friction


def test_scenario_compensation_without_friction_is_refused(tmp_path: Path) -> None:
    data = yaml.safe_load((CONFIGS / "scenarios" / "pa2_stabilization.yaml").read_text())
    data.update(robot=str(CONFIGS / "robots" / "pa2_y_cw.yaml"), friction_compensation=True)
    with pytest.raises(ConfigError) as info:
        Scenario.from_mapping(data, source="test")
    message = str(info.value)
    assert "friction_compensation" in message and "no friction: key" in message
    assert "add friction:" in message
    data["friction_compensation"] = False  # off: no friction needed
    assert Scenario.from_mapping(data, source="test").friction_compensation is False


# the friction `pa-osc rig identify` found from a 20 s `rig excite` of the twin (14-bit
# encoders; docs/identification.md), within 6 % of the plant's
IDENTIFIED_FRICTION = {
    "viscous": [0.0014081857, 0.0012043722, 0.00080102831],
    "coulomb": [0.0060499873, 0.0039916971, 0.0029970197],
}


@pytest.mark.parametrize("friction", ["true", "identified"])
def test_trial_4_converges_with_compensation_near_the_target(tmp_path: Path, friction: str) -> None:
    """Trial 4 of the convergence table: compensating the active joints' friction during
    the approach drives the PD law into a constrained singularity (tens of mm off);
    compensated only near the target (the default e_c = 1 cm) it converges."""
    pytest.importorskip("can")
    from pa_osc.hardware.session import open_session

    q0, target = [-2.071, -0.472, -1.855], [-0.2548, -0.188]
    errors = {}
    for threshold in (None, 0.01):
        path = _known_friction_rig(tmp_path, True)
        rig = yaml.safe_load(path.read_text())
        rig["controller"]["friction_compensation_error"] = threshold
        if friction == "identified":
            robot = yaml.safe_load(Path(rig["robot"]).read_text())
            robot["friction"] = IDENTIFIED_FRICTION
            Path(rig["robot"]).write_text(yaml.safe_dump(robot))
        path.write_text(yaml.safe_dump(rig))
        config = load_rig(path)
        with open_session(config, emulate=True, stepped=True, q0=q0) as session:
            result = session.runner.run(target, 5.0)
            errors[threshold] = float(np.linalg.norm(session.twin.ee_position() - target))
        assert result.fault is None
    assert errors[None] > 10e-3, errors  # the regression, ungated
    assert errors[0.01] < 3e-3, errors  # the paper's rig: ~3 mm


def test_scenario_gate_defaults_to_the_rig_default_and_is_checked(tmp_path: Path) -> None:
    from pa_osc.config.rules import COMPENSATION_ERROR

    assert _scenario(tmp_path).friction_compensation_error == COMPENSATION_ERROR
    assert ControllerSpec().friction_compensation_error == COMPENSATION_ERROR
    always = _scenario(tmp_path, friction_compensation=True, friction_compensation_error=None)
    assert always.friction_compensation_error is None
    with pytest.raises(ConfigError) as info:
        _scenario(tmp_path, friction_compensation_error=-0.01)
    assert "friction_compensation_error" in str(info.value) and "e_c > 0" in str(info.value)
