"""Opening a rig: the bus, the encoders, the clock, and the emulated twin when asked.

:func:`open_session` wires a :class:`~pa_osc.hardware.loop.RigRunner` to one of three
back ends and returns a :class:`RigSession` (a context manager that closes them):

* the real rig: python-can on the config's bus, AS5047D encoders on SPI, the wall clock;
* the emulated rig in this process (``emulate=True``): the twin plays the VESCs on a bus
  (a fresh virtual one by default) and its encoders are read directly; lock-stepped with
  the loop on a stepped clock (``stepped=True``), or free-running in a thread;
* an emulated rig in another process (``remote_emulator=True``, ``pa-osc rig emulate``):
  the encoders come over the bus as ``EMU_ENCODER`` frames.
"""

from __future__ import annotations

import uuid
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from pa_osc.config.rig import EmulatorSpec, RigConfig
from pa_osc.hardware.clock import Clock, SteppedClock, WallClock
from pa_osc.hardware.encoders import BusEncoders, EmulatedEncoders, EncoderSource, SpiAS5047D
from pa_osc.hardware.errors import RigError
from pa_osc.hardware.loop import RigRunner
from pa_osc.hardware.transport import VescBus, open_bus

__all__ = ["RigSession", "default_channel", "open_session"]


def default_channel(interface: str) -> str:
    """The channel used when ``--bus`` differs from the config's and no ``--channel`` is given.

    ``udp_multicast``: python-can's default IPv4 group; ``virtual``: ``pa-osc-rig``;
    ``socketcan``: ``can0``.
    """
    if interface == "udp_multicast":
        return "239.74.163.2"  # python-can's UdpMulticastBus.DEFAULT_GROUP_IPv4
    if interface == "virtual":
        return "pa-osc-rig"
    return "can0"


@dataclass
class RigSession:
    """A runner wired to its bus, encoders and clock (and the twin when emulating).

    Use as a context manager; :meth:`close` stops the twin and shuts the buses down.
    """

    config: RigConfig
    runner: RigRunner
    clock: Clock
    bus: VescBus
    encoders: EncoderSource
    twin: Any = None
    twin_bus: Any = None
    channel: str = ""

    def close(self) -> None:
        """Stop the twin's thread, close the encoders and shut the buses down."""
        if self.twin is not None:
            self.twin.stop()
        self.encoders.close()
        self.bus.close()
        if self.twin_bus is not None:
            self.twin_bus.shutdown()

    def __enter__(self) -> RigSession:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _open_remote(
    config: RigConfig, interface: str | None, channel: str | None, out: Any
) -> RigSession:
    clock = WallClock()
    raw = open_bus(
        interface or config.bus.interface, channel or config.bus.channel, config.bus.bitrate
    )
    bus = VescBus(raw, config.motors, clock)
    encoders = BusEncoders(bus, [j.encoder.channel for j in config.joints])
    runner = RigRunner(config, bus, encoders, clock, out=out)
    return RigSession(config, runner, clock, bus, encoders, channel=channel or "")


def _open_real(
    config: RigConfig, interface: str | None, channel: str | None, out: Any
) -> RigSession:
    sources = {j.encoder.source for j in config.joints}
    if sources != {"spi"}:
        raise RigError(
            f"{config.source}: encoder source(s) {sorted(sources - {'spi'})} need the emulated "
            "rig; run with --emulate or set every encoder's source to spi"
        )
    clock = WallClock()
    raw = open_bus(
        interface or config.bus.interface, channel or config.bus.channel, config.bus.bitrate
    )
    bus = VescBus(raw, config.motors, clock)
    try:
        encoders = SpiAS5047D(
            [j.encoder.channel for j in config.joints],
            bus=config.spi_bus,
            speed_hz=config.spi_speed_hz,
            clock=clock.now,
        )
    except BaseException:
        bus.close()
        raise
    runner = RigRunner(config, bus, encoders, clock, out=out)
    return RigSession(config, runner, clock, bus, encoders, channel=channel or "")


def _open_emulated(
    config: RigConfig,
    *,
    stepped: bool,
    interface: str | None,
    channel: str | None,
    q0: Sequence[float] | None,
    emulator: EmulatorSpec | None,
    out: Any,
) -> RigSession:
    from pa_osc.hardware.emulator import RigTwin

    interface = interface or "virtual"
    channel = channel or f"pa-osc-rig-{uuid.uuid4().hex[:12]}"
    twin_raw = open_bus(interface, channel)
    host_raw = open_bus(interface, channel)
    wall = None if stepped else WallClock()
    twin = RigTwin(
        config,
        twin_raw,
        emulator=emulator,
        q0=None if q0 is None else np.asarray(q0, float),
        t0=0.0 if wall is None else wall.now(),
    )
    clock: Clock
    if wall is None:
        clock = SteppedClock(advance=twin.advance_to)
    else:
        clock = wall
        twin.start(wall)
    bus = VescBus(host_raw, config.motors, clock)
    encoders = EmulatedEncoders(twin)
    runner = RigRunner(
        config,
        bus,
        encoders,
        clock,
        truth=lambda: twin.q.copy(),
        out=out,
        helper_threads=twin.thread_ids,
        truth_meta=twin.truth_meta(),
    )
    return RigSession(config, runner, clock, bus, encoders, twin, twin_raw, channel)


def open_session(
    config: RigConfig,
    *,
    emulate: bool = False,
    stepped: bool = False,
    interface: str | None = None,
    channel: str | None = None,
    q0: Sequence[float] | None = None,
    emulator: EmulatorSpec | None = None,
    remote_emulator: bool = False,
    out: Callable[[str], None] | None = None,
) -> RigSession:
    """Open the bus and encoders of a rig, or of its emulated twin.

    Args:
        config: the rig config.
        emulate: run against the twin (emulated VESCs on the bus, emulated encoders).
        stepped: with ``emulate``, lock-step the twin with the loop (simulated time).
        interface: python-can interface; default ``virtual`` when emulating, else the
            config's ``bus.interface``.
        channel: bus channel; default a fresh virtual channel when emulating, else the
            config's ``bus.channel``.
        q0: the twin's initial joint angles [rad] (default the config's ``emulator.q0``).
        emulator: the twin's physics/timing (default the config's).
        remote_emulator: the twin runs in another process (``pa-osc rig emulate``) on this
            bus; read its encoders from its ``EMU_ENCODER`` frames instead of SPI.
        out: where the runner's progress lines go (default ``print``).

    Raises:
        RigError: contradictory options, or a bus or encoder that cannot be opened.
    """
    if stepped and not emulate:
        raise RigError("stepped (lock-step) mode runs against the emulated rig only; add --emulate")
    if emulate and remote_emulator:
        raise RigError("--emulate runs the twin in this process; drop --remote-emulator")
    if interface is not None and channel is None and interface != config.bus.interface:
        channel = default_channel(interface)
    if remote_emulator:
        return _open_remote(config, interface, channel, out)
    if not emulate:
        return _open_real(config, interface, channel, out)
    return _open_emulated(
        config,
        stepped=stepped,
        interface=interface,
        channel=channel,
        q0=q0,
        emulator=emulator,
        out=out,
    )
