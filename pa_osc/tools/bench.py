"""Timing of the control step against its floor, and of a reference rollout (``pa-osc bench``).

For each joint count N and each law the benchmark

1. runs the closed loop for ``iterations`` control periods (the case's own plant and
   controller, exactly as :func:`pa_osc.simulation.simulate` does) and keeps the states;
2. replays those states through a fresh controller, timing each full
   :meth:`OperationalSpaceController.step <pa_osc.controllers.OperationalSpaceController.step>`
   call from the outside: terms, projection, reference, law, QP, result objects;
3. interleaved with 2, times the **floor** at the same states: the Pinocchio calls that
   :meth:`Robot.terms <pa_osc.model.Robot.terms>` makes (with ``computeMinverse`` for the
   inverse-dynamics law, which reads M⁻¹) and the ProxQP update, solve and
   result reads that :class:`~pa_osc.qp.TorqueQP` makes, on the same QP data (H, g) in the
   same order (so the floor's warm starts follow the controller's), with nothing else;
4. times the same step split into its stages (terms, projection, law, QP, the rest).

The ratio is median(step) / median(floor), both measured in the same run, sample by
sample, so that load on the machine affects both alike. Finally the wall time of a whole
reference rollout (the 20 s PA² stabilization at 1 kHz, RK4: 20 001 control steps and
80 000 ABA calls) is measured. Nothing here is used by the test suite's assertions on
results; ``tests/test_bench.py`` runs it with a tiny iteration count and checks only the
shape of the report.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import platform
import statistics
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from pa_osc.config.reference import resolve
from pa_osc.errors import ConfigError

if TYPE_CHECKING:
    from pa_osc.config.scenario import Scenario

__all__ = [
    "LAWS",
    "SIZES",
    "BenchReport",
    "CaseTiming",
    "RolloutTiming",
    "case_scenario",
    "format_table",
    "machine_info",
    "measure_case",
    "measure_rollout",
    "run",
]

SIZES = (3, 4, 10, 30)
"""Joint counts N benchmarked by default."""
LAWS = ("pd", "id")
"""The two laws: PD stabilization (eq. 15) and inverse-dynamics tracking (eq. 20)."""
REFERENCE_ROLLOUT = "pa2_stabilization"
"""The reference rollout (a shipped scenario): PA² stabilization, 20 s at 1 kHz with RK4."""

_STAGES = ("terms", "project", "law", "qp", "rest")
_ROUND = 100  # states per case and round


@dataclass(frozen=True)
class CaseTiming:
    """Timings of one (N, law) case, in [µs] per control step.

    Attributes:
        n: number of joints N.
        law: ``"pd"`` or ``"id"``.
        samples: timed control steps (and as many floor samples).
        step_median: median wall time of one full control step.
        step_p99: its 99th percentile.
        floor_median: median wall time of the Pinocchio + ProxQP calls alone.
        floor_p99: its 99th percentile.
        pinocchio_median: median of the Pinocchio part of the floor.
        proxqp_median: median of the ProxQP part of the floor.
        qp_iterations: mean ProxQP iterations per step.
        stages: median time of each stage of the step (terms, project, law, qp, rest).
    """

    n: int
    law: str
    samples: int
    step_median: float
    step_p99: float
    floor_median: float
    floor_p99: float
    pinocchio_median: float
    proxqp_median: float
    qp_iterations: float
    stages: dict[str, float] = field(default_factory=dict)

    @property
    def ratio(self) -> float:
        """median(step) / median(floor)."""
        return self.step_median / self.floor_median

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready mapping (times in µs)."""
        return {**dataclasses.asdict(self), "ratio": self.ratio}


