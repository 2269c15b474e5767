"""Joint encoders: one interface (raw counts per channel with timestamps), two backends.

* :class:`SpiAS5047D` — AS5047D magnetic encoders on the Raspberry Pi's SPI bus, one chip
  select per encoder (``/dev/spidev<bus>.<channel>``), through ``spidev`` (imported when
  the backend is opened, never at import time).
* :class:`BusEncoders` — the same samples sent over the CAN bus by an emulated rig running
  in another process (``pa-osc rig emulate``), as ``EMU_ENCODER`` frames.
* :class:`EmulatedEncoders` — samples of the emulated rig (:class:`pa_osc.hardware.
  emulator.RigTwin`), quantized to 14 bit and delayed by the twin's encoder latency.

AS5047D SPI protocol (data sheet §6.5): 16-bit frames, SPI mode 1, MSB first. A read
command is ``PARC | 1 (read) | 14-bit address``, with PARC the even parity of bits 0..14.
The answer arrives in the *next* frame as ``PARD | EF | 14-bit data`` (EF = error flag).
Reading ANGLECOM (0x3FFF) is the command ``0xFFFF``; sending it twice returns the angle.
"""

from __future__ import annotations

import abc
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from pa_osc.hardware.errors import RigError, RigFault

__all__ = [
    "ANGLECOM",
    "BusEncoders",
    "EmulatedEncoders",
    "EncoderReading",
    "EncoderSource",
    "SpiAS5047D",
    "as5047d_command",
    "as5047d_parse",
]

ANGLECOM = 0x3FFF
"""AS5047D register: measured angle with dynamic angle error compensation."""

ERRFL = 0x0001
"""AS5047D error register (cleared on read)."""


def _even_parity(value: int) -> int:
    return bin(value & 0x7FFF).count("1") & 1


def as5047d_command(address: int, read: bool = True) -> int:
    """The 16-bit AS5047D command frame for ``address`` (parity bit 15, R/W bit 14)."""
    frame = (address & 0x3FFF) | (0x4000 if read else 0)
    return frame | (_even_parity(frame) << 15)


def as5047d_parse(frame: int, *, where: str = "AS5047D") -> int:
    """The 14-bit data of an AS5047D answer frame.

    Raises:
        RigError: bad parity (a wiring or clock problem) or the error flag set.
    """
    if _even_parity(frame) != (frame >> 15) & 1:
        raise RigError(
            f"{where}: parity error in answer 0x{frame:04X}; check the SPI wiring, the chip "
            "select and that the clock is ≤ 10 MHz in SPI mode 1"
        )
    if frame & 0x4000:
        raise RigError(
            f"{where}: the encoder set its error flag (answer 0x{frame:04X}); read ERRFL "
            "(0x0001) for the cause: framing error, invalid command or parity error"
        )
    return frame & 0x3FFF


@dataclass(frozen=True)
class EncoderReading:
    """One read of every encoder.

    Attributes:
        counts: raw one-turn counts per channel, (N,) int.
        stamps: time each sample was taken, per channel, in [s] on the runner's clock.
    """

    counts: np.ndarray
    stamps: np.ndarray


class EncoderSource(abc.ABC):
    """Reads raw counts from a set of encoder channels, one per joint (base to tip)."""

    channels: tuple[int, ...]
    source: str = "spi"
    """What is read, for messages: ``spi``, ``emulated`` or ``bus`` (remote emulator)."""
    hint: str = "check the SPI wiring and the encoder's supply"
    """What to check when a sample goes stale."""

    @abc.abstractmethod
    def read(self) -> EncoderReading:
        """Sample every channel once."""

    def close(self) -> None:  # noqa: B027 - optional hook
        """Release the hardware."""


