"""One benchmark case of ``pa-osc bench``: its scenario, its states, and its samples.

:func:`case_scenario` builds the (N, law) case; :class:`CaseRun` runs its closed loop
once, keeps the states, and times the lean step, the full step, the floor, the stage
split (and the bare step) at each of them, interleaved. :mod:`pa_osc.tools.bench`
cycles the cases and reports.
"""

from __future__ import annotations

import math
import statistics
import time
import warnings
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from pa_osc.errors import ConfigError
from pa_osc.tools.bench_bare import BareStep
from pa_osc.tools.bench_floor import Floor
from pa_osc.tools.bench_report import STAGES, CaseTiming

if TYPE_CHECKING:
    from pa_osc.config.scenario import Scenario

__all__ = ["LAWS", "CaseRun", "case_scenario"]

LAWS = ("pd", "id")
"""The two laws: PD stabilization (eq. 15) and inverse-dynamics tracking (eq. 20)."""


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


def _us(seconds: float) -> float:
    return seconds * 1e6


class CaseRun:
    """One (N, law) case: its states, its QP data, and the samples timed so far."""

    def __init__(self, n: int, law: str, iterations: int, warmup: int, bare: bool = False) -> None:
        from pa_osc.core.pa2_kernel import pa2_kernel
        from pa_osc.core.projection import projector
        from pa_osc.core.qp import TorqueQP
        from pa_osc.core.step_work import StepArrays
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
        builder = TorqueQP(range(1, n), lower, upper, scenario.qp)
        self.problems = []
        for t, q, dq in zip(self.times, self.qs, self.dqs, strict=True):
            step = controller.step(t, q, dq)
            self.problems.append(builder.build(step.state.P, step.tau_osc))
        law_object = scenario.make_law()
        minverse = law_object.uses_inverse_inertia
        self.floor = Floor(scenario.robot, scenario.qp, builder.lower, builder.upper, minverse)
        self.controller = scenario.make_controller()
        self.full_controller = scenario.make_controller()
        robot, task = scenario.robot, scenario.task
        model, data = robot.model, robot.model.createData()
        perf = time.perf_counter

        def stage_split(t: float, q: np.ndarray, dq: np.ndarray) -> tuple[float, ...]:
            # the lean step's library calls one by one, on a pipeline of its own (same
            # warm-start path): terms, project, law, qp, and the rest (reference, record);
            # a PA² runs on floats: project and law are one kernel call, timed as "law"
            t0 = perf()
            q = np.array(q, dtype=float)
            dq = np.array(dq, dtype=float)
            M, C, x, Jx, dJx = robot.pinocchio_pass(data, q, dq)
            xx, xy, _ = x.tolist()
            Minv = pin.computeMinverse(model, data, q) if minverse else None
            t1 = perf()
            kernel = self.stage_kernel
            if kernel is not None:
                values = task.reference_values(t)
                t2 = perf()
                done = kernel(M, C, Jx, dJx, Minv, dq, xx, xy, values)
                t3 = perf()
                if done is not None:
                    self.stage_qp.solve(done[0], checked=True)
                    t4 = perf()
                    return t1 - t0, 0.0, t3 - t2, t4 - t3, t2 - t1
            P = projector(M)[0]
            J = Jx.dot(P)
            t2 = perf()
            ref = task.reference(t)
            arrays = StepArrays(q, dq, M, C, xx, xy, Jx, dJx, Minv, P, J)
            t3 = perf()
            tau = law_object.tau_osc_arrays(arrays, ref)
            t4 = perf()
            self.stage_qp.solve(self.stage_qp.build(P, tau))
            t5 = perf()
            return t1 - t0, t2 - t1, t4 - t3, t5 - t4, t3 - t2

        self.stage_split = stage_split
        self.stage_qp = TorqueQP(range(1, n), lower, upper, scenario.qp)
        self.stage_kernel = pa2_kernel(law_object, self.stage_qp, n)
        self.bare = (
            BareStep(
                robot,
                law,
                float(scenario.kp[0, 0]),
                float(scenario.kd[0, 0]),
                task,
                scenario.qp,
                lower,
                upper,
            )
            if bare
            else None
        )
        for k in range(min(warmup, len(self.times))):  # warm caches, untimed
            self.controller.torques(self.times[k], self.qs[k], self.dqs[k])
            self.full_controller.step(self.times[k], self.qs[k], self.dqs[k])
            self.floor(self.qs[k], self.dqs[k], self.problems[k].H, self.problems[k].g)
            stage_split(self.times[k], self.qs[k], self.dqs[k])
            if self.bare is not None:
                self.bare(self.times[k], self.qs[k], self.dqs[k])
        if self.bare is not None:
            self.bare.reset()
        self.controller.reset()
        self.full_controller.reset()
        self.floor.reset()
        self.stage_qp = TorqueQP(range(1, n), lower, upper, scenario.qp)
        self.stage_kernel = pa2_kernel(law_object, self.stage_qp, n)
        self.next = 0
        self.step_times: list[float] = []
        self.full_times: list[float] = []
        self.pin_times: list[float] = []
        self.qp_times: list[float] = []
        self.iterations: list[int] = []
        self.stage_times: dict[str, list[float]] = {name: [] for name in STAGES}
        self.bare_times: list[float] = []

    def sample(self, count: int) -> None:
        """Time the next ``count`` states: step, full step, floor, stages interleaved."""
        perf = time.perf_counter
        controller, full, floor, problems = (
            self.controller,
            self.full_controller,
            self.floor,
            self.problems,
        )
        stop = min(self.next + count, len(self.times))
        for k in range(self.next, stop):
            t, q, dq = self.times[k], self.qs[k], self.dqs[k]
            start = perf()
            controller.torques(t, q, dq)
            self.step_times.append(perf() - start)
            start = perf()
            result = full.step(t, q, dq)
            self.full_times.append(perf() - start)
            self.iterations.append(result.qp.iterations)
            pin_time, qp_time, _ = floor(q, dq, problems[k].H, problems[k].g)
            self.pin_times.append(pin_time)
            self.qp_times.append(qp_time)
            for name, value in zip(STAGES, self.stage_split(t, q, dq), strict=True):
                self.stage_times[name].append(value)
            if self.bare is not None:
                self.bare_times.append(self.bare(t, q, dq)[0])
        self.next = stop

    def timing(self) -> CaseTiming:
        """Medians and 99th percentiles of the samples so far, in [µs]."""
        floor_times = [a + b for a, b in zip(self.pin_times, self.qp_times, strict=True)]
        return CaseTiming(
            n=self.n,
            law=self.law,
            samples=len(self.step_times),
            step_median=_us(statistics.median(self.step_times)),
            step_p99=_us(float(np.percentile(self.step_times, 99))),
            floor_median=_us(statistics.median(floor_times)),
            floor_p99=_us(float(np.percentile(floor_times, 99))),
            pinocchio_median=_us(statistics.median(self.pin_times)),
            proxqp_median=_us(statistics.median(self.qp_times)),
            qp_iterations=float(np.mean(self.iterations)),
            stages={name: _us(statistics.median(v)) for name, v in self.stage_times.items()},
            full_step_median=_us(statistics.median(self.full_times)),
            bare_median=_us(statistics.median(self.bare_times)) if self.bare_times else math.nan,
        )
