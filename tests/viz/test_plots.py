"""The paper-style figure: legends that fit their panels for any N."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from pa_osc.simulation.rollout import Rollout
from pa_osc.viz.plots import LEGEND_MAX, plot_rollout


def synthetic_rollout(n: int, steps: int = 50, *, equal_limits: bool = True) -> Rollout:
    """A rollout of N joints with smooth made-up channels (the figure only draws them)."""
    rng = np.random.default_rng(n)
    t = np.linspace(0.0, 1.0, steps)
    phase = rng.uniform(0, np.pi, n)
    q = np.sin(t[:, None] * 3 + phase)
    u = 0.5 * np.cos(t[:, None] * 2 + phase[1:])
    upper = np.full(n - 1, 1.0) if equal_limits else np.linspace(0.5, 1.5, n - 1)
    x = np.column_stack([np.cos(t), np.sin(t)])
    return Rollout(
        t=t,
        q=q,
        dq=np.gradient(q, t, axis=0),
        u=u,
        tau_osc=np.zeros((steps, n)),
        x=x,
        x_des=np.tile(x[-1], (steps, 1)),
        err=np.linalg.norm(x - x[-1], axis=1),
        p1=np.zeros(steps),
        sigma_min=np.ones(steps),
        qp_iters=np.ones(steps, dtype=np.int32),
        qp_status=np.ones(steps, dtype=np.int32),
        saturated=np.zeros((steps, n - 1), dtype=bool),
        step_time=np.zeros(steps),
        meta={
            "scenario": f"synthetic N = {n}",
            "torque_limits": [(-upper).tolist(), upper.tolist()],
        },
    )


def legend_boxes(fig: Any) -> list[tuple[Any, Any]]:
    """(legend extent, axes extent) in display units, after drawing."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    renderer = canvas.get_renderer()
    return [
        (ax.get_legend().get_window_extent(renderer), ax.get_window_extent(renderer))
        for ax in fig.axes
        if ax.get_legend() is not None
    ]


@pytest.mark.parametrize(("n", "equal"), [(3, True), (8, True), (60, True), (60, False)])
def test_every_legend_fits_inside_its_panel(n: int, equal: bool) -> None:
    fig = plot_rollout(synthetic_rollout(n, equal_limits=equal))
    boxes = legend_boxes(fig)
    assert boxes
    for legend, axes in boxes:
        assert legend.x0 >= axes.x0 - 1 and legend.x1 <= axes.x1 + 1
        assert legend.y0 >= axes.y0 - 1 and legend.y1 <= axes.y1 + 1


def test_small_n_names_every_joint_and_large_n_uses_a_colour_bar() -> None:
    small = plot_rollout(synthetic_rollout(3))
    texts = [t.get_text() for ax in small.axes if ax.get_legend() for t in ax.get_legend().texts]
    assert {"q1 (passive)", "q2", "q3", "u2", "u3"} <= set(texts)
    assert not [ax for ax in small.axes if ax.get_ylabel().startswith("joint index")]
    big = plot_rollout(synthetic_rollout(60))
    texts = [t.get_text() for ax in big.axes if ax.get_legend() for t in ax.get_legend().texts]
    assert "q1 (passive)" in texts and "torque limits ±1 N·m" in texts
    assert len(texts) <= LEGEND_MAX
    uneven = plot_rollout(synthetic_rollout(60, equal_limits=False))
    assert any(
        ax.get_legend() and "widest torque limits" in ax.get_legend().texts[0].get_text()
        for ax in uneven.axes
    )
    (bar,) = [ax for ax in big.axes if ax.get_ylabel().startswith("joint index")]
    assert bar.get_ylim() == pytest.approx((1, 60))


def test_figure_is_written(tmp_path: Path) -> None:
    out = tmp_path / "fig.png"
    plot_rollout(synthetic_rollout(60), out)
    assert out.read_bytes()[:4] == b"\x89PNG"


def settling_rollout(n: int = 3, steps: int = 400) -> Rollout:
    """A stabilization-like run: torques that decay within the first tenth of 10 s."""
    run = synthetic_rollout(n, steps)
    t = np.linspace(0.0, 10.0, steps)
    decay = np.exp(-t / 0.2)[:, None]
    return Rollout(**{**run.__dict__, "t": t, "u": 0.8 * decay * np.ones((steps, n - 1))})


def test_the_limits_are_one_labelled_pair_and_the_torques_differ_in_style() -> None:
    fig = plot_rollout(synthetic_rollout(3))
    torque_axes = [ax for ax in fig.axes if ax.get_ylabel() == "torque [N·m]"]
    (ax,) = torque_axes
    texts = [t.get_text() for t in ax.get_legend().texts]
    assert "torque limits ±1 N·m" in texts and {"u2", "u3"} <= set(texts)
    curves = [line for line in ax.get_lines() if line.get_label() in ("u2", "u3")]
    assert len({line.get_linestyle() for line in curves}) == 2  # u2 cannot hide under u3
    limit_lines = [line for line in ax.get_lines() if list(line.get_ydata()) in ([1, 1], [-1, -1])]
    colours = {line.get_color() for line in limit_lines} | {c.get_color() for c in curves}
    assert len(limit_lines) == 2 and len(colours) == 3  # the limits have their own colour
    assert all(a.xaxis.get_gridlines()[0].get_visible() for a in fig.axes if a.get_xlabel())


def test_a_run_that_settles_early_gets_a_broken_time_axis() -> None:
    fig = plot_rollout(settling_rollout())
    torque = [ax for ax in fig.axes if ax.get_title() == "transient"]
    assert len(torque) == 2  # joint angles and torques, each zoomed on the transient
    for ax in torque:
        assert ax.get_xlim()[1] < 2.0  # the transient's zoom, not the 10 s run
    whole = [ax for ax in fig.axes if "whole run" in ax.get_title()]
    assert [ax.get_xlim()[1] for ax in whole] == [10.0, 10.0]
    steady = plot_rollout(synthetic_rollout(3))  # torques that never settle: one axis
    assert not [ax for ax in steady.axes if ax.get_title() == "transient"]


def test_the_title_names_the_scenario_and_its_description() -> None:
    fig = plot_rollout(synthetic_rollout(3), description="what   the run\nshows")
    assert fig.get_suptitle() == "synthetic N = 3\nwhat the run shows"


@pytest.mark.parametrize("suffix", ["svg", "pdf"])
def test_vector_figures_are_vector(tmp_path: Path, suffix: str) -> None:
    out = tmp_path / f"fig.{suffix}"
    plot_rollout(settling_rollout(), out)
    data = out.read_bytes()
    if suffix == "svg":
        assert b"<svg" in data[:400] and b"<image" not in data  # no raster inside
    else:
        assert data[:5] == b"%PDF-" and b"/Subtype /Image" not in data
