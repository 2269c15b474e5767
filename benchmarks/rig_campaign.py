"""The rig's random campaign on the twin: preflight, then the run, for random targets.

Two sets of seeded cases: targets drawn uniformly by area in the reach
(10 % … 95 % of it) from the twin's default pose, and random start/target pairs (start
angles uniform, joints 2 and 3 inside 90 % of the envelope). Each case is planned by
:func:`~pa_osc.hardware.planning.plan_run`; a refused case is counted with its reason;
an accepted one is run on the emulated rig (lock-step, friction on, the rig's envelope)
with the planned task and law, and its final error (true angles) and fault recorded.

Run ``python -m benchmarks.rig_campaign [RIG.yaml] [--cases 50] [--duration 10]``.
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

__all__ = [
    "CaseResult",
    "draw_pair",
    "draw_target",
    "format_summary",
    "reach_map",
    "run_case",
]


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


def reach_map(
    config: RigConfig,
    q0: np.ndarray,
    path: Path,
    cases: list[CaseResult] | None = None,
    points: int = 21,
) -> tuple[Path, float]:
    """Draw what is reachable from ``q0``: the angle gap of the best two-segment motors'
    path to each target of a grid over the disk, with the campaign's outcomes on top.

    The gap (:func:`~pa_osc.hardware.joint_paths.angle_gap`) is how far about the base
    the end effector would still be from the target when the arm, moved inside the
    envelope, reaches the target's radius: below ``RESIDUAL_MAX`` the planner can close
    it; far above it, no path of that kind gets there from this start.

    Returns:
        The path written and the share of the grid's targets with a gap ≤ ``RESIDUAL_MAX``.
    """
    import io

    from matplotlib.figure import Figure
    from matplotlib.patches import Circle

    from pa_osc.config.io import atomic_write_bytes
    from pa_osc.hardware.joint_paths import RESIDUAL_MAX, angle_gap

    outer = config.robot.reach()[1]
    axis = np.linspace(-outer, outer, points)
    gap = np.full((points, points), np.nan)
    for i, y in enumerate(axis):
        for j, x in enumerate(axis):
            if 0.05 * outer < math.hypot(x, y) < 0.97 * outer:
                gap[i, j] = min(angle_gap(config, q0, np.array([x, y])), math.pi)
    inside = gap[np.isfinite(gap)]
    share = float(np.mean(inside <= RESIDUAL_MAX)) if inside.size else math.nan
    fig = Figure(figsize=(7, 6), layout="constrained")
    ax = fig.subplots()
    mesh = ax.pcolormesh(axis, axis, gap, cmap="viridis_r", shading="nearest", vmin=0, vmax=math.pi)
    fig.colorbar(mesh, ax=ax, label="angle gap about the base [rad]")
    ax.contour(axis, axis, gap, levels=[RESIDUAL_MAX], colors="w", linewidths=1.5)
    x0 = config.robot.ee_position(q0)
    ax.plot(*x0, "w*", ms=14, mec="k", label="start (end effector)")
    if cases:
        tol = config.preflight.tolerance
        good = np.array([c.target for c in cases if c.succeeded(tol)]).reshape(-1, 2)
        bad = np.array([c.target for c in cases if not c.succeeded(tol)]).reshape(-1, 2)
        ax.plot(good[:, 0], good[:, 1], "o", mfc="lime", mec="k", label="accepted, within tol.")
        ax.plot(bad[:, 0], bad[:, 1], "x", c="r", mew=2, label="refused by preflight")
    ax.add_patch(Circle((0, 0), outer, fill=False))
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    q = ", ".join(f"{v:.2f}" for v in q0)
    ax.set_title(
        f"from q0 = [{q}] rad: gap ≤ {RESIDUAL_MAX} rad (white) on {share:.0%} of the disk"
    )
    ax.legend(loc="lower left", fontsize=8)
    buffer = io.BytesIO()
    fig.savefig(buffer, format=path.suffix.lstrip(".") or "png", dpi=110)
    atomic_write_bytes(path, buffer.getvalue())
    return path, share


def main(argv: list[str] | None = None) -> int:
    """The two seeded 50-case campaigns, printed."""
    parser = argparse.ArgumentParser(prog="python -m benchmarks.rig_campaign")
    parser.add_argument("rig", nargs="?", type=Path, default=Path("configs/rigs/pa2_rig.yaml"))
    parser.add_argument("--cases", type=int, default=50)
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--seed", type=int, default=14)
    parser.add_argument("--only", choices=["default", "pairs", "map"])
    parser.add_argument("--map", type=Path, help="draw what is reachable from the default pose")
    args = parser.parse_args(argv)
    config = load_rig(args.rig)
    tol = config.preflight.tolerance
    q_default = np.array(config.emulator.q0)
    start = time.perf_counter()
    if args.only == "map":
        written, share = reach_map(config, q_default, args.map or Path("rig-reach-map.png"))
        print(f"map written to {written}: gap ≤ 0.35 rad on {share:.0%} of the disk")
        return 0
    if args.only != "pairs":
        rng = np.random.default_rng(args.seed)
        cases = [
            run_case(config, q_default, draw_target(config, rng), args.duration)
            for _ in range(args.cases)
        ]
        print(format_summary("targets from the default pose", cases, tol), flush=True)
        if args.map is not None:
            written, share = reach_map(config, q_default, args.map, cases)
            print(f"map written to {written}: gap ≤ 0.35 rad on {share:.0%} of the disk")
    if args.only != "default":
        rng = np.random.default_rng(args.seed + 1)
        pairs = [draw_pair(config, rng) for _ in range(args.cases)]
        cases = [run_case(config, q0, target, args.duration) for q0, target in pairs]
        print(format_summary("random start/target pairs", cases, tol), flush=True)
    print(f"wall {time.perf_counter() - start:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
