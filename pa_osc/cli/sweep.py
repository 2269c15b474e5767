"""``pa-osc sweep``: run a sweep spec, or draw the report of a finished one.

Two forms share the subcommand::

    pa-osc sweep SPEC.yaml --out results.parquet [--workers K | --scheduler tcp://HOST:PORT]
    pa-osc sweep report results.parquet --out report.png [--html report.html]

The first token decides: ``report`` draws, anything else is a spec to run (write
``./report`` for a spec file literally named ``report``).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def register(subparsers: Any) -> None:
    """Add the ``sweep`` subcommand."""
    parser = subparsers.add_parser(
        "sweep",
        help="run many rollouts from a sweep spec, or report on the results",
        description="Run a sweep spec (configs/sweeps/*.yaml) on a local process pool "
        "(default: all cores) or on an existing Dask cluster, writing a resumable Parquet "
        "table; or, as `pa-osc sweep report RESULTS --out report.png`, draw the workspace "
        "convergence map and histograms.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n"
        "  pa-osc sweep configs/sweeps/pa2_workspace.yaml --out out/ws.parquet\n"
        "  pa-osc sweep configs/sweeps/pa2_workspace.yaml --out out/ws.parquet "
        "--scheduler tcp://127.0.0.1:8786\n"
        "  pa-osc sweep report out/ws.parquet --out out/ws.png --html out/ws.html",
    )
    parser.add_argument(
        "spec",
        metavar="SPEC.yaml|report",
        help="the sweep spec to run, or the word `report`",
    )
    parser.add_argument(
        "results", nargs="?", type=Path, metavar="RESULTS", help="with `report`: the table"
    )
    parser.add_argument(
        "-o",
        "--out",
        type=Path,
        required=True,
        help="run: results directory (Parquet dataset); report: the PNG to write",
    )
    run_group = parser.add_argument_group("run")
    run_group.add_argument(
        "--workers", type=int, help="local pool size (default: all cores, os.cpu_count())"
    )
    run_group.add_argument(
        "--scheduler", help="address of an existing Dask scheduler, e.g. tcp://HOST:8786"
    )
    run_group.add_argument(
        "--fresh", action="store_true", help="discard existing results instead of resuming"
    )
    run_group.add_argument(
        "--limit", type=int, help="compute at most this many missing rows, then stop"
    )
    run_group.add_argument("--no-progress", action="store_true", help="no progress bar")
    report_group = parser.add_argument_group("report")
    report_group.add_argument("--html", type=Path, help="also write an HTML page here")
    report_group.add_argument(
        "--tolerance",
        type=float,
        help="final error [m] counted as converged (default: the sweep's tolerance)",
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Dispatch to running a spec or drawing a report."""
    from pa_osc.errors import ConfigError

    if args.spec == "report":
        if args.results is None:
            raise ConfigError("usage: pa-osc sweep report RESULTS --out report.png")
        if args.workers or args.scheduler or args.fresh or args.limit is not None:
            raise ConfigError("--workers, --scheduler, --fresh and --limit are for running")
        from pa_osc.sweep.report import write_report

        written = write_report(args.results, args.out, html=args.html, tolerance=args.tolerance)
        for path in written:
            print(f"wrote {path}")
        return 0
    if args.results is not None:
        raise ConfigError(
            f"unexpected argument {str(args.results)!r}: run a spec with "
            "`pa-osc sweep SPEC.yaml --out results.parquet`"
        )
    if args.html or args.tolerance is not None:
        raise ConfigError("--html and --tolerance are for `pa-osc sweep report`")
    if args.workers is not None and args.scheduler:
        raise ConfigError("give --workers (local pool) or --scheduler (Dask), not both")
    from pa_osc.sweep import SweepSpec, run_sweep

    spec = SweepSpec.from_yaml(args.spec)
    try:
        summary = run_sweep(
            spec,
            args.out,
            workers=args.workers,
            scheduler=args.scheduler,
            fresh=args.fresh,
            max_rows=args.limit,
            progress=not args.no_progress,
        )
    except KeyboardInterrupt:
        import sys

        print(
            f"interrupted: the finished rows are in {args.out}; rerun the same command to "
            "resume where it stopped",
            file=sys.stderr,
        )
        return 130
    print(summary)
    return 0
