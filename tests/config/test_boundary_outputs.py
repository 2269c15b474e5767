"""The one output layer: devices written in place, links written through, inputs kept."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from pa_osc.cli import main
from pa_osc.config.io import atomic_write_bytes
from pa_osc.config.outputs import check_output
from pa_osc.errors import OutputError

needs_devices = pytest.mark.skipif(
    not (Path("/dev/null").exists() and Path("/dev/full").exists()), reason="no /dev/full"
)


@needs_devices
def test_a_character_device_is_written_in_place_never_replaced(
    capsys: pytest.CaptureFixture[str],
) -> None:
    before = os.stat("/dev/null")
    assert check_output("/dev/null", what="-o") == Path("/dev/null")
    assert main(["urdf", "--n", "3", "-o", "/dev/null", "--quiet"]) == 0
    after = os.stat("/dev/null")
    assert stat.S_ISCHR(after.st_mode) and after.st_rdev == before.st_rdev


@needs_devices
def test_a_full_device_fails_with_one_line_and_stays_a_device(
    capsys: pytest.CaptureFixture[str],
) -> None:
    before = os.stat("/dev/full")
    assert main(["urdf", "--n", "3", "-o", "/dev/full"]) == 2
    err = capsys.readouterr().err
    assert "/dev/full" in err and "No space left on device" in err
    assert len(err.splitlines()) == 1
    after = os.stat("/dev/full")
    assert stat.S_ISCHR(after.st_mode) and after.st_rdev == before.st_rdev


def test_a_symlink_is_written_through(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    real = tmp_path / "results" / "arm.urdf"
    real.parent.mkdir()
    real.write_text("old")
    link = tmp_path / "arm.urdf"
    link.symlink_to(real)
    assert main(["urdf", "--n", "3", "-o", str(link), "--quiet"]) == 0
    assert link.is_symlink() and os.readlink(link) == str(real)
    assert real.read_text().startswith("<?xml")
    assert sorted(p.name for p in real.parent.iterdir()) == ["arm.urdf"]  # no temp file left


def test_a_dangling_symlink_creates_the_file_it_names(tmp_path: Path) -> None:
    link = tmp_path / "run.bin"
    link.symlink_to(tmp_path / "target.bin")
    atomic_write_bytes(link, b"payload")
    assert link.is_symlink() and (tmp_path / "target.bin").read_bytes() == b"payload"


def test_fifos_and_folders_are_refused(tmp_path: Path) -> None:
    fifo = tmp_path / "pipe.urdf"
    os.mkfifo(fifo)
    with pytest.raises(OutputError, match=r"is a FIFO \(named pipe\), not a file to write"):
        check_output(fifo, what="-o")
    with pytest.raises(OutputError, match="is a FIFO"):
        atomic_write_bytes(fifo, b"x")  # the writer refuses it too, without blocking
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
    link = tmp_path / "link.urdf"
    link.symlink_to(fifo)
    with pytest.raises(OutputError, match="is a FIFO"):
        check_output(link, what="-o")


def test_an_output_that_is_an_input_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    journal = tmp_path / "J.npz.partial"
    journal.write_bytes(b"journal bytes")
    assert main(["rig", "recover", str(journal), "--out", str(journal)]) == 2
    assert "is also an input of this command" in capsys.readouterr().err
    assert journal.read_bytes() == b"journal bytes"
    alias = tmp_path / "alias.partial"
    alias.symlink_to(journal)  # the same file by another name
    with pytest.raises(OutputError, match="is also an input"):
        check_output(alias, what="--out", inputs=(journal,))
    config = tmp_path / "robot.yaml"
    config.write_text("name: x\n")
    assert main(["urdf", "--config", str(config), "-o", str(config)]) == 2
    assert "is also an input" in capsys.readouterr().err
    assert config.read_text() == "name: x\n"
