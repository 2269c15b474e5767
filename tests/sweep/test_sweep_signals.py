"""A sweep under real signals: `pa-osc sweep` in a subprocess, its pool workers found in /proc.

Kill -9 of the driver must take the workers with it (parent-death signal, watchdog);
SIGTERM, SIGHUP and SIGINT must write the finished rows, stop the workers and exit
with 128 + the signal, so that the same command resumes.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from pa_osc.sweep import SweepSpec, load_results, run_sweep

pytestmark = [
    pytest.mark.skipif(not Path("/proc/self/stat").is_file(), reason="needs /proc"),
    pytest.mark.needs("pandas", "pyarrow"),
]

SPEC = """\
base: {base}
name: signals
seed: 5
overrides: {{duration: 20.0, dt: 0.005, substeps: 1}}
random:
  count: 400
  target: {{annulus: {{margin: 0.2}}}}
"""

MARKER = "multiprocessing.spawn"  # in the command line of every spawned pool worker
TIMEOUT = 60.0  # generous bound for anything to happen on a loaded machine [s]


def _stat(pid: int) -> tuple[int, str, int] | None:
    """(parent pid, state, start time) of ``pid`` from /proc, or None if it is gone."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = text[text.rindex(")") + 2 :].split()
    return int(fields[1]), fields[0], int(fields[19])


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


@dataclass(frozen=True)
class Worker:
    """A pool worker process, identified by pid and start time (pids get reused)."""

    pid: int
    start: int

    def alive(self) -> bool:
        stat = _stat(self.pid)
        return stat is not None and stat[2] == self.start and stat[1] not in ("Z", "X")


def pool_workers(parent: int) -> list[Worker]:
    """The pool workers whose parent is ``parent``."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        stat = _stat(int(entry.name))
        if stat is not None and stat[0] == parent and MARKER in _cmdline(int(entry.name)):
            found.append(Worker(int(entry.name), stat[2]))
    return found


def wait_for(predicate: Callable[[], bool], what: str) -> None:
    deadline = time.monotonic() + TIMEOUT
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {TIMEOUT} s waiting for {what}")
        time.sleep(0.05)


def rows_shown(stderr: Path) -> int:
    """Rows the progress bar has counted so far (0 before the first update)."""
    counts = re.findall(r"(\d+)/\d+ \[", stderr.read_text(errors="replace"))
    return int(counts[-1]) if counts else 0


@dataclass
class Run:
    process: subprocess.Popen[bytes]
    stdout: Path
    stderr: Path
    out: Path
    workers: list[Worker] = field(default_factory=list)


@pytest.fixture
def sweep(tmp_path: Path, repo_root: Path) -> Iterator[Callable[[], Run]]:
    """Start `pa-osc sweep SPEC --workers 2` in a subprocess; clean up whatever survives."""
    base = repo_root / "configs" / "scenarios" / "pa2_stabilization.yaml"
    spec = tmp_path / "spec.yaml"
    spec.write_text(SPEC.format(base=base))
    started: list[Run] = []
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(repo_root), *sys.path])}

    def start() -> Run:
        out = tmp_path / "results.parquet"
        stdout, stderr = tmp_path / "stdout.txt", tmp_path / "stderr.txt"
        with stdout.open("wb") as so, stderr.open("wb") as se:
            argv = ["sweep", str(spec), "--out", str(out), "--workers", "2"]
            process = subprocess.Popen(
                [sys.executable, "-m", "pa_osc", *argv],
                stdout=so,
                stderr=se,
                env=env,
                cwd=tmp_path,
            )
        run = Run(process, stdout, stderr, out)
        started.append(run)
        return run

    yield start
    for run in started:  # a failing test must not leave processes behind
        if run.process.poll() is None:
            run.workers += pool_workers(run.process.pid)
            run.process.kill()
            run.process.wait()
        for worker in run.workers:
            if worker.alive():
                os.kill(worker.pid, signal.SIGKILL)


def started_workers(run: Run) -> list[Worker]:
    """Wait until both workers run rows (a row finished), then return them."""
    wait_for(lambda: len(pool_workers(run.process.pid)) == 2, "two pool workers")
    workers = pool_workers(run.process.pid)
    run.workers += workers
    wait_for(lambda: rows_shown(run.stderr) >= 2 or run.process.poll() is not None, "two rows")
    assert run.process.poll() is None, run.stderr.read_text()
    return workers


def test_kill_9_of_the_driver_takes_the_workers_with_it(sweep: Callable[[], Run]) -> None:
    run = sweep()
    workers = started_workers(run)
    assert all(worker.alive() for worker in workers)
    run.process.send_signal(signal.SIGKILL)
    run.process.wait()
    wait_for(lambda: not any(worker.alive() for worker in workers), "the workers to exit")
    assert not [worker for worker in workers if worker.alive()]


@pytest.mark.parametrize(
    "signum",
    [
        signal.SIGTERM,
        pytest.param(signal.SIGHUP, marks=pytest.mark.slow),
        pytest.param(signal.SIGINT, marks=pytest.mark.slow),
    ],
    ids=lambda s: signal.Signals(s).name,
)
def test_stop_signal_writes_the_finished_rows_and_a_rerun_resumes(
    sweep: Callable[[], Run], signum: int
) -> None:
    run = sweep()
    workers = started_workers(run)
    shown = rows_shown(run.stderr)
    run.process.send_signal(signum)
    code = run.process.wait(timeout=TIMEOUT)
    err = run.stderr.read_text(errors="replace")
    assert code == 128 + signum, err
    assert f"stopped by {signal.Signals(signum).name}" in err
    assert "rerun the same command to resume" in err
    assert "Traceback" not in err
    # the workers were stopped with the driver, not orphaned
    wait_for(lambda: not any(worker.alive() for worker in workers), "the workers to exit")
    # every row the progress bar had counted before the signal is on disk
    first = load_results(run.out)
    assert len(first) >= shown >= 2
    assert first["row"].is_unique and first["ok"].all()
    # the same sweep resumes: nothing already on disk is computed again
    spec = SweepSpec.from_yaml(run.out.parent / "spec.yaml")
    summary = run_sweep(spec, run.out, workers=1, max_rows=1, progress=False)
    assert summary.skipped == len(first) and summary.computed == 1
    again = load_results(run.out).set_index("row")
    for row, run_id in zip(first["row"], first["run_id"], strict=True):
        assert again.loc[row, "run_id"] == run_id
