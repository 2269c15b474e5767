"""simulate: nothing computed is lost when the controller raises or the plant diverges.

The agreed record: ``rollout.meta["error"] = {"type", "message", "t"}`` (absent when the
run completed), a :class:`SimulationFailedWarning` naming t and the cause, and every row
computed before the failure.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from pa_osc import Scenario
from pa_osc.core.controller import OperationalSpaceController
from pa_osc.errors import QPError
from pa_osc.simulation import (
    NonFiniteStateError,
    Plant,
    SimulationFailedWarning,
    simulate,
)

FAIL_STEP = 7


class FailingController:
    """The scenario's controller, raising ``error`` on control step ``at``."""

    def __init__(self, inner: OperationalSpaceController, at: int, error: Exception) -> None:
        self._inner, self._at, self._error, self._calls = inner, at, error, 0

    def reset(self) -> None:
        self._inner.reset()
        self._calls = 0

    def torques(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        if self._calls == self._at:
            raise self._error
        self._calls += 1
        return self._inner.torques(t, q, dq)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)


class FailingScenario(Scenario):
    """A scenario whose controller raises on step :data:`FAIL_STEP`."""

    def make_controller(self, robot: Any = None) -> Any:
        error = QPError("the torque QP did not solve: PROXQP_MAX_ITER_REACHED (injected)")
        return FailingController(super().make_controller(robot), FAIL_STEP, error)


class DivergingPlant(Plant):
    """The true plant, whose state turns NaN over the period starting at step ``at``.

    Periods are counted by their start state (a redo with more substeps starts from the
    same one).
    """

    def __init__(self, robot: Any, at: int) -> None:
        super().__init__(robot)
        self.at, self.periods = at, 0
        self._start: np.ndarray | None = None

    def integrate(self, q, dq, u, dt, substeps=1):  # type: ignore[no-untyped-def]
        if self._start is not None and not np.array_equal(q, self._start):
            self.periods += 1
        self._start = np.array(q)
        q1, dq1, impulse, dissipated = super().integrate(q, dq, u, dt, substeps)
        if self.periods >= self.at:
            dq1 = np.full_like(dq1, np.nan)
        return q1, dq1, impulse, dissipated


@pytest.fixture(scope="module")
def short(reference_scenario: Callable[[str], Scenario]) -> Scenario:
    return reference_scenario("pa2_stabilization").with_overrides(duration=0.03)


def test_a_completed_run_has_no_error_record(short: Scenario) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error", SimulationFailedWarning)
        rollout = simulate(short)
    assert "error" not in rollout.meta
    assert len(rollout) == short.steps + 1


def test_a_controller_that_raises_keeps_the_rows_before_it(short: Scenario) -> None:
    failing = FailingScenario(**{f: getattr(short, f) for f in short.__dataclass_fields__})
    with pytest.warns(SimulationFailedWarning) as caught:
        rollout = simulate(failing)
    assert len(rollout) == FAIL_STEP
    t_fail = FAIL_STEP * short.dt
    assert rollout.meta["error"] == {
        "type": "QPError",
        "message": "the torque QP did not solve: PROXQP_MAX_ITER_REACHED (injected)",
        "t": pytest.approx(t_fail),
    }
    text = str(caught[0].message)
    assert f"t = {t_fail:.6g} s" in text and "QPError" in text and "MAX_ITER" in text
    reference = simulate(short)
    np.testing.assert_array_equal(rollout.q, reference.q[:FAIL_STEP])
    np.testing.assert_array_equal(rollout.u, reference.u[:FAIL_STEP])


def test_a_plant_that_goes_nan_keeps_the_rows_before_it(short: Scenario) -> None:
    at = 5
    plant = DivergingPlant(short.robot, at)
    with pytest.warns(SimulationFailedWarning) as caught:
        rollout = simulate(short, plant=plant)
    # rows 0..at hold finite states; the period from t[at] is the one that failed
    assert len(rollout) == at + 1
    assert rollout.first_nonfinite() is None
    error = rollout.meta["error"]
    assert error["type"] == NonFiniteStateError.__name__
    assert error["t"] == pytest.approx(at * short.dt)
    assert "non-finite" in error["message"] and "lower the gains" in error["message"]
    assert "NonFiniteStateError" in str(caught[0].message)


def test_the_error_record_survives_a_save(short: Scenario, tmp_path: Any) -> None:
    failing = FailingScenario(**{f: getattr(short, f) for f in short.__dataclass_fields__})
    with pytest.warns(SimulationFailedWarning):
        rollout = simulate(failing)
    loaded = type(rollout).load(rollout.save(tmp_path / "failed.npz"))
    assert loaded.meta["error"]["type"] == "QPError"
    assert loaded.meta["error"]["t"] == pytest.approx(FAIL_STEP * short.dt)
