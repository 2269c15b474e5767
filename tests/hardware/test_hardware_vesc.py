"""VESC CAN codec against hand-computed vectors, round trips and refusals."""

from __future__ import annotations

import math

import pytest

from pa_osc.errors import PaOscError
from pa_osc.hardware import vesc
from pa_osc.hardware.errors import RigError

pytest.importorskip("can")


def test_set_current_known_vector() -> None:
    # a vector worked by hand: 51 A to controller 23 → id 0x0117, payload 00 00 C7 38
    frame = vesc.encode_set_current(23, 51.0)
    assert frame.arbitration_id == 0x0117
    assert frame.data == bytes.fromhex("0000C738")


def test_negative_current_is_twos_complement_big_endian() -> None:
    frame = vesc.encode_set_current(1, -2.5)  # -2500 = 0xFFFFF63C
    assert frame.arbitration_id == 0x0101
    assert frame.data == bytes.fromhex("FFFFF63C")


def test_status_known_vector_decodes() -> None:
    # STATUS (9) from controller 5: ERPM -1000, 12.3 A, duty 0.5
    frame = vesc.Frame(0x0905, bytes.fromhex("FFFFFC18007B01F4"))
    value = vesc.decode(frame)
    assert isinstance(value, vesc.Status)
    assert value.controller_id == 5
    assert value.erpm == -1000
    assert value.current == pytest.approx(12.3)
    assert value.duty == pytest.approx(0.5)
    assert vesc.encode_status(5, -1000, 12.3, 0.5) == frame


def test_status4_known_vector_decodes() -> None:
    # STATUS_4 (16) from 23: T_fet 25.5 °C, T_motor 30 °C, input -1.5 A, PID pos 180°
    frame = vesc.Frame(0x1017, bytes.fromhex("00FF012CFFF12328"))
    value = vesc.decode(frame)
    assert isinstance(value, vesc.Status4)
    assert (value.temp_fet, value.temp_motor) == pytest.approx((25.5, 30.0))
    assert value.current_in == pytest.approx(-1.5)
    assert value.pid_pos == pytest.approx(180.0)
    assert vesc.encode_status4(23, 25.5, 30.0, -1.5, 180.0) == frame


def test_ping_and_pong_addressing() -> None:
    ping = vesc.encode_ping(23, sender_id=0xFE)
    assert ping.arbitration_id == (17 << 8) | 23
    assert ping.data == bytes([0xFE])
    pong = vesc.encode_pong(sender_id=0xFE, responder_id=23)
    assert pong.arbitration_id == (18 << 8) | 0xFE  # PONG goes to the pinger's id
    decoded = vesc.decode(pong)
    assert isinstance(decoded, vesc.Pong)
    assert decoded.responder_id == 23
    assert decoded.controller_id == 0xFE


@pytest.mark.parametrize("current", [0.0, 0.001, -0.001, 3.141, -12.0, 1999.999])
@pytest.mark.parametrize("cid", [0, 23, 253])
def test_set_current_round_trip(current: float, cid: int) -> None:
    frame = vesc.encode_set_current(cid, current)
    value = vesc.decode(frame)
    assert isinstance(value, vesc.SetCurrent)
    assert value.controller_id == cid
    assert value.current == pytest.approx(current, abs=5e-4)
    assert frame.command == vesc.Command.SET_CURRENT


@pytest.mark.parametrize(
    ("erpm", "current", "duty"), [(0, 0.0, 0.0), (123456, -45.6, -0.95), (-7, 3276.7, 0.001)]
)
def test_status_round_trip(erpm: int, current: float, duty: float) -> None:
    value = vesc.decode(vesc.encode_status(42, erpm, current, duty))
    assert isinstance(value, vesc.Status)
    assert value.erpm == erpm
    assert value.current == pytest.approx(current, abs=0.05)
    assert value.duty == pytest.approx(duty, abs=5e-4)


def test_status5_round_trip() -> None:
    value = vesc.decode(vesc.encode_status5(7, -12345, 24.3))
    assert isinstance(value, vesc.Status5)
    assert value.tachometer == -12345
    assert value.voltage == pytest.approx(24.3)


def test_split_and_make_id_are_inverse() -> None:
    for command in (0, 1, 9, 16, 27, 255):
        for cid in (0, 1, 127, 255):
            assert vesc.split_id(vesc.make_id(command, cid)) == (command, cid)


def test_out_of_range_values_are_refused_with_the_fix() -> None:
    with pytest.raises(RigError, match=r"out of range; use 0\.\.255"):
        vesc.encode_set_current(256, 1.0)
    with pytest.raises(RigError, match="does not fit"):
        vesc.encode_status(1, 0, 4000.0, 0.0)  # 40000 > int16
    with pytest.raises(RigError, match="does not fit"):
        vesc.encode_set_current(1, 3e6)
    assert issubclass(RigError, PaOscError)


def test_short_payload_is_refused() -> None:
    with pytest.raises(RigError, match="expected 8"):
        vesc.decode(vesc.Frame(0x0905, b"\x00\x01"))


def test_unknown_command_decodes_to_none() -> None:
    assert vesc.decode(vesc.Frame((60 << 8) | 3, b"\x00" * 8)) is None


def test_python_can_message_round_trip() -> None:
    frame = vesc.encode_set_current(23, 51.0)
    message = vesc.to_message(frame)
    assert message.is_extended_id
    assert message.arbitration_id == 0x117
    assert vesc.from_message(message) == frame
    import can

    assert vesc.from_message(can.Message(arbitration_id=0x117, is_extended_id=False)) is None


def test_scaling_rounds_to_nearest() -> None:
    # 0.0005 A rounds to 0 or 1 mA, never truncates a sign
    value = vesc.decode(vesc.encode_set_current(1, -0.0016))
    assert isinstance(value, vesc.SetCurrent)
    assert math.isclose(value.current, -0.002)
