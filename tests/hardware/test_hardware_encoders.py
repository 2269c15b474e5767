"""AS5047D framing, the SPI backend (with a stand-in spidev), and the optional import."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
import types
from typing import ClassVar

import numpy as np
import pytest

from pa_osc.hardware.encoders import (
    ANGLECOM,
    SpiAS5047D,
    as5047d_command,
    as5047d_parse,
)
from pa_osc.hardware.errors import RigError, RigFault


def _parity(value: int) -> int:
    return bin(value & 0x7FFF).count("1") % 2


def _answer(data: int, error: bool = False) -> int:
    frame = (data & 0x3FFF) | (0x4000 if error else 0)
    return frame | (_parity(frame) << 15)


def test_anglecom_read_command_is_0xffff() -> None:
    # 0x3FFF | read bit = 0x7FFF: fifteen ones, odd, so the parity bit is set
    assert as5047d_command(ANGLECOM) == 0xFFFF


def test_errfl_read_command() -> None:
    # 0x0001 | read bit = 0x4001: two ones, even, parity bit clear
    assert as5047d_command(0x0001) == 0x4001


@pytest.mark.parametrize("data", [0, 1, 0x1234, 0x2AAA, 0x3FFF])
def test_parse_answer(data: int) -> None:
    assert as5047d_parse(_answer(data)) == data


def test_parse_rejects_bad_parity_and_error_flag() -> None:
    with pytest.raises(RigError, match="parity error"):
        as5047d_parse(_answer(0x1234) ^ 0x8000)
    with pytest.raises(RigError, match="error flag"):
        as5047d_parse(_answer(0x0100, error=True))


class _FakeSpiDev:
    """Answers ANGLECOM one frame late, as the AS5047D does."""

    angles: ClassVar[dict[int, int]] = {}

    def __init__(self) -> None:
        self.mode = 0
        self.max_speed_hz = 0
        self._pending: list[int] | None = None
        self.channel = -1

    def open(self, bus: int, device: int) -> None:
        self.channel = device

    def xfer2(self, data: list[int]) -> list[int]:
        assert (data[0] << 8) | data[1] == 0xFFFF  # the test double only knows ANGLECOM
        answer = self._pending or [0, 0]
        value = _answer(self.angles[self.channel])
        self._pending = [value >> 8, value & 0xFF]
        return answer

    def close(self) -> None:
        self.channel = -1


def test_spi_backend_reads_every_channel(monkeypatch: pytest.MonkeyPatch) -> None:
    fake = types.ModuleType("spidev")
    fake.SpiDev = _FakeSpiDev  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "spidev", fake)
    monkeypatch.setattr(_FakeSpiDev, "angles", {0: 11, 1: 8192, 2: 16383})
    ticks = iter(np.arange(0.0, 1.0, 0.001))
    source = SpiAS5047D([0, 1, 2], bus=0, speed_hz=2_000_000, clock=lambda: float(next(ticks)))
    reading = source.read()
    assert reading.counts.tolist() == [11, 8192, 16383]
    assert np.all(np.diff(reading.stamps) > 0)  # each channel stamped when read
    assert all(device.mode == 0b01 for device in source._devices)  # SPI mode 1
    source.close()


def test_spi_backend_turns_an_encoder_error_into_a_fault(monkeypatch: pytest.MonkeyPatch) -> None:
    class _Broken(_FakeSpiDev):
        def xfer2(self, data: list[int]) -> list[int]:
            value = _answer(0, error=True)
            return [value >> 8, value & 0xFF]

    fake = types.ModuleType("spidev")
    fake.SpiDev = _Broken  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "spidev", fake)
    source = SpiAS5047D([3], bus=1, clock=lambda: 0.0)
    with pytest.raises(RigFault, match=r"spidev1\.3") as info:
        source.read()
    assert info.value.kind == "encoder"


@pytest.mark.skipif(importlib.util.find_spec("spidev") is not None, reason="spidev installed")
def test_missing_spidev_names_the_install() -> None:
    with pytest.raises(RigError, match="pip install spidev"):
        SpiAS5047D([0], clock=lambda: 0.0)


def test_core_does_not_import_the_hardware_layer() -> None:
    code = (
        "import sys, pa_osc, pa_osc.core.model, pa_osc.simulation, pa_osc.core.controller;"
        "bad = [m for m in sys.modules if m == 'can' or m.startswith('pa_osc.hardware')];"
        "print(bad); sys.exit(1 if bad else 0)"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr


def test_cli_parser_does_not_import_python_can() -> None:
    # `pa-osc --help` stays fast: the rig subcommand imports python-can in its handlers only
    code = (
        "import sys; import pa_osc.cli as cli; cli.build_parser();"
        "assert 'rig' in cli.build_parser()._subparsers._group_actions[0].choices;"
        "sys.exit(1 if 'can' in sys.modules or 'spidev' in sys.modules else 0)"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
