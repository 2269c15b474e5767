"""The rig twin answers on the virtual CAN bus as the VESCs do, with the physics it claims."""

from __future__ import annotations

import math
import uuid
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from pa_osc.config.rig import RigConfig, load_rig
from pa_osc.hardware import vesc
from pa_osc.hardware.emulator import RigTwin
from pa_osc.hardware.errors import RigError
from pa_osc.simulation import Plant

can = pytest.importorskip("can")

RIG = Path(__file__).resolve().parents[2] / "configs" / "rigs" / "pa2_rig.yaml"
Q0 = np.array([0.3, -1.2, 0.9])


@pytest.fixture(scope="module")
def config() -> RigConfig:
    return load_rig(RIG)


@pytest.fixture
def buses() -> Iterator[tuple[object, object]]:
    channel = f"test-twin-{uuid.uuid4().hex}"
    twin_bus = can.Bus(interface="virtual", channel=channel)
    host_bus = can.Bus(interface="virtual", channel=channel)
    yield twin_bus, host_bus
    twin_bus.shutdown()
    host_bus.shutdown()


def _frames(bus: object) -> list[vesc.Frame]:
    frames = []
    while (message := bus.recv(timeout=0.0)) is not None:  # type: ignore[attr-defined]
        frame = vesc.from_message(message)
        if frame is not None:
            frames.append(frame)
    return frames


def _send(bus: object, frame: vesc.Frame) -> None:
    bus.send(vesc.to_message(frame))  # type: ignore[attr-defined]


def test_set_current_applies_kt_times_current_to_the_plant(config: RigConfig, buses) -> None:
    twin_bus, host = buses
    free = config.emulator.without_friction()
    twin = RigTwin(config, twin_bus, emulator=replace(free, command_latency=0.0), q0=Q0)
    _send(host, vesc.encode_set_current(23, 2.0))
    _send(host, vesc.encode_set_current(24, -1.0))
    twin.advance_to(0.02)
    # independent expectation: the plant under u = k_t · I (direction +1, reduction 1)
    u = np.array([0.0251 * 2.0, 0.0251 * -1.0])
    q, dq = Q0.copy(), np.zeros(3)
    plant = Plant(config.robot)
    for _ in range(40):
        q, dq = plant.step(q, dq, u, 0.0005)
    np.testing.assert_allclose(twin.q, q, atol=1e-12)
    np.testing.assert_allclose(twin.dq, dq, atol=1e-10)
    np.testing.assert_allclose(twin.motor_currents(), [2.0, -1.0])


def test_negative_direction_and_reduction_flip_and_scale_the_torque(
    config: RigConfig, buses
) -> None:
    twin_bus, host = buses
    joints = list(config.joints)
    assert joints[2].motor is not None
    motor = replace(joints[2].motor, direction=-1, reduction=2.0)
    joints[2] = replace(joints[2], motor=motor)
    flipped = replace(config, joints=tuple(joints))
    free = replace(config.emulator.without_friction(), command_latency=0.0)
    twin = RigTwin(flipped, twin_bus, emulator=free, q0=Q0)
    _send(host, vesc.encode_set_current(24, 1.0))
    twin.advance_to(0.01)
    q, dq = Q0.copy(), np.zeros(3)
    plant = Plant(config.robot)
    for _ in range(20):
        q, dq = plant.step(q, dq, np.array([0.0, -2.0 * 0.0251]), 0.0005)
    np.testing.assert_allclose(twin.dq, dq, atol=1e-10)
    assert twin.dq[2] < 0  # positive current, negative direction: the joint turns negative


def test_current_is_clipped_at_the_motor_limit(config: RigConfig, buses) -> None:
    twin_bus, host = buses
    twin = RigTwin(config, twin_bus, q0=Q0)
    _send(host, vesc.encode_set_current(23, 100.0))
    _send(host, vesc.encode_set_current(24, -100.0))
    twin.advance_to(0.002)
    np.testing.assert_allclose(twin.motor_currents(), [12.0, -4.0])


def test_command_latency_delays_the_current(config: RigConfig, buses) -> None:
    twin_bus, host = buses
    spec = replace(config.emulator, command_latency=0.003)
    twin = RigTwin(config, twin_bus, emulator=spec, q0=Q0)
    _send(host, vesc.encode_set_current(23, 1.0))
    twin.advance_to(0.0025)
    assert twin.motor_currents()[0] == 0.0
    twin.advance_to(0.004)
    assert twin.motor_currents()[0] == 1.0


def test_vesc_command_timeout_releases_the_motor(config: RigConfig, buses) -> None:
    twin_bus, host = buses
    twin = RigTwin(config, twin_bus, q0=Q0)
    _send(host, vesc.encode_set_current(23, 1.0))
    twin.advance_to(0.4)
    assert twin.motor_currents()[0] == 1.0
    twin.advance_to(config.emulator.command_timeout + 0.01)
    assert twin.motor_currents()[0] == 0.0


def test_ping_is_answered_with_pong_to_the_sender(config: RigConfig, buses) -> None:
    twin_bus, host = buses
    twin = RigTwin(config, twin_bus, q0=Q0)
    _send(host, vesc.encode_ping(24, sender_id=0xFE))
    twin.service_bus()
    pongs = [vesc.decode(f) for f in _frames(host) if f.command == vesc.Command.PONG]
    assert len(pongs) == 1
    assert isinstance(pongs[0], vesc.Pong)
    assert pongs[0].responder_id == 24
    assert pongs[0].controller_id == 0xFE


