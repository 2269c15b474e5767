"""``pa-osc simulate``: one scenario, its summary, figure and replay (``paper`` is in cli.paper)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def register(subparsers: Any) -> None:
    """Add the ``simulate`` subcommand."""
    parser = subparsers.add_parser(
        "simulate",
        help="run a scenario against the true plant; summary, figure, replay",
        description="Simulate SCENARIO.yaml in closed loop against the original dynamics "
        "(ABA, RK4, zero-order hold) and print a summary.",
    )
    parser.add_argument(
        "scenario",
        help="scenario YAML, or the name of a shipped one (e.g. pa2_stabilization)",
    )
    parser.add_argument("--out", type=Path, help="save the rollout here (.npz)")
    parser.add_argument("--plot", type=Path, help="write the paper-style figure here (.png)")
    parser.add_argument("--duration", type=float, help="override the duration [s]")
    parser.add_argument("--mode", choices=["paper", "exact"], help="override the QP mode")
    parser.add_argument(
        "--no-progress", action="store_true", help="no progress bar (it shows on a terminal)"
    )
    _add_viz_arguments(parser)
    parser.set_defaults(func=run_simulate)


def _add_viz_arguments(parser: argparse.ArgumentParser) -> None:
    from pa_osc.cli.viz_args import add_viz_arguments

    add_viz_arguments(parser)


def summary_lines(rollout: Any) -> list[str]:
    """The printed summary of a rollout."""
    import numpy as np

    limits = rollout.meta.get("torque_limits") or [[], []]
    u_max = rollout.max_abs_u()
    torques = ", ".join(
        f"u{j + 2} {u:.3f}/{lim:g}" for j, (u, lim) in enumerate(zip(u_max, limits[1], strict=True))
    )
    saturated = 100.0 * float(np.mean(np.any(rollout.saturated, axis=1)))
    steady = rollout.max_error_over_last(min(5.0, float(rollout.t[-1]) / 4))
    return [
        f"scenario {rollout.meta.get('scenario')}: {len(rollout) - 1} steps of "
        f"{rollout.meta.get('dt')} s, law {rollout.meta.get('law')}, "
        f"QP {rollout.meta.get('qp_mode')} "
        f"(r = {rollout.meta.get('r')})",
        f"  error: start {rollout.err[0]:.3e} m, at 10 s {rollout.error_at(10.0):.3e} m, "
        f"final {rollout.final_error():.3e} m, steady (max over last quarter ≤ 5 s) {steady:.3e} m",
        f"  max |u| / limit [N·m]: {torques}; saturated {saturated:.1f}% of steps",
        f"  max |p1| drift: {rollout.max_abs_p1():.2e} kg·m²/s;  "
        f"min σ(J): {rollout.sigma_min.min():.3e}",
        f"  control step: median {1e6 * float(np.median(rollout.step_time)):.0f} µs, "
        f"QP iterations median {float(np.median(rollout.qp_iters)):.0f}; "
        f"wall time {rollout.meta.get('wall_time', 0.0):.2f} s",
    ]


def run_simulate(args: argparse.Namespace) -> int:
    """Load, simulate, summarize, save, plot, replay."""
    import sys
    import warnings

    from pa_osc.config.reference import resolve
    from pa_osc.config.scenario import Scenario
    from pa_osc.simulation.simulate import SingularityWarning, simulate

    scenario = Scenario.from_yaml(resolve(args.scenario, "scenarios"))
    overrides: dict[str, Any] = {}
    if args.duration is not None:
        overrides["duration"] = args.duration
    if args.mode is not None:
        overrides["mode"] = args.mode
    if overrides:
        scenario = scenario.with_overrides(**overrides)
    progress = not args.no_progress and sys.stderr.isatty()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", SingularityWarning)
        rollout = simulate(scenario, progress=progress)
    for line in summary_lines(rollout):
        print(line)
    for warning in caught:
        if issubclass(warning.category, SingularityWarning):
            print(f"  warning: {warning.message}")
    if args.out is not None:
        rollout.save(args.out)
        print(f"wrote {args.out}")
    if args.plot is not None:
        from pa_osc.viz.plots import plot_rollout

        plot_rollout(rollout, args.plot)
        print(f"wrote {args.plot}")
    if hasattr(args, "viz"):
        from pa_osc.cli.viz_args import run_viz_from_args

        run_viz_from_args(rollout, args)
    return 0


def __getattr__(name: str) -> object:
    if name == "run_paper":  # moved to pa_osc.cli.paper; the old path keeps working
        from pa_osc.cli.paper import run_paper

        return run_paper
    raise AttributeError(f"module 'pa_osc.cli.simulate' has no attribute {name!r}")
