"""The sweep table on disk: a Parquet dataset directory written in atomic chunks.

Layout of ``results.parquet/`` (``pandas.read_parquet(path)`` reads it as one table)::

    _sweep.json                 spec key, name, row count, column types (ignored by readers)
    part-<run>-<seq>.parquet    chunks, written as rows finish (temp file + os.replace)
    data.parquet                all rows sorted by ``row``, once the sweep is complete

Files starting with ``_`` or ``.`` (the metadata and temporary files) are skipped by
Parquet readers. Rows are identified by ``row``: resuming skips the rows already on
disk, and :func:`load_results` drops duplicates should a crash leave any. A chunk
that cannot be read (truncated by a full disk, a copy cut short) is renamed to
``<chunk>.bad`` with a :class:`DamagedChunkWarning`; its rows count as missing, so the
next run recomputes them.
"""

from __future__ import annotations

import io
import json
import os
import uuid
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pa_osc.config.io import atomic_write_bytes, atomic_write_text
from pa_osc.errors import ConfigError, PaOscError

__all__ = ["FORMAT", "DamagedChunkWarning", "ResultStore", "load_results"]

FORMAT = "pa_osc.sweep"
VERSION = 1
_COMPLETE = "data.parquet"


class DamagedChunkWarning(UserWarning):
    """A chunk of a sweep table could not be read and was set aside as ``*.bad``."""


def _parts(path: Path) -> list[Path]:
    return sorted(p for p in path.glob("*.parquet") if not p.name.startswith((".", "_")))


def _read_part(part: Path, *, schema: Any = None, columns: list[str] | None = None) -> Any:
    """The table of one chunk, or None after quarantining a chunk that cannot be read."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        return pq.read_table(part, schema=schema, columns=columns)
    except (pa.ArrowException, OSError) as exc:
        bad = part.with_name(part.name + ".bad")
        os.replace(part, bad)
        reason = str(exc).split(". ")[0].replace(str(part), "").replace("''", "").strip(": ")
        warnings.warn(
            f"{part} is damaged ({type(exc).__name__}: {reason[:100]}); moved it to "
            f"{bad.name}: its rows count as missing and a rerun of the sweep recomputes them",
            DamagedChunkWarning,
            stacklevel=3,
        )
        return None


def _read_meta(meta_path: Path) -> dict[str, Any]:
    try:
        meta = json.loads(meta_path.read_text())
    except (ValueError, UnicodeDecodeError) as exc:
        raise ConfigError(
            f"{meta_path} is damaged ({exc}); pass --fresh to start the sweep over, or "
            "choose another --out"
        ) from exc
    if not isinstance(meta, dict) or not isinstance(meta.get("columns"), dict):
        raise ConfigError(
            f"{meta_path} is not a pa_osc sweep description; pass --fresh to start over"
        )
    return meta


def _schema(types: Mapping[str, str]) -> Any:
    import pyarrow as pa

    kinds = {"int": pa.int64(), "float": pa.float64(), "bool": pa.bool_(), "str": pa.string()}
    return pa.schema([(name, kinds[kind]) for name, kind in types.items()])


class ResultStore:
    """Chunked, resumable storage of one sweep's rows.

    Args:
        path: the dataset directory (created if missing).
        key: the spec's content hash; a directory written by another spec is refused.
        name: the sweep name.
        rows: total number of rows of the spec.
        types: column name → type (see :func:`pa_osc.sweep.worker.columns`).
        fresh: delete whatever the directory holds first.

    Raises:
        ConfigError: ``path`` is a file, or holds results of a different spec.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        key: str,
        name: str,
        rows: int,
        types: Mapping[str, str],
        fresh: bool = False,
    ) -> None:
        self.path = Path(path)
        self.key = key
        self.rows = rows
        self.types = dict(types)
        self.schema = _schema(self.types)
        self.run_id = uuid.uuid4().hex[:12]
        self._pending: list[dict[str, Any]] = []
        self._seq = 0
        if self.path.exists() and not self.path.is_dir():
            raise ConfigError(
                f"{self.path} is a file; sweep results are a Parquet dataset directory: "
                "choose another --out or remove the file"
            )
        meta_path = self.path / "_sweep.json"
        if fresh and meta_path.is_file():
            # remove only what a sweep writes: --out may point into a shared folder
            for item in [
                *self.path.glob("*.parquet"),
                *self.path.glob("*.parquet.bad"),
                *self.path.glob(".*.tmp"),
                meta_path,
            ]:
                item.unlink(missing_ok=True)
        if meta_path.is_file():
            meta = _read_meta(meta_path)
            if meta.get("key") != key:
                raise ConfigError(
                    f"{self.path} holds results of another spec ({meta.get('name')!r}, key "
                    f"{meta.get('key')}; this spec has key {key}): pass --fresh to start over "
                    "or choose another --out"
                )
            if meta.get("columns") != self.types:
                raise ConfigError(
                    f"{self.path} was written with other columns (another pa_osc version): "
                    "pass --fresh to start over or choose another --out"
                )
        elif self.path.is_dir() and any(self.path.glob("*.parquet")):
            raise ConfigError(
                f"{self.path} holds Parquet files but no _sweep.json: it is not a pa_osc "
                "sweep; choose another --out"
            )
        else:
            meta = {"format": FORMAT, "version": VERSION, "key": key, "name": name}
            meta.update(rows=rows, columns=self.types)
            atomic_write_text(meta_path, json.dumps(meta, indent=1))
        self.done: set[int] = self._finished_rows()

    def _parts(self) -> list[Path]:
        return _parts(self.path)

    def _finished_rows(self) -> set[int]:
        done: set[int] = set()
        for part in self._parts():
            # read it whole: a chunk whose footer survives can still have torn pages
            table = _read_part(part, schema=self.schema)
            if table is not None:
                done.update(int(v) for v in table["row"].to_pylist())
        return done

    def add(self, row: Mapping[str, Any]) -> bool:
        """Queue a finished row; False (and ignored) if that row is already stored."""
        index = int(row["row"])
        if index in self.done:
            return False
        self.done.add(index)
        self._pending.append({**row, "run_id": self.run_id})
        return True

    @property
    def pending(self) -> int:
        """Rows queued but not yet written."""
        return len(self._pending)

    def flush(self) -> Path | None:
        """Write the queued rows as one chunk file (atomically); return its path."""
        if not self._pending:
            return None
        import pyarrow as pa

        table = pa.Table.from_pylist(
            [{name: row.get(name) for name in self.types} for row in self._pending],
            schema=self.schema,
        )
        path = self.path / f"part-{self.run_id}-{self._seq:05d}.parquet"
        atomic_write_bytes(path, _parquet_bytes(table))
        self._seq += 1
        self._pending = []
        return path

    @property
    def complete(self) -> bool:
        """Every row of the spec is on disk."""
        return len(self.done) >= self.rows and not self._pending

    def compact(self) -> Path:
        """Merge the chunks into ``data.parquet`` (sorted by row, duplicates dropped)."""
        self.flush()
        parts = self._parts()
        if [p.name for p in parts] == [_COMPLETE]:
            return parts[0]
        table = _read_table(parts, self.schema)
        target = self.path / _COMPLETE
        atomic_write_bytes(target, _parquet_bytes(table))
        for part in parts:
            if part.name != _COMPLETE:
                part.unlink(missing_ok=True)
        return target


