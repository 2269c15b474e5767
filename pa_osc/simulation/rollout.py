"""The Rollout record: one simulated run or rig log, saved and loaded atomically.

File format (``.npz``, readable with numpy alone: ``np.load(path)``, no pickle):

* one array per channel, named as in :data:`CHANNELS` (time along axis 0);
* ``extra/<name>`` arrays for channels a producer adds (rig logs add raw encoder
  counts and motor currents, for example);
* ``meta`` a 0-d unicode array holding a JSON object: ``format`` ("pa_osc.rollout"),
  ``version``, ``robot_urdf`` (the URDF text, so a replay can rebuild the arm),
  ``ee_frame``, ``scenario`` (name), ``dt`` [s], ``source`` ("simulation" or "rig"),
  ``torque_limits`` ([u_min, u_max]) and whatever else the producer records.

To read one with pandas: ``pd.DataFrame({k: f[k] for k in ("t", "err", "p1")})``,
or :meth:`Rollout.to_frame`.
"""

from __future__ import annotations

import io
import json
import os
import zipfile
import zlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from pa_osc.config.io import input_file
from pa_osc.errors import OutputError, RolloutError

if TYPE_CHECKING:
    from pa_osc.config.outputs import Written

__all__ = ["CHANNELS", "FORMAT", "Rollout"]

FORMAT = "pa_osc.rollout"
VERSION = 1
_ZIP_MAGIC = b"PK\x03\x04"  # every .npz is a zip archive

CHANNELS: dict[str, str] = {
    "t": "time [s], (T,)",
    "q": "joint angles [rad], (T, N)",
    "dq": "joint velocities [rad/s], (T, N)",
    "u": "motor torques applied from t on [N·m], (T, N-1)",
    "tau_osc": "desired generalized force of the law [N·m], (T, N)",
    "x": "end-effector position [m], (T, 2)",
    "x_des": "desired end-effector position [m], (T, 2)",
    "err": "task error norm ‖x_d − x‖ [m], (T,)",
    "p1": "momentum conjugate to q1, A q̇ [kg·m²/s], (T,)",
    "sigma_min": "smallest singular value of J, (T,)",
    "qp_iters": "QP iterations, (T,)",
    "qp_status": "QP status code (0 solved), (T,)",
    "saturated": "torque at its limit, per active joint, (T, N-1) bool",
    "step_time": "wall time of the control step [s], (T,)",
}


