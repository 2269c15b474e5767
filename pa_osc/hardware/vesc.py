"""VESC CAN codec: the frames a VESC motor controller sends and accepts (no bus I/O here).

A VESC frame uses a 29-bit extended identifier ``(command << 8) | controller_id`` and a
big-endian payload of scaled integers (firmware ``comm_can.c``, ``buffer_append_int32``):

==================  ====  ==========================================================
command             id    payload
==================  ====  ==========================================================
``SET_DUTY``         0    int32 duty × 100000
``SET_CURRENT``      1    int32 current [A] × 1000
``SET_CURRENT_BRAKE`` 2   int32 current [A] × 1000
``SET_RPM``          3    int32 ERPM
``STATUS``           9    int32 ERPM, int16 current [A] × 10, int16 duty × 1000
``STATUS_4``        16    int16 T_fet [°C] × 10, int16 T_motor [°C] × 10,
                          int16 input current [A] × 10, int16 PID position [deg] × 50
``PING``            17    uint8 sender id (the VESC answers with ``PONG``)
``PONG``            18    uint8 responder id, uint8 hardware type; sent to the pinger's id
``STATUS_5``        27    int32 tachometer [steps], int16 input voltage [V] × 10, int16 0
``EMU_ENCODER``    240    int32 raw encoder counts, uint32 sample age [µs]; the controller
                          id field carries the encoder channel. Not a VESC command: only
                          the emulated rig sends it, so a runner in another process can
                          read the twin's encoders (``pa-osc rig run --remote-emulator``)
==================  ====  ==========================================================

Example: 51 A to controller 23 is id ``0x0117`` with payload ``00 00 C7 38``.

The functions here return and accept ``(arbitration_id, payload)`` pairs and python-can
``Message`` objects only through :func:`to_message` / :func:`from_message`, so the codec
can be tested without a bus.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from enum import IntEnum
from typing import Any

from pa_osc.hardware.errors import RigError

__all__ = [
    "HOST_ID",
    "Command",
    "EmuEncoder",
    "Frame",
    "Ping",
    "Pong",
    "SetCurrent",
    "Status",
    "Status4",
    "Status5",
    "decode",
    "encode_emu_encoder",
    "encode_ping",
    "encode_pong",
    "encode_set_current",
    "encode_status",
    "encode_status4",
    "encode_status5",
    "from_message",
    "make_id",
    "split_id",
    "to_message",
]

HOST_ID = 0xFE
"""Controller id the host (the Pi) uses as sender of ``PING`` frames."""

_INT32 = (-(2**31), 2**31 - 1)
_INT16 = (-(2**15), 2**15 - 1)


class Command(IntEnum):
    """VESC ``CAN_PACKET_ID`` values used here."""

    SET_DUTY = 0
    SET_CURRENT = 1
    SET_CURRENT_BRAKE = 2
    SET_RPM = 3
    STATUS = 9
    STATUS_2 = 14
    STATUS_3 = 15
    STATUS_4 = 16
    PING = 17
    PONG = 18
    STATUS_5 = 27
    EMU_ENCODER = 0xF0


@dataclass(frozen=True)
class Frame:
    """A raw VESC frame: 29-bit identifier and payload bytes."""

    arbitration_id: int
    data: bytes

    @property
    def command(self) -> int:
        """The command byte, ``arbitration_id >> 8``."""
        return split_id(self.arbitration_id)[0]

    @property
    def controller_id(self) -> int:
        """The controller id, ``arbitration_id & 0xFF``."""
        return split_id(self.arbitration_id)[1]


@dataclass(frozen=True)
class SetCurrent:
    """A ``SET_CURRENT`` command: motor current in [A]."""

    controller_id: int
    current: float


@dataclass(frozen=True)
class Status:
    """``STATUS`` (9): electrical RPM, motor current in [A], duty cycle (−1..1)."""

    controller_id: int
    erpm: int
    current: float
    duty: float


@dataclass(frozen=True)
class Status4:
    """``STATUS_4`` (16): temperatures [°C], input current [A], PID position [deg]."""

    controller_id: int
    temp_fet: float
    temp_motor: float
    current_in: float
    pid_pos: float


@dataclass(frozen=True)
class Status5:
    """``STATUS_5`` (27): tachometer [steps], input voltage [V]."""

    controller_id: int
    tachometer: int
    voltage: float


@dataclass(frozen=True)
class Ping:
    """``PING`` (17) addressed to ``controller_id`` from ``sender_id``."""

    controller_id: int
    sender_id: int


@dataclass(frozen=True)
class Pong:
    """``PONG`` (18): the answer of ``responder_id`` to a ping from ``controller_id``."""

    controller_id: int
    responder_id: int
    hw_type: int


@dataclass(frozen=True)
class EmuEncoder:
    """``EMU_ENCODER`` (emulator only): raw counts of ``channel`` and the sample's age [s]."""

    channel: int
    counts: int
    age: float