class SpiAS5047D(EncoderSource):
    """AS5047D encoders on SPI (one chip select per channel).

    Args:
        channels: chip-select numbers, one per joint.
        bus: SPI bus number (``/dev/spidev<bus>.*``).
        speed_hz: SPI clock in [Hz].
        clock: the runner's clock (``now() -> float`` in [s]) that stamps the samples.
        counts_per_turn: the encoders' resolution (16384 for the AS5047D).
    """

    def __init__(
        self,
        channels: Sequence[int],
        *,
        bus: int = 0,
        speed_hz: int = 1_000_000,
        clock: Callable[[], float],
    ) -> None:
        try:
            import spidev  # deferred: only on the Pi
        except ImportError as exc:
            raise RigError(
                "reading AS5047D encoders needs the 'spidev' package, which is not installed; "
                "on the Raspberry Pi run `pip install spidev` (and enable SPI with "
                "`sudo raspi-config` → Interface Options → SPI), or use --emulate"
            ) from exc
        self.channels = tuple(int(c) for c in channels)
        self._clock = clock
        self._devices: list[Any] = []
        for channel in self.channels:
            device = spidev.SpiDev()
            try:
                device.open(bus, channel)
            except OSError as exc:
                raise RigError(
                    f"cannot open /dev/spidev{bus}.{channel} ({exc}); enable SPI on the Pi and "
                    "check spi.bus and the encoder channel in the rig config"
                ) from exc
            device.max_speed_hz = int(speed_hz)
            device.mode = 0b01
            self._devices.append(device)
        self.bus = bus
        command = as5047d_command(ANGLECOM)
        self._command = [command >> 8, command & 0xFF]

    def read(self) -> EncoderReading:
        """Read ANGLECOM of every encoder (two frames each: the answer comes one late)."""
        counts = np.zeros(len(self._devices), dtype=np.int64)
        stamps = np.zeros(len(self._devices))
        for i, device in enumerate(self._devices):
            device.xfer2(list(self._command))
            answer = device.xfer2(list(self._command))
            stamps[i] = self._clock()
            where = f"AS5047D on /dev/spidev{self.bus}.{self.channels[i]}"
            try:
                counts[i] = as5047d_parse((answer[0] << 8) | answer[1], where=where)
            except RigError as exc:
                raise RigFault(str(exc), kind="encoder", device=where) from exc
        return EncoderReading(counts=counts, stamps=stamps)

    def close(self) -> None:
        """Close the SPI devices."""
        for device in self._devices:
            device.close()
        self._devices = []


class EmulatedEncoders(EncoderSource):
    """Encoders of the emulated rig: the twin's latest sample at least ``latency`` old.

    Args:
        twin: a :class:`pa_osc.hardware.emulator.RigTwin`.
    """

    source = "emulated"
    hint = (
        "the emulated rig stopped sampling its encoders, or its sampling thread was starved "
        "(CPU load without real-time priority: run as root or with CAP_SYS_NICE)"
    )

    def __init__(self, twin: Any) -> None:
        self._twin = twin
        self.channels = tuple(range(twin.config.n))

    def read(self) -> EncoderReading:
        """The twin's quantized sample; its stamp is the time the sample was taken."""
        counts, stamp = self._twin.encoder_sample()
        return EncoderReading(
            counts=np.asarray(counts, dtype=np.int64), stamps=np.full(len(counts), stamp)
        )


class BusEncoders(EncoderSource):
    """Encoders of an emulated rig in another process, read from ``EMU_ENCODER`` frames.

    Args:
        bus: the :class:`pa_osc.hardware.transport.VescBus` that polls the frames.
        channels: the encoder channel of each joint.
    """

    source = "bus"
    hint = "check that `pa-osc rig emulate` is still running on this bus"

    def __init__(self, bus: Any, channels: Sequence[int]) -> None:
        self._bus = bus
        self.channels = tuple(int(c) for c in channels)

    def read(self) -> EncoderReading:
        """The newest sample of each channel; a channel never heard has stamp −∞ (stale)."""
        samples = [self._bus.encoder_samples.get(c, (0, -np.inf)) for c in self.channels]
        return EncoderReading(
            counts=np.array([s[0] for s in samples], dtype=np.int64),
            stamps=np.array([s[1] for s in samples], dtype=float),
        )
