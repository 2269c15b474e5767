"""Singularity awareness: a PD run that stalls where J is rank-deficient warns.

See docs/mathematics.md, "Conventions" (the zero of joint 1 decides where PD settles).
"""

from __future__ import annotations

import dataclasses
import re
import warnings
from pathlib import Path

import numpy as np
import pytest

from pa_osc import Robot, RobotConfig, Rollout, Scenario, project, simulate
from pa_osc.simulation import CHANNELS, SingularityWarning, singular_stall
from pa_osc.simulation.simulate import SINGULAR_SIGMA, STALL_ERROR

ROOT = Path(__file__).resolve().parents[2]
PA2_STAB = ROOT / "configs/scenarios/pa2_stabilization.yaml"


def parse_stall(message: str) -> tuple[float, float, np.ndarray]:
    """(final error [m], time [s], q [rad]) named by a stall message."""
    found = re.search(
        r"ended ([0-9.e+-]+) m from the target.*since t = ([0-9.]+) s, at q = \[([^\]]+)\] rad",
        message,
    )
    assert found is not None, message
    q = np.array([float(v) for v in found.group(3).split(",")])
    return float(found.group(1)), float(found.group(2)), q


def test_pd_stabilization_under_the_standard_convention_stalls_and_warns() -> None:
    """PA² stabilization under `standard` stalls at 0.67 m with J singular."""
    config = RobotConfig.from_yaml(ROOT / "configs/robots/pa2_y_cw.yaml")
    standard = dataclasses.replace(config, convention="standard", name="pa2_standard")
    robot = Robot.from_config(standard)
    assert robot.config is not None and robot.config.convention == "standard"
    scenario = Scenario.from_yaml(PA2_STAB).with_overrides(robot=robot)
    with pytest.warns(SingularityWarning) as record:
        rollout = simulate(scenario)
    stalls = [w for w in record if issubclass(w.category, SingularityWarning)]
    assert len(stalls) == 1
    message = str(stalls[0].message)
    assert "constrained singularity" in message and "inverse-dynamics law" in message
    # it stalled: far from the target, at rest, with J rank-deficient
    assert 0.6 < rollout.final_error() < 0.75
    assert np.linalg.norm(rollout.dq[-1]) < 1e-3
    state = project(robot.terms(rollout.q[-1], rollout.dq[-1]))
    singular_values = np.linalg.svd(state.J, compute_uv=False)
    assert singular_values[-1] < SINGULAR_SIGMA < singular_values[0]
    # the message names the error, when σ_min(J) fell below the threshold for good, and q there
    error, t_singular, q_singular = parse_stall(message)
    assert error == pytest.approx(rollout.final_error(), rel=1e-2)
    below = rollout.sigma_min < SINGULAR_SIGMA
    first = int(np.nonzero(~below)[0][-1] + 1)  # start of the final run below the threshold
    assert np.all(below[first:]) and not below[first - 1]
    assert t_singular == pytest.approx(rollout.t[first], abs=1e-3)
    np.testing.assert_allclose(q_singular, rollout.q[first], atol=1e-4)
    assert 1.0 < t_singular < scenario.duration


