"""The rig log's journal: rows flushed in chunks during a run, so a crash keeps them.

While a run records, its rows also go, every ``flush_every`` seconds of run time, to an
append-only journal next to the log (``<log>.partial``), written by a background thread
so that the loop never waits for the disk. A clean or faulted end saves the log itself
and removes the journal; after a crash (``kill -9``, power loss) the journal holds every
chunk that was flushed, and :func:`read_journal` (or ``pa-osc view LOG.npz.partial``) turns
it into a :class:`~pa_osc.simulation.Rollout` with ``meta["complete"] = False``.

Format: the line ``pa_osc.rig-journal 1``, then records, each an 8-byte little-endian
length and a payload: first the metadata (UTF-8 JSON), then one record per chunk: a
4-byte little-endian header length, a JSON header listing each channel (``t``, ``q``, …,
``extra/<name>``) with its dtype and shape, and the channels' raw bytes in that order
(plain copies, so a chunk costs the loop next to nothing). A record cut short by the crash
is ignored.
"""

from __future__ import annotations

import json
import os
import queue
import struct
import threading
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from pa_osc.config.io import input_file
from pa_osc.errors import RolloutError
from pa_osc.simulation import RolloutBuffer

__all__ = ["MAGIC", "ChunkedBuffer", "Journal", "is_journal", "journal_path", "read_journal"]

MAGIC = b"pa_osc.rig-journal 1\n"
_LENGTH = struct.Struct("<Q")
_HEADER = struct.Struct("<I")


def journal_path(log_path: str | os.PathLike[str]) -> Path:
    """Where the journal of the log ``log_path`` goes: ``<log_path>.partial``."""
    return Path(f"{os.fspath(log_path)}.partial")


