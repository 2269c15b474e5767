"""The rig's random campaign on the twin: preflight, then the run, for random targets.

Two sets of seeded cases (issue 14): targets drawn uniformly by area in the reach
(10 % … 95 % of it) from the twin's default pose, and random start/target pairs (start
angles uniform, joints 2 and 3 inside 90 % of the envelope). Each case is planned by
:func:`~pa_osc.hardware.planning.plan_run`; a refused case is counted with its reason;
an accepted one is run on the emulated rig (lock-step, friction on, the rig's envelope)
with the planned task and law, and its final error (true angles) and fault recorded.

Run ``python -m pa_osc.tools.rig_campaign [RIG.yaml] [--cases 50] [--duration 10]``.
"""

from __future__ import annotations

import argparse
import math
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pa_osc.config.rig import RigConfig, load_rig
from pa_osc.core.tasks import SetPoint
from pa_osc.hardware.planning import plan_run
from pa_osc.hardware.session import open_session

__all__ = ["CaseResult", "draw_pair", "draw_target", "format_summary", "run_case"]


@dataclass(frozen=True)
class CaseResult:
    """One case of the campaign.

    Attributes:
        q0: start [rad]; target: (x, y) [m].
        accepted: preflight passed (the run was made).
        how: ``step``, ``minimum-jerk``, ``joint path`` or the refusal's kind.
        reason: the refusal's reason ("" when accepted).
        model_error: the model's final error [m] (accepted runs).
        twin_error: the twin's final error [m] from its true angles (accepted runs).
        fault: the twin run's fault kind, or "".
        preflight_time: wall time of the plan [s]; checked: model runs it took.
    """

    q0: tuple[float, ...]
    target: tuple[float, float]
    accepted: bool
    how: str
    reason: str
    model_error: float
    twin_error: float
    fault: str
    preflight_time: float
    checked: int

    def succeeded(self, tolerance: float) -> bool:
        """Accepted, no fault, and the twin ended within ``tolerance`` [m]."""
        return self.accepted and not self.fault and self.twin_error <= tolerance


def draw_target(config: RigConfig, rng: np.random.Generator) -> np.ndarray:
    """A target uniform by area in 10 %…95 % of the reach [m]."""
    outer = config.robot.reach()[1]
    radius = outer * math.sqrt(rng.uniform(0.1**2, 0.95**2))
    angle = rng.uniform(-math.pi, math.pi)
    return radius * np.array([math.cos(angle), math.sin(angle)])


def draw_pair(config: RigConfig, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A random start (joint 1 uniform, joints 2, 3 in 90 % of the envelope) and target."""
    lower = np.array(config.safety.position_lower)
    upper = np.array(config.safety.position_upper)
    q0 = np.concatenate([[rng.uniform(-math.pi, math.pi)], 0.9 * rng.uniform(lower[1:], upper[1:])])
    return q0, draw_target(config, rng)


def _how(plan: object) -> str:
    task = type(plan.accepted.task).__name__  # type: ignore[attr-defined]
    return {"SetPoint": "step", "MinimumJerk": "minimum-jerk", "JointPathTask": "joint path"}.get(
        task, task
    )


def run_case(config: RigConfig, q0: np.ndarray, target: np.ndarray, duration: float) -> CaseResult:
    """Plan one case and, when accepted, run it on the twin."""
    plan = plan_run(config, [float(v) for v in q0], SetPoint(target), duration, suggest=False)
    base = (tuple(float(v) for v in q0), (float(target[0]), float(target[1])))
    if plan.accepted is None:
        v = plan.requested
        return CaseResult(
            *base, False, v.kind, v.reason, math.nan, math.nan, "", plan.elapsed, plan.checked
        )
    accepted = plan.accepted
    start = [float(v) for v in q0]
    with open_session(config, emulate=True, stepped=True, q0=start, out=lambda _: None) as session:
        result = session.runner.run(
            base[1], duration, task=accepted.task, law=accepted.law, realtime_priority=False
        )
        q_true = session.twin.q.copy()
    x = config.robot.ee_position(q_true)
    twin_error = float(np.hypot(*(np.asarray(target) - x)))
    fault = result.fault.kind.value if result.fault is not None else ""
    return CaseResult(
        *base, True, _how(plan), "", accepted.final_error, twin_error, str(fault),
        plan.elapsed, plan.checked,
    )  # fmt: skip


def format_summary(name: str, cases: list[CaseResult], tolerance: float) -> str:
    """Accepted / refused / succeeded, refusal kinds, model-vs-twin, preflight times."""
    accepted = [c for c in cases if c.accepted]
    refused = [c for c in cases if not c.accepted]
    good = [c for c in cases if c.succeeded(tolerance)]
    faults = [c for c in accepted if c.fault]
    misses = [c for c in accepted if not c.fault and not c.twin_error <= tolerance]
    kinds = Counter(c.how for c in refused)
    hows = Counter(c.how for c in accepted)
    gap = [abs(c.model_error - c.twin_error) for c in accepted]
    times = [c.preflight_time / max(c.checked, 1) for c in cases]
    lines = [
        f"{name}: {len(cases)} cases: {len(accepted)} accepted ({dict(hows)}), "
        f"{len(refused)} refused ({dict(kinds)}), {len(good)} ended within "
        f"{tolerance * 1e3:g} mm ({100 * len(good) / max(len(cases), 1):.0f} %); "
        f"accepted runs with a safety stop: {len(faults)}; accepted beyond the tolerance: "
        f"{len(misses)}",
        f"  |model − twin| final error: max {max(gap, default=math.nan) * 1e3:.2f} mm, "
        f"median {float(np.median(gap)) * 1e3 if gap else math.nan:.2f} mm",
        f"  preflight: {float(np.median(times)):.3f} s per model run (median), "
        f"{float(np.median([c.preflight_time for c in cases])):.2f} s per case (median), "
        f"{max(c.preflight_time for c in cases):.1f} s worst",
    ]
    for c in refused[:50]:
        lines.append(f"  refused ({c.target[0]:+.3f}, {c.target[1]:+.3f}): {c.reason}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """The two 50-case campaigns of issue 14 (seeded), printed."""
    parser = argparse.ArgumentParser(prog="python -m pa_osc.tools.rig_campaign")
    parser.add_argument("rig", nargs="?", type=Path, default=Path("configs/rigs/pa2_rig.yaml"))
    parser.add_argument("--cases", type=int, default=50)
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--seed", type=int, default=14)
    parser.add_argument("--only", choices=["default", "pairs"])
    args = parser.parse_args(argv)
    config = load_rig(args.rig)
    tol = config.preflight.tolerance
    q_default = np.array(config.emulator.q0)
    start = time.perf_counter()
    if args.only != "pairs":
        rng = np.random.default_rng(args.seed)
        cases = [
            run_case(config, q_default, draw_target(config, rng), args.duration)
            for _ in range(args.cases)
        ]
        print(format_summary("targets from the default pose", cases, tol), flush=True)
    if args.only != "default":
        rng = np.random.default_rng(args.seed + 1)
        pairs = [draw_pair(config, rng) for _ in range(args.cases)]
        cases = [run_case(config, q0, target, args.duration) for q0, target in pairs]
        print(format_summary("random start/target pairs", cases, tol), flush=True)
    print(f"wall {time.perf_counter() - start:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
