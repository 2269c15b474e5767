"""Counts ↔ angles (wrap-around, multi-turn, negative direction), torque ↔ current, filter."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pa_osc.config.rig import EncoderSpec, MotorSpec
from pa_osc.hardware.mapping import (
    CurrentCommand,
    TurnTracker,
    VelocityFilter,
    angle_from_counts,
    counts_from_angle,
    current_from_torque,
    erpm_from_joint_velocity,
    joint_velocity_from_erpm,
    motor_angle_from_joint,
    torque_from_current,
)

CPT = 16384
COUNT = 2 * math.pi / CPT  # one 14-bit count in [rad]

ENCODERS = [
    EncoderSpec(channel=0, zero_offset=0, direction=1),
    EncoderSpec(channel=1, zero_offset=16000, direction=1),
    EncoderSpec(channel=2, zero_offset=123, direction=-1),
    EncoderSpec(channel=3, zero_offset=16383, direction=-1),
]


@pytest.mark.parametrize("spec", ENCODERS)
@pytest.mark.parametrize("angle", [0.0, 1e-5, -1e-5, 0.5, -0.5, 3.0, -3.0, math.pi - 1e-4])
def test_angle_counts_round_trip_within_one_count(spec: EncoderSpec, angle: float) -> None:
    raw = counts_from_angle(spec, angle)
    assert 0 <= raw < CPT
    tracker = TurnTracker([spec])
    recovered = tracker.angles(np.array([raw]))[0]
    # floor quantization: the reading is at most one count below (in the count direction)
    assert abs(recovered - angle) <= COUNT + 1e-12


@pytest.mark.parametrize("spec", ENCODERS)
def test_counts_angle_round_trip_is_exact(spec: EncoderSpec) -> None:
    for raw in (0, 1, 8191, 8192, 16383, spec.zero_offset):
        # the count's own angle maps back to the same count (centre of the bin)
        angle = angle_from_counts(spec, raw + 0.5)
        assert counts_from_angle(spec, angle) == raw % CPT


def test_zero_offset_and_direction() -> None:
    forward = EncoderSpec(zero_offset=100, direction=1)
    backward = EncoderSpec(zero_offset=100, direction=-1)
    assert angle_from_counts(forward, 100) == 0.0
    assert angle_from_counts(forward, 100 + CPT // 4) == pytest.approx(math.pi / 2)
    assert angle_from_counts(backward, 100 + CPT // 4) == pytest.approx(-math.pi / 2)


@pytest.mark.parametrize("spec", ENCODERS)
def test_multi_turn_tracking_through_wrap_around(spec: EncoderSpec) -> None:
    # a joint turning 2.5 turns forward, then 4 back, sampled finely
    angles = np.concatenate(
        [np.linspace(0.0, 5 * math.pi, 800), np.linspace(5 * math.pi, -3 * math.pi, 1200)]
    )
    tracker = TurnTracker([spec])
    wrapped = 0
    previous = None
    for angle in angles:
        raw = counts_from_angle(spec, float(angle))
        if previous is not None and abs(raw - previous) > CPT // 2:
            wrapped += 1
        previous = raw
        recovered = tracker.angles(np.array([raw]))[0]
        assert abs(recovered - angle) <= COUNT + 1e-9
    assert wrapped >= 4  # the raw reading really did wrap several times


def test_first_reading_is_placed_in_minus_pi_to_pi() -> None:
    spec = EncoderSpec(zero_offset=1000, direction=-1)
    for angle in (-3.1, -1.0, 0.0, 2.0, 3.1):
        tracker = TurnTracker([spec])
        raw = counts_from_angle(spec, angle + 4 * math.pi)  # the sensor cannot tell turns
        assert tracker.angles(np.array([raw]))[0] == pytest.approx(angle, abs=COUNT)


def test_tracker_handles_joints_independently() -> None:
    tracker = TurnTracker(ENCODERS[:3])
    q = np.array([3.0, -3.0, 3.0])
    for _ in range(50):
        q = q + np.array([0.05, -0.05, 0.07])
        raw = np.array([counts_from_angle(s, a) for s, a in zip(ENCODERS[:3], q, strict=True)])
        recovered = tracker.angles(raw)
    np.testing.assert_allclose(recovered, q, atol=COUNT + 1e-9)


MOTORS = [
    MotorSpec(can_id=1, torque_constant=0.0251, current_limit=12.0),
    MotorSpec(can_id=2, torque_constant=0.0251, current_limit=4.0, direction=-1),
    MotorSpec(can_id=3, torque_constant=0.05, current_limit=10.0, direction=-1, reduction=6.0),
]


@pytest.mark.parametrize("motor", MOTORS)
@pytest.mark.parametrize("torque", [0.0, 0.05, -0.05, 0.3, -0.1])
def test_torque_current_round_trip(motor: MotorSpec, torque: float) -> None:
    current = current_from_torque(motor, torque)
    assert torque_from_current(motor, current) == pytest.approx(torque)
    # sign: a positive torque needs a current of sign `direction`
    if torque:
        assert np.sign(current) == np.sign(torque) * motor.direction
    # magnitude: τ = n k_t |I|
    assert abs(current) * motor.torque_constant * motor.reduction == pytest.approx(abs(torque))


def test_current_command_clips_at_the_limit() -> None:
    command = CurrentCommand(MOTORS[:2])
    currents, clipped = command.currents(np.array([0.5, -0.05]))
    assert currents[0] == pytest.approx(12.0)  # 0.5 N·m needs 19.9 A > 12 A
    assert clipped.tolist() == [True, False]
    assert currents[1] == pytest.approx(0.05 / 0.0251)  # direction −1 flips the sign
    np.testing.assert_allclose(command.torques(currents), [12 * 0.0251, -0.05])


@pytest.mark.parametrize("motor", MOTORS)
def test_erpm_round_trip_and_motor_angle(motor: MotorSpec) -> None:
    velocity = -2.5
    erpm = erpm_from_joint_velocity(motor, velocity)
    assert joint_velocity_from_erpm(motor, erpm) == pytest.approx(velocity)
    # 1 rad/s at the joint is n/(2π)·60 rpm at the motor, times the pole pairs
    expected = motor.direction * motor.reduction * 60 / (2 * math.pi) * motor.pole_pairs
    assert erpm_from_joint_velocity(motor, 1.0) == pytest.approx(expected)
    assert motor_angle_from_joint(motor, 0.2) == pytest.approx(
        motor.direction * motor.reduction * 0.2
    )


def test_velocity_filter_tracks_a_ramp_and_rejects_quantization() -> None:
    spec = EncoderSpec()
    tracker = TurnTracker([spec])
    filt = VelocityFilter(1, cutoff=40.0)
    dt, speed = 0.002, 0.7
    estimates = []
    for k in range(1000):
        t = k * dt
        raw = counts_from_angle(spec, speed * t)
        estimates.append(filt.update(t, tracker.angles(np.array([raw])))[0])
    tail = np.array(estimates[500:])
    assert abs(np.mean(tail) - speed) < 0.01
    raw_step = COUNT / dt  # what a plain difference jumps by on one count
    assert np.std(tail) < 0.5 * raw_step


def test_velocity_filter_lag_matches_its_cutoff() -> None:
    # a first-order low-pass reaches 1 − 1/e of a velocity step after 1/(2π f_c)
    cutoff, dt = 10.0, 1e-4
    filt = VelocityFilter(1, cutoff=cutoff)
    filt.update(0.0, np.array([0.0]))
    tau = 1 / (2 * math.pi * cutoff)
    steps = round(tau / dt)
    for k in range(1, steps + 1):
        v = filt.update(k * dt, np.array([k * dt]))[0]  # unit velocity from t = 0
    assert v == pytest.approx(1 - math.exp(-1), abs=0.01)