def _parquet_bytes(table: Any) -> bytes:
    import pyarrow.parquet as pq

    buffer = io.BytesIO()
    pq.write_table(table, buffer, compression="zstd")
    return buffer.getvalue()


def _read_table(parts: list[Path], schema: Any) -> Any:
    import pyarrow as pa
    import pyarrow.compute as pc

    tables = [t for t in (_read_part(part, schema=schema) for part in parts) if t is not None]
    table = pa.concat_tables(tables) if tables else schema.empty_table()
    # keep the first copy of each row (crash between writing data.parquet and cleanup)
    rows = table["row"].to_pylist()
    seen: set[int] = set()
    keep = []
    for i, value in enumerate(rows):
        if value not in seen:
            seen.add(value)
            keep.append(i)
    table = table.take(pa.array(keep, type=pa.int64()))
    return table.take(pc.sort_indices(table, sort_keys=[("row", "ascending")]))


def load_results(path: str | os.PathLike[str]) -> Any:
    """The sweep table as a pandas DataFrame, one row per ``row``, sorted.

    ``pandas.read_parquet(path)`` reads the same data; this also drops duplicate
    rows a crash may have left and checks the directory is a sweep.

    Raises:
        PaOscError: ``path`` is missing or not a sweep result.
    """
    path = Path(path)
    if path.is_file():
        return _load_file(path)
    meta_path = path / "_sweep.json"
    if not meta_path.is_file():
        raise PaOscError(
            f"{path}: not a sweep result (no _sweep.json); run `pa-osc sweep SPEC.yaml --out "
            f"{path}` first"
        )
    meta = _read_meta(meta_path)
    table = _read_table(_parts(path), _schema(meta["columns"]))
    frame = table.to_pandas()
    frame.attrs["sweep"] = {k: meta[k] for k in ("name", "key", "rows") if k in meta}
    return frame


def _load_file(path: Path) -> Any:
    """One Parquet file as a table; a spec or another file is refused with what is expected."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    expected = (
        "`pa-osc sweep report` wants the results directory a run wrote (its --out), e.g. "
        "`pa-osc sweep SPEC.yaml --out out/ws.parquet` then `pa-osc sweep report "
        "out/ws.parquet --out ws.png`"
    )
    if path.suffix.lower() in (".yaml", ".yml", ".json"):
        raise PaOscError(
            f"{path} is a {path.suffix[1:].upper()} file, not sweep results: {expected}"
        )
    try:
        return pq.read_table(path).to_pandas()
    except (pa.ArrowException, OSError) as exc:
        raise PaOscError(
            f"{path} is not a readable Parquet file ({type(exc).__name__}): {expected}"
        ) from exc
