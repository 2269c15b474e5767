"""The hot records of one control step (plain tuples, not value objects).

:class:`StepArrays` is the hot record the controller hands to a law's
:meth:`~pa_osc.core.laws.Law.tau_osc_arrays`: the fresh arrays of the step's Pinocchio
pass and of the projection, nothing copied, nothing flagged. It lives for one step;
:meth:`StepArrays.state` turns it into the read-only value objects on demand;
:class:`PA2StepArrays` is what the PA² step on floats keeps instead. What a step hands
to rollouts, :class:`StepDiagnostics` and :class:`StepRecord`, is defined here too.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from pa_osc.core.model import Terms
from pa_osc.core.projection import ProjectedState, projector, sigma_min, sigma_min_of_gram

__all__ = ["PA2StepArrays", "StepArrays", "StepDiagnostics", "StepRecord"]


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

    def full(self) -> StepArrays:
        """The step's arrays with P and J (these are: the numpy path's record)."""
        return self

    def sigma_min(self) -> float:
        """σ_min(J) of the step."""
        return sigma_min(self.J)

    def momentum(self) -> float:
        """p1 = A q̇ in [kg·m²/s]."""
        return float(self.M[0].dot(self.dq))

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


class PA2StepArrays(NamedTuple):
    """What a PA² step on floats (:mod:`pa_osc.core.pa2_kernel`) kept: the Pinocchio
    pass, p1 and the reference it tracked; :meth:`full` builds the :class:`StepArrays`
    (with P and J) on demand.

    Attributes:
        q: joint angles in [rad], (3,).
        dq: joint velocities in [rad/s], (3,).
        M: inertia matrix in [kg·m²], (3, 3).
        C: Coriolis matrix, (3, 3).
        xx: end-effector x in [m].
        xy: end-effector y in [m].
        Jx: translational Jacobian in [m/rad], (2, 3).
        dJx: its time derivative, (2, 3).
        Minv: M⁻¹ when the law reads it, else None.
        p1: momentum A q̇ in [kg·m²/s].
        reference: the task's reference values (x_d, y_d, ẋ_d, ẏ_d, ẍ_d, ÿ_d).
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
    p1: float
    reference: tuple[float, float, float, float, float, float]

    def full(self) -> StepArrays:
        """The :class:`StepArrays` of the step, with P from
        :func:`~pa_osc.core.projection.projector` and J = Jx P as arrays (the kernel's
        floats agree with them to round-off)."""
        P = projector(self.M)[0]
        return StepArrays(
            self.q, self.dq, self.M, self.C, self.xx, self.xy, self.Jx, self.dJx, self.Minv,
            P, self.Jx.dot(P),
        )  # fmt: skip

    def sigma_min(self) -> float:
        """σ_min(J) from J Jᵀ = Jx Jxᵀ − (Jx a)(Jx a)ᵀ/‖a‖² (J = Jx P, a = M's first row)."""
        (j00, j01, j02), (j10, j11, j12) = self.Jx.tolist()
        a0, a1, a2 = self.M[0].tolist()
        s = 1.0 / (a0 * a0 + a1 * a1 + a2 * a2)
        b0 = j00 * a0 + j01 * a1 + j02 * a2
        b1 = j10 * a0 + j11 * a1 + j12 * a2
        return sigma_min_of_gram(
            j00 * j00 + j01 * j01 + j02 * j02 - b0 * b0 * s,
            j00 * j10 + j01 * j11 + j02 * j12 - b0 * b1 * s,
            j10 * j10 + j11 * j11 + j12 * j12 - b1 * b1 * s,
        )

    def momentum(self) -> float:
        """p1 = A q̇ in [kg·m²/s]."""
        return self.p1


class StepDiagnostics(NamedTuple):
    """The per-step numbers a rollout records, without the value objects (a hot record).

    Attributes:
        t: time in [s].
        u: motor torques in [N·m], (N−1,).
        tau_osc: the law's desired generalized force in [N·m], (N,).
        x: end-effector position in [m], (2,).
        x_des: reference position in [m], (2,).
        err: ‖x_des − x‖ in [m].
        sigma_min: smallest singular value of the task Jacobian J.
        p1: momentum A q̇ in [kg·m²/s].
        qp_iterations: ProxQP iterations.
        qp_status: QP status code (0 solved).
        saturated: which torques sit at a limit, (N−1,) bool.
        compute_time: wall time of the step in [s].
        qp_refinement: ``""`` (ProxQP's u), ``"polished"`` (made exact on its active
            set) or ``"fallback"`` (ProxQP failed; the exact box solver answered).
    """

    t: float
    u: np.ndarray
    tau_osc: np.ndarray
    x: np.ndarray
    x_des: np.ndarray
    err: float
    sigma_min: float
    p1: float
    qp_iterations: int
    qp_status: int
    saturated: np.ndarray
    compute_time: float
    qp_refinement: str = ""


class StepRecord(NamedTuple):
    """A step's numbers as a rollout stores them, before what it computes for all steps at
    once (:meth:`OperationalSpaceController.record
    <pa_osc.core.controller.OperationalSpaceController.record>`; a hot record).

    σ_min(J), the saturation mask and ‖e‖ are left out: they follow from ``Jx`` and ``a``
    (:func:`~pa_osc.core.projection.sigma_min_batch`), from u
    (:meth:`OperationalSpaceController.saturated
    <pa_osc.core.controller.OperationalSpaceController.saturated>`) and from x and x_des,
    for a whole run at once.

    Attributes:
        t: time in [s].
        u: motor torques in [N·m], (N−1,).
        tau_osc: the law's desired generalized force in [N·m], (N,).
        x: end-effector position (x, y) in [m].
        x_des: reference position (x, y) in [m].
        p1: momentum A q̇ in [kg·m²/s].
        qp_iterations: ProxQP iterations.
        qp_status: QP status code (0 solved).
        compute_time: wall time of the step in [s].
        Jx: translational Jacobian in [m/rad], (2, N) (the step's own array).
        a: the first row of M in [kg·m²], (N,) (a view of the step's M).
    """

    t: float
    u: np.ndarray
    tau_osc: np.ndarray
    x: tuple[float, float]
    x_des: tuple[float, float]
    p1: float
    qp_iterations: int
    qp_status: int
    compute_time: float
    Jx: np.ndarray
    a: np.ndarray
