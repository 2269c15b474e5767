"""Preallocated rows of a run, frozen into a :class:`~pa_osc.simulation.rollout.Rollout`.

:class:`RolloutBuffer` takes one row per control step — from keyword channels
(:meth:`~RolloutBuffer.append`), from a step's diagnostics
(:meth:`~RolloutBuffer.append_step`) or from the controller's lean record
(:meth:`~RolloutBuffer.append_record`, whose σ_min, ‖e‖ and saturation mask
:meth:`~RolloutBuffer.complete_records` computes for the whole run at once) — and
:meth:`~RolloutBuffer.freeze` makes the rollout.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from pa_osc.core.projection import sigma_min_batch
from pa_osc.errors import RolloutError
from pa_osc.simulation.rollout import Rollout

if TYPE_CHECKING:
    from pa_osc.core.step_work import StepDiagnostics, StepRecord

__all__ = ["RolloutBuffer"]


class RolloutBuffer:
    """Preallocated rows for a run of known maximal length; :meth:`freeze` makes the Rollout.

    Args:
        steps: maximal number of rows.
        n: number of joints N.
        extra: shapes of extra per-step channels, e.g. ``{"counts": (3,)}``.
    """

    def __init__(self, steps: int, n: int, extra: Mapping[str, tuple[int, ...]] | None = None):
        self.size = 0
        self._arrays: dict[str, np.ndarray] = {
            "t": np.zeros(steps),
            "q": np.zeros((steps, n)),
            "dq": np.zeros((steps, n)),
            "u": np.zeros((steps, n - 1)),
            "tau_osc": np.zeros((steps, n)),
            "x": np.zeros((steps, 2)),
            "x_des": np.zeros((steps, 2)),
            "err": np.zeros(steps),
            "p1": np.zeros(steps),
            "sigma_min": np.zeros(steps),
            "qp_iters": np.zeros(steps, dtype=np.int32),
            "qp_status": np.zeros(steps, dtype=np.int32),
            "saturated": np.zeros((steps, n - 1), dtype=bool),
            "step_time": np.zeros(steps),
        }
        self._extra = {name: np.zeros((steps, *shape)) for name, shape in (extra or {}).items()}
        self._columns = tuple(self._arrays.values())  # in CHANNELS order, for append_step
        self._length = steps
        # append_record's rows: J's inputs, and which rows complete_records still owes
        self._jacobians: np.ndarray | None = None
        self._inertia_rows: np.ndarray | None = None
        self._pending: np.ndarray | None = None

    def append_step(self, q: np.ndarray, dq: np.ndarray, d: StepDiagnostics, **extra: Any) -> None:
        """Store one row from a control step's diagnostics ``d`` and the state it saw.

        The same row as :meth:`append` with the channels taken from ``d`` (its
        ``compute_time`` as ``step_time``), written without the keyword dictionary:
        the rollout's per-period path.
        """
        k = self.size
        if k >= self._length:
            raise RolloutError("rollout buffer is full: allocate more steps")
        t, q_, dq_, u, tau, x, x_des, err, p1, sigma, iters, status, saturated, time_ = (
            self._columns
        )
        # unpacked once: a NamedTuple's fields cost a property call each
        t_k, u_k, tau_k, x_k, x_des_k, err_k, sigma_k, p1_k, iters_k, status_k, sat_k, time_k = d[
            :12
        ]
        t[k], q_[k], dq_[k], u[k], tau[k], x[k], x_des[k] = t_k, q, dq, u_k, tau_k, x_k, x_des_k
        err[k], p1[k], sigma[k], iters[k], status[k] = err_k, p1_k, sigma_k, iters_k, status_k
        saturated[k], time_[k] = sat_k, time_k
        if extra:
            for name, value in extra.items():
                self._extra[name][k] = value
        self.size = k + 1

    def append_record(
        self, q: np.ndarray, dq: np.ndarray, record: StepRecord, **extra: Any
    ) -> None:
        """Store one row from a controller's :class:`~pa_osc.core.step_work.StepRecord`.

        ``err``, ``sigma_min`` and ``saturated`` are left for :meth:`complete_records`,
        which computes them for every such row at once (from x and x_des, from the
        record's Jx and a, and from u).
        """
        k = self.size
        if k >= self._length:
            raise RolloutError("rollout buffer is full: allocate more steps")
        t, q_, dq_, u, tau, x, x_des, _, p1, _, iters, status, _, time_ = self._columns
        t_k, u_k, tau_k, x_k, x_des_k, p1_k, iters_k, status_k, time_k, Jx, a = record
        t[k], q_[k], dq_[k], u[k], tau[k] = t_k, q, dq, u_k, tau_k
        x[k], x_des[k], p1[k], iters[k], status[k], time_[k] = (
            x_k, x_des_k, p1_k, iters_k, status_k, time_k
        )  # fmt: skip
        jacobians, inertia_rows, pending = self._jacobians, self._inertia_rows, self._pending
        if jacobians is None or inertia_rows is None or pending is None:
            n = q_.shape[1]
            jacobians = self._jacobians = np.zeros((self._length, 2, n))
            inertia_rows = self._inertia_rows = np.zeros((self._length, n))
            pending = self._pending = np.zeros(self._length, dtype=bool)
        jacobians[k], inertia_rows[k], pending[k] = Jx, a, True
        if extra:
            for name, value in extra.items():
                self._extra[name][k] = value
        self.size = k + 1

    def complete_records(self, saturated: Callable[[np.ndarray], np.ndarray]) -> None:
        """``err``, ``sigma_min`` and ``saturated`` of the rows :meth:`append_record` stored.

        Args:
            saturated: the controller's saturation test (u (K, N−1) → bool (K, N−1)),
                e.g. :meth:`OperationalSpaceController.saturated
                <pa_osc.core.controller.OperationalSpaceController.saturated>`.
        """
        if self._pending is None:
            return
        rows = np.flatnonzero(self._pending[: self.size])
        if rows.size:
            arrays = self._arrays
            gap = arrays["x_des"][rows] - arrays["x"][rows]
            arrays["err"][rows] = np.hypot(gap[:, 0], gap[:, 1])
            assert self._jacobians is not None and self._inertia_rows is not None
            arrays["sigma_min"][rows] = sigma_min_batch(
                self._jacobians[rows], self._inertia_rows[rows]
            )
            arrays["saturated"][rows] = saturated(arrays["u"][rows])
            self._pending[rows] = False

    def append(self, **row: Any) -> None:
        """Store one row; every channel of :data:`CHANNELS` must be given, extras optional."""
        k = self.size
        if k >= self._arrays["t"].shape[0]:
            raise RolloutError("rollout buffer is full: allocate more steps")
        for name, array in self._arrays.items():
            array[k] = row[name]
        for name, array in self._extra.items():
            if name in row:
                array[k] = row[name]
        self.size = k + 1

    def freeze(self, meta: Mapping[str, Any] | None = None) -> Rollout:
        """The rows stored so far as a :class:`Rollout` (a partial run is still a Rollout).

        Raises:
            RolloutError: rows of :meth:`append_record` wait for :meth:`complete_records`.
        """
        k = self.size
        if self._pending is not None and self._pending[:k].any():
            raise RolloutError("call complete_records before freeze: rows lack σ_min and ‖e‖")
        channels = {name: array[:k] for name, array in self._arrays.items()}
        extra = {name: array[:k] for name, array in self._extra.items()}
        return Rollout(**channels, meta=dict(meta or {}), extra=extra)
