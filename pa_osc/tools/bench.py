"""Timing of the control step against its floor, and of a reference rollout (``pa-osc bench``).

For each joint count N and each law the benchmark

1. runs the closed loop for ``iterations`` control periods (the case's own plant and
   controller, exactly as :func:`pa_osc.simulation.simulate` does) and keeps the states;
2. replays those states through a fresh controller, timing each lean step
   (:meth:`~pa_osc.core.controller.OperationalSpaceController.torques`: terms,
   projection, reference, law, QP; what :func:`~pa_osc.simulation.simulate` calls each
   period) from the outside, and, on a second controller, each full
   :meth:`~pa_osc.core.controller.OperationalSpaceController.step` (the same plus
   every diagnostic and the result objects: what the hardware loop calls);
3. interleaved with 2, times the **floor** at the same states
   (:class:`~pa_osc.tools.bench_floor.Floor`): the lean step's Pinocchio calls (with
   ``computeMinverse`` for the inverse-dynamics law, which reads M⁻¹) and its ProxQP
   calls, on the same QP data (H, g) in the same order (so the floor's warm starts
   follow the controller's), with nothing else;
4. times the lean step split into its stages (terms, projection, law, QP, and the rest:
   the reference and the record handed to the law, timed directly, so never negative);
5. with ``bare``, times the bare step (:class:`~pa_osc.tools.bench_bare.BareStep`):
   the floor's calls plus the fewest numpy operations a step of the law needs, a lower
   bound for any Python step that keeps those calls.

The ratio is median(step) / median(floor), both measured in the same run, sample by
sample, so that load on the machine affects both alike. Finally the wall time of a whole
reference rollout (the 20 s PA² stabilization at 1 kHz, RK4: 20 001 control steps and
80 000 ABA calls) is measured. Nothing here is used by the test suite's assertions on
results; ``tests/tools/test_bench.py`` runs it with a tiny iteration count and checks only the
shape of the report.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

from pa_osc.config.reference import resolve
from pa_osc.tools.bench_case import LAWS, CaseRun
from pa_osc.tools.bench_report import (
    BenchReport,
    CaseTiming,
    RolloutTiming,
    machine_info,
)

if TYPE_CHECKING:
    from pa_osc.config.scenario import Scenario

__all__ = ["SIZES", "measure_case", "measure_rollout", "rollout_scenario", "run"]

SIZES = (3, 4, 10, 30)
"""Joint counts N benchmarked by default."""
REFERENCE_ROLLOUT = "pa2_stabilization"
"""The reference rollout (a shipped scenario): PA² stabilization, 20 s at 1 kHz with RK4."""

_ROUND = 100  # states per case and round


def measure_case(
    n: int, law: str, iterations: int = 2000, warmup: int = 200, bare: bool = False
) -> CaseTiming:
    """Time the control step and its floor for N joints and a law.

    Args:
        n: number of joints N ≥ 3.
        law: ``"pd"`` or ``"id"``.
        iterations: timed control steps (states of a closed-loop run of that many
            1 ms periods); the floor is sampled as often.
        warmup: untimed replays of the first states before timing.
    """
    case = CaseRun(n, law, iterations, warmup, bare)
    case.sample(iterations)
    return case.timing()


def rollout_scenario(
    path: str | os.PathLike[str] = REFERENCE_ROLLOUT, duration: float | None = None
) -> Scenario:
    """The scenario of the rollout timing: a shipped name or a YAML path, loaded and checked.

    Raises:
        ConfigError: the name or file does not exist or does not load.
    """
    from pa_osc.config.scenario import Scenario

    scenario = Scenario.from_yaml(resolve(path, "scenarios"))
    if duration is not None:
        scenario = scenario.with_overrides(duration=duration)
    return scenario


def measure_rollout(
    path: str | os.PathLike[str] | Scenario = REFERENCE_ROLLOUT,
    repeats: int = 3,
    duration: float | None = None,
) -> RolloutTiming:
    """Wall time of :func:`~pa_osc.simulation.simulate` on a scenario.

    Args:
        path: scenario name or YAML (default the 20 s PA² stabilization), or a
            :class:`~pa_osc.config.scenario.Scenario`.
        repeats: complete runs; the report gives each and their median.
        duration: override the scenario's duration [s] (for a quick check).
    """
    from pa_osc.config.scenario import Scenario
    from pa_osc.simulation import simulate

    if isinstance(path, Scenario):
        scenario = path if duration is None else path.with_overrides(duration=duration)
    else:
        scenario = rollout_scenario(path, duration)
    walls = []
    for _ in range(max(1, repeats)):
        start = time.perf_counter()
        rollout = simulate(scenario)
        walls.append(time.perf_counter() - start)
    return RolloutTiming(
        scenario=scenario.name,
        duration=float(scenario.duration),
        dt=float(scenario.dt),
        substeps=int(rollout.meta.get("substeps_max", 0)),  # the most per period (auto)
        control_steps=len(rollout),
        wall_times=tuple(walls),
        final_error=rollout.final_error(),
    )


def run(
    iterations: int = 2000,
    *,
    sizes: Sequence[int] = SIZES,
    laws: Sequence[str] = LAWS,
    rollout_path: str | os.PathLike[str] = REFERENCE_ROLLOUT,
    rollout_repeats: int = 3,
    rollout_duration: float | None = None,
    progress: Callable[[str], None] | None = None,
    bare: bool = False,
) -> BenchReport:
    """Measure every case and the reference rollout in one process.

    The rollout's scenario is loaded first, so that a bad name or file fails before
    any timing.

    Args:
        iterations: timed control steps per case.
        sizes: joint counts N.
        laws: laws to time.
        rollout_path: scenario of the rollout timing (a shipped name or a YAML path).
        rollout_repeats: complete rollouts timed.
        rollout_duration: override the rollout's duration [s] (None: the file's).
        progress: called with a short message before each measurement.
        bare: also time the bare step (:class:`~pa_osc.tools.bench_bare.BareStep`) of
            each case, interleaved with the others.
    """
    scenario = rollout_scenario(rollout_path, rollout_duration)
    runs = []
    for n in sizes:
        for law in laws:
            if progress is not None:
                progress(f"N = {n}, {law}: closed-loop states")
            runs.append(CaseRun(n, law, iterations, warmup=min(200, iterations), bare=bare))
    # every case in turn, in rounds of 100 states: a burst of load on a shared
    # machine lands on all cases alike instead of on one
    if progress is not None:
        progress("timing")
    for _ in range(0, iterations, _ROUND):
        for case in runs:
            case.sample(_ROUND)
    cases = [case.timing() for case in runs]
    if progress is not None:
        progress("rollout")
    rollout = measure_rollout(scenario, rollout_repeats)
    return BenchReport(machine_info(), iterations, tuple(cases), rollout)
