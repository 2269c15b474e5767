"""``pa-osc paper``: the paper's four cases in each QP variant, next to the published figures.

Exit status 0 when every case meets its goal in at least one variant, 1 when some
case misses it in every variant that was run, 2 for a usage mistake.
"""

from __future__ import annotations

import argparse
import sys
import threading
from pathlib import Path
from typing import Any

from pa_osc.cli.arguments import bounded_int


def register(subparsers: Any) -> None:
    """Add the ``paper`` subcommand."""
    paper = subparsers.add_parser(
        "paper",
        help="run the paper's four cases (paper and exact QP modes) and print the table",
        description="Simulate the paper's four cases in the paper's QP form and in the "
        "exact-realization variant, and print a Markdown table next to the published figures. "
        "Exit status 1 if a case misses its goal in every variant run.",
    )
    paper.add_argument(
        "--scenarios",
        type=Path,
        default=None,
        help="scenario folder (default: the shipped reference scenarios)",
    )
    paper.add_argument(
        "--variants",
        default=",_exact",
        help="comma-separated suffixes of the case files to run; a variant file that does "
        "not exist for a case is skipped (default: ',_exact')",
    )
    paper.add_argument(
        "--workers",
        type=bounded_int(1, "the number of processes"),
        default=2,
        help="processes (default 2)",
    )
    paper.add_argument("--out", type=Path, help="folder for each case's rollout and figure")
    paper.add_argument(
        "--no-progress", action="store_true", help="no progress bar (it shows on a terminal)"
    )
    paper.set_defaults(func=run_paper)


def _stopped(stop: BaseException, done: list[Any], total: int, out: Any) -> int:
    """The runs finished before a stop signal as a table, then one line; 128 + n."""
    import contextlib

    from pa_osc.signals import exit_code, signal_name
    from pa_osc.tools.paper import format_table

    if done:
        print(format_table(done))
    where = f"; their rollouts and figures are in {out}" if out is not None and done else ""
    with contextlib.suppress(OSError):  # after SIGHUP the terminal may be gone
        print(
            f"pa-osc paper: stopped by {signal_name(stop)} after {len(done)} of {total} "
            f"runs{where}",
            file=sys.stderr,
        )
    return exit_code(stop)


def run_paper(args: argparse.Namespace) -> int:
    """Run the four cases in each variant and print the table; 1 if a case missed its goal."""
    from pa_osc.config.reference import reference_dir
    from pa_osc.errors import ConfigError
    from pa_osc.tools.paper import (
        format_comparison,
        format_table,
        missed_cases,
        run_cases,
        select_cases,
    )

    scenarios = args.scenarios if args.scenarios is not None else reference_dir("scenarios")
    names = select_cases(scenarios, args.variants.split(","))
    if args.out is not None:
        if args.out.exists() and not args.out.is_dir():
            raise ConfigError(
                f"--out {args.out} is a file; it is the folder for the rollouts and figures: "
                "give a folder name"
            )
        args.out.mkdir(parents=True, exist_ok=True)  # unwritable: refused before any run
    bar = None
    ticking = threading.Event()
    if not args.no_progress and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=len(names), unit="case", desc="paper cases", file=sys.stderr)
        bar.set_postfix_str(f"{len(names)} runs on {min(args.workers, len(names))} processes")

        def tick(bar: Any = bar) -> None:  # a case takes tens of seconds: keep the clock moving
            while not ticking.wait(1.0):
                bar.refresh()

        threading.Thread(target=tick, name="pa-osc-paper-progress", daemon=True).start()

    done: list[Any] = []

    def finished(result: Any) -> None:
        done.append(result)
        if bar is not None:
            bar.set_postfix_str(f"{result.name}: {'met' if result.meets_goal else 'missed'}")
            bar.update(1)

    try:
        results = run_cases(
            scenarios, names, workers=args.workers, out_dir=args.out, on_result=finished
        )
    except KeyboardInterrupt as stop:  # Ctrl-C, SIGTERM, SIGHUP: the finished cases stay
        return _stopped(stop, done, len(names), args.out)
    finally:
        ticking.set()
        if bar is not None:
            bar.close()
    print(format_comparison(results))
    print()
    print(format_table(results))
    runs = [r.name for r in results if not r.meets_goal]
    if runs:
        print(f"\ngoal missed by the runs: {', '.join(runs)}")
    missed = missed_cases(results)
    if missed:
        print(
            f"goal missed in every variant run by the cases: {', '.join(missed)} "
            "(each case must meet it in some variant)"
        )
        return 1
    return 0