@dataclass(frozen=True)
class RolloutTiming:
    """Wall time of complete :func:`~pa_osc.simulation.simulate` runs.

    Attributes:
        scenario: scenario name.
        duration: simulated time in [s].
        dt: control period in [s].
        substeps: RK4 steps per control period.
        control_steps: rows of the rollout.
        wall_times: wall time of each repetition in [s].
        final_error: final ‖e‖ of the last repetition in [m].
    """

    scenario: str
    duration: float
    dt: float
    substeps: int
    control_steps: int
    wall_times: tuple[float, ...]
    final_error: float

    @property
    def wall_median(self) -> float:
        """Median wall time in [s]."""
        return statistics.median(self.wall_times)

    @property
    def wall_min(self) -> float:
        """Fastest run in [s]: the machine's capability when nothing else competes."""
        return min(self.wall_times)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready mapping."""
        return {
            **dataclasses.asdict(self),
            "wall_times": list(self.wall_times),
            "wall_median": self.wall_median,
            "wall_min": self.wall_min,
        }


@dataclass(frozen=True)
class BenchReport:
    """Everything one ``pa-osc bench`` run measured.

    Attributes:
        machine: CPU model, core count, library versions, BLAS-related environment.
        iterations: timed control steps per case.
        cases: one :class:`CaseTiming` per (N, law).
        rollout: the reference rollout's timing.
    """

    machine: dict[str, Any]
    iterations: int
    cases: tuple[CaseTiming, ...]
    rollout: RolloutTiming

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready mapping: ``machine``, ``iterations``, ``units``, ``cases``, ``rollout``."""
        return {
            "machine": self.machine,
            "iterations": self.iterations,
            "units": {"cases": "µs per control step", "rollout": "s"},
            "cases": [case.to_dict() for case in self.cases],
            "rollout": self.rollout.to_dict(),
        }

    def to_json(self) -> str:
        """The report as indented JSON text."""
        return json.dumps(self.to_dict(), indent=2, ensure_ascii=False)


# --------------------------------------------------------------------------- cases
def case_scenario(n: int, law: str, duration: float) -> Scenario:
    """The benchmark scenario for N joints and a law (uniform 1 kg, 1 m links, |u| ≤ 10 N·m).

    The arm starts at rest, curled (q1 = 100°, every other joint 20°), ``y_ccw``
    convention. ``"pd"``: stabilization to a set-point 0.3 m from the start (eq. 15,
    Kp = Kd = 50, paper QP r = 1). ``"id"``: tracking of a 0.2 m, 0.5 Hz sinusoid
    through the start (eq. 20, τ0 = 0, Kp = Kd = 100, paper QP r = 50).
    """
    from pa_osc.config.robot import Robot
    from pa_osc.config.scenario import Scenario
    from pa_osc.core.qp import QPSettings
    from pa_osc.core.tasks import SetPoint, Sinusoid

    if law not in LAWS:
        raise ConfigError(f"benchmark law {law!r} is not one of {', '.join(LAWS)}")
    robot = Robot.uniform(n, convention="y_ccw")
    q0 = np.deg2rad(np.r_[100.0, np.full(n - 1, 20.0)])
    start = robot.ee_position(q0)
    if law == "pd":
        task: Any = SetPoint(start + np.array([0.2, -0.2236]))
        kp = kd = 50.0
        qp = QPSettings(r=1.0)
    else:
        task = Sinusoid(start, np.array([0.0, 0.2]), omega=math.pi)
        kp = kd = 100.0
        qp = QPSettings(r=50.0)
    return Scenario(
        name=f"bench_n{n}_{law}",
        robot=robot,
        q0=q0,
        law=law,
        kp=np.eye(2) * kp,
        kd=np.eye(2) * kd,
        task=task,
        duration=duration,
        dt=1e-3,
        qp=qp,
    )


def _percentile(values: Sequence[float], q: float) -> float:
    return float(np.percentile(np.asarray(values), q))


def _us(seconds: float) -> float:
    return seconds * 1e6


