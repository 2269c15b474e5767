"""Sweeps: thousands of rollouts over postures, targets, gains and model errors.

A spec (``configs/sweeps/*.yaml``, :class:`SweepSpec`) is a base scenario plus axes;
:func:`run_sweep` runs its rows on a local process pool or an existing Dask cluster and
writes a resumable Parquet table; :func:`write_report` draws the workspace convergence
map and histograms. Needs the ``sweep`` extra (pandas, pyarrow; dask for clusters).
"""

from pa_osc.config.sweep import SweepSpec
from pa_osc.config.sweep_axes import AXES, annulus_grid
from pa_osc.sweep.execute import SweepSummary, run_sweep
from pa_osc.sweep.results import DamagedChunkWarning, ResultStore, load_results
from pa_osc.sweep.worker import columns, rollout_metrics, run_row, settle_time

__all__ = [
    "AXES",
    "DamagedChunkWarning",
    "ResultStore",
    "SweepSpec",
    "SweepSummary",
    "annulus_grid",
    "columns",
    "load_results",
    "rollout_metrics",
    "run_row",
    "run_sweep",
    "settle_time",
    "write_report",
]


def __getattr__(name: str) -> object:
    if name == "write_report":  # matplotlib loads only when a report is drawn
        from pa_osc.sweep.report import write_report

        return write_report
    raise AttributeError(f"module 'pa_osc.sweep' has no attribute {name!r}")
