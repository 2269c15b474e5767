"""Running a sweep: a local process pool by default, an existing Dask cluster on request.

Both backends get the same plain data — the spec payload and row indices — and
return rows as they finish; the driver writes them in atomic chunks
(:class:`ResultStore`), so an interrupted sweep resumes where it stopped.
"""

from __future__ import annotations

import itertools
import multiprocessing
import os
import re
import signal
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pa_osc.config.sweep import SweepSpec
from pa_osc.errors import ConfigError
from pa_osc.sweep.lifeline import die_with_parent
from pa_osc.sweep.results import ResultStore
from pa_osc.sweep.worker import columns, failed_row, run_row

__all__ = ["POOL_CONTEXT", "SweepSummary", "check_scheduler", "run_sweep"]

POOL_CONTEXT = "spawn"
"""Start method of the local pool: fresh interpreters, no forked Pinocchio/ProxQP state."""

MAX_ATTEMPTS = 3
"""A row whose worker process dies this many times is recorded as failed."""


@dataclass(frozen=True)
class SweepSummary:
    """What one invocation of :func:`run_sweep` did.

    Attributes:
        path: the results directory.
        rows: rows of the spec.
        skipped: rows already on disk before this run.
        computed: rows this run computed and stored.
        failed: rows of this run whose rollout raised (recorded with the error).
        wall_time: wall time of the run in [s] (pool start-up included).
        backend: ``"local:<workers>"`` or the scheduler address.
        complete: every row of the spec is on disk.
    """

    path: Path
    rows: int
    skipped: int
    computed: int
    failed: int
    wall_time: float
    backend: str
    complete: bool

    @property
    def rate(self) -> float:
        """Rollouts per second of this run."""
        return self.computed / self.wall_time if self.wall_time > 0 else 0.0

    def __str__(self) -> str:
        state = "complete" if self.complete else f"{self.skipped + self.computed}/{self.rows}"
        return (
            f"{self.computed} rollouts in {self.wall_time:.1f} s on {self.backend} "
            f"({self.rate:.2f} rollouts/s), {self.failed} failed, {self.skipped} already "
            f"done; {self.path}: {state}"
        )


_WORKER_PAYLOAD: dict[str, Any] = {}


def _init_pool_worker(payload: Mapping[str, Any], parent_pid: int) -> None:
    die_with_parent(parent_pid)  # never outlive a driver killed without a shutdown
    # Ctrl-C reaches the whole process group: the driver alone decides what stops
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _WORKER_PAYLOAD.clear()
    _WORKER_PAYLOAD.update(payload)


def _terminate_workers(pool: ProcessPoolExecutor) -> None:
    """Stop the pool's processes now (their rows are lost; a rerun recomputes them)."""
    terminate = getattr(pool, "terminate_workers", None)  # Python ≥ 3.14
    if terminate is not None:
        terminate()
        return
    for process in list((getattr(pool, "_processes", None) or {}).values()):
        if process.is_alive():
            process.terminate()


def _pool_run(index: int) -> dict[str, Any]:
    return run_row(_WORKER_PAYLOAD, index)


def _local_rows(
    payload: Mapping[str, Any], todo: Sequence[int], workers: int
) -> Iterator[dict[str, Any]]:
    """Rows from a local process pool, in completion order; survives dying workers."""
    n = int(payload["n"])
    pending = list(todo)
    attempts: dict[int, int] = {}
    context = multiprocessing.get_context(POOL_CONTEXT)
    while pending:
        finished: set[int] = set()
        pool = ProcessPoolExecutor(
            max_workers=min(workers, len(pending)),
            mp_context=context,
            initializer=_init_pool_worker,
            initargs=(dict(payload), os.getpid()),
        )
        stopped = True  # until the loop ends normally or with a broken pool
        try:
            futures = {pool.submit(_pool_run, index): index for index in pending}
            for future in as_completed(futures):
                index = futures[future]
                try:
                    row = future.result()
                except BrokenProcessPool:
                    raise
                except Exception as exc:  # e.g. a result that could not be sent back
                    row = failed_row(n, index, f"{type(exc).__name__}: {exc}")
                finished.add(index)
                yield row
            pending = []
            stopped = False
        except BrokenProcessPool:
            stopped = False
            pending = [index for index in pending if index not in finished]
            retry = []
            for index in pending:
                attempts[index] = attempts.get(index, 0) + 1
                if attempts[index] >= MAX_ATTEMPTS:
                    yield failed_row(
                        n,
                        index,
                        f"WorkerDied: a worker process died {MAX_ATTEMPTS} times while this "
                        "row was pending (crash or out of memory)",
                    )
                else:
                    retry.append(index)
            pending = retry
        finally:
            if stopped:  # Ctrl-C, SIGTERM, the consumer closed us: do not wait for rollouts
                _terminate_workers(pool)
            pool.shutdown(wait=True, cancel_futures=True)