def test_the_converging_y_cw_case_does_not_warn() -> None:
    scenario = Scenario.from_yaml(PA2_STAB).with_overrides(duration=10.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", SingularityWarning)
        rollout = simulate(scenario)
    assert rollout.final_error() < 1e-4
    assert np.min(rollout.sigma_min) > SINGULAR_SIGMA


def synthetic(err: np.ndarray, sigma: np.ndarray) -> Rollout:
    steps = err.shape[0]
    channels = {name: np.zeros(steps) for name in CHANNELS}
    channels.update(
        t=0.5 * np.arange(steps),
        q=np.tile([0.1, 0.2, 0.3], (steps, 1)) + np.arange(steps)[:, None],
        err=err,
        sigma_min=sigma,
    )
    return Rollout(**channels)


def test_singular_stall_needs_both_a_singular_j_and_a_large_error() -> None:
    far, near = 10 * STALL_ERROR, 0.1 * STALL_ERROR
    low, high = 0.1 * SINGULAR_SIGMA, 10 * SINGULAR_SIGMA
    sigma = np.array([high, low, high, low, low])
    assert singular_stall(synthetic(np.full(5, near), sigma)) == ""
    assert singular_stall(synthetic(np.full(5, far), np.full(5, high))) == ""
    message = singular_stall(synthetic(np.full(5, far), sigma))
    error, t_singular, q_singular = parse_stall(message)
    assert error == pytest.approx(far, rel=1e-2)
    assert t_singular == 1.5  # row 3: the start of the final run below the threshold
    np.testing.assert_allclose(q_singular, [3.1, 3.2, 3.3])
    # singular from the first row on
    error, t_singular, _ = parse_stall(singular_stall(synthetic(np.full(3, far), np.full(3, low))))
    assert t_singular == 0.0
    assert singular_stall(synthetic(np.zeros(0), np.zeros(0))) == ""


STALL_ROBOT = """\
name: pa2_standard
convention: standard
torque_limit: 10.0
links:
  - {mass: 1.0, length: 1.0, com: 0.5, inertia: 0.08333333333333333}
  - {mass: 1.0, length: 1.0, com: 0.5, inertia: 0.08333333333333333}
  - {mass: 1.0, length: 1.0, com: 0.5, inertia: 0.08333333333333333}
"""
STALL_SCENARIO = """\
name: pa2_rocking_stall
robot: robot.yaml
q0: [0.2, 0.4, 0.4]
law: pd
gains: {kp: 50, kd: 50}
task: {type: setpoint, target: [2.1457045, 1.7047828]}
qp: {mode: exact}
duration: 15.0
dt: 0.002
"""


def test_cli_warns_on_a_pd_stall_that_rocks_through_the_singularity(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Uniform PA², standard convention: the tip stops 5.9 cm short from t ≈ 3 s while the
    arm rocks through a constrained singularity (σ_min(J) dips to 1e-7 and back to 1e-2),
    so σ_min(J) at the end is above the threshold; the stall must still be named."""
    from pa_osc.cli import main

    (tmp_path / "robot.yaml").write_text(STALL_ROBOT)
    (tmp_path / "stall.yaml").write_text(STALL_SCENARIO)
    out = tmp_path / "run.npz"
    code = main(["simulate", str(tmp_path / "stall.yaml"), "--no-progress", "--out", str(out)])
    text = capsys.readouterr().out
    assert code == 0
    rollout = Rollout.load(out)
    assert 0.05 < rollout.final_error() < 0.07
    assert rollout.sigma_min[-1] > SINGULAR_SIGMA > float(np.min(rollout.sigma_min))
    warned = [line for line in text.splitlines() if line.startswith("  warning:")]
    assert len(warned) == 1, text
    found = re.search(
        r"ended ([0-9.e+-]+) m from the target, stalled there since t = ([0-9.]+) s .*"
        r"fell to ([0-9.e+-]+) at t = ([0-9.]+) s, at q = \[([^\]]+)\] rad",
        warned[0],
    )
    assert found is not None, warned[0]
    assert "PD law" in warned[0] and "inverse-dynamics law" in warned[0]
    assert float(found.group(1)) == pytest.approx(rollout.final_error(), rel=1e-2)
    settled, least = float(found.group(2)), float(found.group(4))
    # the error stays within 5 % of its final value from the named time on, not before
    k = round(settled / 0.002)
    assert np.all(np.abs(rollout.err[k:] - rollout.err[-1]) <= 0.05 * rollout.err[-1])
    assert abs(rollout.err[k - 1] - rollout.err[-1]) > 0.05 * rollout.err[-1]
    assert 1.0 < settled < 4.0 < least
    # the named minimum is σ_min(J)'s over the settled tail, at the configuration named
    i = round(least / 0.002)
    assert rollout.sigma_min[i] == pytest.approx(float(np.min(rollout.sigma_min[k:])))
    assert float(found.group(3)) == pytest.approx(rollout.sigma_min[i], rel=1e-2)
    q = np.array([float(v) for v in found.group(5).split(",")])
    np.testing.assert_allclose(q, rollout.q[i], atol=1e-4)


def test_singular_stall_names_a_settled_run_that_passes_the_singularity() -> None:
    far = 10 * STALL_ERROR
    low, high = 0.1 * SINGULAR_SIGMA, 10 * SINGULAR_SIGMA
    err = np.array([5 * far, 2 * far, far, 1.01 * far, far, far])
    sigma = np.array([high, low, high, 0.5 * low, high, high])
    message = singular_stall(synthetic(err, sigma))
    assert "stalled there since t = 1.000 s" in message  # row 2: ‖e‖ within 5 % from there
    assert f"fell to {0.5 * low:.2e} at t = 1.500 s" in message  # row 3, not row 1
    assert "below 0.001 in 25.0% of the steps" in message
    # a run still converging, or settled with J regular, is no stall
    assert singular_stall(synthetic(np.array([4, 3, 2, 1.0]) * far, sigma[1:5])) == ""
    sigma[3] = high
    assert singular_stall(synthetic(err, sigma)) == ""


def test_the_stall_advice_follows_the_law() -> None:
    far, low = 10 * STALL_ERROR, 0.1 * SINGULAR_SIGMA
    rollout = synthetic(np.full(3, far), np.full(3, low))
    inverse_dynamics = dataclasses.replace(rollout, meta={"law": "id"})
    assert "PD law" in singular_stall(rollout)
    message = singular_stall(inverse_dynamics)
    assert "inverse-dynamics law" in message and "PD law" not in message