Decoded = SetCurrent | Status | Status4 | Status5 | Ping | Pong | EmuEncoder


def make_id(command: int, controller_id: int) -> int:
    """The 29-bit identifier ``(command << 8) | controller_id``.

    Raises:
        RigError: the controller id is not in 0..255 or the command not in 0..255.
    """
    if not 0 <= int(controller_id) <= 0xFF:
        raise RigError(
            f"VESC controller id {controller_id} is out of range; use 0..255 "
            "(set it in VESC Tool → App Settings → General → Controller ID)"
        )
    if not 0 <= int(command) <= 0xFF:
        raise RigError(f"VESC command {command} is out of range 0..255")
    return (int(command) << 8) | int(controller_id)


def split_id(arbitration_id: int) -> tuple[int, int]:
    """``(command, controller_id)`` of a 29-bit identifier."""
    return (arbitration_id >> 8) & 0xFF, arbitration_id & 0xFF


def _scaled(value: float, scale: float, bounds: tuple[int, int], what: str) -> int:
    number = round(float(value) * scale)
    if not bounds[0] <= number <= bounds[1]:
        raise RigError(
            f"{what} = {value} does not fit the VESC field (scaled by {scale:g} it must lie in "
            f"{bounds[0]}..{bounds[1]}); command a smaller value"
        )
    return number


def encode_set_current(controller_id: int, current: float) -> Frame:
    """``SET_CURRENT``: ``current`` in [A] (positive drives the motor forward)."""
    value = _scaled(current, 1000.0, _INT32, "current [A]")
    return Frame(make_id(Command.SET_CURRENT, controller_id), struct.pack(">i", value))


def encode_status(controller_id: int, erpm: float, current: float, duty: float) -> Frame:
    """``STATUS``: electrical RPM, motor current in [A], duty cycle."""
    payload = struct.pack(
        ">ihh",
        _scaled(erpm, 1.0, _INT32, "erpm"),
        _scaled(current, 10.0, _INT16, "current [A]"),
        _scaled(duty, 1000.0, _INT16, "duty"),
    )
    return Frame(make_id(Command.STATUS, controller_id), payload)


def encode_status4(
    controller_id: int, temp_fet: float, temp_motor: float, current_in: float, pid_pos: float
) -> Frame:
    """``STATUS_4``: temperatures in [°C], input current in [A], PID position in [deg]."""
    payload = struct.pack(
        ">hhhh",
        _scaled(temp_fet, 10.0, _INT16, "temp_fet [°C]"),
        _scaled(temp_motor, 10.0, _INT16, "temp_motor [°C]"),
        _scaled(current_in, 10.0, _INT16, "current_in [A]"),
        _scaled(pid_pos, 50.0, _INT16, "pid_pos [deg]"),
    )
    return Frame(make_id(Command.STATUS_4, controller_id), payload)


