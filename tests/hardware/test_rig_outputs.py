"""Nothing recorded is lost: unwritable logs refused first, a journal during the run, a
fallback when the final save fails, and the rows of a killed run recovered."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import uuid
from pathlib import Path

import numpy as np
import pytest

from pa_osc.cli import main
from pa_osc.config.rig import load_rig
from pa_osc.errors import RolloutError
from pa_osc.hardware.errors import RigError
from pa_osc.hardware.journal import MAGIC, ChunkedBuffer, Journal, journal_path, read_journal
from pa_osc.hardware.rig_log import check_log_path, extra_shapes
from pa_osc.hardware.session import open_session
from pa_osc.simulation import Rollout
from pa_osc.simulation.rollout import CHANNELS

can = pytest.importorskip("can")

ROOT = Path(__file__).resolve().parents[2]
RIG = ROOT / "configs" / "rigs" / "pa2_rig.yaml"
TARGET = [-0.2548, -0.188]
Q0 = [-2.071, -0.472, -1.855]


def _read_only_dir(tmp_path: Path) -> Path:
    """A folder no file can be created in: chmod 555, or /proc when root ignores modes."""
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    probe = folder / "probe"
    try:
        probe.touch()
    except OSError:
        return folder
    probe.unlink()
    return Path("/proc")  # root writes anywhere but here (Linux)


@pytest.mark.parametrize(
    ("make", "phrase"),
    [
        (lambda tmp: tmp, "is a directory; give a file name"),
        (lambda tmp: (tmp / "f").write_text("x") and tmp / "f" / "log.npz", "is a file, not a"),
        (lambda tmp: _read_only_dir(tmp) / "log.npz", "cannot create files in"),
    ],
    ids=["directory", "under-a-file", "read-only"],
)
def test_an_unwritable_log_is_refused_before_the_bus_opens(
    tmp_path: Path, capsys, make, phrase: str
) -> None:
    log = make(tmp_path)
    with pytest.raises(RigError, match=phrase):
        check_log_path(log)
    channel = f"test-log-{uuid.uuid4().hex}"
    listener = can.Bus(interface="virtual", channel=channel)
    try:
        code = main(
            ["rig", "run", str(RIG), "--target=-0.2548,-0.188", "--emulate", "--stepped",
             "--channel", channel, "--log", str(log)]
        )  # fmt: skip
        heard = listener.recv(timeout=0.0)
    finally:
        listener.shutdown()
    err = capsys.readouterr().err
    assert code == 2
    assert phrase in err and len(err.strip().splitlines()) == 1
    assert heard is None  # the bus was never opened, let alone written


def test_a_failed_final_save_goes_to_a_fallback_file(tmp_path: Path) -> None:
    config = load_rig(RIG)
    folder = tmp_path / "logs"
    folder.mkdir()
    log = folder / "run.npz"
    fallback = tmp_path / "fallback"
    fallback.mkdir()

    def lose_the_folder(k: int, t: float) -> None:
        if k == 10:  # the folder is replaced by a file mid-run: the save must fail
            for child in folder.iterdir():
                child.unlink()
            folder.rmdir()
            folder.write_text("not a folder any more")

    with open_session(config, emulate=True, stepped=True, q0=Q0) as rig:
        result = rig.runner.run(
            TARGET, 0.2, log_path=log, on_step=lose_the_folder, fallback_dir=str(fallback)
        )
    assert result.fault is None
    assert result.log_path is not None and result.log_path.parent == fallback
    assert str(log) in result.log_note and str(result.log_path) in result.log_note
    saved = Rollout.load(result.log_path)
    assert len(saved) == 100
    np.testing.assert_array_equal(saved.q, result.rollout.q)


def test_the_journal_grows_during_the_run_and_goes_at_its_end(tmp_path: Path) -> None:
    config = load_rig(RIG)
    log = tmp_path / "run.npz"
    partial = journal_path(log)
    sizes: list[int] = []

    def peek(k: int, t: float) -> None:
        if k in (60, 120):  # chunks of 25 rows (0.05 s at 500 Hz) reach the disk meanwhile
            sizes.append(partial.stat().st_size)

    with open_session(config, emulate=True, stepped=True, q0=Q0) as rig:
        rig.runner.run(TARGET, 0.3, log_path=log, on_step=peek, flush_every=0.05)
    assert len(sizes) == 2 and len(MAGIC) < sizes[0] <= sizes[1]
    assert not partial.exists()  # removed once the log was saved
    assert len(Rollout.load(log)) == 150


def _rows(steps: int, n: int = 3) -> ChunkedBuffer:
    buffer = ChunkedBuffer(steps, n, extra=extra_shapes(n, truth=False))
    rng = np.random.default_rng(7)
    for k in range(steps):
        buffer.append(
            t=0.002 * k, q=rng.normal(size=n), dq=rng.normal(size=n), u=rng.normal(size=n - 1),
            tau_osc=rng.normal(size=n), x=rng.normal(size=2), x_des=np.zeros(2),
            err=float(k), p1=0.0, sigma_min=1.0, qp_iters=k % 7, qp_status=0,
            saturated=np.array([k % 2 == 0, False]), step_time=1e-4,
            counts=rng.integers(0, 16384, size=n), current_cmd=rng.normal(size=n - 1),
            current_meas=rng.normal(size=n - 1), erpm=rng.normal(size=n - 1), encoder_age=5e-4,
        )  # fmt: skip
    return buffer


def test_a_journal_cut_by_a_crash_gives_back_its_whole_chunks(tmp_path: Path) -> None:
    partial = tmp_path / "run.npz.partial"
    full = _rows(100)
    buffer = ChunkedBuffer(100, 3, extra=extra_shapes(3, truth=False))
    journal = Journal(partial, {"source": "rig", "dt": 0.002}, flush_rows=30)
    rows = full.freeze()
    for k in range(100):  # the loop offers the buffer after every row
        buffer.append(**{name: getattr(rows, name)[k] for name in CHANNELS},
                      **{name: rows.extra[name][k] for name in rows.extra})  # fmt: skip
        journal.offer(buffer)
    journal.close(remove=False)  # three chunks of 30 rows; the last 10 never flushed
    whole = partial.read_bytes()
    partial.write_bytes(whole + whole[len(MAGIC) : len(MAGIC) + 20])  # a record cut short
    recovered = read_journal(partial)
    assert len(recovered) == 90
    np.testing.assert_array_equal(recovered.q, rows.q[:90])
    np.testing.assert_array_equal(recovered.saturated, rows.saturated[:90])
    np.testing.assert_array_equal(recovered.extra["counts"], rows.extra["counts"][:90])
    assert recovered.meta["complete"] is False and recovered.meta["source"] == "rig"


def test_a_journal_that_is_not_one_is_refused(tmp_path: Path) -> None:
    bogus = tmp_path / "x.npz.partial"
    bogus.write_bytes(b"hello")
    with pytest.raises(RolloutError, match="not a pa_osc rig-log journal"):
        read_journal(bogus)
    header_only = tmp_path / "y.npz.partial"
    header_only.write_bytes(MAGIC)
    with pytest.raises(RolloutError, match="holds no metadata"):
        read_journal(header_only)


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
def test_a_killed_run_keeps_its_flushed_rows(tmp_path: Path, capsys) -> None:
    # kill -9 leaves no chance to save: the journal must hold what was flushed before
    log = tmp_path / "killed.npz"
    env = dict(
        os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])
    )
    rig = subprocess.Popen(
        [sys.executable, "-m", "pa_osc", "rig", "run", str(RIG), "--target=-0.2548,-0.188",
         "--q0=-2.071,-0.472,-1.855", "--emulate", "--dry-run", "--duration", "30",
         "--log", str(log)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )  # fmt: skip
    printed: dict[float, list[float]] = {}
    try:
        assert rig.stdout is not None
        for line in rig.stdout:  # the dry run prints the state five times a second
            if line.startswith("t="):
                t = float(line[2:].split("s")[0])
                printed[round(t, 2)] = [
                    float(v) for v in line.split("[")[1].split("]")[0].split(",")
                ]
                if t >= 1.6:  # chunks of 0.5 s: two were queued at least 0.6 s ago
                    break
    finally:
        rig.send_signal(signal.SIGKILL)
        rig.wait(timeout=30)
    assert rig.returncode == -signal.SIGKILL
    assert not log.exists()
    recovered = read_journal(journal_path(log))
    assert len(recovered) >= 500 and len(recovered) % 250 == 0  # whole chunks only
    assert np.all(np.diff(recovered.t) > 0)
    assert recovered.meta["complete"] is False and recovered.meta["dry_run"] is True
    # the recovered rows are the ones the run printed
    for t, q in printed.items():
        k = int(np.argmin(np.abs(recovered.t - t)))
        if abs(recovered.t[k] - t) < 0.002:
            np.testing.assert_allclose(recovered.q[k], q, atol=6e-4)
    # and `pa-osc rig recover` turns them into a log
    assert main(["rig", "recover", str(journal_path(log))]) == 0
    assert len(Rollout.load(log)) == len(recovered)
    assert "recovered" in capsys.readouterr().out


def test_a_journal_without_rows_says_so(tmp_path: Path) -> None:
    partial = tmp_path / "early.npz.partial"
    Journal(partial, {"source": "rig"}, flush_rows=10).close(remove=False)
    with pytest.raises(RolloutError, match="holds no rows yet"):
        read_journal(partial)
