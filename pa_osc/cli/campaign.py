"""``pa-osc campaign``: the random campaign (seeded random arms, starts and set-points)."""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
from pathlib import Path
from typing import Any

from pa_osc.cli.arguments import bounded_int

NULL_SPACE_FORMS = ("plain", "dissipative")
"""The choices of --null-space-form: :data:`pa_osc.core.laws.NULL_SPACE_FORMS`, written out
so that the CLI's start imports no numerics (a test checks they agree)."""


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
    parser.add_argument(
        "--null-space-form", choices=NULL_SPACE_FORMS, default=NULL_SPACE_FORMS[0],
        help="the ID law's null-space damping: plain, q̈0 = −k_n q̇ (default), or "
        "dissipative, q̈0 = −k_n q̇ − M̄⁻¹ Ḃ (q̇ − ½ N q̇)",
    )  # fmt: skip
    parser.add_argument("--json", type=Path, metavar="PATH", help="write every case as JSON")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the campaign, print the summary, optionally write the JSON; 1 if any case failed."""
    from pa_osc.config.outputs import check_output
    from pa_osc.signals import exit_code, signal_name
    from pa_osc.tools.campaign import iter_campaign

    if args.json is not None:
        check_output(args.json, what="the campaign JSON", suffixes=(".json",))
    outcomes: list[Any] = []
    try:
        for outcome in iter_campaign(
            args.cases, seed=args.seed, workers=args.workers, null_space_form=args.null_space_form
        ):
            outcomes.append(outcome)
    except KeyboardInterrupt as stop:  # Ctrl-C, SIGTERM, SIGHUP: report the cases run
        if outcomes:
            _report(outcomes, args)
        with contextlib.suppress(OSError):
            where = f"; they are in {args.json}" if args.json and outcomes else ""
            print(
                f"pa-osc campaign: stopped by {signal_name(stop)} after {len(outcomes)} of "
                f"{args.cases} cases{where}",
                file=sys.stderr,
            )
        return exit_code(stop)
    return 1 if _report(outcomes, args)["exceptions"] else 0


def _report(outcomes: list[Any], args: argparse.Namespace) -> dict[str, Any]:
    """Print the summary of ``outcomes``, write it as JSON with --json; the summary data."""
    from pa_osc.config.outputs import write_with_fallback
    from pa_osc.tools.campaign import format_summary, summary

    print(format_summary(outcomes))
    data = summary(outcomes)
    if args.json is not None:
        payload = json.dumps(data, indent=2, allow_nan=True) + "\n"
        if not write_with_fallback(args.json, payload.encode()).fell_back:
            print(f"wrote {args.json}", file=sys.stderr)
    return data