class _Floor:
    """The floor at one state: exactly the library calls one control step makes.

    Pinocchio: the calls of :meth:`Robot._pinocchio_pass <pa_osc.model.Robot>`, and
    ``computeMinverse`` when ``minverse`` is set (for a law that reads
    :attr:`Terms.Minv <pa_osc.model.Terms>`, as the inverse-dynamics law does);
    ProxQP: the ``init`` (first step) or ``update`` with ``update_preconditioner=False``,
    the ``solve`` and the result reads of :meth:`TorqueQP.solve <pa_osc.qp.TorqueQP.solve>`,
    on a solver of its own with the same settings, fed the controller's H and g in the
    controller's order. ``tests/test_bench.py`` checks the Pinocchio outputs equal
    :meth:`Robot.terms <pa_osc.model.Robot.terms>`.
    """

    def __init__(
        self,
        robot: Any,
        settings: Any,
        lower: np.ndarray,
        upper: np.ndarray,
        minverse: bool = False,
    ) -> None:
        import pinocchio as pin

        self.pin = pin
        self.model = robot.model
        self.data = self.model.createData()
        self.ee = self.model.getFrameId(robot.ee_frame)
        self.frame = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        self.settings = settings
        self.lower, self.upper = lower, upper
        self.n_active = robot.n - 1
        self.minverse = minverse
        self.reset()

    def reset(self) -> None:
        """A fresh solver, as :meth:`OperationalSpaceController.reset` makes."""
        import proxsuite

        solver = proxsuite.proxqp.dense.QP(self.n_active, 0, 0, True)
        solver.settings.eps_abs = self.settings.eps_abs
        solver.settings.eps_rel = self.settings.eps_rel
        solver.settings.max_iter = int(self.settings.max_iter)
        solver.settings.verbose = False
        if self.settings.warm_start:
            solver.settings.initial_guess = (
                proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            )
        self.solver = solver
        self.initialized = False

    def __call__(
        self, q: np.ndarray, dq: np.ndarray, H: np.ndarray, g: np.ndarray
    ) -> tuple[float, float, tuple[Any, ...]]:
        """(Pinocchio seconds, ProxQP seconds, the Pinocchio outputs) at one state."""
        pin = self.pin
        model, data, ee, frame, solver = self.model, self.data, self.ee, self.frame, self.solver
        perf = time.perf_counter
        start = perf()
        M = pin.crba(model, data, q)
        C = pin.computeCoriolisMatrix(model, data, q, dq)
        x = pin.updateFramePlacement(model, data, ee).translation
        Jx = pin.getFrameJacobian(model, data, ee, frame)
        dJx = pin.getFrameJacobianTimeVariation(model, data, ee, frame)
        Minv = pin.computeMinverse(model, data, q) if self.minverse else None
        middle = perf()
        if self.initialized:
            solver.update(H=H, g=g, update_preconditioner=False)
        else:
            solver.init(H, g, None, None, None, None, None, self.lower, self.upper)
            self.initialized = True
        solver.solve()
        results = solver.results
        info = results.info
        _ = (info.status.name, results.x, info.iter, info.pri_res, info.dua_res)
        end = perf()
        return middle - start, end - middle, (M, C, x, Jx, dJx, Minv)


