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
