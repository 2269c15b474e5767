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
    """

    def __init__(
        self, controller: Any, friction: Friction, torque_limits: tuple[np.ndarray, np.ndarray]
    ) -> None:
        self.controller = controller
        self.friction = friction
        self.lower, self.upper = (np.asarray(v, dtype=float) for v in torque_limits)
        self._u = np.zeros(len(self.lower))
        self._saturated = np.zeros(len(self.lower), dtype=bool)

    def __getattr__(self, name: str) -> Any:
        # robot, task, law, qp_settings, ...: the wrapped controller's
        return getattr(self.controller, name)

    def feed_forward(self, dq: np.ndarray) -> np.ndarray:
        """τ̂_f on the active joints in [N·m], (N−1,), at joint velocities ``dq`` [rad/s]."""
        return self.friction.torque(np.asarray(dq, dtype=float))[1:]

    def _add(self, u: np.ndarray, dq: np.ndarray) -> np.ndarray:
        total = u + self.feed_forward(dq)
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
        return self._add(self.controller.torques(t, q, dq), dq)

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
        self._add(step.u, dq)
        return self._replaced(step)

    @property
    def last(self) -> Any:
        """The wrapped controller's last step with the compensated u, or None."""
        step = self.controller.last
        return None if step is None else self._replaced(step)