class _CaseRun:
    """One (N, law) case: its states, its QP data, and the samples timed so far."""

    def __init__(self, n: int, law: str, iterations: int, warmup: int) -> None:
        from pa_osc.core.projection import project
        from pa_osc.core.qp import TorqueQP
        from pa_osc.simulation import simulate

        if iterations < 1:
            raise ConfigError(f"benchmark iterations must be ≥ 1, got {iterations}")
        self.n, self.law = n, law
        scenario = case_scenario(n, law, duration=max(iterations - 1, 1) * 1e-3)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            rollout = simulate(scenario)
        self.times = [float(t) for t in rollout.t[:iterations]]
        self.qs = [np.ascontiguousarray(q) for q in rollout.q[:iterations]]
        self.dqs = [np.ascontiguousarray(dq) for dq in rollout.dq[:iterations]]
        lower, upper = scenario.torque_limits or scenario.robot.torque_limits

        # the QP data of every step, for the floor (built outside any timing)
        controller = scenario.make_controller()
        builder = TorqueQP(n - 1, lower, upper, scenario.qp)
        self.problems = []
        for t, q, dq in zip(self.times, self.qs, self.dqs, strict=True):
            step = controller.step(t, q, dq)
            self.problems.append(builder.build(step.state.P, step.tau_osc))
        self.floor = _Floor(
            scenario.robot,
            scenario.qp,
            builder.lower,
            builder.upper,
            minverse=scenario.make_law().uses_inverse_inertia,
        )
        self.controller = scenario.make_controller()
        stage_law = scenario.make_law()
        robot, task = scenario.robot, scenario.task
        perf = time.perf_counter

        def stage_split(t: float, q: np.ndarray, dq: np.ndarray) -> tuple[float, ...]:
            # the step's calls one by one, on a pipeline of its own (same warm-start path)
            t0 = perf()
            terms = robot.terms(q, dq, inverse_inertia=stage_law.uses_inverse_inertia)
            t1 = perf()
            state = project(terms)
            t2 = perf()
            tau = stage_law.tau_osc(state, task.reference(t))
            t3 = perf()
            self.stage_qp(state.P, tau)
            t4 = perf()
            return t1 - t0, t2 - t1, t3 - t2, t4 - t3

        self.stage_split = stage_split
        self.stage_qp = TorqueQP(n - 1, lower, upper, scenario.qp)
        for k in range(min(warmup, len(self.times))):  # warm caches, untimed
            self.controller.step(self.times[k], self.qs[k], self.dqs[k])
            self.floor(self.qs[k], self.dqs[k], self.problems[k].H, self.problems[k].g)
            stage_split(self.times[k], self.qs[k], self.dqs[k])
        self.controller.reset()
        self.floor.reset()
        self.stage_qp = TorqueQP(n - 1, lower, upper, scenario.qp)
        self.next = 0
        self.step_times: list[float] = []
        self.pin_times: list[float] = []
        self.qp_times: list[float] = []
        self.iterations: list[int] = []
        self.stage_times: dict[str, list[float]] = {name: [] for name in _STAGES[:-1]}

    def sample(self, count: int) -> None:
        """Time the next ``count`` states: step, floor and stages interleaved per state."""
        perf = time.perf_counter
        controller, floor, problems = self.controller, self.floor, self.problems
        stop = min(self.next + count, len(self.times))
        for k in range(self.next, stop):
            t, q, dq = self.times[k], self.qs[k], self.dqs[k]
            start = perf()
            result = controller.step(t, q, dq)
            self.step_times.append(perf() - start)
            self.iterations.append(result.qp.iterations)
            pin_time, qp_time, _ = floor(q, dq, problems[k].H, problems[k].g)
            self.pin_times.append(pin_time)
            self.qp_times.append(qp_time)
            for name, value in zip(_STAGES, self.stage_split(t, q, dq), strict=False):
                self.stage_times[name].append(value)
        self.next = stop

    def timing(self) -> CaseTiming:
        """Medians and 99th percentiles of the samples so far, in [µs]."""
        floor_times = [a + b for a, b in zip(self.pin_times, self.qp_times, strict=True)]
        step_median = statistics.median(self.step_times)
        stages = {name: _us(statistics.median(v)) for name, v in self.stage_times.items()}
        stages["rest"] = _us(step_median) - sum(stages.values())  # reference, err, σ_min, result
        return CaseTiming(
            n=self.n,
            law=self.law,
            samples=len(self.step_times),
            step_median=_us(step_median),
            step_p99=_us(_percentile(self.step_times, 99)),
            floor_median=_us(statistics.median(floor_times)),
            floor_p99=_us(_percentile(floor_times, 99)),
            pinocchio_median=_us(statistics.median(self.pin_times)),
            proxqp_median=_us(statistics.median(self.qp_times)),
            qp_iterations=float(np.mean(self.iterations)),
            stages=stages,
        )


def measure_case(n: int, law: str, iterations: int = 2000, warmup: int = 200) -> CaseTiming:
    """Time the control step and its floor for N joints and a law.

    Args:
        n: number of joints N ≥ 3.
        law: ``"pd"`` or ``"id"``.
        iterations: timed control steps (states of a closed-loop run of that many
            1 ms periods); the floor is sampled as often.
        warmup: untimed replays of the first states before timing.
    """
    case = _CaseRun(n, law, iterations, warmup)
    case.sample(iterations)
    return case.timing()


