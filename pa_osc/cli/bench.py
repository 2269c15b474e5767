"""``pa-osc bench``: control-step timings against the Pinocchio + ProxQP floor, and a rollout."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

QUICK_ITERATIONS = 300
"""Timed steps per case with ``--quick``."""
QUICK_ROLLOUT_DURATION = 2.0
"""Simulated seconds of the rollout with ``--quick`` [s]."""


def register(subparsers: Any) -> None:
    """Add the ``bench`` subcommand."""
    parser = subparsers.add_parser(
        "bench",
        help="time the control step against its Pinocchio + ProxQP floor, and a rollout",
        description="Time one full control step (terms, projection, law, QP) for N = 3, 4, "
        "10, 30 and both laws, next to the floor (the same Pinocchio and ProxQP calls "
        "alone, measured in the same run at the same states), and the wall time of the "
        "20 s PA² stabilization rollout at 1 kHz. Prints Markdown tables; --json writes "
        "the numbers. Times are this machine's.",
    )
    parser.add_argument(
        "--iterations",
        type=int,
        default=None,
        metavar="K",
        help="timed control steps per case (default 2000, or 300 with --quick)",
    )
    parser.add_argument("--json", type=Path, metavar="PATH", help="write the report as JSON")
    parser.add_argument(
        "--quick",
        action="store_true",
        help="fewer steps and a 2 s rollout run once: a smoke run, not a measurement",
    )
    parser.add_argument(
        "--sizes",
        default="3,4,10,30",
        help="comma-separated joint counts N (default 3,4,10,30)",
    )
    parser.add_argument(
        "--scenario",
        default=None,
        help="scenario of the rollout timing: a shipped name or a YAML path "
        "(default pa2_stabilization); checked before any timing",
    )
    parser.add_argument(
        "--repeats", type=int, default=3, help="complete rollouts timed (default 3)"
    )
    parser.add_argument(
        "--bare",
        action="store_true",
        help="also time the bare step of each case: the floor's calls plus the fewest "
        "numpy operations the law needs (no checks, polish or diagnostics), a lower bound "
        "for the step",
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Measure, print the tables, optionally write the JSON."""
    from pa_osc.config.io import atomic_write_text
    from pa_osc.errors import ConfigError
    from pa_osc.tools import bench
    from pa_osc.tools.bench_report import format_table

    try:
        sizes = tuple(int(item) for item in str(args.sizes).split(",") if item.strip())
    except ValueError:
        raise ConfigError(f"--sizes must be comma-separated integers, got {args.sizes!r}") from None
    if not sizes or min(sizes) < 3:
        raise ConfigError(f"--sizes needs joint counts N ≥ 3, got {args.sizes!r}")
    iterations = args.iterations
    if iterations is None:
        iterations = QUICK_ITERATIONS if args.quick else 2000
    if iterations < 1:
        raise ConfigError(f"--iterations must be ≥ 1, got {iterations}")
    # the rollout's scenario first: a bad --scenario fails before minutes of timing
    scenario = bench.REFERENCE_ROLLOUT if args.scenario is None else args.scenario
    bench.rollout_scenario(scenario)  # an empty --scenario is refused, not the default
    report = bench.run(
        iterations,
        sizes=sizes,
        rollout_path=scenario,
        rollout_repeats=1 if args.quick else max(1, args.repeats),
        rollout_duration=QUICK_ROLLOUT_DURATION if args.quick else None,
        progress=lambda message: print(f"bench: {message}", file=sys.stderr, flush=True),
        bare=bool(args.bare),
    )
    print(format_table(report))
    if args.json is not None:
        atomic_write_text(args.json, report.to_json() + "\n")
        print(f"wrote {args.json}")
    return 0