_ADDRESS = re.compile(r"^(?:(?:tcp|tls|inproc|ucx|ws|wss)://)?[A-Za-z0-9_.\-\[\]:]+:\d{1,5}$")


def check_scheduler(address: str) -> str:
    """``address`` if it looks like a Dask scheduler address, else a :class:`ConfigError`.

    Accepted: ``[PROTOCOL://]HOST:PORT`` with protocol tcp, tls, ucx, ws, wss or inproc.
    """
    if not _ADDRESS.match(address):
        raise ConfigError(
            f"--scheduler {address!r} is not a Dask scheduler address: give "
            "[PROTOCOL://]HOST:PORT, e.g. tcp://127.0.0.1:8786 (start one with `dask scheduler`)"
        )
    return address


def _dask_rows(
    payload: Mapping[str, Any], todo: Sequence[int], scheduler: str
) -> Iterator[dict[str, Any]]:
    """Rows from an existing Dask distributed cluster, in completion order."""
    try:
        from distributed import Client
        from distributed import as_completed as dask_completed
    except ImportError:  # pragma: no cover - depends on the environment
        raise ConfigError(
            "--scheduler needs dask.distributed: pip install 'pa_osc[sweep]'"
        ) from None
    n = int(payload["n"])
    # one key per row and run: a resumed run never collides with its cancelled tasks
    key = f"{payload.get('_key', 'sweep')}-{payload.get('_run', '')}"
    try:
        client = Client(scheduler, timeout=30)
    except (OSError, ValueError, TypeError) as exc:
        raise ConfigError(
            f"cannot reach the Dask scheduler at {scheduler} ({exc}); start one with "
            "`dask scheduler` and workers with `dask worker ADDRESS`, or drop --scheduler"
        ) from exc
    try:
        futures = {}
        for index in todo:
            future = client.submit(
                run_row, payload, index, key=f"pa-osc-{key}-row-{index}", pure=False
            )
            futures[future] = index
        for future in dask_completed(list(futures)):
            index = futures[future]
            try:
                row = future.result()
            except Exception as exc:  # e.g. KilledWorker after repeated worker deaths
                row = failed_row(n, index, f"{type(exc).__name__}: {exc}")
            future.release()
            yield row
    finally:
        client.cancel(list(futures))
        client.close()


ROW_BYTES = 200
"""Memory a row costs the driver while the sweep runs [bytes]: its index in the to-do list
and the done set, its result until the chunk is written (a lower bound)."""


def check_budget(spec: SweepSpec, workers: int, max_rows: int | None = None) -> None:
    """Refuse a sweep whose rows would not fit in memory, or whose rollouts would take
    longer than :data:`~pa_osc.config.budget.TIME_LIMIT`, before any work.

    Raises:
        ConfigError: with the estimate, the limit and the fix.
    """
    from pa_osc.config.budget import STEP_SECONDS, check_memory, check_time

    rows = spec.rows if max_rows is None else min(spec.rows, max_rows)
    fix = "give fewer grid values, a smaller random count, or run a part with --limit"
    check_memory(rows * ROW_BYTES, what=f"{spec.source or spec.name}: {rows:.3g} rows", fix=fix)
    fixed = {**spec.scenario, **spec.overrides}
    duration, dt = fixed.get("duration"), fixed.get("dt")
    if isinstance(duration, (int, float)) and isinstance(dt, (int, float)) and dt > 0:
        seconds = rows * (duration / dt) * STEP_SECONDS / max(workers, 1)
        check_time(
            seconds,
            what=f"{spec.source or spec.name}: {rows:.3g} rollouts of {duration / dt:.3g} "
            f"steps on {max(workers, 1)} processes",
            fix=fix,
        )