def measure_rollout(
    path: str | os.PathLike[str] = REFERENCE_ROLLOUT,
    repeats: int = 3,
    duration: float | None = None,
) -> RolloutTiming:
    """Wall time of :func:`~pa_osc.simulation.simulate` on a scenario file.

    Args:
        path: scenario YAML (default the 20 s PA² stabilization).
        repeats: complete runs; the report gives each and their median.
        duration: override the scenario's duration [s] (for a quick check).
    """
    from pa_osc.config.scenario import Scenario
    from pa_osc.simulation import simulate

    scenario = Scenario.from_yaml(resolve(path, "scenarios"))
    if duration is not None:
        scenario = scenario.with_overrides(duration=duration)
    walls = []
    for _ in range(max(1, repeats)):
        start = time.perf_counter()
        rollout = simulate(scenario)
        walls.append(time.perf_counter() - start)
    return RolloutTiming(
        scenario=scenario.name,
        duration=float(scenario.duration),
        dt=float(scenario.dt),
        substeps=int(scenario.substeps),
        control_steps=len(rollout),
        wall_times=tuple(walls),
        final_error=rollout.final_error(),
    )


def machine_info() -> dict[str, Any]:
    """CPU model (as ``lscpu`` names it), cores, Python and library versions, BLAS env."""
    import pinocchio
    import proxsuite

    model = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as cpuinfo:
            for line in cpuinfo:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {
        "cpu": model,
        "cores": os.cpu_count(),
        "load_average": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "pinocchio": pinocchio.__version__,
        "proxsuite": proxsuite.__version__,
        "env": {
            name: os.environ.get(name)
            for name in ("OPENBLAS_CORETYPE", "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")
        },
    }


def run(
    iterations: int = 2000,
    *,
    sizes: Sequence[int] = SIZES,
    laws: Sequence[str] = LAWS,
    rollout_path: str | os.PathLike[str] = REFERENCE_ROLLOUT,
    rollout_repeats: int = 3,
    rollout_duration: float | None = None,
    progress: Callable[[str], None] | None = None,
) -> BenchReport:
    """Measure every case and the reference rollout in one process.

    Args:
        iterations: timed control steps per case.
        sizes: joint counts N.
        laws: laws to time.
        rollout_path: scenario of the rollout timing.
        rollout_repeats: complete rollouts timed.
        rollout_duration: override the rollout's duration [s] (None: the file's).
        progress: called with a short message before each measurement.
    """
    runs = []
    for n in sizes:
        for law in laws:
            if progress is not None:
                progress(f"N = {n}, {law}: closed-loop states")
            runs.append(_CaseRun(n, law, iterations, warmup=min(200, iterations)))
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
    rollout = measure_rollout(rollout_path, rollout_repeats, rollout_duration)
    return BenchReport(machine_info(), iterations, tuple(cases), rollout)


def format_table(report: BenchReport) -> str:
    """The report as Markdown tables: per-case timings, stage split, the rollout."""
    lines = [
        f"machine: {report.machine['cpu']} ({report.machine['cores']} cores), "
        f"Python {report.machine['python']}, numpy {report.machine['numpy']}, "
        f"Pinocchio {report.machine['pinocchio']}, ProxSuite {report.machine['proxsuite']}; "
        f"{report.iterations} steps per case; times in µs on this machine",
        "",
        "| N | law | step median | step p99 | floor median | floor p99 | ratio "
        "| Pinocchio | ProxQP | QP iters |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for c in report.cases:
        lines.append(
            f"| {c.n} | {c.law} | {c.step_median:.1f} | {c.step_p99:.1f} | "
            f"{c.floor_median:.1f} | {c.floor_p99:.1f} | {c.ratio:.2f}× | "
            f"{c.pinocchio_median:.1f} | {c.proxqp_median:.1f} | {c.qp_iterations:.1f} |"
        )
    lines += [
        "",
        "| N | law | " + " | ".join(_STAGES) + " |",
        "|---|---|" + "---|" * len(_STAGES),
    ]
    for c in report.cases:
        cells = " | ".join(f"{c.stages.get(name, math.nan):.1f}" for name in _STAGES)
        lines.append(f"| {c.n} | {c.law} | {cells} |")
    r = report.rollout
    walls = ", ".join(f"{w:.3f}" for w in r.wall_times)
    lines += [
        "",
        f"rollout {r.scenario}: {r.duration:g} s at {1 / r.dt:g} Hz, RK4 × {r.substeps}, "
        f"{r.control_steps} control steps: median {r.wall_median:.3f} s, "
        f"fastest {r.wall_min:.3f} s (runs: {walls} s), "
        f"final ‖e‖ = {r.final_error:.3g} m",
    ]
    return "\n".join(lines)
