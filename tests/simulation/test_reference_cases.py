"""The paper's four cases (§IV) and their exact-realization variants, run in full.

Each scenario runs once per module (20 s of simulated time, a few seconds of wall
time) and every assertion shares the rollout. The rollouts are marked ``slow``:
``make test`` runs them, ``make test-fast`` (``-m "not slow"``) skips them. The goals
are the paper's figures, with the link parameters assumed (docs/mathematics.md,
"Assumed link parameters"); the PA³ stabilization case reaches its goal only with the
exact-realization QP (docs/mathematics.md, "Torque QP": with r = 1.5 the ½‖u‖² term
slows it down).
"""

from __future__ import annotations

import functools
import warnings
from collections.abc import Callable

import numpy as np
import pytest

from pa_osc import Rollout, Scenario, simulate
from pa_osc.simulation import SingularityWarning

CASES = ("pa2_stabilization", "pa2_tracking", "pa3_stabilization", "pa3_tracking")
VARIANTS = tuple(f"{case}{suffix}" for case in CASES for suffix in ("", "_exact"))

# the paper's figures: (metric, bound [m])
GOALS = {
    "pa2_stabilization": ("final_error", 2.6e-5),
    "pa2_tracking": ("max_error_last_5s", 2.69e-4),
    "pa3_stabilization": ("final_error", 4.64e-4),
    "pa3_tracking": ("max_error_last_5s", 5.84e-4),
}
P1_BOUND = 1e-9  # [kg·m²/s]: substeps: auto keeps every reference run below it
PA3_STAB_PAPER_MODE_BOUND = 5e-3  # [m]: the paper-mode run is still converging at 20 s
RANGE_JOINTS = (0, 2, 3)  # joints 1, 3, 4 kept in [−π, π] by the secondary task


def case_of(name: str) -> str:
    return name.removesuffix("_exact")


Run = Callable[[str], tuple[Rollout, tuple[str, ...]]]


@pytest.fixture(scope="module")
def scenario(reference_scenario: Callable[[str], Scenario]) -> Callable[[str], Scenario]:
    return reference_scenario


@pytest.fixture(scope="module")
def run(scenario: Callable[[str], Scenario]) -> Run:
    """The rollout of one shipped scenario and the warnings it raised (once per module)."""

    @functools.cache
    def rollout_of(name: str) -> tuple[Rollout, tuple[str, ...]]:
        with warnings.catch_warnings(record=True) as record:
            warnings.simplefilter("always")
            rollout = simulate(scenario(name))
        return rollout, tuple(f"{w.category.__name__}: {w.message}" for w in record)

    return rollout_of


def metric(rollout: Rollout, kind: str) -> float:
    if kind == "final_error":
        return rollout.final_error()
    return rollout.max_error_over_last(5.0)


@pytest.mark.parametrize("name", VARIANTS)
def test_the_goal_in_the_config_is_the_papers(
    name: str, scenario: Callable[[str], Scenario]
) -> None:
    kind, bound = GOALS[case_of(name)]
    paper = scenario(name).paper
    assert paper["metric"] == kind and float(paper["bound"]) == bound
    assert scenario(name).qp.mode == ("exact" if name.endswith("_exact") else "paper")


@pytest.mark.slow
@pytest.mark.parametrize("name", VARIANTS)
def test_momentum_of_the_passive_joint_is_conserved(
    name: str, run: Run, scenario: Callable[[str], Scenario]
) -> None:
    rollout, _ = run(name)
    assert len(rollout) == scenario(name).steps + 1
    assert rollout.max_abs_p1() < P1_BOUND
    assert rollout.meta["p1_drift_max"] < P1_BOUND  # the plant's own account
    assert "error" not in rollout.meta


@pytest.mark.slow
@pytest.mark.parametrize("name", VARIANTS)
def test_every_torque_is_inside_its_limit_and_every_qp_solved(
    name: str, run: Run, scenario: Callable[[str], Scenario]
) -> None:
    rollout, warned = run(name)
    limits = scenario(name).torque_limits
    assert limits is not None  # every shipped scenario states its limits
    lower, upper = limits
    assert np.all(rollout.u >= lower - 1e-9)
    assert np.all(rollout.u <= upper + 1e-9)
    assert np.all(rollout.qp_status == 0)
    assert np.all(np.isfinite(rollout.q)) and np.all(np.isfinite(rollout.u))
    assert not [w for w in warned if w.startswith(SingularityWarning.__name__)], warned


@pytest.mark.slow
@pytest.mark.parametrize(
    "name", [v for v in VARIANTS if v != "pa3_stabilization"]
)  # the paper-mode PA³ stabilization is checked below
def test_the_papers_goal_is_met(name: str, run: Run) -> None:
    rollout, _ = run(name)
    kind, bound = GOALS[case_of(name)]
    assert metric(rollout, kind) <= bound
    # the runs start far from the reference: the goal is not met trivially
    assert rollout.err[0] > 0.1


@pytest.mark.slow
@pytest.mark.parametrize("name", ["pa3_stabilization", "pa3_stabilization_exact"])
def test_pa3_stabilization_keeps_joints_1_3_4_in_range(name: str, run: Run) -> None:
    rollout, _ = run(name)
    kept = rollout.q[:, list(RANGE_JOINTS)]
    assert np.all(np.abs(kept) <= np.pi), np.max(np.abs(kept), axis=0)


@pytest.mark.slow
def test_pa3_stabilization_in_paper_mode_converges_but_slowly(run: Run) -> None:
    """With r = 1.5 the ½‖u‖² bias leaves ~2e-3 m at 20 s, above the paper's goal (Torque QP)."""
    rollout, _ = run("pa3_stabilization")
    assert rollout.final_error() <= PA3_STAB_PAPER_MODE_BOUND
    assert rollout.final_error() < 1e-2 * rollout.err[0]
    assert rollout.final_error() < rollout.error_at(10.0) < rollout.error_at(5.0)


@pytest.mark.slow
@pytest.mark.parametrize("case", ["pa2_tracking", "pa3_stabilization", "pa3_tracking"])
def test_exact_realization_beats_the_biased_paper_qp_for_the_id_law(case: str, run: Run) -> None:
    kind, _ = GOALS[case]
    paper, _ = run(case)
    exact, _ = run(f"{case}_exact")
    assert metric(exact, kind) < metric(paper, kind)