def run_sweep(
    spec: SweepSpec | str | os.PathLike[str],
    out: str | os.PathLike[str],
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    fresh: bool = False,
    max_rows: int | None = None,
    progress: bool = True,
    flush_rows: int = 64,
    flush_seconds: float = 5.0,
    on_row: Callable[[Mapping[str, Any]], None] | None = None,
) -> SweepSummary:
    """Run the rows of ``spec`` not yet in ``out``; write them as they finish.

    Args:
        spec: a :class:`SweepSpec` or the path of its YAML file.
        out: results directory (a Parquet dataset, see :mod:`pa_osc.sweep.results`).
        workers: local pool size; default ``os.cpu_count()``. Ignored with ``scheduler``.
        scheduler: address of an existing Dask scheduler, e.g. ``tcp://10.0.0.2:8786``.
        fresh: discard existing results in ``out`` first.
        max_rows: compute at most this many of the missing rows (then stop).
        progress: show a progress bar with ETA (tqdm).
        flush_rows: write a chunk after this many finished rows ...
        flush_seconds: ... or after this many seconds [s], whichever comes first.
        on_row: called in the driver with every stored row (after it is queued).

    Returns:
        A :class:`SweepSummary`; on an exception (Ctrl-C, ``on_row`` raising) the
        finished rows are written before it propagates.
    """
    if not isinstance(spec, SweepSpec):
        spec = SweepSpec.from_yaml(spec)
    if workers is not None and workers < 1:
        raise ConfigError(f"workers must be ≥ 1, got {workers}: give --workers 1 or more")
    if max_rows is not None and max_rows < 0:
        raise ConfigError(
            f"max_rows (--limit) must be ≥ 0, got {max_rows}: give the number of missing "
            "rows to compute, or leave it out to compute them all"
        )
    if scheduler is not None:
        check_scheduler(scheduler)
    workers = workers or os.cpu_count() or 1
    types = columns(spec.n)
    check_budget(spec, workers if scheduler is None else 1, max_rows)
    store = ResultStore(out, key=spec.key, name=spec.name, rows=spec.rows, types=types, fresh=fresh)
    skipped = len(store.done)
    missing = (index for index in range(spec.rows) if index not in store.done)
    todo = list(itertools.islice(missing, max_rows))
    payload = {**spec.to_payload(), "_key": spec.key, "_run": store.run_id}
    backend = scheduler or f"local:{min(workers, max(len(todo), 1))}"
    start = time.perf_counter()
    computed = failed = 0
    bar = None
    if progress and todo:
        from tqdm import tqdm

        bar = tqdm(total=len(todo), unit="rollout", desc=spec.name, mininterval=0.5)
    last_flush = time.monotonic()
    try:
        if todo:
            rows = (
                _dask_rows(payload, todo, scheduler)
                if scheduler
                else _local_rows(payload, todo, workers)
            )
            try:
                for row in rows:
                    if not store.add(row):
                        continue
                    computed += 1
                    failed += not row["ok"]
                    if bar is not None:
                        bar.update(1)
                        if failed:
                            bar.set_postfix(failed=failed, refresh=False)
                    if (
                        store.pending >= flush_rows
                        or time.monotonic() - last_flush >= flush_seconds
                    ):
                        store.flush()
                        last_flush = time.monotonic()
                    if on_row is not None:
                        on_row(row)
            finally:
                close = getattr(rows, "close", None)
                if close is not None:
                    close()
    finally:
        store.flush()
        if bar is not None:
            bar.close()
    if store.complete:
        store.compact()
    return SweepSummary(
        path=store.path,
        rows=spec.rows,
        skipped=skipped,
        computed=computed,
        failed=failed,
        wall_time=time.perf_counter() - start,
        backend=backend,
        complete=store.complete,
    )
