"""pa_osc.tools.bench and ``pa-osc bench``: a smoke run with a tiny iteration count.

Only the structure of the report is checked, never a time: wall-clock numbers
depend on the machine and its load, and belong in the benchmark's own output.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from pa_osc.cli import main
from pa_osc.config.scenario import Scenario
from pa_osc.errors import ConfigError
from pa_osc.simulation.rollout import Rollout
from pa_osc.tools import bench
from pa_osc.tools.bench_case import case_scenario
from pa_osc.tools.bench_report import format_table

CASE_KEYS = {
    "n",
    "law",
    "samples",
    "step_median",
    "step_p99",
    "floor_median",
    "floor_p99",
    "pinocchio_median",
    "proxqp_median",
    "qp_iterations",
    "stages",
    "ratio",
    "full_step_median",
    "full_ratio",
    "bare_median",
    "bare_ratio",
}


def test_cli_prints_the_tables_and_writes_the_json(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "bench.json"
    code = main(["bench", "--quick", "--iterations", "5", "--sizes", "3,4", "--json", str(out)])
    assert code == 0
    printed = capsys.readouterr().out
    assert (
        "| N | law | step median [µs] | step p99 [µs] | floor median [µs] | floor p99 [µs] | ratio"
        in printed
    )
    assert "| N | law | terms [µs] | project [µs] | law [µs] | qp [µs] | rest [µs] |" in printed
    assert "rollout pa2_stabilization" in printed
    report = json.loads(out.read_text())
    assert set(report) == {"machine", "iterations", "units", "cases", "rollout"}
    assert report["iterations"] == 5
    assert report["machine"]["cpu"]
    cases = report["cases"]
    assert [(c["n"], c["law"]) for c in cases] == [(3, "pd"), (3, "id"), (4, "pd"), (4, "id")]
    for case in cases:
        assert set(case) == CASE_KEYS
        assert case["samples"] == 5
        assert set(case["stages"]) == {"terms", "project", "law", "qp", "rest"}
        assert all(value >= 0 for value in case["stages"].values()), case["stages"]
        for key in (
            "step_median",
            "step_p99",
            "floor_median",
            "floor_p99",
            "ratio",
            "full_step_median",
        ):
            assert math.isfinite(case[key]) and case[key] > 0, key
        assert case["ratio"] == pytest.approx(case["step_median"] / case["floor_median"])
    rollout = report["rollout"]
    assert rollout["scenario"] == "pa2_stabilization"
    assert rollout["duration"] == pytest.approx(bench_quick_duration())
    assert rollout["control_steps"] == round(rollout["duration"] / rollout["dt"]) + 1
    assert len(rollout["wall_times"]) == 1


def bench_quick_duration() -> float:
    from pa_osc.cli.bench import QUICK_ROLLOUT_DURATION

    return QUICK_ROLLOUT_DURATION


@pytest.mark.parametrize("law", ["pd", "id"])
def test_floor_makes_the_same_pinocchio_calls_as_the_lean_step(law: str) -> None:
    # the floor must time exactly the library work of a step: the same Pinocchio outputs
    # as the controller's pass (with M⁻¹ for the inverse-dynamics law, which reads it),
    # on a solver made by the library's factory with the controller's settings
    from pa_osc.tools.bench_floor import Floor

    scenario = case_scenario(4, law, duration=0.01)
    robot = scenario.robot
    minverse = law == "id"
    floor = Floor(robot, scenario.qp, *robot.torque_limits, minverse=minverse)
    assert floor.solver.settings.eps_abs == scenario.qp.eps_abs
    rng = np.random.default_rng(3)
    q, dq = rng.uniform(-np.pi, np.pi, 4), rng.uniform(-1.0, 1.0, 4)
    H, g = np.eye(3), np.zeros(3)
    *_, (M, C, x, Jx, dJx, Minv) = floor(q, dq, H, g)
    controller = scenario.make_controller()
    controller.torques(0.0, q, dq)
    step = controller.last
    assert step is not None
    arrays = step.arrays
    for mine, theirs in ((M, arrays.M), (C, arrays.C), (Jx[:2], arrays.Jx), (dJx[:2], arrays.dJx)):
        np.testing.assert_array_equal(mine, theirs)
    np.testing.assert_array_equal(x[:2], (arrays.xx, arrays.xy))
    if minverse:
        np.testing.assert_array_equal(Minv, arrays.Minv)
    else:
        assert Minv is None and arrays.Minv is None


@pytest.mark.parametrize("law", ["pd", "id"])
def test_the_bare_step_computes_the_controllers_torques(law: str) -> None:
    """Where the controller neither polishes nor truncates Λ (N = 3: no null-space term),
    the bare step's u is the controller's: it times the same arithmetic, cut short."""
    from pa_osc.tools.bench_bare import BareStep

    scenario = case_scenario(3, law, duration=2.0)
    rollout = simulate_quietly(scenario)
    robot = scenario.robot
    lower, upper = robot.torque_limits
    kp, kd = float(scenario.kp[0, 0]), float(scenario.kd[0, 0])
    bare = BareStep(robot, law, kp, kd, scenario.task, scenario.qp, lower, upper)
    controller = scenario.make_controller()
    compared = 0
    for t, q, dq in zip(rollout.t, rollout.q, rollout.dq, strict=True):
        u = controller.torques(float(t), q, dq)
        seconds, bare_u = bare(float(t), q, dq)
        assert seconds > 0.0
        if controller.diagnostics().qp_refinement == "":
            np.testing.assert_allclose(bare_u, u, rtol=0, atol=1e-9)
            compared += 1
    assert compared > len(rollout) // 4


def simulate_quietly(scenario: Scenario) -> Rollout:
    import warnings

    from pa_osc.simulation import simulate

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return simulate(scenario)


def test_bench_bare_adds_its_table(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "--quick", "--iterations", "5", "--sizes", "3", "--bare"]) == 0
    printed = capsys.readouterr().out
    assert "| N | law | bare step [µs] | bare ratio | step − bare [µs] |" in printed
    report = bench.run(5, sizes=(3,), laws=("pd",), rollout_duration=0.01, bare=True)
    (case,) = report.cases
    assert math.isfinite(case.bare_median) and case.bare_median > 0
    assert case.to_dict()["bare_ratio"] == pytest.approx(case.bare_median / case.floor_median)
    plain = bench.run(5, sizes=(3,), laws=("pd",), rollout_duration=0.01)
    assert plain.cases[0].to_dict()["bare_median"] is None
    assert "bare step" not in format_table(plain)


def test_a_bad_scenario_fails_before_any_timing(capsys: pytest.CaptureFixture[str]) -> None:
    calls: list[str] = []
    with pytest.raises(ConfigError, match="no shipped scenario"):
        bench.run(5, sizes=(3,), rollout_path="no_such_scenario", progress=calls.append)
    assert calls == []  # not one case was set up
    assert main(["bench", "--quick", "--scenario", "no_such_scenario"]) == 2
    err = capsys.readouterr().err
    assert "no_such_scenario" in err and "bench: N =" not in err


def test_bad_arguments_are_one_line_errors(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "--sizes", "2"]) == 2
    assert "N ≥ 3" in capsys.readouterr().err
    assert main(["bench", "--iterations", "0"]) == 2
    assert "--iterations" in capsys.readouterr().err


def test_deferred_fields_are_the_same_however_they_are_reached() -> None:
    # project() and Robot.terms() compute some fields on first access (for speed);
    # a copy taken before that access must read the same values, read-only
    import copy
    import pickle

    from pa_osc import Robot, project

    robot = Robot.uniform(4, convention="y_ccw")
    q, dq = np.array([0.1, 0.5, -0.4, 0.9]), np.array([0.3, -0.2, 0.5, 0.1])
    fresh = [project(robot.terms(q, dq)) for _ in range(3)]
    copies = [pickle.loads(pickle.dumps(fresh[1])), copy.deepcopy(fresh[2])]
    reference = fresh[0]
    for state in copies:
        for name in ("A", "Adot", "A_pinv", "Pdot", "Mbar", "cbar", "Jdot"):
            value = getattr(state, name)
            np.testing.assert_array_equal(value, getattr(reference, name))
            assert not value.flags.writeable, name
        for name in ("h", "Mdot", "Minv"):
            np.testing.assert_array_equal(
                getattr(state.terms, name), getattr(reference.terms, name)
            )
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        _ = reference.nothing  # type: ignore[attr-defined]
