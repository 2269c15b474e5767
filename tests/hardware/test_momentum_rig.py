"""The rig twin with and without momentum awareness (docs/mathematics.md, "Non-zero momentum").

The 20 trials of tests/hardware/test_hardware_convergence.py on the twin with friction, through the
full rig path, with the rig config's ``controller.momentum`` set to ``zero`` (the paper's
PD law, damping J q̇ = Jx P q̇) and to ``measured`` (the default: p1 = A q̇ from the filtered
velocity, damping the tip's true velocity). Friction at the support makes p1 ≠ 0.
Run ``pytest tests/hardware/test_momentum_rig.py -m slow -s`` for the side-by-side table.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pa_osc.config.rig import RigConfig
from pa_osc.hardware.session import open_session
from tests.hardware.test_hardware_convergence import DURATION, TRIALS

pytest.importorskip("can")


def _trial(config: RigConfig, mode: str, q0: list[float], target: list[float]) -> dict[str, float]:
    spec = dataclasses.replace(config.controller, momentum=mode)
    config = dataclasses.replace(config, controller=spec)
    with open_session(
        config, emulate=True, stepped=True, q0=q0, emulator=config.emulator
    ) as session:
        assert session.runner.make_controller(target).law.momentum == mode
        result = session.runner.run(target, DURATION)
        final = float(np.linalg.norm(session.twin.ee_position() - np.asarray(target)))
    run = result.rollout
    error = np.linalg.norm(np.asarray(run.x_des) - np.asarray(run.x), axis=1)
    t = np.asarray(run.t)
    return {
        "fault": result.fault,
        "final": final,
        "mean": float(np.trapezoid(error, t) / (t[-1] - t[0])),  # ∫‖e‖ dt / T
        "p1": float(np.max(np.abs(run.p1))),
    }


@pytest.mark.slow
def test_twin_with_friction_zero_vs_measured_momentum(rig_config: RigConfig) -> None:
    rows = [
        {mode: _trial(rig_config, mode, q0, target) for mode in ("zero", "measured")}
        for q0, target in TRIALS
    ]
    lines = ["#  final zero  final meas.  mean zero  mean meas.  max|p1| zero  max|p1| meas."]
    for i, row in enumerate(rows):
        z, m = row["zero"], row["measured"]
        lines.append(
            f"{i + 1:2d} {z['final']:10.2e} {m['final']:12.2e} {z['mean']:10.2e} "
            f"{m['mean']:11.2e} {z['p1']:13.2e} {m['p1']:14.2e}"
        )
    print("\n" + "\n".join(lines))
    for row in rows:
        for mode in ("zero", "measured"):
            assert row[mode]["fault"] is None
            assert row[mode]["final"] < 0.018  # the paper's experimental bound
            assert row[mode]["p1"] > 1e-4  # friction at the support did inject momentum
