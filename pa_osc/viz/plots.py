"""Paper-style figures of a rollout (matplotlib): path, joints, torques, error."""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from pa_osc.simulation.rollout import Rollout

__all__ = ["LEGEND_MAX", "figure_bytes", "plot_rollout"]

LEGEND_MAX = 8
"""Up to this many joints the angle and torque panels name every curve in a legend; beyond,
curves are coloured by joint index with a colour bar, and the legend keeps only the
passive joint and the limits (a legend of N entries would overflow the panel)."""


def plot_rollout(
    rollout: Rollout, path: str | os.PathLike[str] | None = None, *, title: str | None = None
) -> Any:
    """The four panels of the paper's Figs. 2–5 for ``rollout``.

    (a) end-effector path with the target (marker or desired path), (b) joint
    angles, (c) torques with their limit lines, (d) task error on a log scale.

    Args:
        rollout: the run to draw.
        path: if given, the figure is also written there (PNG, SVG or PDF by suffix),
            atomically.
        title: figure title; default the scenario name from the rollout's metadata.

    Returns:
        The matplotlib ``Figure``.
    """
    from matplotlib.figure import Figure  # no pyplot: no global state, any backend

    fig = Figure(figsize=(11, 8), layout="constrained")
    axes = fig.subplots(2, 2)
    ax_path, ax_q, ax_u, ax_err = axes.ravel()
    t = rollout.t

    ax_path.plot(rollout.x[:, 0], rollout.x[:, 1], color="tab:blue", label="end-effector")
    ax_path.plot(*rollout.x[0], "o", color="tab:blue", label="start")
    if rollout.meta.get("setpoint", True) and np.allclose(rollout.x_des, rollout.x_des[0]):
        ax_path.plot(*rollout.x_des[0], "x", color="tab:red", ms=10, mew=2, label="target")
    else:
        ax_path.plot(
            rollout.x_des[:, 0], rollout.x_des[:, 1], "--", color="tab:red", label="desired path"
        )
    ax_path.set_xlabel("x [m]")
    ax_path.set_ylabel("y [m]")
    ax_path.set_aspect("equal", adjustable="datalim")
    ax_path.set_title("(a) end-effector position")
    ax_path.legend(loc="best", fontsize="small")

    many = rollout.n > LEGEND_MAX
    colours = _joint_colours(rollout.n) if many else [None] * rollout.n
    for j in range(rollout.n):
        if many and j == 0:
            ax_q.plot(t, rollout.q[:, 0], color="k", lw=1.6, label="q1 (passive)")
        elif many:
            ax_q.plot(t, rollout.q[:, j], color=colours[j], lw=0.8)
        else:
            ax_q.plot(t, rollout.q[:, j], label=f"q{j + 1}" + (" (passive)" if j == 0 else ""))
    ax_q.set_xlabel("t [s]")
    ax_q.set_ylabel("joint angle [rad]")
    ax_q.set_title("(b) joint angles")
    ax_q.legend(loc="best", fontsize="small")

    limits = rollout.meta.get("torque_limits") or []
    shared = len(limits) == 2 and many
    for j in range(rollout.u.shape[1]):
        if many:
            (line,) = ax_u.plot(t, rollout.u[:, j], color=colours[j + 1], lw=0.8)
        else:
            (line,) = ax_u.plot(t, rollout.u[:, j], label=f"u{j + 2}")
        if len(limits) == 2 and not shared:
            for bound in (limits[0][j], limits[1][j]):
                ax_u.axhline(bound, color=line.get_color(), ls=":", lw=1)
    if shared:  # N−1 pairs of lines would hide the curves: the envelope of the limits
        lower, upper = float(np.min(limits[0])), float(np.max(limits[1]))
        equal = np.ptp(limits[0]) == 0 and np.ptp(limits[1]) == 0
        label = "torque limits" if equal else "widest torque limits"
        ax_u.axhline(lower, color="0.3", ls=":", lw=1, label=label)
        ax_u.axhline(upper, color="0.3", ls=":", lw=1)
    ax_u.set_xlabel("t [s]")
    ax_u.set_ylabel("torque [N·m]")
    ax_u.set_title("(c) motor torques (dotted: limits)")
    if not many or shared:
        ax_u.legend(loc="best", fontsize="small")
    if many:
        from matplotlib.cm import ScalarMappable
        from matplotlib.colors import Normalize

        scale = ScalarMappable(norm=Normalize(1, rollout.n), cmap=_CMAP)
        fig.colorbar(scale, ax=[ax_q, ax_u], label="joint index i (q_i, u_i)", shrink=0.8)

    ax_err.semilogy(t, np.maximum(rollout.err, 1e-16), color="tab:purple")
    ax_err.set_xlabel("t [s]")
    ax_err.set_ylabel("‖x_d − x‖ [m]")
    ax_err.set_title("(d) task error")
    ax_err.grid(True, which="both", alpha=0.3)

    fig.suptitle(title or str(rollout.meta.get("scenario", "rollout")))
    if path is not None:
        _save_figure(fig, path)
    return fig


_CMAP = "viridis"


def _joint_colours(n: int) -> list[Any]:
    """A colour per joint index 1..N from the colour map (index 0 unused: passive in black)."""
    from matplotlib import colormaps

    cmap = colormaps[_CMAP]
    return [cmap(j / max(n - 1, 1)) for j in range(n)]


def figure_bytes(fig: Any, suffix: str = "png") -> bytes:
    """The figure ``fig`` rendered as a PNG, SVG or PDF file's bytes (by ``suffix``)."""
    import io

    buffer = io.BytesIO()
    fig.savefig(buffer, format=suffix.lstrip(".").lower() or "png", dpi=110)
    return buffer.getvalue()


def _save_figure(fig: Any, path: str | os.PathLike[str]) -> None:
    from pathlib import Path

    from pa_osc.config.io import atomic_write_bytes

    atomic_write_bytes(path, figure_bytes(fig, Path(path).suffix))
