"""CAN transport over python-can: SocketCAN on the Pi, the virtual bus in tests.

:func:`open_bus` opens a python-can bus with an install or setup hint when it cannot;
:class:`VescBus` sends VESC commands and keeps the latest STATUS / STATUS_4 / PONG of each
motor with the time (on the runner's clock) it arrived. It polls without blocking: the
runner drains the receive queue once per control period.
"""

from __future__ import annotations

import contextlib
import socket
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from pa_osc.config.rig import MotorSpec
from pa_osc.hardware import vesc
from pa_osc.hardware.clock import Clock
from pa_osc.hardware.errors import RigError

__all__ = ["MotorState", "VescBus", "open_bus"]


def _import_can() -> Any:
    try:
        import can
    except ImportError as exc:
        raise RigError(
            "the rig needs python-can, which is not installed; run `pip install 'pa_osc[rig]'` "
            "(or `pip install python-can`)"
        ) from exc
    return can


def open_bus(interface: str, channel: str, bitrate: int | None = None) -> Any:
    """A python-can bus.

    Args:
        interface: ``socketcan`` (the Pi: ``can0`` brought up with ``ip link``),
            ``virtual`` (in-process, tests) or ``udp_multicast`` (across processes).
        channel: interface channel, e.g. ``can0`` or a virtual bus name.
        bitrate: [bit/s]; SocketCAN takes it from ``ip link``, so it is only checked there.

    Raises:
        RigError: python-can is missing or the interface cannot be opened.
    """
    can = _import_can()
    kwargs: dict[str, Any] = {}
    if interface == "virtual":
        kwargs["receive_own_messages"] = False
    try:
        bus = can.Bus(interface=interface, channel=channel, **kwargs)
    except (OSError, can.CanError, ValueError) as exc:
        hint = (
            f"; bring the interface up with `sudo ip link set {channel} up type can bitrate "
            f"{bitrate or 1000000}` and check the CAN hat's overlay in /boot/config.txt"
            if interface == "socketcan"
            else ""
        )
        raise RigError(f"cannot open CAN bus {interface}:{channel} ({exc}){hint}") from exc
    if interface == "udp_multicast":
        _own_group_only(bus)
    return bus


_IP_MULTICAST_ALL = 49
"""Linux's IP_MULTICAST_ALL socket option (``socket`` does not name it)."""


def _own_group_only(bus: Any) -> None:
    """Receive only the bus's own multicast group.

    python-can binds its udp_multicast socket to the port on every address, and Linux
    then delivers to it the datagrams of *every* group any socket of the host joined on
    that port (IP_MULTICAST_ALL defaults to 1): two emulated rigs on different groups, at
    the same time on one machine, would read each other's frames. Cleared where the
    socket is reachable (python-can's ``_multicast._socket``) and the option exists.
    """
    sock = getattr(getattr(bus, "_multicast", None), "_socket", None)
    if sock is None or getattr(bus._multicast, "ip_version", 4) != 4:
        return
    with contextlib.suppress(OSError):
        sock.setsockopt(socket.IPPROTO_IP, _IP_MULTICAST_ALL, 0)


@dataclass
class MotorState:
    """What the host last heard from one VESC.

    Attributes:
        status: the latest STATUS (ERPM, current, duty), or None.
        status4: the latest STATUS_4, or None.
        t_status: arrival time of the latest STATUS in [s] (runner's clock), or None.
        t_pong: arrival time of the latest PONG in [s], or None.
        frames: frames received from this controller.
    """

    status: vesc.Status | None = None
    status4: vesc.Status4 | None = None
    t_status: float | None = None
    t_pong: float | None = None
    frames: int = 0


class VescBus:
    """VESC motors on one CAN bus.

    Args:
        bus: an open python-can bus.
        motors: the motors, joints 2..N in order.
        clock: stamps received frames.
        host_id: sender id of PING frames.
    """

    def __init__(
        self, bus: Any, motors: Sequence[MotorSpec], clock: Clock, host_id: int = vesc.HOST_ID
    ) -> None:
        self.bus = bus
        self.motors = tuple(motors)
        self.clock = clock
        self.host_id = host_id
        self.state = {m.can_id: MotorState() for m in self.motors}
        self.encoder_samples: dict[int, tuple[int, float]] = {}
        """Latest ``EMU_ENCODER`` sample per channel: (raw counts, sample time [s])."""

    def _send(self, frame: vesc.Frame) -> None:
        can = _import_can()
        try:
            self.bus.send(vesc.to_message(frame))
        except can.CanError as exc:
            raise RigError(
                f"CAN send of 0x{frame.arbitration_id:X} failed ({exc}); check the bus wiring, "
                "the 120 Ω terminations and that the VESCs are powered"
            ) from exc

    def send_currents(self, currents: Sequence[float] | np.ndarray) -> None:
        """SET_CURRENT to every motor, in order, currents in [A]."""
        for motor, current in zip(self.motors, currents, strict=True):
            self._send(vesc.encode_set_current(motor.can_id, float(current)))

    def zero_all(self) -> list[str]:
        """SET_CURRENT 0 A to every motor; try each one; return the failures (empty if none)."""
        failures = []
        for motor in self.motors:
            try:
                self._send(vesc.encode_set_current(motor.can_id, 0.0))
            except Exception as exc:  # keep going: every other motor must still be stopped
                failures.append(f"VESC {motor.can_id}: {exc}")
        return failures

    def ping_all(self) -> None:
        """PING every motor; answers arrive as PONG (see :attr:`MotorState.t_pong`)."""
        for motor in self.motors:
            self._send(vesc.encode_ping(motor.can_id, self.host_id))

    def poll(self) -> int:
        """Drain the receive queue without blocking; return the number of frames read."""
        count = 0
        while True:
            message = self.bus.recv(timeout=0.0)
            if message is None:
                return count
            count += 1
            frame = vesc.from_message(message)
            if frame is None:
                continue
            try:
                value = vesc.decode(frame)
            except RigError:
                continue  # a malformed frame from a foreign node: not ours to judge
            now = self.clock.now()
            if isinstance(value, vesc.EmuEncoder):
                self.encoder_samples[value.channel] = (value.counts, now - value.age)
                continue
            if isinstance(value, vesc.Pong):
                if value.controller_id == self.host_id and value.responder_id in self.state:
                    self.state[value.responder_id].t_pong = now
                continue
            if isinstance(value, (vesc.Status, vesc.Status4, vesc.Status5)):
                state = self.state.get(value.controller_id)
                if state is None:
                    continue
                state.frames += 1
                if isinstance(value, vesc.Status):
                    state.status = value
                    state.t_status = now
                elif isinstance(value, vesc.Status4):
                    state.status4 = value

    def close(self) -> None:
        """Shut the python-can bus down."""
        self.bus.shutdown()
