"""Velocities and accelerations by zero-phase filtering, and the whole path from a logged
run (angles, held torques) to the parameters on a simulated excitation."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pa_osc.config.rig import load_rig
from pa_osc.errors import ConfigError
from pa_osc.identification import (
    differentiate,
    dynamic_parameters,
    identify,
    read_rig_log,
    samples,
)
from pa_osc.simulation import Friction
from tests.support.identification_data import excite, write_rig_log

T = np.arange(0.0, 10.0, 0.002)  # 500 Hz, as the rig logs
W1, W2 = 2 * np.pi * 1.0, 2 * np.pi * 2.5


def _sinusoid() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    q = np.column_stack([0.8 * np.sin(W1 * T) + 0.3 * np.sin(W2 * T + 1), 0.5 * np.cos(W2 * T)])
    dq = np.column_stack(
        [0.8 * W1 * np.cos(W1 * T) + 0.3 * W2 * np.cos(W2 * T + 1), -0.5 * W2 * np.sin(W2 * T)]
    )
    ddq = np.column_stack(
        [
            -0.8 * W1**2 * np.sin(W1 * T) - 0.3 * W2**2 * np.sin(W2 * T + 1),
            -0.5 * W2**2 * np.cos(W2 * T),
        ]
    )
    return q, dq, ddq


def test_the_derivatives_of_a_sinusoid_match_the_analytic_ones() -> None:
    """At the default 10 Hz cutoff: q̇ to 5e-4 and q̈ to 3e-3 of their peaks (central
    differences alone: (ω Δt)² / 6 = 1.6e-4 at 2.5 Hz); with 14-bit angles, 1e-3 and 5e-3."""
    q, dq, ddq = _sinusoid()
    d = differentiate(T, q)
    k = d.keep
    assert k[0] == 150 and k[-1] == T.size - 151  # three cutoff periods dropped at each end
    assert np.max(np.abs(d.dq - dq[k])) < 5e-4 * np.max(np.abs(dq))
    assert np.max(np.abs(d.ddq - ddq[k])) < 3e-3 * np.max(np.abs(ddq))
    counts = 2 * np.pi / 16384
    quantized = differentiate(T, np.floor(q / counts) * counts)
    assert np.max(np.abs(quantized.dq - dq[k])) < 1e-3 * np.max(np.abs(dq))
    assert np.max(np.abs(quantized.ddq - ddq[k])) < 5e-3 * np.max(np.abs(ddq))


def test_no_lag_zero_phase() -> None:
    """A causal filter would delay the estimate; this one's error is even in time shift:
    the best shift of the estimate against the truth is zero."""
    q, dq, _ = _sinusoid()
    d = differentiate(T, q, cutoff=5.0)
    errors = [np.max(np.abs(np.roll(d.dq, s, axis=0) - dq[d.keep])[10:-10]) for s in (-1, 0, 1)]
    assert errors[1] < min(errors[0], errors[2])


@pytest.mark.parametrize(
    ("cutoff", "phrase"), [(300.0, "below half the log's sample rate"), (1e-3, "too few")]
)
def test_a_bad_cutoff_is_refused(cutoff: float, phrase: str) -> None:
    q, _, _ = _sinusoid()
    with pytest.raises(ConfigError, match=phrase):
        differentiate(T, q, cutoff)


@pytest.fixture(scope="module")
def rig():
    return load_rig(Path(__file__).resolve().parents[2] / "configs/rigs/pa2_rig.yaml")


def test_a_simulated_excitation_gives_the_parameters_through_the_log(rig, tmp_path) -> None:
    """Noise-free angles at 500 Hz, torques held over each period, friction on every
    joint: base parameters within 0.1 %, friction within 1 % (the filter's bias)."""
    friction = Friction(viscous=[1.5e-3, 1.2e-3, 8e-4], coulomb=[6e-3, 4e-3, 3e-3], smoothing=0.02)
    run = excite(rig.robot, friction, duration=12.0)
    log = read_rig_log(write_rig_log(tmp_path / "excite.npz", rig.robot, run))
    data = samples(log, rig.motors, cutoff=20.0, smoothing=0.02)
    result = identify(
        rig.robot.model, data.q, data.dq, data.ddq, data.tau, smoothing=0.02, sign=data.sign
    )
    truth = result.base.of(dynamic_parameters(rig.robot.model, friction.viscous, friction.coulomb))
    errors = result.errors(truth)
    inertial = [k for k, name in enumerate(result.names) if not name.startswith("f")]
    assert np.nanmax(np.abs(errors[inertial])) < 1e-3
    np.testing.assert_allclose(result.viscous, friction.viscous, rtol=1e-2)
    np.testing.assert_allclose(result.coulomb, friction.coulomb, rtol=1e-2)
    assert result.condition < 100


def test_14_bit_angles_and_the_twins_latencies_stay_within_5_and_10_percent(rig, tmp_path) -> None:
    """The twin's encoders (14 bit, 0.5 ms old) and command latency (0.2 ms) on the true
    plant pa2_rig_true.yaml, 20 s of excitation: with the defaults (10 Hz, delay = the
    rig's 0.7 ms), base parameters within 5 % and friction within 10 % (measured: 0.8 %
    and 3 %)."""
    from pa_osc import Robot

    true = Robot.from_config(Path(rig.source).parent.parent / "robots" / "pa2_rig_true.yaml")
    f = true.config.friction
    friction = Friction(viscous=f.viscous, coulomb=f.coulomb, smoothing=0.02)
    run = excite(
        true,
        friction,
        duration=20.0,
        counts_per_turn=16384,
        encoder_latency=5e-4,
        command_latency=2e-4,
    )
    log = read_rig_log(write_rig_log(tmp_path / "twin.npz", rig.robot, run))
    data = samples(log, rig.motors, cutoff=10.0, smoothing=0.02, delay=7e-4)
    result = identify(
        rig.robot.model, data.q, data.dq, data.ddq, data.tau, smoothing=0.02, sign=data.sign
    )
    truth = result.base.of(dynamic_parameters(true.model, f.viscous, f.coulomb))
    errors = np.abs(result.errors(truth))
    friction_rows = result.base.friction_rows
    inertial = np.setdiff1d(np.arange(result.base.rank), friction_rows)
    assert np.nanmax(errors[inertial]) < 0.05
    assert np.max(errors[friction_rows]) < 0.10


def _jittered_log(rng: np.random.Generator) -> tuple[object, np.ndarray]:
    """A timed log (sample_t, send_t) of a loop whose steps wake 0-4 ms late, with angles
    q(t) = the sinusoid of :func:`_sinusoid` and commands of random values."""
    from pa_osc.identification.logs import RigLog

    due = T + rng.uniform(0.0, 0.004, T.size) * (rng.random(T.size) < 0.3)
    busy = rng.uniform(1e-4, 6e-4, T.size)  # from the wake-up to the send
    wake, send = np.empty(T.size), np.empty(T.size)
    for k in range(T.size):  # a step wakes when due, or when the one before has sent
        wake[k] = max(due[k], send[k - 1] + 1e-5) if k else due[k]
        send[k] = wake[k] + busy[k]
    sample = np.column_stack([wake - 0.0005, wake - 0.0005])
    sample[1::7] = sample[:-1:7]  # a sample read twice (the encoder had no newer one)
    q = np.column_stack(
        [0.8 * np.sin(W1 * sample[:, 0]) + 0.3 * np.sin(W2 * sample[:, 0] + 1),
         0.5 * np.cos(W2 * sample[:, 1])]
    )  # fmt: skip
    held = np.column_stack([np.zeros(T.size), rng.normal(size=T.size)])
    log = RigLog(Path("x.npz"), wake, q, held[:, 1:], {}, sample, send)
    return log, held


def test_a_jittered_log_is_put_on_a_uniform_grid_with_the_angles_at_their_sample_times() -> None:
    from pa_osc.identification.logs import uniform

    log, held = _jittered_log(np.random.default_rng(0))
    grid, q, _ = uniform(log, held, delay=2e-4)
    steps = np.diff(grid)
    np.testing.assert_allclose(steps, np.median(np.diff(log.t)), rtol=1e-9)
    exact = np.column_stack([0.8 * np.sin(W1 * grid) + 0.3 * np.sin(W2 * grid + 1),
                             0.5 * np.cos(W2 * grid)])  # fmt: skip
    # linear interpolation between fresh samples h apart: error ≤ h²/8 max|q̈|
    _, _, ddq = _sinusoid()
    h = np.max(np.diff(np.unique(log.sample_t[:, 0])))
    assert np.max(np.abs(q - exact)) <= h**2 / 8 * np.max(np.abs(ddq)) * 1.01
    # taking the angles at the wake times instead (what the old alignment did) is 10× off
    naive = np.column_stack([np.interp(grid, log.t, log.q[:, j]) for j in range(2)])
    assert np.max(np.abs(naive - exact)) > 10 * np.max(np.abs(q - exact))


def test_the_grid_torque_is_what_the_second_difference_of_a_double_integrator_sees() -> None:
    """q̈ = u under the zero-order hold of each command from its send time + delay,
    integrated independently on a 1 µs grid: its three-point second difference on the
    uniform grid equals the torque uniform() gives."""
    from pa_osc.identification.filtering import second_difference
    from pa_osc.identification.logs import uniform

    log, held = _jittered_log(np.random.default_rng(1))
    delay = 2e-4
    grid, _, tau = uniform(log, held, delay)
    fine = np.arange(log.send_t[0] + delay, grid[-1] + 0.003, 1e-6)
    k = np.searchsorted(log.send_t + delay, fine, side="right") - 1
    u = held[k, 1]
    dq = np.concatenate([[0.0], np.cumsum((u[1:] + u[:-1]) / 2) * 1e-6])
    q = np.concatenate([[0.0], np.cumsum((dq[1:] + dq[:-1]) / 2) * 1e-6])
    at = np.interp(grid, fine, q)
    np.testing.assert_allclose(second_difference(grid, at)[1:-1], tau[1:-1, 1], atol=2e-3)
    assert np.std(tau[:, 1]) > 0.3  # not trivially small
