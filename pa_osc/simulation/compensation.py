"""Friction feed-forward: the model's joint friction added to a controller's torques.

:class:`FrictionFeedForward` wraps a controller (the operational-space controller, or any
with ``reset``, ``torques``, ``diagnostics`` and ``step``) and adds the friction the
model expects on the active joints, τ̂_f = b q̇ + c tanh(q̇ / v_s) (joints 2..N), **after**
the torque QP, then clips the sum to the same torque box:

    u = clip(u_QP + τ̂_f,active(q̇), u_min, u_max).

The QP keeps solving the law's problem unchanged (the controller's hot path is not
touched); the limits hold because the sum is clipped, and a torque that the clip cut is
flagged ``saturated``. The passive joint's friction cannot be compensated (it has no
motor). Off unless asked for (``controller.friction_compensation: true`` in a rig
config, ``friction_compensation: true`` in a scenario).

**Near the target only** (``error_threshold`` e_c, by default in rigs and scenarios
:data:`COMPENSATION_ERROR` = 1 cm): the feed-forward is scaled by

    w(‖e‖) = clip(2 − ‖e‖ / e_c, 0, 1)

(full while the task error ‖e‖ ≤ e_c, fading to none at 2 e_c). Far from the target the
active joints' friction damps the unactuated motion, and cancelling it there let the PD law
race into a constrained singularity on the twin (trial 4 of the convergence table: 124 mm
off with the identified friction, 0.5 mm with the gate); near the target, where the
friction-limited final error arises, it is compensated in full. ``None``: always on.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from pa_osc.simulation.plant import Friction

__all__ = ["COMPENSATION_SMOOTHING", "FrictionFeedForward"]

COMPENSATION_SMOOTHING = 0.05
"""v_s of the feed-forward's Coulomb term in [rad/s] by default: wider than the plant's, so
that encoder noise at rest (one 14-bit count over a 2 ms period reads as 0.19 rad/s before
the velocity filter) does not make the feed-forward chatter at ±c."""


class FrictionFeedForward:
    """``controller``'s torques plus the model's friction on the active joints, clipped.

    Args:
        controller: the controller to wrap.
        friction: the model's friction (per joint, the passive one first; its
            ``smoothing`` is the feed-forward's v_s).
        torque_limits: (u_min, u_max) in [N·m], each (N−1,): the box the sum is clipped to.
        error_threshold: e_c in [m]: the feed-forward in full while the task error is at
            most e_c, none beyond 2 e_c, linear between; None (the default): always in full.

    Raises:
        ValueError: ``error_threshold`` is not None and not positive and finite.
    """

    def __init__(
        self,
        controller: Any,
        friction: Friction,
        torque_limits: tuple[np.ndarray, np.ndarray],
        error_threshold: float | None = None,
    ) -> None:
        if error_threshold is not None and not (0 < error_threshold < np.inf):
            raise ValueError(f"error_threshold must be positive and finite, got {error_threshold}")
        self.controller = controller
        self.friction = friction
        self.error_threshold = error_threshold
        self.lower, self.upper = (np.asarray(v, dtype=float) for v in torque_limits)
        self._u = np.zeros(len(self.lower))
        self._saturated = np.zeros(len(self.lower), dtype=bool)

    @classmethod
    def of(
        cls,
        controller: Any,
        friction: Any,
        torque_limits: tuple[np.ndarray, np.ndarray],
        error_threshold: float | None = None,
    ) -> FrictionFeedForward:
        """The feed-forward of a robot config's ``friction:`` (a
        :class:`~pa_osc.config.friction.JointFriction`), with v_s = :data:`COMPENSATION_SMOOTHING`.
        """
        model = Friction(friction.viscous, friction.coulomb, COMPENSATION_SMOOTHING)
        return cls(controller, model, torque_limits, error_threshold)

    def __getattr__(self, name: str) -> Any:
        # robot, task, law, qp_settings, ...: the wrapped controller's
        return getattr(self.controller, name)

    def feed_forward(self, dq: np.ndarray) -> np.ndarray:
        """τ̂_f on the active joints in [N·m], (N−1,), at joint velocities ``dq`` [rad/s]."""
        return self.friction.torque(np.asarray(dq, dtype=float))[1:]

    def weight(self, err: float) -> float:
        """w in [0, 1]: the share of the feed-forward applied at task error ``err`` [m]."""
        if self.error_threshold is None:
            return 1.0
        return float(min(1.0, max(0.0, 2.0 - err / self.error_threshold)))

    def _add(self, u: np.ndarray, dq: np.ndarray, err: float) -> np.ndarray:
        total = u + self.weight(err) * self.feed_forward(dq)
        out = np.clip(total, self.lower, self.upper)
        tol = 1e-12 * np.maximum(1.0, np.abs(self.upper))
        self._saturated = (out >= self.upper - tol) | (out <= self.lower + tol)
        self._u = out
        return out

    def reset(self) -> None:
        """Reset the wrapped controller."""
        self.controller.reset()

    def torques(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """u in [N·m], (N−1,): the wrapped controller's plus the feed-forward, clipped."""
        u = self.controller.torques(t, q, dq)
        err = self.controller.diagnostics().err if self.error_threshold is not None else 0.0
        return self._add(u, dq, err)

    def diagnostics(self) -> Any:
        """The wrapped controller's diagnostics with the compensated u and its saturation."""
        d = self.controller.diagnostics()
        return d._replace(u=self._u, saturated=self._saturated | d.saturated)

    def _replaced(self, step: Any) -> Any:
        qp = dataclasses.replace(step.qp, saturated=self._saturated | step.qp.saturated)
        return dataclasses.replace(step, u=self._u, qp=qp)

    def step(self, t: float, q: np.ndarray, dq: np.ndarray) -> Any:
        """The wrapped controller's step with the compensated u (``tau_osc`` is the law's)."""
        step = self.controller.step(t, q, dq)
        self._add(step.u, dq, step.err)
        return self._replaced(step)

    @property
    def last(self) -> Any:
        """The wrapped controller's last step with the compensated u, or None."""
        step = self.controller.last
        return None if step is None else self._replaced(step)
