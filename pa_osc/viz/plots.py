"""Paper-style figures of a rollout (matplotlib): path, joints, torques, error."""

from __future__ import annotations

import os
import textwrap
from typing import Any

import numpy as np

from pa_osc.simulation.rollout import Rollout

__all__ = ["LEGEND_MAX", "figure_bytes", "plot_rollout", "settling_time", "style_axes"]

LEGEND_MAX = 8
"""Up to this many joints the angle and torque panels name every curve in a legend; beyond,
curves are coloured by joint index with a colour bar, and the legend keeps only the
passive joint and the limits (a legend of N entries would overflow the panel)."""

SETTLED = 0.05
"""The transient is over once every torque stays within this fraction of its largest
excursion from its final value."""

BREAK_BEFORE = 0.3
"""The time axes of panels (b) and (c) are broken when the run settles within this fraction
of its duration: the transient gets a zoomed left part, the convergence the right part."""

_STYLES = ("-", "--", "-.", ":")
_LIMIT = {"color": "0.25", "lw": 1.0, "ls": (0, (6, 3))}


def settling_time(rollout: Rollout) -> float:
    """The end of the torque transient [s].

    The earlier of: the time after which every torque stays within :data:`SETTLED` of its
    largest excursion from its final value (a stabilization), and the last time a torque
    exceeds 1.5 times its largest magnitude over the second half of the run (the start-up
    peak of a tracking run, whose torques never settle).
    """
    u = np.asarray(rollout.u, dtype=float)
    t = np.asarray(rollout.t, dtype=float)
    finite = np.all(np.isfinite(u), axis=1) if u.ndim == 2 else np.zeros(0, bool)
    u, t = u[finite], t[finite]
    if len(u) < 2:
        return float(rollout.t[-1]) if len(rollout.t) else 0.0
    away = np.abs(u - u[-1])
    above = np.nonzero(np.any(away > SETTLED * np.max(away, axis=0), axis=1))[0]
    settled = float(t[min(above[-1] + 1, len(u) - 1)]) if len(above) else float(t[0])
    late = np.max(np.abs(u[len(u) // 2 :]), axis=0)
    peaks = np.nonzero(np.any(np.abs(u) > 1.5 * late + 1e-12, axis=1))[0]
    peaked = float(t[min(peaks[-1] + 1, len(u) - 1)]) if len(peaks) else float(t[-1])
    return min(settled, peaked)


def style_axes(ax: Any, title: str, xlabel: str, ylabel: str) -> None:
    """One look for every panel of the package's figures: title, units, a light grid."""
    ax.set_title(title, fontsize="medium")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, which="major", alpha=0.3)


def plot_rollout(
    rollout: Rollout,
    path: str | os.PathLike[str] | None = None,
    *,
    title: str | None = None,
    description: str | None = None,
) -> Any:
    """The four panels of the paper's Figs. 2–5 for ``rollout``.

    (a) end-effector path with the target (marker or desired path; for a 3-D task its
    x–y projection), (b) joint angles, (c) torques with their limit lines, (d) task error
    on a log scale. When the run settles early (:func:`settling_time` below
    :data:`BREAK_BEFORE` of the duration), panels (b) and (c) have a broken time axis:
    the transient zoomed on the left, the whole run on the right.

    Args:
        rollout: the run to draw (a PA^(N-1) run, a floating-base run or a rig log).
        path: if given, the figure is also written there (PNG, SVG or PDF by suffix),
            atomically.
        title: figure title; default the scenario name from the rollout's metadata.
        description: a line or two under the title (e.g. the scenario's description);
            default ``meta["description"]`` if present.

    Returns:
        The matplotlib ``Figure``.
    """
    from matplotlib.figure import Figure  # no pyplot: no global state, any backend

    fig = Figure(figsize=(11, 8.5), layout="constrained")
    grid = fig.add_gridspec(2, 2)
    ax_path = fig.add_subplot(grid[0, 0])
    ax_err = fig.add_subplot(grid[1, 1])
    t = np.asarray(rollout.t)
    split = _split_time(rollout)
    q_axes = _time_axes(fig, grid[0, 1], t, split)
    u_axes = _time_axes(fig, grid[1, 0], t, split)

    _plot_path(ax_path, rollout)
    angles, names = _joint_angles(rollout)
    n = angles.shape[1]
    many = n > LEGEND_MAX
    colours = _joint_colours(n) if many else [f"C{j}" for j in range(n)]
    for ax in q_axes:
        for j in range(angles.shape[1]):
            label = names[j]
            if many and j > 0:
                ax.plot(t, angles[:, j], color=colours[j], lw=0.8)
            elif many:
                ax.plot(t, angles[:, 0], color="k", lw=1.6, label=label)
            else:
                ax.plot(t, angles[:, j], color=colours[j], ls=_STYLES[j % 4], lw=1.4, label=label)
    _label_time_axes(q_axes, "(b) joint angles", "joint angle [rad]", split)
    q_axes[-1].legend(loc="best", fontsize="small")

    limits = rollout.meta.get("torque_limits") or []
    m = rollout.u.shape[1]
    offset = n - m  # the torque columns are the last m joints (0 on a floating base)
    lower, upper = _limit_arrays(limits, m)
    equal = lower is not None and np.ptp(lower) == 0 and np.ptp(upper) == 0
    peak = float(np.nanmax(np.abs(rollout.u), initial=0.0))
    off_scale = lower is not None and peak < 0.25 * float(np.min(np.abs([*lower, *upper])))
    if off_scale:  # far inside the limits: draw the torques, name the limits
        word = (
            f"±{_fmt(float(upper[0]))} N·m" if equal else f"up to ±{_fmt(float(np.max(upper)))} N·m"
        )
        lower = upper = None
    for ax in u_axes:
        for j in range(m):
            name = names[j + offset]
            label = "u" + name[1:] if name[:1] == "q" and name[1:].isdigit() else f"u ({name})"
            style = {"color": colours[j + offset], "lw": 0.8 if many else 1.4}
            if not many:
                style["ls"] = _STYLES[j % 4]
            ax.plot(t, rollout.u[:, j], label=None if many else label, **style)
            if lower is not None and not equal and not many:
                ax.axhline(upper[j], color=style["color"], ls=(0, (1, 2)), lw=1.2)
                ax.axhline(lower[j], color=style["color"], ls=(0, (1, 2)), lw=1.2)
        if lower is not None and (equal or many):
            low, high = float(np.min(lower)), float(np.max(upper))
            ax.axhline(high, **_LIMIT)
            ax.axhline(low, **_LIMIT)
        if lower is not None:
            span = float(np.max(upper) - np.min(lower))
            ax.set_ylim(float(np.min(lower)) - 0.06 * span, float(np.max(upper)) + 0.06 * span)
    if lower is not None and (equal or many):
        low, high = float(np.min(lower)), float(np.max(upper))
        word = "torque limits" if equal else "widest torque limits"
        label = f"{word} ±{_fmt(high)} N·m" if equal and low == -high else word
        u_axes[-1].plot([], [], label=label, **_LIMIT)
        for ax in u_axes:
            _limit_labels(ax, low, high, ax is u_axes[0])
    elif lower is not None and not many:
        u_axes[-1].plot([], [], color="0.4", ls=(0, (1, 2)), lw=1.2, label="limits (dotted)")
    elif lower is None and not off_scale:
        u_axes[-1].plot([], [], " ", label="no torque limits recorded")
    if off_scale:
        u_axes[-1].plot([], [], " ", label=f"limits {word}: off the axes")
    _label_time_axes(u_axes, "(c) motor torques", "torque [N·m]", split)
    if not many or lower is not None or off_scale:
        u_axes[-1].legend(loc="lower right", fontsize="small")
    if many:
        from matplotlib.cm import ScalarMappable
        from matplotlib.colors import Normalize

        scale = ScalarMappable(norm=Normalize(1, n), cmap=_CMAP)
        fig.colorbar(scale, ax=[*q_axes, *u_axes], label="joint index i (q_i, u_i)", shrink=0.8)

    err = np.asarray(rollout.err, dtype=float)
    ax_err.semilogy(t, np.maximum(err, 1e-16), color="tab:purple", lw=1.4)
    positive = err[np.isfinite(err) & (err > 0)]
    if len(positive):  # a run that starts on its path: not 16 decades of nothing
        ax_err.set_ylim(bottom=max(1e-16, 0.5 * float(np.percentile(positive, 1))))
    style_axes(ax_err, "(d) task error", "t [s]", "‖x_d − x‖ [m]")
    ax_err.grid(True, which="minor", alpha=0.15)
    if split is not None:
        ax_err.axvline(split, color="0.5", lw=0.8, ls=":")

    heading = title or str(rollout.meta.get("scenario", "rollout"))
    text = description if description is not None else rollout.meta.get("description", "")
    if text:
        wrapped = textwrap.fill(" ".join(str(text).split()), 130)
        heading = f"{heading}\n{wrapped}"
    fig.suptitle(heading, fontsize="medium")
    if path is not None:
        _save_figure(fig, path)
    return fig


def _fmt(value: float) -> str:
    return f"{value:g}"


def _split_time(rollout: Rollout) -> float | None:
    """Where the time axes break (the end of the transient), or None: one axis."""
    if len(rollout.t) < 3:
        return None
    start, end = float(rollout.t[0]), float(rollout.t[-1])
    settle = settling_time(rollout)
    if end <= start or settle - start > BREAK_BEFORE * (end - start):
        return None
    return start + max(1.2 * (settle - start), 0.05 * (end - start))


def _time_axes(fig: Any, cell: Any, t: np.ndarray, split: float | None) -> list[Any]:
    """One axes over the whole run, or two (transient | whole run) sharing y."""
    if split is None:
        return [fig.add_subplot(cell)]
    inner = cell.subgridspec(1, 2, width_ratios=(1, 2), wspace=0.0)
    left = fig.add_subplot(inner[0, 0])
    right = fig.add_subplot(inner[0, 1], sharey=left)
    left.set_xlim(float(t[0]), split)
    right.set_xlim(float(t[0]), float(t[-1]))
    right.tick_params(labelleft=False)
    left.axvspan(float(t[0]), split, color="0.5", alpha=0.0)
    right.axvspan(float(t[0]), split, color="0.85", alpha=0.5, lw=0)
    return [left, right]


def _label_time_axes(axes: list[Any], title: str, ylabel: str, split: float | None) -> None:
    if split is None:
        style_axes(axes[0], title, "t [s]", ylabel)
        return
    left, right = axes
    style_axes(left, "transient", "t [s]", ylabel)
    style_axes(right, f"{title}: whole run (grey: the zoom)", "t [s]", "")


def _limit_labels(ax: Any, low: float, high: float, show: bool) -> None:
    if not show:
        return
    for value in (low, high):
        ax.annotate(
            f"{'+' if value > 0 else '−'}limit",
            (0.01, value),
            xycoords=("axes fraction", "data"),
            xytext=(0, 2 if value > 0 else -2),
            textcoords="offset points",
            va="bottom" if value > 0 else "top",
            fontsize="x-small",
            color="0.25",
        )


def _limit_arrays(limits: Any, m: int) -> tuple[Any, Any]:
    if len(limits) != 2:
        return None, None
    lower, upper = np.asarray(limits[0], float).ravel(), np.asarray(limits[1], float).ravel()
    if lower.shape != (m,) or upper.shape != (m,):
        return None, None
    return lower, upper


def _passive_label(rollout: Rollout) -> bool:
    """Whether column 0 of the angles is the passive joint (a PA^(N-1) run or rig log)."""
    return rollout.meta.get("kind") != "cyclic"


def _joint_angles(rollout: Rollout) -> tuple[np.ndarray, list[str]]:
    """The joint-angle columns and their labels.

    A PA^(N-1) run: every joint, q1 passive. A floating-base run: the actuated joints,
    the last columns of Pinocchio's configuration (the base's pose is not an angle).
    """
    q = np.asarray(rollout.q)
    if _passive_label(rollout):
        return q, [f"q{j + 1}" + (" (passive)" if j == 0 else "") for j in range(q.shape[1])]
    m = rollout.u.shape[1]
    names = list(rollout.meta.get("actuated_joints") or [f"q{j + 1}" for j in range(m)])
    return q[:, -m:], names[:m]


def _plot_path(ax: Any, rollout: Rollout) -> None:
    x, x_des = np.asarray(rollout.x), np.asarray(rollout.x_des)
    ax.plot(x[:, 0], x[:, 1], color="tab:blue", lw=1.4, label="end-effector")
    ax.plot(x[0, 0], x[0, 1], "o", color="tab:blue", label="start")
    if rollout.meta.get("setpoint", True) and np.allclose(x_des, x_des[0]):
        ax.plot(x_des[0, 0], x_des[0, 1], "x", color="tab:red", ms=10, mew=2, label="target")
    else:
        ax.plot(x_des[:, 0], x_des[:, 1], "--", color="tab:red", label="desired path")
    title = "(a) end-effector position" + (", x–y projection" if x.shape[1] > 2 else "")
    style_axes(ax, title, "x [m]", "y [m]")
    points = np.vstack([x[:, :2], x_des[:, :2]])
    points = points[np.all(np.isfinite(points), axis=1)]
    span = np.ptp(points, axis=0) if len(points) else np.ones(2)
    if np.max(span) <= 4 * max(np.min(span), 1e-12):
        ax.set_aspect("equal", adjustable="datalim")
    else:  # a long thin path: equal axes would leave the panel empty
        ax.set_title(title + " (axes not to scale)", fontsize="medium")
    ax.legend(loc="best", fontsize="small")


_CMAP = "viridis"


def _joint_colours(n: int) -> list[Any]:
    """A colour per joint index 1..N from the colour map (index 0 unused: passive in black)."""
    from matplotlib import colormaps

    cmap = colormaps[_CMAP]
    return [cmap(j / max(n - 1, 1)) for j in range(n)]


def figure_bytes(fig: Any, suffix: str = "png") -> bytes:
    """The figure ``fig`` rendered as a PNG, SVG or PDF file's bytes (by ``suffix``).

    PNG at 150 dpi; SVG and PDF are vector (lines and text), with the fonts embedded as
    paths in SVG so the file looks the same on a machine without them.
    """
    import io

    from matplotlib import rc_context

    fmt = suffix.lstrip(".").lower() or "png"
    buffer = io.BytesIO()
    with rc_context({"svg.fonttype": "path", "pdf.fonttype": 42}):
        fig.savefig(buffer, format=fmt, dpi=150)
    return buffer.getvalue()


def _save_figure(fig: Any, path: str | os.PathLike[str]) -> None:
    from pathlib import Path

    from pa_osc.config.io import atomic_write_bytes

    atomic_write_bytes(path, figure_bytes(fig, Path(path).suffix))