def is_journal(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` is a rig-log journal (by its first bytes)."""
    try:
        with open(input_file(path, error=RolloutError), "rb") as handle:
            return handle.read(len(MAGIC)) == MAGIC
    except (OSError, RolloutError):  # missing, or a FIFO or device (never opened)
        return False


class ChunkedBuffer(RolloutBuffer):
    """A :class:`~pa_osc.simulation.RolloutBuffer` that can hand out rows it holds."""

    def rows(self, lo: int, hi: int) -> dict[str, np.ndarray]:
        """Copies of rows ``lo:hi`` of every channel (extras as ``extra/<name>``)."""
        out = {name: np.array(array[lo:hi]) for name, array in self._arrays.items()}
        for name, array in self._extra.items():
            out[f"extra/{name}"] = np.array(array[lo:hi])
        return out


def _pack(arrays: Mapping[str, np.ndarray]) -> bytes:
    """One chunk record: header length, JSON header (name, dtype, shape), raw bytes."""
    header = [
        {"name": name, "dtype": array.dtype.str, "shape": list(array.shape)}
        for name, array in arrays.items()
    ]
    head = json.dumps(header).encode()
    body = [np.ascontiguousarray(array).tobytes() for array in arrays.values()]
    return b"".join([_HEADER.pack(len(head)), head, *body])


def _unpack(record: bytes) -> dict[str, np.ndarray]:
    (size,) = _HEADER.unpack_from(record, 0)
    header = json.loads(record[_HEADER.size : _HEADER.size + size])
    at, out = _HEADER.size + size, {}
    for entry in header:
        dtype = np.dtype(entry["dtype"])
        count = int(np.prod(entry["shape"], dtype=np.int64))
        array = np.frombuffer(record, dtype=dtype, count=count, offset=at)
        out[entry["name"]] = array.reshape(entry["shape"])
        at += count * dtype.itemsize
    return out


class Journal:
    """The journal of one run, written by a background thread.

    Args:
        path: the journal file (see :func:`journal_path`); created or truncated.
        meta: the log's metadata as known at the start (JSON-ready).
        flush_rows: rows per chunk.

    Raises:
        OSError: the file cannot be created.
    """

    def __init__(self, path: Path, meta: Mapping[str, Any], flush_rows: int) -> None:
        self.path = Path(path)
        self.flush_rows = max(1, int(flush_rows))
        self.flushed = 0
        self.error: OSError | None = None
        self._handle = open(self.path, "wb")  # noqa: SIM115 - closed by close()
        self._handle.write(MAGIC)
        self._write_record(json.dumps(meta, default=str).encode())
        self._queue: queue.SimpleQueue[bytes | dict[str, np.ndarray] | None] = queue.SimpleQueue()
        self._thread = threading.Thread(target=self._drain, name="pa-osc-rig-journal", daemon=True)
        self._thread.start()

    @property
    def thread_id(self) -> int | None:
        """The native id of the writer thread (for real-time scheduling)."""
        return self._thread.native_id

    def _write_record(self, payload: bytes) -> None:
        self._handle.write(_LENGTH.pack(len(payload)))
        self._handle.write(payload)
        self._handle.flush()
        os.fsync(self._handle.fileno())

    def _drain(self) -> None:
        while (item := self._queue.get()) is not None:
            if self.error is not None:
                continue
            try:
                self._write_record(item if isinstance(item, bytes) else _pack(item))
            except OSError as exc:  # disk full: the final save still has every row
                self.error = exc

    def offer(self, buffer: ChunkedBuffer) -> None:
        """Queue the rows recorded since the last chunk once there are ``flush_rows``."""
        if buffer.size - self.flushed >= self.flush_rows:
            self.flush(buffer)

    def flush(self, buffer: ChunkedBuffer) -> None:
        """Queue every row not yet in the journal."""
        if buffer.size > self.flushed:
            self._queue.put(buffer.rows(self.flushed, buffer.size))
            self.flushed = buffer.size

    def close(self, *, remove: bool) -> None:
        """Write what is queued, close the file, and delete it when ``remove``."""
        self._queue.put(None)
        self._thread.join(timeout=10.0)
        self._handle.close()
        if remove:
            self.path.unlink(missing_ok=True)


def _records(data: bytes, path: Path) -> list[bytes]:
    if not data.startswith(MAGIC):
        raise RolloutError(f"{path}: not a pa_osc rig-log journal (no {MAGIC.strip()!r} header)")
    records, at = [], len(MAGIC)
    while at + _LENGTH.size <= len(data):
        (length,) = _LENGTH.unpack_from(data, at)
        at += _LENGTH.size
        if at + length > len(data):
            break  # the record the crash cut short
        records.append(data[at : at + length])
        at += length
    return records


def read_journal(path: str | os.PathLike[str]) -> Any:
    """The rows of a journal as a :class:`~pa_osc.simulation.Rollout` (``complete: False``).

    Raises:
        RolloutError: the file is missing, not a journal, or holds no metadata.
    """
    from pa_osc.simulation import Rollout

    path = input_file(
        path,
        what="journal",
        fix="give the LOG.npz.partial a rig run left next to its --log",
        error=RolloutError,
    )
    try:
        records = _records(path.read_bytes(), path)
    except OSError as exc:
        raise RolloutError(f"{path}: cannot read the journal ({exc.strerror or exc})") from exc
    if not records:
        raise RolloutError(f"{path}: the journal holds no metadata; the run wrote nothing")
    try:
        meta = json.loads(records[0])
        chunks = [_unpack(record) for record in records[1:]]
    except (ValueError, KeyError, TypeError) as exc:
        raise RolloutError(f"{path}: the journal is damaged ({exc})") from exc
    if not chunks:
        raise RolloutError(
            f"{path}: the journal holds no rows yet (the run ended before its first chunk)"
        )
    names = chunks[0].keys()
    arrays = {name: np.concatenate([c[name] for c in chunks]) for name in names}
    channels = {k: v for k, v in arrays.items() if not k.startswith("extra/")}
    extra = {k.removeprefix("extra/"): v for k, v in arrays.items() if k.startswith("extra/")}
    meta.update(complete=False, recovered_from=str(path))
    return Rollout(**channels, meta=meta, extra=extra)
