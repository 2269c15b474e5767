"""benchmarks.cyclic_bench: the report's shape (tests never assert on times)."""

from __future__ import annotations

import pytest

from benchmarks import cyclic_bench
from pa_osc.config.reference import resolve
from pa_osc.config.scenario import Scenario


def test_measure_reports_step_floor_and_ratio() -> None:
    scenario = Scenario.from_yaml(resolve("space_planar_track", "scenarios"))
    scenario = scenario.with_overrides(duration=0.2)
    report = cyclic_bench.measure(scenario, steps=50)
    assert report["steps"] == 50
    assert set(report) == {"step", "floor", "pinocchio", "proxqp", "ratio", "steps"}
    assert all(report[k] > 0 for k in ("step", "floor", "pinocchio", "proxqp", "ratio"))
    assert report["floor"] == pytest.approx(report["pinocchio"] + report["proxqp"], rel=0.5)


def test_a_pa_scenario_is_refused_with_the_command_to_use(capsys) -> None:
    with pytest.raises(SystemExit) as stop:
        cyclic_bench.main(["pa2_stabilization"])
    assert stop.value.code == 2
    assert "pa-osc bench" in capsys.readouterr().err
