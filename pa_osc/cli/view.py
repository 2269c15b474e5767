"""``pa-osc view``: replay a saved rollout or rig log in Meshcat, live or as an HTML file."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def register(subparsers: Any) -> None:
    """Add the ``view`` subcommand."""
    from pa_osc.cli.viz_args import add_viz_arguments

    parser = subparsers.add_parser(
        "view",
        help="replay a saved rollout (.npz) in Meshcat",
        description="Replay a rollout or rig log written by `pa-osc simulate --out` or "
        "`pa-osc rig`: serve it to the browser (--viz, the default) and/or write a "
        "self-contained HTML replay (--html PATH). The server binds 127.0.0.1 unless "
        "--host says otherwise.",
    )
    parser.add_argument(
        "run",
        type=Path,
        metavar="RUN.npz",
        help="the rollout file (or the journal LOG.npz.partial of a rig run that crashed)",
    )
    add_viz_arguments(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Load the rollout, then write the HTML and/or serve it (serving when neither is asked)."""
    from pa_osc.cli.viz_args import run_viz_from_args
    from pa_osc.simulation.rollout import Rollout

    if args.run.suffix == ".partial":  # the journal of a rig run that did not end
        from pa_osc.hardware.journal import read_journal

        rollout = read_journal(args.run)
    else:
        rollout = Rollout.load(args.run)
    if not args.html and not args.viz:
        args.viz = True
    source = rollout.meta.get("source", "run")
    scenario = rollout.meta.get("scenario") or args.run.stem
    print(
        f"{args.run}: {source} {scenario}, N = {rollout.n}, {len(rollout)} samples, "
        f"{float(rollout.t[-1] - rollout.t[0]):.3g} s, final error {rollout.final_error():.3g} m"
    )
    return run_viz_from_args(rollout, args)
