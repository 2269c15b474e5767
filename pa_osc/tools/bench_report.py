"""The benchmark's results as value objects, JSON and Markdown tables (``pa-osc bench``)."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import platform
import statistics
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["STAGES", "BenchReport", "CaseTiming", "RolloutTiming", "format_table", "machine_info"]

STAGES = ("terms", "project", "law", "qp", "rest")
"""The stages of the lean step, in order; "rest" is the step's time outside the other four."""


@dataclass(frozen=True)
class CaseTiming:
    """Timings of one (N, law) case, in [µs] per control step.

    Attributes:
        n: number of joints N.
        law: ``"pd"`` or ``"id"``.
        samples: timed control steps (and as many floor samples).
        step_median: median wall time of one lean control step
            (:meth:`~pa_osc.core.controller.OperationalSpaceController.torques`).
        step_p99: its 99th percentile.
        floor_median: median wall time of the step's Pinocchio + ProxQP calls alone.
        floor_p99: its 99th percentile.
        pinocchio_median: median of the Pinocchio part of the floor.
        proxqp_median: median of the ProxQP part of the floor.
        qp_iterations: mean ProxQP iterations per step.
        stages: median time of each stage of the lean step (see :data:`STAGES`).
        full_step_median: median wall time of the step with every diagnostic
            (:meth:`~pa_osc.core.controller.OperationalSpaceController.step`).
        bare_median: median wall time of the bare step
            (:class:`~pa_osc.tools.bench_bare.BareStep`), NaN when not measured.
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
    full_step_median: float = math.nan
    bare_median: float = math.nan

    @property
    def ratio(self) -> float:
        """median(step) / median(floor)."""
        return self.step_median / self.floor_median

    @property
    def full_ratio(self) -> float:
        """median(full step) / median(floor)."""
        return self.full_step_median / self.floor_median

    @property
    def bare_ratio(self) -> float:
        """median(bare step) / median(floor) (NaN when the bare step was not measured)."""
        return self.bare_median / self.floor_median

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready mapping (times in µs; the bare step's None when not measured)."""
        fields = {**dataclasses.asdict(self), "ratio": self.ratio, "full_ratio": self.full_ratio}
        measured = math.isfinite(self.bare_median)
        fields["bare_median"] = self.bare_median if measured else None
        fields["bare_ratio"] = self.bare_ratio if measured else None
        return fields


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


def format_table(report: BenchReport) -> str:
    """The report as Markdown tables: per-case timings, stage split, the rollout."""
    machine = report.machine
    load = machine.get("load_average")
    load_text = f"; load average {load[0]:.2f}" if load else ""
    lines = [
        f"machine: {machine['cpu']} ({machine['cores']} cores), "
        f"Python {machine['python']}, numpy {machine['numpy']}, "
        f"Pinocchio {machine['pinocchio']}, ProxSuite {machine['proxsuite']}{load_text}; "
        f"{report.iterations} steps per case; times in µs on this machine; "
        "step = torques() (the lean step), full step = step() (with its diagnostics)",
        "",
        "| N | law | step median [µs] | step p99 [µs] | floor median [µs] | floor p99 [µs] "
        "| ratio | full step median [µs] | full ratio | Pinocchio [µs] | ProxQP [µs] "
        "| QP iters |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for c in report.cases:
        lines.append(
            f"| {c.n} | {c.law} | {c.step_median:.1f} | {c.step_p99:.1f} | "
            f"{c.floor_median:.1f} | {c.floor_p99:.1f} | {c.ratio:.2f}× | "
            f"{c.full_step_median:.1f} | {c.full_ratio:.2f}× | "
            f"{c.pinocchio_median:.1f} | {c.proxqp_median:.1f} | {c.qp_iterations:.1f} |"
        )
    lines += [
        "",
        "| N | law | " + " | ".join(f"{name} [µs]" for name in STAGES) + " |",
        "|---|---|" + "---|" * len(STAGES),
    ]
    for c in report.cases:
        cells = " | ".join(f"{c.stages.get(name, math.nan):.1f}" for name in STAGES)
        lines.append(f"| {c.n} | {c.law} | {cells} |")
    bare = [c for c in report.cases if math.isfinite(c.bare_median)]
    if bare:
        lines += [
            "",
            "| N | law | bare step [µs] | bare ratio | step − bare [µs] |",
            "|---|---|---|---|---|",
        ]
        lines += [
            f"| {c.n} | {c.law} | {c.bare_median:.1f} | {c.bare_ratio:.2f}× | "
            f"{c.step_median - c.bare_median:.1f} |"
            for c in bare
        ]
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