def test_status_broadcast_rate_and_content(config: RigConfig, buses) -> None:
    twin_bus, host = buses
    twin = RigTwin(config, twin_bus, q0=Q0)
    twin.advance_to(0.1)
    frames = _frames(host)
    status = [vesc.decode(f) for f in frames if f.command == vesc.Command.STATUS]
    status4 = [vesc.decode(f) for f in frames if f.command == vesc.Command.STATUS_4]
    per_motor = 0.1 / config.emulator.status_period
    for cid in (23, 24):
        mine = [s for s in status if s.controller_id == cid]  # type: ignore[union-attr]
        assert len(mine) == pytest.approx(per_motor, abs=1)
        assert len([s for s in status4 if s.controller_id == cid]) >= 1  # type: ignore[union-attr]
    # PID position is the motor angle in degrees (direction +1, reduction 1)
    last4 = [s for s in status4 if s.controller_id == 24][-1]  # type: ignore[union-attr]
    assert last4.pid_pos == pytest.approx(math.degrees(Q0[2]) % 360, abs=0.05)  # type: ignore[union-attr]


def test_status_reports_erpm_of_a_moving_joint(config: RigConfig, buses) -> None:
    twin_bus, host = buses
    free = config.emulator.without_friction()
    twin = RigTwin(config, twin_bus, emulator=free, q0=Q0)
    _send(host, vesc.encode_set_current(23, 3.0))
    twin.advance_to(0.05)
    _frames(host)  # drop the history
    twin.advance_to(0.05 + config.emulator.status_period)
    status = [vesc.decode(f) for f in _frames(host) if f.command == vesc.Command.STATUS]
    mine = [s for s in status if s.controller_id == 23][-1]  # type: ignore[union-attr]
    expected = twin.dq[1] * 60 / (2 * math.pi) * 11  # 11 pole pairs
    assert mine.erpm == pytest.approx(expected, abs=0.02 * abs(expected) + 1)  # type: ignore[union-attr]
    assert mine.current == pytest.approx(3.0)  # type: ignore[union-attr]


def test_encoder_sample_is_quantized_and_late(config: RigConfig, buses) -> None:
    twin_bus, host = buses
    free = config.emulator.without_friction()
    twin = RigTwin(config, twin_bus, emulator=free, q0=Q0)
    _send(host, vesc.encode_set_current(23, 3.0))
    history = {}
    for k in range(1, 41):
        twin.advance_to(k * 0.0005)
        history[round(twin.t, 6)] = twin.q.copy()
    counts, stamp = twin.encoder_sample()
    assert stamp == pytest.approx(twin.t - free.encoder_latency)
    q_then = history[round(stamp, 6)]
    count = 2 * math.pi / 16384
    for spec, c, angle in zip([j.encoder for j in config.joints], counts, q_then, strict=True):
        assert 0 <= c < 16384
        # one 14-bit count below the true angle at the sample time (floor quantization)
        continuous = (spec.zero_offset + spec.direction * angle / count) % 16384
        assert c == math.floor(continuous)
    assert not np.allclose(q_then, twin.q)  # the arm moved since: the latency is real


def test_silenced_node_stops_answering(config: RigConfig, buses) -> None:
    twin_bus, host = buses
    twin = RigTwin(config, twin_bus, q0=Q0)
    twin.silence(24, at=0.01)
    twin.advance_to(0.02)
    frames = _frames(host)
    late = [f for f in frames if f.command == vesc.Command.STATUS and f.controller_id == 24]
    early = [f for f in frames if f.command == vesc.Command.STATUS and f.controller_id == 23]
    assert len(late) == pytest.approx(0.01 / config.emulator.status_period, abs=1)
    assert len(early) == pytest.approx(0.02 / config.emulator.status_period, abs=1)
    _send(host, vesc.encode_ping(24))
    twin.service_bus()
    assert not [f for f in _frames(host) if f.command == vesc.Command.PONG]
    with pytest.raises(RigError, match="has VESC CAN ids 23, 24; give one of them"):
        twin.silence(99)


def test_friction_slows_a_coasting_joint(config: RigConfig, buses) -> None:
    twin_bus, host = buses
    with_friction = RigTwin(config, twin_bus, q0=Q0)
    spin = np.array([0.0, 0.0, 2.0])
    with_friction.dq = spin.copy()
    with_friction.advance_to(0.2)
    free = RigTwin(config, host, emulator=config.emulator.without_friction(), q0=Q0)
    free.dq = spin.copy()
    free.advance_to(0.2)
    # energy is lost with friction, kept without it
    M_f = config.robot.terms(with_friction.q, with_friction.dq).M
    M_0 = config.robot.terms(free.q, free.dq).M
    e_f = 0.5 * with_friction.dq @ M_f @ with_friction.dq
    e_0 = 0.5 * free.dq @ M_0 @ free.dq
    e_start = 0.5 * spin @ config.robot.terms(Q0, spin).M @ spin
    assert e_0 == pytest.approx(e_start, rel=1e-6)
    assert e_f < 0.9 * e_start
