"""The arrays of one control step as the lean path computes them (not a value object).

:class:`StepArrays` is the hot record the controller hands to a law's
:meth:`~pa_osc.core.laws.Law.tau_osc_arrays`: the fresh arrays of the step's Pinocchio
pass and of the projection, nothing copied, nothing flagged. It lives for one step;
:meth:`StepArrays.state` turns it into the read-only value objects on demand.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from pa_osc.core.model import Terms
from pa_osc.core.projection import ProjectedState

__all__ = ["StepArrays"]


class StepArrays(NamedTuple):
    """What one control step computed before the law, as plain arrays.

    Attributes:
        q: joint angles in [rad], (N,) (the controller's own copy).
        dq: joint velocities in [rad/s], (N,) (the controller's own copy).
        M: inertia matrix in [kg·m²], (N, N).
        C: Coriolis matrix, (N, N).
        xx: end-effector x in [m].
        xy: end-effector y in [m].
        Jx: translational Jacobian in [m/rad], (2, N).
        dJx: its time derivative, (2, N).
        Minv: M⁻¹ from Pinocchio's ``computeMinverse`` when the law reads it, else None.
        P: null-space projector (:func:`~pa_osc.core.projection.projector`), (N, N).
        J: task Jacobian Jx P, (2, N).
    """

    q: np.ndarray
    dq: np.ndarray
    M: np.ndarray
    C: np.ndarray
    xx: float
    xy: float
    Jx: np.ndarray
    dJx: np.ndarray
    Minv: np.ndarray | None
    P: np.ndarray
    J: np.ndarray

    @classmethod
    def of_state(cls, state: ProjectedState, *, minverse: bool) -> StepArrays:
        """The step arrays of a projected state (M⁻¹ the terms' when ``minverse``)."""
        terms = state.terms
        xx, xy = terms.x.tolist()
        return cls(
            terms.q,
            terms.dq,
            terms.M,
            terms.C,
            xx,
            xy,
            terms.Jx,
            terms.dJx,
            terms.Minv if minverse else None,
            state.P,
            state.J,
        )

    def terms(self) -> Terms:
        """The step's :class:`~pa_osc.core.model.Terms` (arrays flagged read-only)."""
        x = np.array((self.xx, self.xy))
        for array in (self.q, self.dq, self.M, self.C, x, self.Jx, self.dJx):
            array.setflags(write=False)
        return Terms(self.q, self.dq, self.M, self.C, x, self.Jx, self.dJx)

    def state(self) -> ProjectedState:
        """The step's :class:`~pa_osc.core.projection.ProjectedState` (its P and J)."""
        terms = self.terms()
        self.P.setflags(write=False)
        self.J.setflags(write=False)
        return ProjectedState(terms, self.P, self.J, float(self.M[0].dot(self.dq)))
