"""Scenarios with an initial momentum: the keys, the PA² hold refused at load, the hover.

docs/mathematics.md, "Non-zero momentum".
"""

from __future__ import annotations

import numpy as np
import pytest

from pa_osc import Scenario, simulate
from pa_osc.core.objectives import ManipulabilityObjective
from pa_osc.core.self_motion import hold_obstruction, self_motion_loop
from pa_osc.errors import ConfigError
from pa_osc.simulation.diagnosis import hold_summary, momentum_diagnosis


def _p1(scenario: Scenario) -> float:
    return float(np.asarray(scenario.robot.terms(scenario.q0, scenario.dq0).M)[0] @ scenario.dq0)


def test_momentum_key_picks_the_least_norm_velocity(scenario_path) -> None:
    base = Scenario.from_yaml(scenario_path("pa2_tracking_exact"))
    case = base.with_overrides(momentum=0.03)
    assert _p1(case) == pytest.approx(0.03, abs=1e-15)
    M = np.asarray(case.robot.terms(case.q0, case.dq0).M)
    np.testing.assert_allclose(case.dq0, M[0] * 0.03 / (M[0] @ M[0]), atol=1e-15)  # A⁺ p1
    # with a dq0 too: its admissible part is kept, its momentum replaced
    given = base.with_overrides(dq0=[0.002, 0.0, 0.0], momentum=0.0)
    assert abs(_p1(given)) < 1e-15 and np.linalg.norm(given.dq0) > 1e-4
    assert base.with_overrides(momentum=0.0).dq0.tolist() == [0.0, 0.0, 0.0]


def test_law_momentum_reaches_the_law(scenario_path) -> None:
    base = Scenario.from_yaml(scenario_path("pa2_tracking_exact"))
    assert base.make_law().momentum == "measured"
    assert base.with_overrides(law_momentum="zero").make_law().momentum == "zero"
    assert base.with_overrides(law_momentum=0.2).make_law().momentum == 0.2
    with pytest.raises(ConfigError, match=r"law_momentum.*'measured'"):
        base.with_overrides(law_momentum="assumed")


def test_bad_momentum_values_are_config_errors(scenario_path, tmp_path) -> None:
    text = scenario_path("pa2_tracking_exact").read_text(encoding="utf-8")
    robot = str(scenario_path("pa2_tracking_exact").parent.parent / "robots" / "pa2.yaml")
    for value, phrase in (("'fast'", "momentum"), ("1e9", "momentum"), ("[0.1]", "momentum")):
        path = tmp_path / "bad.yaml"
        body = text.replace("../robots/pa2.yaml", robot)
        path.write_text(body + f"momentum: {value}\n", encoding="utf-8")
        with pytest.raises(ConfigError, match=phrase):
            Scenario.from_yaml(path)


@pytest.mark.parametrize("key", ["momentum", "dq0"])
def test_pa2_setpoint_with_momentum_is_refused_with_the_reason(scenario_path, key) -> None:
    base = Scenario.from_yaml(scenario_path("pa2_stabilization"))
    change = {"momentum": 0.01} if key == "momentum" else {"dq0": [0.002, 0.0, 0.0]}
    with pytest.raises(ConfigError) as raised:
        base.with_overrides(**change)
    message = str(raised.value)
    assert "PA² cannot hold the tip still with p1 = " in message
    assert "kg·m²/s" in message and "self-motion" in message and "changes sign 2 times" in message
    assert f"{key}:" in message and "N ≥ 4" in message
    # at rest, or tracking, it loads
    assert base.with_overrides(momentum=0.0).dq0.tolist() == [0.0, 0.0, 0.0]
    tracking = Scenario.from_yaml(scenario_path("pa2_tracking_exact"))
    assert _p1(tracking.with_overrides(momentum=0.01)) == pytest.approx(0.01)


