"""What a finished rollout says about itself: divergence, the reported error, the failure."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
import pytest

from pa_osc.config.scenario import Scenario
from pa_osc.simulation.diagnosis import (
    DIVERGE_ERROR,
    DIVERGE_SATURATION,
    P1_DRIFT,
    divergence,
    failure,
    momentum_drift,
    reported_error,
)
from pa_osc.simulation.integration import IntegrationWarning
from pa_osc.simulation.rollout import Rollout
from pa_osc.simulation.rollout_buffer import RolloutBuffer
from pa_osc.simulation.simulate import simulate


def synthetic(err: np.ndarray, saturated: np.ndarray, dt: float = 0.1) -> Rollout:
    """A rollout of len(err) rows with the given ‖e‖ [m] and saturation flags (N = 3)."""
    buffer = RolloutBuffer(len(err), 3)
    for k, (e, s) in enumerate(zip(err, saturated, strict=True)):
        buffer.append(
            t=k * dt,
            q=np.zeros(3),
            dq=np.zeros(3),
            u=np.zeros(2),
            tau_osc=np.zeros(3),
            x=np.array([e, 0.0]),
            x_des=np.zeros(2),
            err=e,
            p1=0.0,
            sigma_min=0.5,
            qp_iters=1,
            qp_status=0,
            saturated=np.array([s, False]),
            step_time=1e-5,
        )
    return buffer.freeze(meta={"scenario": "synthetic"})


GROWING = np.linspace(0.1, 0.5, 50)


def test_error_growing_while_saturated_is_a_divergence() -> None:
    saturated = np.arange(50) % 4 != 0  # 37 of 50 rows
    message = divergence(synthetic(GROWING, saturated))
    assert "the run diverged" in message
    assert "grew from 0.1 m at t = 0 s to 0.5 m at t = 4.9 s" in message
    assert "74% of the steps" in message
    assert "raise torque_limit" in message


@pytest.mark.parametrize(
    ("err", "saturated_fraction"),
    [
        (GROWING, DIVERGE_SATURATION - 0.1),  # growing, but the motors mostly have room
        (GROWING[::-1], 1.0),  # saturated, but the error shrinks
        (np.linspace(0.1, 0.19, 50), 1.0),  # grows, but by less than the factor
        (np.linspace(0.0, 0.5 * DIVERGE_ERROR, 50), 1.0),  # from 0, but stays tiny
    ],
)
def test_no_divergence_without_both_growth_and_saturation(
    err: np.ndarray, saturated_fraction: float
) -> None:
    saturated = np.arange(50) < round(saturated_fraction * 50)
    assert divergence(synthetic(err, saturated)) == ""


def test_divergence_ignores_the_non_finite_tail() -> None:
    rollout = synthetic(GROWING, np.ones(50, dtype=bool))
    q = np.array(rollout.q)
    q[30:] = np.nan
    cut = dataclasses.replace(rollout, q=q)
    message = divergence(cut)
    assert "to 0.337 m at t = 2.9 s" in message  # the last finite row, not t = 4.9 s


def test_reported_error_is_at_10_s_or_at_the_end_of_a_shorter_run() -> None:
    err = np.linspace(1.0, 0.0, 201)  # 20 s at 0.1 s
    long = reported_error(synthetic(err, np.zeros(201, dtype=bool)), 10.0)
    assert long == (10.0, pytest.approx(0.5), False)
    short = reported_error(synthetic(err[:31], np.zeros(31, dtype=bool)), 10.0)
    assert short.at_end and short.time == pytest.approx(3.0)
    assert short.error == pytest.approx(err[30])


def test_failure_reads_the_meta_error_then_the_first_non_finite_state() -> None:
    rollout = synthetic(GROWING, np.zeros(50, dtype=bool))
    assert failure(rollout) == ""
    error = {"type": "QPError", "message": "the torque QP did not solve", "t": 0.25}
    failed = dataclasses.replace(rollout, meta={"error": error})
    assert failure(failed) == "the run failed at t = 0.25 s: QPError: the torque QP did not solve"
    dq = np.array(rollout.dq)
    dq[7:] = np.inf
    message = failure(dataclasses.replace(rollout, dq=dq))
    assert "non-finite at t = 0.7 s (row 7 of 50)" in message
    assert "shorten dt" in message


def test_a_p1_drift_above_the_bound_warns_with_the_period() -> None:
    rollout = synthetic(GROWING, np.zeros(50, dtype=bool))
    p1 = 0.5 + np.linspace(0.0, 3.0 * P1_DRIFT, 50)  # p1 starts at 0.5: only the change counts
    drifting = dataclasses.replace(rollout, p1=p1, meta={"dt": 0.1, "substeps": 1})
    message = momentum_drift(drifting)
    assert f"drifted by {3.0 * P1_DRIFT:.3g} kg·m²/s by t = 4.9 s" in message
    assert "(dt = 0.1 s, 1 RK4 step per period); shorten dt or raise substeps" in message
    steady = dataclasses.replace(rollout, p1=0.5 + np.linspace(0.0, 0.5 * P1_DRIFT, 50))
    assert momentum_drift(steady) == ""


def test_the_shipped_case_at_1_ms_does_not_drift(
    reference_scenario: Callable[[str], Scenario],
) -> None:
    rollout = simulate(reference_scenario("pa2_stabilization").with_overrides(duration=1.0))
    assert momentum_drift(rollout) == ""
    coarse = reference_scenario("pa2_stabilization").with_overrides(
        duration=1.0, dt=0.05, substeps=1
    )
    with pytest.warns(IntegrationWarning, match="drifted"):
        coarse_run = simulate(coarse)
    assert "shorten dt" in momentum_drift(coarse_run)
