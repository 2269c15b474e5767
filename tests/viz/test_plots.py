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
    assert len(small.axes) == 4  # no colour bar
    big = plot_rollout(synthetic_rollout(60))
    texts = [t.get_text() for ax in big.axes if ax.get_legend() for t in ax.get_legend().texts]
    assert "q1 (passive)" in texts and "torque limits" in texts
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
