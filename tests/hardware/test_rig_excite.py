"""``pa-osc rig excite``: the windowed Fourier reference, the joint PD, the regressor's
condition number, the plan inside the envelope, and the run through ``rig run``'s path."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from pa_osc import Robot, Rollout
from pa_osc.config.rig import load_rig
from pa_osc.hardware.excitation import FourierExcitation, JointPD
from pa_osc.hardware.excitation_plan import (
    MARGIN,
    base_columns,
    plan_excitation,
    regressor_condition,
)
from pa_osc.hardware.excitation_plan import _regressor_rows as regressor_rows
from pa_osc.hardware.rig_log import log_row

ROOT = Path(__file__).resolve().parents[2]
TWIN = ROOT / "configs" / "rigs" / "pa2_rig_twin.yaml"


def _excitation(duration: float = 6.0) -> FourierExcitation:
    return FourierExcitation(
        start=(-1.9, -1.9),
        period=2.0,
        amplitudes=((0.3, 0.0, 0.1, 0.0), (0.0, 0.2, 0.0, 0.05)),
        phases=((0.4, 0.0, 1.3, 0.0), (0.0, 2.1, 0.0, 0.7)),
        duration=duration,
        ramp=1.0,
    )


def test_reference_derivatives_match_finite_differences() -> None:
    ex = _excitation()
    t = np.linspace(0.05, 5.95, 60)
    h = 1e-5
    q, dq, ddq = ex.reference(t)
    q_plus, dq_plus, _ = ex.reference(t + h)
    q_minus, dq_minus, _ = ex.reference(t - h)
    np.testing.assert_allclose(dq, (q_plus - q_minus) / (2 * h), atol=1e-6)
    np.testing.assert_allclose(ddq, (dq_plus - dq_minus) / (2 * h), atol=1e-5)
    assert q.shape == (60, 2) and ex.reference(1.0)[0].shape == (2,)


def test_reference_starts_and_ends_at_rest_at_the_start_pose() -> None:
    ex = _excitation()
    for t in (0.0, ex.duration, -1.0, ex.duration + 1.0):
        q, dq, ddq = ex.reference(t)
        np.testing.assert_allclose(q, ex.start, atol=1e-15)
        np.testing.assert_allclose(dq, 0.0, atol=1e-15)
        np.testing.assert_allclose(ddq, 0.0, atol=1e-15)


def test_disjoint_harmonics_enclose_no_area_over_a_period() -> None:
    """∮ q2 dq3 over a full period of the un-windowed middle is 0 (no first-order drift)."""
    ex = _excitation(duration=10.0)
    t = np.linspace(4.0, 6.0, 20001)  # the window is 1 here: one period of 2 s
    q, dq, _ = ex.reference(t)
    area = np.trapezoid(q[:, 0] * dq[:, 1], t)
    scale = np.trapezoid(np.abs(q[:, 0] * dq[:, 1]), t)
    assert abs(area) < 1e-6 * scale
    # the same harmonics on both joints enclose an area
    shared = FourierExcitation(
        start=(0.0, 0.0), period=2.0, amplitudes=((0.3,), (0.2,)), phases=((0.0,), (1.0,)),
        duration=10.0, ramp=1.0,
    )  # fmt: skip
    q, dq, _ = shared.reference(t)
    assert abs(np.trapezoid(q[:, 0] * dq[:, 1], t)) > 0.01


def test_joint_pd_is_a_clipped_pd_and_logs_like_a_control_step() -> None:
    config = load_rig(TWIN)
    ex = _excitation()
    kp, kd = np.array([0.01, 50.0]), np.array([0.001, 0.03])  # joint 3 saturates
    pd = JointPD(config.robot, ex, kp, kd, config.torque_limits())
    q, dq = np.array([0.1, -1.7, -2.0]), np.array([0.3, 1.0, -2.0])
    step = pd.step(1.3, q, dq)
    q_d, dq_d, _ = ex.reference(1.3)
    raw = kp * (q_d - q[1:]) + kd * (dq_d - dq[1:])
    lower, upper = config.torque_limits()
    np.testing.assert_allclose(step.u, np.clip(raw, lower, upper))
    np.testing.assert_allclose(step.tau_osc[1:], raw)
    assert step.qp.saturated.tolist() == [False, True]
    np.testing.assert_allclose(step.x, config.robot.ee_position(q))
    q_ref = np.array([q[0], *q_d])
    assert step.err == pytest.approx(np.linalg.norm(config.robot.ee_position(q_ref) - step.x))
    M = pin.crba(config.robot.model, config.robot.model.createData(), q)
    assert step.p1 == pytest.approx(M[0] @ dq)
    row = log_row(1.3, q, dq, step, np.zeros(3), np.zeros(3), np.zeros(2), [], False)
    assert row["qp_status"] == 0 and math.isnan(row["sigma_min"])


def test_regressor_rows_times_parameters_are_the_inverse_dynamics_plus_friction() -> None:
    robot = Robot.uniform(3)
    rng = np.random.default_rng(3)
    b, c, vs = np.array([0.1, 0.2, 0.3]), np.array([0.05, 0.02, 0.01]), 0.02
    theta = np.concatenate(
        [*(robot.model.inertias[i].toDynamicParameters() for i in range(1, 4)), b, c]
    )
    q, dq, ddq = (rng.normal(size=(5, 3)) for _ in range(3))
    W = regressor_rows(robot, q, dq, ddq, vs)
    data = robot.model.createData()
    expected = np.concatenate(
        [
            pin.rnea(robot.model, data, q[i], dq[i], ddq[i]) + b * dq[i] + c * np.tanh(dq[i] / vs)
            for i in range(5)
        ]
    )
    np.testing.assert_allclose(W @ theta, expected, atol=1e-10)


@pytest.mark.parametrize(("n", "inertial"), [(3, 7), (4, 10)])
def test_base_columns_of_a_planar_chain(n: int, inertial: int) -> None:
    """A planar chain of N revolute z joints has 3N − 2 base inertial parameters."""
    columns = base_columns(Robot.uniform(n))
    assert len(columns) == inertial + 2 * n  # + viscous and Coulomb per joint
    assert inertial == 3 * n - 2


def test_condition_number_tells_a_rich_run_from_a_poor_one() -> None:
    robot = Robot.uniform(3)
    dt = 0.002
    t = np.arange(0, 6, dt)[:, None]
    rich = np.hstack(
        [0.3 * np.sin(1.1 * t), np.sin(2 * t) + 0.4 * np.sin(5 * t + 1), np.cos(3 * t)]
    )
    poor = np.hstack([np.zeros_like(t), np.sin(2 * t), np.zeros_like(t)])  # one joint moves
    cond_rich, count = regressor_condition(robot, rich, dt)
    cond_poor, _ = regressor_condition(robot, poor, dt)
    assert count == 13
    assert cond_rich < 100
    assert cond_poor > 1e3 * cond_rich


@pytest.fixture(scope="module")
def plan():
    config = load_rig(TWIN)
    return config, plan_excitation(config, config.emulator.q0, 8.0, candidates=2)


def test_plan_stays_inside_the_envelope_and_the_box(plan) -> None:
    config, p = plan
    assert p.ok and p.verdict.kind == "ok" and p.reason == ""
    assert p.verdict.peak_torque <= 0.95
    q = p.verdict.rollout.q
    lower = np.array(config.safety.position_lower)
    upper = np.array(config.safety.position_upper)
    assert np.all(q >= lower) and np.all(q <= upper)
    ref = np.array(p.excitation.reference(np.linspace(0, 8, 4001))[0])
    assert np.all(ref >= lower[1:] + MARGIN - 1e-9) and np.all(ref <= upper[1:] - MARGIN + 1e-9)
    assert 1 < p.condition < 100 and p.base_count == 13


def test_a_start_at_the_limit_is_refused_saying_what_to_change() -> None:
    config = load_rig(TWIN)
    p = plan_excitation(config, [0.0, 2.85, 0.0], 8.0)
    assert not p.ok and p.verdict is None
    assert "joint2 starts at +2.850 rad" in p.reason and "start nearer the middle" in p.reason


def test_a_fault_during_excitation_stops_the_motors_and_keeps_the_log(plan, tmp_path) -> None:
    pytest.importorskip("can")
    from pa_osc.hardware.session import open_session

    config, p = plan
    log = tmp_path / "excite.npz"
    with open_session(config, emulate=True, stepped=True) as session:
        session.twin.silence("encoders", at=1.0)
        result = session.runner.run(
            config.robot.ee_position(np.array(config.emulator.q0)), 8.0,
            log_path=log, controller=p.controller(config),
        )  # fmt: skip
        currents = session.twin.motor_currents()
        session.twin.advance_to(session.twin.t + 0.01)
        after = session.twin.motor_currents()
    assert result.fault is not None and result.exit_code == 1
    assert "stale" in str(result.fault).lower() or result.fault.kind == "stale"
    assert np.all(after == 0.0), (currents, after)
    saved = Rollout.load(log)
    assert 0 < len(saved) < 8.0 / config.period
    assert saved.meta["fault"] is not None


def test_rig_excite_cli_on_the_twin(tmp_path: Path, capsys) -> None:
    pytest.importorskip("can")
    from pa_osc.cli import main

    log = tmp_path / "excite.npz"
    code = main(
        ["rig", "excite", str(TWIN), "--emulate", "--stepped", "--duration", "6", "--log", str(log)]
    )
    out = capsys.readouterr().out
    assert code == 0, out
    assert "regressor condition number" in out and "preflight: OK" in out
    assert f"log saved to {log}" in out
    rollout = Rollout.load(log)
    assert len(rollout) == 3000
    meta = rollout.meta
    assert meta["law"] == "joint_pd" and meta["excitation"]["kind"] == "fourier"
    assert meta["twin"]["differs_from_model"] is True and meta["condition_number"] > 1
    assert "current_meas" in rollout.extra and "q_true" in rollout.extra
    ref = FourierExcitation(
        **{k: v for k, v in meta["excitation"].items() if k not in ("kind",)}
    ).reference(rollout.t)[0]
    assert np.sqrt(np.mean((ref - rollout.q[:, 1:]) ** 2)) < 0.05  # [rad]: it tracked


def test_rig_excite_refused_start_exits_3(tmp_path: Path, capsys) -> None:
    pytest.importorskip("can")
    from pa_osc.cli import main

    code = main(
        ["rig", "excite", str(TWIN), "--emulate", "--stepped", "--duration", "6",
         "--q0=0,2.85,0", "--log", str(tmp_path / "x.npz")]
    )  # fmt: skip
    err = capsys.readouterr().err
    assert code == 3
    assert "refused the excitation" in err and "joint2" in err
    assert not (tmp_path / "x.npz").exists()
