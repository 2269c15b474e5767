"""``pa-osc sweep``: run a sweep spec, or draw the report of a finished one.

Two forms share the subcommand::

    pa-osc sweep SPEC.yaml --out results.parquet [--workers K | --scheduler tcp://HOST:PORT]
    pa-osc sweep report results.parquet --out report.png [--html report.html]

The first token decides: ``report`` draws, anything else is a spec to run (write
``./report`` for a spec file literally named ``report``).

A run stopped by Ctrl-C, SIGTERM or SIGHUP writes the rows that finished, stops the
pool's workers and exits with 128 + the signal number; the same command resumes it.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import signal
import sys
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from pa_osc.cli.arguments import bounded_float, bounded_int


@contextlib.contextmanager
def _warnings_on_stderr(command: str) -> Iterator[None]:
    """Print the sweep's warnings (a damaged chunk set aside) as one line each."""
    from pa_osc.sweep.results import DamagedChunkWarning

    with warnings.catch_warnings():
        original = warnings.showwarning

        def show(message: Any, category: Any, *args: Any, **kwargs: Any) -> None:
            if issubclass(category, DamagedChunkWarning):
                print(f"pa-osc {command}: warning: {message}", file=sys.stderr, flush=True)
            else:
                original(message, category, *args, **kwargs)

        warnings.simplefilter("always", DamagedChunkWarning)
        warnings.showwarning = show
        yield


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
        "--workers",
        type=bounded_int(1, "the number of local worker processes"),
        help="local pool size (default: all cores, os.cpu_count())",
    )
    run_group.add_argument(
        "--scheduler", help="address of an existing Dask scheduler, e.g. tcp://HOST:8786"
    )
    run_group.add_argument(
        "--fresh", action="store_true", help="discard existing results instead of resuming"
    )
    run_group.add_argument(
        "--limit",
        type=bounded_int(0, "how many of the missing rows to compute"),
        help="compute at most this many missing rows, then stop",
    )
    run_group.add_argument("--no-progress", action="store_true", help="no progress bar")
    report_group = parser.add_argument_group("report")
    report_group.add_argument("--html", type=Path, help="also write an HTML page here")
    report_group.add_argument(
        "--tolerance",
        type=bounded_float(0.0, "the final error in [m] counted as converged, e.g. 0.001"),
        help="final error [m] counted as converged (default: the sweep's tolerance)",
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Dispatch to running a spec or drawing a report."""
    _require_the_sweep_extra()
    with _warnings_on_stderr("sweep"):
        if args.spec == "report":
            return _report(args)
        return _run(args)


def _require_the_sweep_extra() -> None:
    """Refuse, naming the install, when the results table's packages are missing."""
    from pa_osc.errors import ConfigError

    for module in ("pyarrow", "pandas"):
        try:
            importlib.import_module(module)
        except ImportError:
            raise ConfigError(
                f"pa-osc sweep needs {module} (the optional extra `sweep`): "
                "pip install 'pa_osc[sweep]'"
            ) from None


def _report(args: argparse.Namespace) -> int:
    from pa_osc.cli.extras import require
    from pa_osc.errors import ConfigError

    require("sweep", "pa-osc sweep report")

    if args.results is None:
        raise ConfigError(
            "usage: pa-osc sweep report RESULTS --out report.png (RESULTS: the --out "
            "directory of a sweep run)"
        )
    if args.workers or args.scheduler or args.fresh or args.limit is not None:
        raise ConfigError(
            "--workers, --scheduler, --fresh and --limit are for running a spec; drop them "
            "from `pa-osc sweep report`"
        )
    if args.out.suffix.lower() != ".png":
        raise ConfigError(
            f"--out {args.out}: the report is a PNG image; give a file name ending in .png"
        )
    if args.html is not None and args.html.suffix.lower() not in (".html", ".htm"):
        raise ConfigError(f"--html {args.html}: give a file name ending in .html")
    for flag, path in (("--out", args.out), ("--html", args.html)):
        if path is None:
            continue
        if path.is_dir():
            raise ConfigError(f"{flag} {path} is a directory; give the file to write")
        blocked = next((p for p in path.parents if p.exists()), None)
        if blocked is not None and not blocked.is_dir():
            raise ConfigError(
                f"{flag} {path}: {blocked} is a file, not a folder; choose another path"
            )
    from pa_osc.sweep.report import write_report

    written = write_report(args.results, args.out, html=args.html, tolerance=args.tolerance)
    for path in written:
        print(f"wrote {path}")
    return 0


def _run(args: argparse.Namespace) -> int:
    from pa_osc.cli.extras import require
    from pa_osc.errors import ConfigError

    require("sweep", "pa-osc sweep")  # before any work: the results are a Parquet dataset

    if args.results is not None:
        raise ConfigError(
            f"unexpected argument {str(args.results)!r}: run a spec with "
            "`pa-osc sweep SPEC.yaml --out results.parquet`"
        )
    if args.html or args.tolerance is not None:
        raise ConfigError(
            "--html and --tolerance are for `pa-osc sweep report RESULTS --out report.png`"
        )
    if args.workers is not None and args.scheduler:
        raise ConfigError("give --workers (local pool) or --scheduler (Dask), not both")
    from pa_osc.signals import exit_code, signal_number
    from pa_osc.sweep import SweepSpec, run_sweep
    from pa_osc.sweep.execute import check_scheduler

    if args.scheduler is not None:
        check_scheduler(args.scheduler)
    if Path(args.spec).is_dir():
        raise ConfigError(
            f"{args.spec} is a directory; `pa-osc sweep` runs a spec YAML file (e.g. "
            f"configs/sweeps/pa2_workspace.yaml); to draw the report of results there: "
            f"`pa-osc sweep report {args.spec} --out report.png`"
        )
    spec = SweepSpec.from_yaml(args.spec)
    try:  # SIGTERM and SIGHUP arrive as Ctrl-C does (pa_osc.signals, set up by cli.main)
        summary = run_sweep(
            spec,
            args.out,
            workers=args.workers,
            scheduler=args.scheduler,
            fresh=args.fresh,
            max_rows=args.limit,
            progress=not args.no_progress,
        )
    except KeyboardInterrupt as stop:
        with contextlib.suppress(OSError):  # after SIGHUP the terminal may be gone
            print(
                f"stopped by {signal.Signals(signal_number(stop)).name}: the finished rows "
                f"are in {args.out}; rerun the same command to resume where it stopped",
                file=sys.stderr,
            )
        return exit_code(stop)
    print(summary)
    return 0
