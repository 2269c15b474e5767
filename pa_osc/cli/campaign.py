"""``pa-osc campaign``: the random campaign (seeded random arms, starts and set-points)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from pa_osc.cli.arguments import bounded_int


def register(subparsers: Any) -> None:
    """Add the ``campaign`` subcommand."""
    parser = subparsers.add_parser(
        "campaign",
        help="run the random campaign: seeded random arms, starts and set-points",
        description="Draw seeded random arms (N = 3…7, random masses, lengths, centres of "
        "mass and inertias), well-conditioned starts at rest and nearby reachable "
        "set-points; run the inverse-dynamics law in exact QP mode with loose torque "
        "limits against the true plant; print the cases run, the share converged to "
        "1e-6 m, the worst momentum drift, the worst ‖τ_osc‖ and every failure.",
    )
    parser.add_argument(
        "--cases", type=bounded_int(1, "the number of cases"), default=60, metavar="N",
        help="cases to run (default 60)",
    )  # fmt: skip
    parser.add_argument(
        "--seed", type=bounded_int(0, "the first case's seed"), default=0, metavar="S",
        help="seed of the first case; case i has seed S + i (default 0)",
    )  # fmt: skip
    parser.add_argument(
        "--workers", type=bounded_int(1, "the number of processes"), default=1, metavar="W",
        help="processes to run the cases in (default 1)",
    )  # fmt: skip
    parser.add_argument("--json", type=Path, metavar="PATH", help="write every case as JSON")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the campaign, print the summary, optionally write the JSON; 1 if any case failed."""
    from pa_osc.config.io import atomic_write_text
    from pa_osc.config.outputs import check_output
    from pa_osc.tools.campaign import format_summary, run_campaign, summary

    if args.json is not None:
        check_output(args.json, what="the campaign JSON", suffixes=(".json",))
    outcomes = run_campaign(args.cases, seed=args.seed, workers=args.workers)
    print(format_summary(outcomes))
    data = summary(outcomes)
    if args.json is not None:
        atomic_write_text(args.json, json.dumps(data, indent=2, allow_nan=True) + "\n")
        print(f"wrote {args.json}", file=sys.stderr)
    return 1 if data["exceptions"] else 0