def test_the_self_motion_loop_holds_the_tip_and_A_t_changes_sign(scenario_path) -> None:
    case = Scenario.from_yaml(scenario_path("pa2_stabilization"))
    target = case.task.reference(0.0).x
    path = self_motion_loop(case.robot, case.q0, target)
    assert len(path) > 100
    for q in path[:: len(path) // 20]:
        np.testing.assert_allclose(case.robot.terms(q, np.zeros(3)).x, target, atol=1e-9)
    gap = (path[-1] - path[0] + np.pi) % (2 * np.pi) - np.pi
    assert np.linalg.norm(gap) < 0.05  # the loop closes
    found = hold_obstruction(case.robot, case.q0, target)
    assert found.sign_changes == 2 and found.min_ratio < 5e-3
    np.testing.assert_allclose(case.robot.terms(found.q, np.zeros(3)).x, target, atol=1e-9)


def test_manipulability_objective_climbs_log_det(reference_robot) -> None:
    robot = reference_robot("pa3")
    objective = ManipulabilityObjective(robot, k0=0.5)
    rng = np.random.default_rng(7)
    for _ in range(4):
        q, dq = rng.uniform(-np.pi, np.pi, 4), rng.uniform(-1, 1, 4)
        dq0, ddq0 = objective.desired_motion(q, dq)
        assert objective.value(q + 1e-4 * dq0) < objective.value(q)  # a descent of H
        h = 1e-5
        ahead, behind = (
            objective.desired_motion(q + h * dq, dq),
            objective.desired_motion(q - h * dq, dq),
        )
        rate = (ahead[0] - behind[0]) / (2 * h)
        np.testing.assert_allclose(ddq0, rate, atol=1e-4 * max(1.0, np.max(np.abs(rate))))
    with pytest.raises(ConfigError, match="k0"):
        ManipulabilityObjective(robot, k0=0.0)


def test_manipulability_secondary_from_yaml(scenario_path) -> None:
    case = Scenario.from_yaml(scenario_path("momentum_pa3_hover"))
    assert isinstance(case.secondary, ManipulabilityObjective) and case.null_space_damping == 2.0
    assert _p1(case) == pytest.approx(0.1, abs=1e-14)
    assert case.make_law().momentum == "measured"


def test_hold_summary_and_diagnosis_of_a_short_run(scenario_path) -> None:
    case = Scenario.from_yaml(scenario_path("momentum_pa2_tracking"))
    run = simulate(case.with_overrides(duration=1.0, law_momentum="zero"))
    summary = hold_summary(run, 1e-4)
    assert summary.p1 == pytest.approx(0.1, abs=1e-4) and summary.held_from is None
    assert summary.min_sigma > 0 and summary.max_speed > 0
    message = momentum_diagnosis(run, goal=1e-4)
    assert message is not None and "p1 = 0.1 kg·m²/s" in message and "t = " in message
    assert momentum_diagnosis(run, goal=10.0) is None  # nothing to say when it met the goal


@pytest.mark.slow
def test_shipped_momentum_tracking_meets_the_paper_bound_only_with_the_measured_law(
    scenario_path,
) -> None:
    case = Scenario.from_yaml(scenario_path("momentum_pa2_tracking"))
    new = simulate(case).max_error_over_last(5.0)
    old = simulate(case.with_overrides(law_momentum="zero")).max_error_over_last(5.0)
    assert new < 2.69e-4 < 1e-3 < old, (new, old)


@pytest.mark.slow
def test_pa3_hovers_with_momentum(scenario_path) -> None:
    summary = hold_summary(simulate(Scenario.from_yaml(scenario_path("momentum_pa3_hover"))))
    assert summary.held_for > 10.0, summary
    assert summary.p1 == pytest.approx(0.1, abs=1e-5)


def test_cli_refuses_a_pa2_hold_with_momentum_in_one_line(
    tmp_path, capsys: pytest.CaptureFixture[str], configs_dir
) -> None:
    from pa_osc.cli import main

    bad = tmp_path / "hold.yaml"
    text = (configs_dir / "scenarios" / "pa2_stabilization.yaml").read_text(encoding="utf-8")
    text = text.replace("../robots/", str(configs_dir / "robots") + "/")
    bad.write_text(text + "momentum: 0.02\n", encoding="utf-8")
    code = main(["simulate", str(bad), "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err
    assert len(err.strip().splitlines()) <= 2
    assert "PA² cannot hold the tip still with p1 = 0.02 kg·m²/s" in err
    assert "start at rest" in err and str(bad) in err
