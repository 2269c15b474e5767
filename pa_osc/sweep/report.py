"""Pictures of a sweep: workspace convergence maps, histograms, a summary table.

One column of panels per group of rows (the combination of convention, law or
variant, and QP mode that the sweep varies). Rows of panels: targets coloured by
final error, by settling time, and by the fraction of time a torque was at its
limit, with stalls at constrained singularities and failed rollouts marked; then
histograms of final error and settling time.
"""

from __future__ import annotations

import base64
import html as html_lib
import io
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from pa_osc.config.io import atomic_write_bytes, atomic_write_text

__all__ = ["check_tolerance", "group_columns", "summary_table", "write_report"]

_GROUPING = ("convention", "variant", "law", "mode")


def check_tolerance(tolerance: float | None) -> float | None:
    """``tolerance`` [m] if it is None or a finite number > 0, else a ConfigError."""
    from pa_osc.errors import ConfigError

    if tolerance is not None and not (math.isfinite(tolerance) and tolerance > 0):
        raise ConfigError(
            f"tolerance must be a final error > 0 [m], got {tolerance}: give e.g. "
            "--tolerance 0.001, or leave it out to use the sweep's own tolerance"
        )
    return tolerance


def group_columns(frame: Any) -> list[str]:
    """The categorical columns that vary across the table (they define the panels)."""
    chosen = []
    for name in _GROUPING:
        if name not in frame or frame[name].nunique(dropna=False) <= 1:
            continue
        # the variant names already say which law when each variant has one
        if (
            name == "law"
            and "variant" in chosen
            and frame.groupby("variant")["law"].nunique().max() <= 1
        ):
            continue
        chosen.append(name)
    return chosen


def _groups(frame: Any) -> list[tuple[str, Any]]:
    keys = group_columns(frame)
    if not keys:
        return [(str(frame.attrs.get("sweep", {}).get("name", "all rows")), frame)]
    out = []
    for values, part in frame.groupby(keys, sort=False):
        values = values if isinstance(values, tuple) else (values,)
        out.append((", ".join(f"{k}={v}" for k, v in zip(keys, values, strict=True)), part))
    return out


def summary_table(frame: Any, tolerance: float | None = None) -> Any:
    """Per group: rows, converged (final error ≤ tolerance), stalls, failures, medians."""
    import pandas as pd

    check_tolerance(tolerance)
    records = []
    for label, part in _groups(frame):
        tol = tolerance if tolerance is not None else float(part["tolerance"].max())
        ok = part[part["ok"]]
        records.append(
            {
                "group": label,
                "rows": len(part),
                "converged": int((ok["final_error"] <= tol).sum()),
                "stalled": int(ok["stalled"].sum()),
                "failed": int((~part["ok"]).sum()),
                "median final error [m]": float(ok["final_error"].median()),
                "median settle time [s]": float(ok["settle_time"].median()),
                "mean saturated fraction": float(ok["saturated_frac"].mean()),
                "max |p1|": float(ok["max_abs_p1"].max()),
            }
        )
    return pd.DataFrame.from_records(records)


