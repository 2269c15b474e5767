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
    parser.add_argument(
        "--plot", type=Path, help="write the paper-style figure here (.png, .svg or .pdf)"
    )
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


FIGURE_SUFFIXES = (".png", ".svg", ".pdf")


def rollout_bytes(steps: int, n: int) -> int:
    """Memory of a rollout of ``steps`` rows for N = ``n`` joints [bytes].

    Every channel of :data:`pa_osc.simulation.rollout.CHANNELS` counted at 8 bytes a
    column: t, q, q̇, u, τ_osc, x, x_d, ‖e‖, p1, σ_min, QP iterations and status,
    saturation, step time.
    """
    columns = 1 + n + n + (n - 1) + n + 2 + 2 + 1 + 1 + 1 + 1 + 1 + (n - 1) + 1
    return int(steps) * columns * 8


def check_memory(scenario: Any) -> None:
    """Refuse a scenario whose rollout would not fit in memory, before allocating it.

    Raises:
        ConfigError: with the estimate, the limit and the longest duration that fits.
    """
    from pa_osc.config.budget import check_memory as check
    from pa_osc.config.budget import memory_limit, size_text

    need = rollout_bytes(scenario.steps + 1, scenario.robot.n)
    longest = memory_limit() / (rollout_bytes(1, scenario.robot.n) / scenario.dt)
    check(
        need,
        what=f"duration {scenario.duration:g} s at dt = {scenario.dt:g} s is "
        f"{scenario.steps + 1:.3g} steps, a {size_text(need)} rollout: it",
        fix=f"give --duration {longest:.3g} or less, or a larger dt",
    )


def summary_lines(rollout: Any) -> list[str]:
    """The printed summary of a rollout."""
    import numpy as np

    from pa_osc.simulation.diagnosis import reported_error

    limits = rollout.meta.get("torque_limits") or [[], []]
    u_max = rollout.max_abs_u()
    torques = ", ".join(
        f"u{j + 2} {u:.3f}/{lim:g}" for j, (u, lim) in enumerate(zip(u_max, limits[1], strict=True))
    )
    saturated = 100.0 * float(np.mean(np.any(rollout.saturated, axis=1)))
    window = min(5.0, float(rollout.t[-1] - rollout.t[0]) / 4)
    steady = rollout.max_error_over_last(window)
    at = reported_error(rollout, 10.0)
    when = f"at the end ({at.time:.3g} s)" if at.at_end else f"at {at.time:g} s"
    return [
        f"scenario {rollout.meta.get('scenario')}: {len(rollout) - 1} steps of "
        f"{rollout.meta.get('dt')} s, law {rollout.meta.get('law')}, "
        f"QP {rollout.meta.get('qp_mode')} "
        f"(r = {rollout.meta.get('r')})",
        f"  error: start {rollout.err[0]:.3e} m, {when} {at.error:.3e} m, "
        f"final {rollout.final_error():.3e} m, max over the last {window:.3g} s {steady:.3e} m",
        f"  max |u| / limit [N·m]: {torques}; saturated {saturated:.1f}% of steps",
        f"  max |p1| drift: {rollout.max_abs_p1():.2e} kg·m²/s;  "
        f"min σ(J): {rollout.sigma_min.min():.3e}",
        f"  control step: median {1e6 * float(np.median(rollout.step_time)):.0f} µs, "
        f"QP iterations median {float(np.median(rollout.qp_iters)):.0f}; "
        f"wall time {rollout.meta.get('wall_time', 0.0):.2f} s",
    ]


def check_outputs(args: argparse.Namespace) -> None:
    """Refuse --out, --plot and --html paths that cannot be written, before any work."""
    from pa_osc.config.outputs import check_output

    inputs = (getattr(args, "scenario", None),)
    if args.out is not None:
        check_output(args.out, what="--out rollout", suffixes=(".npz",), inputs=inputs)
    if args.plot is not None:
        check_output(args.plot, what="--plot figure", suffixes=FIGURE_SUFFIXES, inputs=inputs)
    if getattr(args, "html", None):
        check_output(args.html, what="--html replay", suffixes=(".html",), inputs=inputs)


