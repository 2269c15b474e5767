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
    """Load the rollout, then write the HTML and/or serve it (serving when neither is asked).

    A rollout whose states turn NaN or infinite is replayed up to its last finite row,
    with a warning naming the first bad time.

    Raises:
        RolloutError: the file is not a rollout, or has no finite sample to replay.
        OutputError: ``--html`` cannot be written (checked before loading).
    """
    import sys

    from pa_osc.cli.extras import require
    from pa_osc.cli.viz_args import run_viz_from_args
    from pa_osc.errors import RolloutError
    from pa_osc.simulation.rollout import Rollout

    require("viz", "pa-osc view")  # the replay, in a browser or as --html, is Meshcat's
    if args.html:
        from pa_osc.config.outputs import check_output

        check_output(args.html, what="--html replay", suffixes=(".html",), inputs=(args.run,))
    if args.run.suffix == ".partial":  # the journal of a rig run that did not end
        from pa_osc.hardware.journal import read_journal

        if args.run.is_dir():
            raise RolloutError(
                f"{args.run}: is a folder, not a journal file; give the LOG.npz.partial "
                "a rig run left next to its --log"
            )
        if not args.run.is_file():
            raise RolloutError(
                f"{args.run}: no such journal file; check the path (a rig run writes "
                "LOG.npz.partial next to its --log while it runs)"
            )
        rollout = read_journal(args.run)
    else:
        rollout = Rollout.load(args.run)
    bad = rollout.first_nonfinite()
    if bad == 0 or len(rollout) == 0:
        raise RolloutError(
            f"{args.run}: no finite sample to replay (the state is NaN or infinite from "
            "the first row); run the case again, with a smaller dt or lower gains"
        )
    if bad is not None:
        print(
            f"pa-osc view: warning: the state is NaN or infinite from t = "
            f"{float(rollout.t[bad]):.4g} s (row {bad} of {len(rollout)}); replaying "
            f"up to t = {float(rollout.t[bad - 1]):.4g} s",
            file=sys.stderr,
        )
        rollout = rollout.head(bad)
    if not args.html and not args.viz:
        args.viz = True
    source = rollout.meta.get("source", "run")
    scenario = rollout.meta.get("scenario") or args.run.stem
    print(
        f"{args.run}: {source} {scenario}, N = {rollout.n}, {len(rollout)} samples, "
        f"{float(rollout.t[-1] - rollout.t[0]):.3g} s, final error {rollout.final_error():.3g} m"
    )
    return run_viz_from_args(rollout, args)