@dataclass(frozen=True)
class Rollout:
    """A recorded run: per-step channels (see :data:`CHANNELS`), extras and metadata.

    All arrays are read-only. Row k holds the state at ``t[k]`` and the command
    computed from it (held until ``t[k+1]``).
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    u: np.ndarray
    tau_osc: np.ndarray
    x: np.ndarray
    x_des: np.ndarray
    err: np.ndarray
    p1: np.ndarray
    sigma_min: np.ndarray
    qp_iters: np.ndarray
    qp_status: np.ndarray
    saturated: np.ndarray
    step_time: np.ndarray
    meta: Mapping[str, Any] = field(default_factory=dict)
    extra: Mapping[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        length = None
        for name in CHANNELS:
            array = np.array(getattr(self, name), copy=True)
            array.flags.writeable = False
            object.__setattr__(self, name, array)
            if length is None:
                length = array.shape[0]
            elif array.shape[0] != length:
                raise RolloutError(
                    f"channel {name!r} has {array.shape[0]} rows but 't' has {length}"
                )
        extras = {}
        for name, value in self.extra.items():
            array = np.array(value, copy=True)
            array.flags.writeable = False
            extras[name] = array
        object.__setattr__(self, "extra", extras)
        object.__setattr__(self, "meta", dict(self.meta))

    def __repr__(self) -> str:
        """One line: the scenario, N, the rows and the span (not every channel and the
        metadata, which holds the whole URDF)."""
        span = f", t {float(self.t[0]):.4g}…{float(self.t[-1]):.4g} s" if len(self) else ""
        name = self.meta.get("scenario") or self.meta.get("source") or "?"
        return f"Rollout({name!s}, N = {self.n}, {len(self)} rows{span})"

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def n(self) -> int:
        """Number of joints N."""
        return int(self.q.shape[1])

    # ----------------------------------------------------------------- summary
    def final_error(self) -> float:
        """‖e‖ at the last sample in [m]."""
        return float(self.err[-1])

    def error_at(self, time: float) -> float:
        """‖e‖ at the first sample with t ≥ ``time`` [s] (the last sample if none)."""
        index = int(np.searchsorted(self.t, time - 1e-12))
        return float(self.err[min(index, len(self) - 1)])

    def max_error_over_last(self, seconds: float) -> float:
        """max ‖e‖ over the last ``seconds`` of the run in [m]."""
        mask = self.t >= self.t[-1] - seconds - 1e-12
        return float(np.max(self.err[mask]))

    def max_abs_u(self) -> np.ndarray:
        """max |u| per active joint in [N·m]."""
        return np.max(np.abs(self.u), axis=0)

    def max_abs_p1(self) -> float:
        """max |p1| over the run: the integrator's honesty check."""
        return float(np.max(np.abs(self.p1)))

    def to_frame(self) -> Any:
        """A pandas DataFrame with one column per scalar channel and per vector component."""
        import pandas as pd

        columns: dict[str, np.ndarray] = {}
        for name in CHANNELS:
            array = getattr(self, name)
            if array.ndim == 1:
                columns[name] = array
            else:
                for j in range(array.shape[1]):
                    columns[f"{name}_{j + 1}"] = array[:, j]
        return pd.DataFrame(columns)

    def first_nonfinite(self) -> int | None:
        """Index of the first row whose q, q̇, x or u is NaN or infinite, or None.

        A run that diverged, or a rig log cut by a fault, can end in such rows; a replay
        or a summary should stop before them.
        """
        bad = np.zeros(len(self), dtype=bool)
        for name in ("q", "dq", "x", "u"):
            array = getattr(self, name)
            bad |= ~np.isfinite(array.reshape(len(self), -1)).all(axis=1)
        rows = np.flatnonzero(bad)
        return int(rows[0]) if rows.size else None

    def head(self, rows: int) -> Rollout:
        """The first ``rows`` rows (all channels and extras), the same metadata."""
        channels = {name: getattr(self, name)[:rows] for name in CHANNELS}
        extra = {name: value[:rows] for name, value in self.extra.items()}
        return Rollout(**channels, meta=self.meta, extra=extra)

    # --------------------------------------------------------------------- I/O
    def to_bytes(self) -> bytes:
        """The ``.npz`` file's bytes (see the module docstring for the format).

        Raises:
            RolloutError: the metadata cannot be stored as JSON.
        """
        arrays: dict[str, np.ndarray] = {name: getattr(self, name) for name in CHANNELS}
        for name, value in self.extra.items():
            arrays[f"extra/{name}"] = value
        meta = {"format": FORMAT, "version": VERSION, **self.meta}
        try:
            arrays["meta"] = np.array(json.dumps(meta, default=_json_default))
        except (TypeError, ValueError) as exc:
            raise RolloutError(
                f"the rollout's metadata cannot be stored as JSON ({exc}); "
                "keep meta to numbers, strings, lists, dicts and numpy arrays"
            ) from exc
        buffer = io.BytesIO()
        np.savez_compressed(buffer, **arrays)  # type: ignore[arg-type]
        return buffer.getvalue()

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the rollout to ``path`` (``.npz``) atomically; return the path.

        Raises:
            RolloutError: the metadata cannot be stored as JSON.
            OutputError: the file cannot be written (naming the cause).
        """
        from pa_osc.config.io import atomic_write_bytes

        payload = self._payload(path)
        try:
            return atomic_write_bytes(path, payload)
        except OSError as exc:
            raise OutputError(
                f"{path}: cannot write the rollout ({exc.strerror or exc}); "
                "choose a writable folder with free space"
            ) from exc

    def save_with_fallback(self, path: str | os.PathLike[str]) -> Written:
        """Like :meth:`save`, but if ``path`` cannot be written the rollout goes to the
        temporary directory instead; the result says where (``written.fell_back``)."""
        from pa_osc.config.outputs import write_with_fallback

        return write_with_fallback(path, self._payload(path))

    def _payload(self, path: str | os.PathLike[str]) -> bytes:
        try:
            return self.to_bytes()
        except RolloutError as exc:
            raise RolloutError(f"{path}: {exc}") from exc

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Rollout:
        """Read a rollout written by :meth:`save`.

        Raises:
            RolloutError: the file is missing, a folder, truncated, or not a pa_osc
                rollout; the message says which.
        """
        path = input_file(
            path,
            what="rollout file",
            fix="give the .npz written by `pa-osc simulate --out` or `pa-osc rig run --log`",
            error=RolloutError,
        )
        try:
            with path.open("rb") as handle:
                magic = handle.read(4)
        except FileNotFoundError as exc:
            raise RolloutError(f"{path}: no such rollout file; check the path") from exc
        except OSError as exc:
            raise RolloutError(f"{path}: cannot read it ({exc.strerror}); check the path") from exc
        if magic != _ZIP_MAGIC:
            raise RolloutError(
                f"{path}: not a pa_osc rollout (an .npz archive written by "
                "`pa-osc simulate --out` or `pa-osc rig run --log`); check the file"
            )
        try:
            with np.load(path, allow_pickle=False) as data:
                files = set(data.files)
                if "meta" not in files:
                    raise RolloutError(f"{path}: no 'meta' entry: not a pa_osc rollout file")
                meta = json.loads(str(data["meta"][()]))
                found = meta.get("format") if isinstance(meta, dict) else type(meta).__name__
                if found != FORMAT:
                    raise RolloutError(f"{path}: format {found!r} is not {FORMAT!r}")
                missing = [name for name in CHANNELS if name not in files]
                if missing:
                    raise RolloutError(f"{path}: missing channels {', '.join(missing)}")
                channels = {name: data[name] for name in CHANNELS}
                extra = {
                    name.removeprefix("extra/"): data[name]
                    for name in data.files
                    if name.startswith("extra/")
                }
        except RolloutError:
            raise
        # a truncated or corrupted archive raises BadZipFile (not an OSError) or zlib.error;
        # an entry holding pickled objects raises ValueError (allow_pickle=False)
        except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
            raise RolloutError(
                f"{path}: cannot read the rollout ({type(exc).__name__}); the file is "
                "damaged or not written by pa_osc: save the run again"
            ) from exc
        return cls(**channels, meta=meta, extra=extra)


def _json_default(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"cannot store {type(value).__name__} in rollout metadata")