def _counting_plant(robot: Any) -> Any:
    """The default plant, counting its steps: the time of a failed control step is known."""
    import numpy as np

    from pa_osc.simulation.plant import Plant

    class CountingPlant(Plant):
        steps = 0

        def step(
            self, q: np.ndarray, dq: np.ndarray, u: np.ndarray, dt: float, substeps: int = 1
        ) -> tuple[np.ndarray, np.ndarray]:
            self.steps += 1
            return super().step(q, dq, u, dt, substeps)

    return CountingPlant(robot)


def _failed(exc: BaseException, when: float | None) -> int:
    """The one line of a simulation that raised; exit status 1."""
    import sys

    when = getattr(exc, "t", when)
    at = f" at t = {float(when):.4g} s" if isinstance(when, (int, float)) else ""
    print(
        f"pa-osc simulate: error: the run failed{at}: {type(exc).__name__}: {exc}",
        file=sys.stderr,
    )
    return 1


def _stopped(stop: Any, args: argparse.Namespace) -> int:
    """A run stopped by a signal: save the rows computed (with --out), one line, 128 + n."""
    import contextlib
    import sys

    from pa_osc.signals import exit_code, signal_name

    rollout = stop.partial
    saved = ""
    if args.out is not None and len(rollout):
        written = rollout.save_with_fallback(args.out)  # a fallback is named by cli.main
        saved = f"; the {len(rollout)} rows computed are in {written.path}"
    when = f" at t = {float(rollout.t[-1]):.4g} s" if len(rollout) else ""
    with contextlib.suppress(OSError):  # after SIGHUP the terminal may be gone
        print(f"pa-osc simulate: stopped by {signal_name(stop)}{when}{saved}", file=sys.stderr)
    return int(exit_code(stop))


def run_simulate(args: argparse.Namespace) -> int:
    """Check the outputs, load, simulate, summarize, save, plot, replay.

    Exit status 0, 1 when the run failed (the partial rollout is still saved with
    ``--out``), 2 for bad input (raised as a PaOscError, printed by :func:`pa_osc.cli.main`).
    """
    import sys
    import warnings

    import numpy as np

    from pa_osc.config.reference import resolve
    from pa_osc.config.scenario import Scenario
    from pa_osc.errors import PaOscError
    from pa_osc.signals import Interrupted
    from pa_osc.simulation.diagnosis import divergence, failure, momentum_drift
    from pa_osc.simulation.simulate import SingularityWarning, simulate

    if getattr(args, "html", None) or getattr(args, "viz", False):
        from pa_osc.cli.extras import require

        require("viz", "--html" if getattr(args, "html", None) else "--viz")
    check_outputs(args)
    scenario = Scenario.from_yaml(resolve(args.scenario, "scenarios"))
    if not scenario.robot.planar_chain:
        return _run_cyclic(scenario, args)
    scenario = _prepared(scenario, args, scenario.robot.n)
    progress = not args.no_progress and sys.stderr.isatty()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", SingularityWarning)
        plant = _counting_plant(scenario.robot)
        try:
            rollout = simulate(scenario, plant=plant, progress=progress)
        except Interrupted as stop:
            return _stopped(stop, args)
        except (PaOscError, ArithmeticError, np.linalg.LinAlgError) as exc:
            return _failed(exc, plant.steps * scenario.dt)
    failed = failure(rollout)
    good = rollout.first_nonfinite()
    shown = rollout.head(good) if good else rollout
    if len(shown):
        for line in summary_lines(shown):
            print(line)
    for warning in caught:
        if issubclass(warning.category, SingularityWarning):
            print(f"  warning: {warning.message}")
    for message in (divergence(rollout), momentum_drift(rollout)):
        if message:
            print(f"  warning: {message}")
    if args.out is not None:
        _save(rollout, args.out)
    if failed:
        print(f"pa-osc simulate: error: {failed}", file=sys.stderr)
        return 1
    if args.plot is not None:
        _plot(rollout, args.plot, scenario.description)
    if hasattr(args, "viz"):
        from pa_osc.cli.viz_args import run_viz_from_args

        return run_viz_from_args(rollout, args)
    return 0