def _draw(frame: Any, tolerance: float | None) -> Any:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm, Normalize

    groups = _groups(frame)
    columns = len(groups)
    fig, axes = plt.subplots(
        4, columns, figsize=(4.2 * columns + 1.5, 16), squeeze=False, layout="constrained"
    )
    ok = frame[frame["ok"]]
    errors = ok["final_error"].to_numpy(float)
    positive = errors[np.isfinite(errors) & (errors > 0)]
    lo = max(float(positive.min()) if positive.size else 1e-9, 1e-12)
    hi = max(float(positive.max()) if positive.size else 1.0, lo * 10)
    error_norm = LogNorm(vmin=lo, vmax=hi)
    settle = ok["settle_time"].to_numpy(float)
    settle_max = float(np.nanmax(settle)) if np.isfinite(settle).any() else 1.0
    settle_norm = Normalize(vmin=0.0, vmax=max(settle_max, 1e-9))
    sat_norm = Normalize(vmin=0.0, vmax=1.0)
    maps = (
        ("final_error", error_norm, "viridis", "final error ‖e‖ [m]"),
        ("settle_time", settle_norm, "plasma", "settling time [s] (grey: never)"),
        ("saturated_frac", sat_norm, "magma", "fraction of time at a torque limit"),
    )
    size = max(6.0, min(60.0, 9000.0 / max(len(frame) / max(columns, 1), 1)))
    for col, (label, part) in enumerate(groups):
        good = part[part["ok"]]
        bad = part[~part["ok"]]
        stalls = good[good["stalled"]]
        outer = float(part["reach_outer"].max())
        inner = float(part["reach_inner"].min())
        for row, (name, norm, cmap, title) in enumerate(maps):
            ax = axes[row, col]
            values = good[name].to_numpy(float)
            finite = np.isfinite(values)
            if name == "final_error":
                values = np.clip(values, lo, None)
            if (~finite).any():
                ax.scatter(
                    good["target_x"][~finite],
                    good["target_y"][~finite],
                    s=size,
                    c="0.75",
                    marker="s",
                    linewidths=0,
                )
            artist = ax.scatter(
                good["target_x"][finite],
                good["target_y"][finite],
                c=values[finite],
                s=size,
                cmap=cmap,
                norm=norm,
                marker="s",
                linewidths=0,
            )
            if len(stalls):
                ax.scatter(
                    stalls["target_x"],
                    stalls["target_y"],
                    s=size * 0.6,
                    marker="x",
                    c="red",
                    linewidths=0.8,
                    label=f"stall at singularity ({len(stalls)})",
                )
            if len(bad):
                ax.scatter(
                    bad["target_x"],
                    bad["target_y"],
                    s=size,
                    marker="+",
                    c="black",
                    label=f"failed ({len(bad)})",
                )
            x0 = part[["x0_x", "x0_y"]].dropna().drop_duplicates()
            if 0 < len(x0) <= 3:
                ax.scatter(
                    x0["x0_x"],
                    x0["x0_y"],
                    marker="*",
                    s=160,
                    c="cyan",
                    edgecolors="k",
                    label="start x(q0)",
                )
            elif len(x0) > 3:
                for (_, r0), (_, rt) in zip(
                    part[["x0_x", "x0_y"]].iterrows(),
                    part[["target_x", "target_y"]].iterrows(),
                    strict=True,
                ):
                    ax.plot(
                        [r0["x0_x"], rt["target_x"]],
                        [r0["x0_y"], rt["target_y"]],
                        c="0.6",
                        lw=0.5,
                        zorder=0,
                    )
            angle = np.linspace(0, 2 * math.pi, 200)
            for radius in (outer, inner):
                if radius > 0:
                    ax.plot(radius * np.cos(angle), radius * np.sin(angle), "k--", lw=0.6)
            ax.set_aspect("equal")
            ax.grid(True, alpha=0.3)
            ax.set_xlabel("target x [m]")
            ax.set_ylabel("target y [m]")
            ax.set_title(f"{label}\n{title}", fontsize=9)
            if row == 0 and (len(stalls) or len(bad) or 0 < len(x0) <= 3):
                ax.legend(fontsize=7, loc="lower left")
            if col == columns - 1:
                fig.colorbar(artist, ax=axes[row, :].tolist(), shrink=0.8, label=title)
        tol = tolerance if tolerance is not None else float(part["tolerance"].max())
        # the last row: two histograms side by side (an inset would cover the bars)
        cell = axes[3, col].get_subplotspec()
        axes[3, col].remove()
        ax, ax_time = (fig.add_subplot(spec) for spec in cell.subgridspec(1, 2, wspace=0.08))
        errs = good["final_error"].to_numpy(float)
        errs = np.clip(errs[np.isfinite(errs)], lo, None)
        bins = np.logspace(math.log10(lo), math.log10(hi), 40)
        ax.hist(errs, bins=bins.tolist(), color="C0", alpha=0.8, label="final error")
        ax.axvline(tol, color="k", ls="--", lw=0.8, label=f"tolerance {tol:g} m")
        ax.set_xscale("log")
        ax.set_xlabel("final error [m]")
        ax.set_ylabel("rollouts")
        ax.grid(True, alpha=0.3)
        converged = int((good["final_error"] <= tol).sum())
        ax.set_title(
            f"{label}\n{converged}/{len(part)} within {tol:g} m, {len(stalls)} stalls, "
            f"{len(bad)} failed",
            fontsize=9,
            loc="left",
        )
        ax.legend(fontsize=7, loc="upper left")
        times = good["settle_time"].to_numpy(float)
        never = int((~np.isfinite(times)).sum())
        times = times[np.isfinite(times)]
        if times.size:
            ax_time.hist(times, bins=20, color="C1", alpha=0.8)
        ax_time.set_xlabel("settling time [s]")
        ax_time.set_title(f"never settled: {never}", fontsize=9, loc="right")
        ax_time.grid(True, alpha=0.3)
    name = frame.attrs.get("sweep", {}).get("name", "sweep")
    fig.suptitle(f"{name}: {len(frame)} rollouts", fontsize=12)
    return fig


def write_report(
    results: str | os.PathLike[str] | Any,
    out: str | os.PathLike[str],
    *,
    html: str | os.PathLike[str] | None = None,
    tolerance: float | None = None,
) -> Sequence[Path]:
    """Draw the report of a sweep table; return the files written.

    Args:
        results: the results directory (or file), or a DataFrame from
            :func:`pa_osc.sweep.load_results`.
        out: the PNG to write.
        html: also write an HTML page (summary table, the figure, failures) here.
        tolerance: final error [m] counted as converged; default the sweep's.
    """
    import matplotlib.pyplot as plt

    from pa_osc.errors import PaOscError
    from pa_osc.sweep.results import load_results

    check_tolerance(tolerance)
    frame: Any = results if hasattr(results, "columns") else load_results(results)
    if len(frame) == 0:
        raise PaOscError(f"{results}: the sweep table has no rows yet; run the sweep first")
    fig = _draw(frame, tolerance)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    plt.close(fig)
    png = buffer.getvalue()
    written = [atomic_write_bytes(out, png)]
    if html is not None:
        table = summary_table(frame, tolerance)
        failures = frame[~frame["ok"]][["row", "error", "params"]].head(50)
        name = html_lib.escape(str(frame.attrs.get("sweep", {}).get("name", "sweep")))
        page = (
            "<!doctype html><html><head><meta charset='utf-8'>"
            f"<title>{name} sweep report</title>"
            "<style>body{font-family:sans-serif;margin:2em}table{border-collapse:collapse}"
            "td,th{border:1px solid #ccc;padding:2px 6px;font-size:13px}</style></head><body>"
            f"<h1>{name}: {len(frame)} rollouts</h1>"
            f"<h2>Summary</h2>{table.to_html(index=False, float_format=lambda v: f'{v:.3g}')}"
            f"<h2>Maps and histograms</h2><img style='max-width:100%' "
            f"src='data:image/png;base64,{base64.b64encode(png).decode()}'>"
            f"<h2>Failed rollouts ({int((~frame['ok']).sum())})</h2>"
            f"{failures.to_html(index=False) if len(failures) else '<p>none</p>'}"
            "</body></html>"
        )
        written.append(atomic_write_text(html, page))
    return written
