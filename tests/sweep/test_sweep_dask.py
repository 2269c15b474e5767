"""Sweeps on a Dask cluster the test starts on 127.0.0.1: a scheduler and two workers over TCP."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

from pa_osc.sweep import SweepSpec, load_results, run_sweep

pd = pytest.importorskip("pandas")
distributed = pytest.importorskip("distributed")
pytest.importorskip("pyarrow")

VOLATILE = ["wall_time", "cpu_time", "worker", "run_id"]
DASK = Path(sys.executable).with_name("dask")
pytestmark = pytest.mark.skipif(
    not DASK.exists(), reason=f"no dask command next to {sys.executable}"
)

SPEC = """\
name: dask_tiny
seed: 11
overrides: {{duration: {duration}, dt: 0.005, substeps: 1}}
grid:
  variant:
    - {{name: pd, law: pd}}
    - {{name: id, law: id, kp: 25, kd: 10}}
random:
  count: {count}
  target: {{annulus: {{margin: 0.2}}}}
  mass_error: {{uniform: [-0.1, 0.1]}}
"""


@dataclass
class Cluster:
    """A scheduler and workers running as subprocesses bound to 127.0.0.1."""

    address: str
    scheduler: subprocess.Popen[bytes]
    workers: list[subprocess.Popen[bytes]] = field(default_factory=list)

    def worker_pids(self) -> set[int]:
        return {worker.pid for worker in self.workers}


def _wait_for(predicate: Any, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise TimeoutError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.1)


def _start_cluster(tmp_path: Path, workers: int = 2) -> Cluster:
    scheduler_file = tmp_path / "scheduler.json"
    loopback = ["--host", "127.0.0.1", "--no-dashboard"]
    scheduler = subprocess.Popen(
        [str(DASK), "scheduler", "--port", "0", "--scheduler-file", str(scheduler_file), *loopback],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    _wait_for(scheduler_file.is_file, 60, "the Dask scheduler file")
    _wait_for(lambda: "address" in scheduler_file.read_text(), 10, "the scheduler address")
    address = json.loads(scheduler_file.read_text())["address"]
    assert address.startswith("tcp://127.0.0.1:")
    cluster = Cluster(address=address, scheduler=scheduler)
    for _ in range(workers):
        cluster.workers.append(
            subprocess.Popen(
                [str(DASK), "worker", address, "--nthreads", "1", "--no-nanny", *loopback],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
        )
    with distributed.Client(address, timeout=30) as client:
        client.wait_for_workers(workers, timeout=90)
    return cluster


def _stop_cluster(cluster: Cluster) -> None:
    for process in [*cluster.workers, cluster.scheduler]:
        if process.poll() is None:
            process.terminate()
    for process in [*cluster.workers, cluster.scheduler]:
        try:
            process.wait(timeout=20)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait(timeout=10)


@pytest.fixture()
def cluster(tmp_path: Path) -> Iterator[Cluster]:
    started = _start_cluster(tmp_path)
    try:
        yield started
    finally:
        _stop_cluster(started)


def _spec(tmp_path: Path, repo_root: Path, *, count: int, duration: float) -> SweepSpec:
    base = repo_root / "configs" / "scenarios" / "pa2_stabilization.yaml"
    path = tmp_path / "spec.yaml"
    path.write_text(f"base: {base}\n" + SPEC.format(count=count, duration=duration))
    return SweepSpec.from_yaml(path)


def _stable(frame: pd.DataFrame) -> pd.DataFrame:
    return frame.drop(columns=VOLATILE).sort_values("row").reset_index(drop=True)


def test_dask_cluster_gives_the_local_rows(
    cluster: Cluster, tmp_path: Path, repo_root: Path
) -> None:
    spec = _spec(tmp_path, repo_root, count=3, duration=0.6)
    local = run_sweep(spec, tmp_path / "local.parquet", workers=2, progress=False)
    remote = run_sweep(spec, tmp_path / "dask.parquet", scheduler=cluster.address, progress=False)
    assert local.complete and remote.complete
    assert remote.backend == cluster.address and remote.computed == spec.rows
    local_rows = load_results(tmp_path / "local.parquet")
    dask_rows = load_results(tmp_path / "dask.parquet")
    assert dask_rows["ok"].all()
    pd.testing.assert_frame_equal(_stable(local_rows), _stable(dask_rows), check_exact=True)
    # the rows really ran on the cluster's worker processes
    pids = {int(w.rsplit(":", 1)[1]) for w in dask_rows["worker"]}
    assert pids <= cluster.worker_pids() and pids


def test_killed_worker_still_ends_with_every_row_once(
    cluster: Cluster, tmp_path: Path, repo_root: Path
) -> None:
    spec = _spec(tmp_path, repo_root, count=5, duration=1.5)
    killed: list[int] = []

    def kill_a_busy_worker(row: Any) -> None:
        if killed:
            return
        pid = int(str(row["worker"]).rsplit(":", 1)[1])
        assert pid in cluster.worker_pids()
        os.kill(pid, signal.SIGKILL)  # it has already taken its next row
        killed.append(pid)

    out = tmp_path / "killed.parquet"
    summary = run_sweep(
        spec, out, scheduler=cluster.address, progress=False, on_row=kill_a_busy_worker
    )
    assert killed and summary.complete
    victim = next(w for w in cluster.workers if w.pid == killed[0])
    assert victim.wait(timeout=10) == -signal.SIGKILL
    frame = load_results(out)
    assert sorted(frame["row"]) == list(range(spec.rows))  # every row exactly once
    assert len(pd.read_parquet(out)) == spec.rows
    assert frame["ok"].all(), frame.loc[~frame["ok"], "error"].tolist()
    survivor = next(w.pid for w in cluster.workers if w.pid != killed[0])
    later = frame[frame["worker"].str.endswith(f":{survivor}")]
    assert len(later) >= spec.rows // 2  # the survivor took over the victim's rows
    # and the rows are the ones a local run computes
    reference = run_sweep(spec, tmp_path / "local.parquet", workers=2, progress=False)
    assert reference.complete
    pd.testing.assert_frame_equal(
        _stable(frame), _stable(load_results(tmp_path / "local.parquet")), check_exact=True
    )