def _prepared(scenario: Any, args: argparse.Namespace, n: int) -> Any:
    """The scenario with --duration/--mode applied, its memory and replay size checked."""
    overrides: dict[str, Any] = {}
    if args.duration is not None:
        overrides["duration"] = args.duration
    if args.mode is not None:
        overrides["mode"] = args.mode
    if overrides:
        scenario = scenario.with_overrides(**overrides)
    check_memory(scenario)
    if getattr(args, "html", None) or getattr(args, "viz", False):
        from pa_osc.cli.viz_args import check_frames

        check_frames(scenario.duration, n, args)
    return scenario


def _run_cyclic(scenario: Any, args: argparse.Namespace) -> int:
    """``simulate`` for a floating-base (cyclic) scenario: summary, --out, --plot, replays."""
    import sys

    from pa_osc.signals import Interrupted
    from pa_osc.simulation.diagnosis import failure
    from pa_osc.simulation.simulate import simulate

    scenario = _prepared(scenario, args, scenario.robot.nq)
    try:
        rollout = simulate(scenario)
    except Interrupted as stop:
        return _stopped(stop, args)
    for line in cyclic_summary_lines(rollout):
        print(line)
    if args.out is not None:
        _save(rollout, args.out)
    failed = failure(rollout)
    if failed:
        print(f"pa-osc simulate: error: {failed}", file=sys.stderr)
        return 1
    if args.plot is not None:
        _plot(rollout, args.plot, scenario.description)
    if hasattr(args, "viz"):
        from pa_osc.cli.viz_args import run_viz_from_args

        return run_viz_from_args(rollout, args)
    return 0


def cyclic_summary_lines(rollout: Any) -> list[str]:
    """The printed summary of a floating-base (cyclic) rollout."""
    import numpy as np

    meta = rollout.meta
    limits = meta.get("torque_limits") or [[], []]
    ratio = float(np.max(rollout.max_abs_u() / np.asarray(limits[1]))) if len(rollout) else 0.0
    momentum = float(np.abs(rollout.extra["centroidal_momentum"]).max())
    pose = rollout.extra["base_pose"]
    drift = float(np.linalg.norm(pose[-1, :3] - pose[0, :3]))
    window = min(2.0, float(rollout.t[-1] - rollout.t[0]) / 4)
    steady = rollout.max_error_over_last(window)
    return [
        f"scenario {meta.get('scenario')}: {len(rollout) - 1} steps of {meta.get('dt')} s, "
        f"base {meta.get('base')} (k = {meta.get('k')}), law {meta.get('law')}, "
        f"QP {meta.get('qp_mode')}",
        f"  error: start {rollout.err[0]:.3e} m, final {rollout.final_error():.3e} m, "
        f"max over the last {window:.3g} s {steady:.3e} m",
        f"  max |u|/limit {ratio:.3f}; saturated "
        f"{100.0 * float(np.mean(np.any(rollout.saturated, axis=1))):.1f}% of steps",
        f"  max |S M v| {rollout.max_abs_p1():.2e}; max |centroidal momentum| "
        f"(Pinocchio) {momentum:.2e}; base moved {drift:.3g} m",
        f"  control step: median {1e6 * float(np.median(rollout.step_time)):.0f} µs; "
        f"wall time {meta.get('wall_time', 0.0):.2f} s",
    ]


def _save(rollout: Any, path: Path) -> None:
    written = rollout.save_with_fallback(path)  # a fallback is reported by pa_osc.cli.main
    if not written.fell_back:
        print(f"wrote {written.path}")


def _plot(rollout: Any, path: Path, description: str = "") -> None:
    from pa_osc.config.outputs import write_with_fallback
    from pa_osc.viz.plots import figure_bytes, plot_rollout

    figure = plot_rollout(rollout, description=description)
    written = write_with_fallback(path, figure_bytes(figure, path.suffix))
    if not written.fell_back:  # a fallback is reported by pa_osc.cli.main
        print(f"wrote {written.path}")