def encode_status5(controller_id: int, tachometer: int, voltage: float) -> Frame:
    """``STATUS_5``: tachometer in [steps], input voltage in [V]."""
    payload = struct.pack(
        ">ihh",
        _scaled(tachometer, 1.0, _INT32, "tachometer"),
        _scaled(voltage, 10.0, _INT16, "voltage [V]"),
        0,
    )
    return Frame(make_id(Command.STATUS_5, controller_id), payload)


def encode_ping(controller_id: int, sender_id: int = HOST_ID) -> Frame:
    """``PING`` to ``controller_id``; the VESC answers ``PONG`` to ``sender_id``."""
    make_id(0, sender_id)  # range check
    return Frame(make_id(Command.PING, controller_id), bytes([sender_id]))


def encode_pong(sender_id: int, responder_id: int, hw_type: int = 0) -> Frame:
    """``PONG`` from ``responder_id``, addressed to the pinger ``sender_id``."""
    make_id(0, responder_id)
    return Frame(make_id(Command.PONG, sender_id), bytes([responder_id, hw_type & 0xFF]))


def encode_emu_encoder(channel: int, counts: int, age: float) -> Frame:
    """``EMU_ENCODER``: the emulated encoder ``channel`` read ``counts``, ``age`` [s] ago."""
    age_us = min(max(round(age * 1e6), 0), 2**32 - 1)
    payload = struct.pack(">iI", int(counts), age_us)
    return Frame(make_id(Command.EMU_ENCODER, channel), payload)


def _need(frame: Frame, size: int, name: str) -> None:
    if len(frame.data) < size:
        raise RigError(
            f"VESC {name} frame from controller {frame.controller_id} has {len(frame.data)} "
            f"bytes, expected {size}; check the bus for a non-VESC node using this id"
        )


def decode(frame: Frame) -> Decoded | None:
    """The value carried by ``frame``, or None for a command this codec does not handle.

    Raises:
        RigError: a known command with a payload that is too short.
    """
    command, cid = split_id(frame.arbitration_id)
    data = frame.data
    if command == Command.SET_CURRENT:
        _need(frame, 4, "SET_CURRENT")
        return SetCurrent(cid, struct.unpack(">i", data[:4])[0] / 1000.0)
    if command == Command.STATUS:
        _need(frame, 8, "STATUS")
        erpm, current, duty = struct.unpack(">ihh", data[:8])
        return Status(cid, erpm, current / 10.0, duty / 1000.0)
    if command == Command.STATUS_4:
        _need(frame, 8, "STATUS_4")
        t_fet, t_motor, i_in, pid = struct.unpack(">hhhh", data[:8])
        return Status4(cid, t_fet / 10.0, t_motor / 10.0, i_in / 10.0, pid / 50.0)
    if command == Command.STATUS_5:
        _need(frame, 6, "STATUS_5")
        tach, volts = struct.unpack(">ih", data[:6])
        return Status5(cid, tach, volts / 10.0)
    if command == Command.PING:
        _need(frame, 1, "PING")
        return Ping(cid, data[0])
    if command == Command.PONG:
        _need(frame, 1, "PONG")
        return Pong(cid, data[0], data[1] if len(data) > 1 else 0)
    if command == Command.EMU_ENCODER:
        _need(frame, 8, "EMU_ENCODER")
        counts, age_us = struct.unpack(">iI", data[:8])
        return EmuEncoder(cid, counts, age_us * 1e-6)
    return None


def to_message(frame: Frame) -> Any:
    """A python-can ``Message`` (extended id) carrying ``frame``."""
    import can

    return can.Message(arbitration_id=frame.arbitration_id, data=frame.data, is_extended_id=True)


def from_message(message: Any) -> Frame | None:
    """The :class:`Frame` of a python-can message, or None for standard-id/error/remote frames."""
    if (
        not getattr(message, "is_extended_id", False)
        or getattr(message, "is_error_frame", False)
        or getattr(message, "is_remote_frame", False)
    ):
        return None
    return Frame(int(message.arbitration_id), bytes(message.data))
