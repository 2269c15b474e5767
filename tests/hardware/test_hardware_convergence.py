"""The paper's rig experiment (§V, Fig. 6d) against the emulated rig, through the full path.

Each trial runs the rig runner in lock-step with the twin: 14-bit encoder counts with
latency → multi-turn tracking → filtered velocities → PD law (Kp = diag(45, 60), Kd = 30 I)
→ torque QP (|u2| ≤ 0.3, |u3| ≤ 0.1 N·m from the rig envelope) → currents → VESC CAN
frames → the twin's VESC nodes → plant with friction.

The 20 (initial q, target) pairs were drawn from a seeded generator (numpy seed 2021:
q1 ∈ U(−3, 3), |q2|, |q3| ∈ U(0.3, 2.2) with random signs, target = forward kinematics of
q0 + (U(±1), U(±0.8), U(±0.8))) and kept when the PD law itself, in the ideal simulation
(no friction, exact state, 6 s), reached the target within 1 mm with the elbows inside
±2.8 rad. 20 of 53 draws passed: the rest stall at a constrained singularity (σ_min(J) → 0,
docs/mathematics.md, "Singularities"), a property of law (15), not of the hardware path.
The rig path is tested for keeping the law's convergence despite quantization, latency,
friction and the bus.

By default four of the trials run (``SUBSET``, the hardest: trial 1 ends farthest from
its target with friction and starts farthest from it, trial 3 ends farthest without
friction, trial 14 starts second farthest, trial 4 is the README's ``--emulate``
example); ``-m slow`` (and so ``make test``) runs all 20. Run
``pytest tests/hardware/test_hardware_convergence.py -m slow -s`` to print the full table.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from pa_osc.config.rig import RigConfig
from pa_osc.hardware.session import open_session

pytest.importorskip("can")

DURATION = 5.0  # [s] of simulated time per trial, at the rig's 500 Hz

TRIALS = [
    ([1.542, 2.089, 0.906], [-0.3754, 0.1227]),
    ([-2.869, 0.546, -1.163], [-0.4363, -0.2705]),
    ([2.605, -0.891, 0.387], [-0.3559, 0.2536]),
    ([-2.071, -0.472, -1.855], [-0.2548, -0.188]),
    ([1.419, 1.335, -1.001], [-0.232, 0.4272]),
    ([2.669, -0.45, 1.475], [-0.4221, 0.226]),
    ([1.496, 1.899, 2.175], [-0.1167, -0.0725]),
    ([0.38, -1.576, -2.016], [0.0151, -0.0402]),
    ([-2.635, 1.556, -1.011], [-0.0736, -0.4226]),
    ([1.948, -1.896, 1.219], [0.1076, 0.3397]),
    ([0.35, 1.96, 0.553], [0.0542, 0.2562]),
    ([2.044, -1.174, -1.486], [0.0637, 0.2393]),
    ([-0.068, -2.01, 1.378], [0.1757, -0.284]),
    ([2.863, -1.657, 2.0], [-0.0699, 0.315]),
    ([0.983, -0.73, -0.624], [0.303, 0.1307]),
    ([0.74, 1.339, -1.418], [0.2375, 0.3948]),
    ([1.246, -1.426, 1.718], [0.2645, 0.3279]),
    ([2.513, -1.958, -1.898], [0.0704, 0.092]),
    ([1.955, -0.516, -1.154], [-0.006, 0.5108]),
    ([2.094, 1.426, 0.824], [-0.3021, 0.0757]),
]

SUBSET = (0, 2, 3, 13)  # indices into TRIALS: trials 1, 3, 4 and 14


def _trial(
    config: RigConfig, q0: list[float], target: list[float], friction: bool
) -> dict[str, Any]:
    emulator = config.emulator if friction else config.emulator.without_friction()
    with open_session(config, emulate=True, stepped=True, q0=q0, emulator=emulator) as session:
        result = session.runner.run(target, DURATION)
        true_error = float(np.linalg.norm(session.twin.ee_position() - np.asarray(target)))
    start = float(np.linalg.norm(config.robot.ee_position(np.asarray(q0)) - np.asarray(target)))
    return {
        "fault": result.fault,
        "start": start,
        "measured": result.final_error(),
        "true": true_error,
        "steps": len(result.rollout),
    }


_ROWS: dict[int, dict[str, Any]] = {}  # trial index -> row, so the 20 reuse the 4


def _row(config: RigConfig, index: int) -> dict[str, Any]:
    """Trial ``index`` with and without friction (run once per session)."""
    if index not in _ROWS:
        q0, target = TRIALS[index]
        _ROWS[index] = {
            "trial": index + 1,
            "q0": q0,
            "target": target,
            "friction": _trial(config, q0, target, friction=True),
            "free": _trial(config, q0, target, friction=False),
        }
    return _ROWS[index]


def _table(config: RigConfig, indices: tuple[int, ...]) -> list[dict[str, Any]]:
    """The trials ``indices`` with and without friction; prints their table."""
    rows = [_row(config, index) for index in indices]
    lines = [
        f"{'#':>2} {'q0 [rad]':>24} {'target [m]':>18} {'start':>7} "
        f"{'friction: enc':>13} {'true':>9} {'no friction':>11}"
    ]
    for row in rows:
        q_text = ", ".join(f"{v:+.3f}" for v in row["q0"])
        tgt = ", ".join(f"{v:+.4f}" for v in row["target"])
        lines.append(
            f"{row['trial']:>2} [{q_text}] ({tgt}) {row['friction']['start']:7.4f} "
            f"{row['friction']['measured']:13.2e} {row['friction']['true']:9.2e} "
            f"{row['free']['true']:11.2e}"
        )
    free = [row["free"]["true"] for row in rows]
    fric = [row["friction"]["true"] for row in rows]
    lines.append(
        f"friction: max {max(fric):.2e} m, median {np.median(fric):.2e} m; "
        f"friction-free: max {max(free):.2e} m, median {np.median(free):.2e} m"
    )
    print("\n" + "\n".join(lines))
    return rows


@pytest.fixture(
    scope="module",
    params=[
        pytest.param(SUBSET, id="4_trials"),
        pytest.param(tuple(range(len(TRIALS))), id="20_trials", marks=pytest.mark.slow),
    ],
)
def table(request: pytest.FixtureRequest, rig_config: RigConfig) -> list[dict[str, Any]]:
    """The rows of one set of trials: the default subset, or all 20 under ``-m slow``."""
    rows = _table(rig_config, request.param)
    assert [row["trial"] - 1 for row in rows] == list(request.param)
    return rows


def test_every_trial_runs_to_the_end_without_a_fault(table: list[dict[str, Any]]) -> None:
    expected = round(DURATION * 500)
    for row in table:
        for case in ("friction", "free"):
            assert row[case]["fault"] is None, (row["q0"], case, row[case]["fault"])
            assert row[case]["steps"] == expected


def test_with_friction_every_trial_ends_within_the_papers_bound(
    table: list[dict[str, Any]],
) -> None:
    for row in table:
        # the paper's experimental bound: 0.018 m, both as the encoders see it and truly
        assert row["friction"]["measured"] < 0.018, row
        assert row["friction"]["true"] < 0.018, row
        # and the trials are not trivial: the arm had to move
        assert row["friction"]["start"] > 0.02


def test_friction_free_median_within_3_mm(table: list[dict[str, Any]]) -> None:
    median = float(np.median([row["free"]["true"] for row in table]))
    assert median < 0.003
    measured = float(np.median([row["free"]["measured"] for row in table]))
    assert measured < 0.003
