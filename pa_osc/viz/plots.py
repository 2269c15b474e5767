"""Paper-style figures of a rollout (matplotlib): path, joints, torques, error."""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from pa_osc.simulation.rollout import Rollout

__all__ = ["plot_rollout"]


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

    for j in range(rollout.n):
        ax_q.plot(t, rollout.q[:, j], label=f"q{j + 1}" + (" (passive)" if j == 0 else ""))
    ax_q.set_xlabel("t [s]")
    ax_q.set_ylabel("joint angle [rad]")
    ax_q.set_title("(b) joint angles")
    ax_q.legend(loc="best", fontsize="small")

    limits = rollout.meta.get("torque_limits") or []
    for j in range(rollout.u.shape[1]):
        (line,) = ax_u.plot(t, rollout.u[:, j], label=f"u{j + 2}")
        if len(limits) == 2:
            for bound in (limits[0][j], limits[1][j]):
                ax_u.axhline(bound, color=line.get_color(), ls=":", lw=1)
    ax_u.set_xlabel("t [s]")
    ax_u.set_ylabel("torque [N·m]")
    ax_u.set_title("(c) motor torques (dotted: limits)")
    ax_u.legend(loc="best", fontsize="small")

    ax_err.semilogy(t, np.maximum(rollout.err, 1e-16), color="tab:purple")
    ax_err.set_xlabel("t [s]")
    ax_err.set_ylabel("‖x_d − x‖ [m]")
    ax_err.set_title("(d) task error")
    ax_err.grid(True, which="both", alpha=0.3)

    fig.suptitle(title or str(rollout.meta.get("scenario", "rollout")))
    if path is not None:
        _save_figure(fig, path)
    return fig


def _save_figure(fig: Any, path: str | os.PathLike[str]) -> None:
    import io
    from pathlib import Path

    from pa_osc.config.io import atomic_write_bytes

    suffix = Path(path).suffix.lstrip(".").lower() or "png"
    buffer = io.BytesIO()
    fig.savefig(buffer, format=suffix, dpi=110)
    atomic_write_bytes(path, buffer.getvalue())
