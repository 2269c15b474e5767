"""The Pinocchio model of a PA^(N-1) arm: B, limits, and all terms at a state in one pass.

The URDF and chain checks run at load time and live in :mod:`pa_osc.core.urdf_checks`.
"""

from __future__ import annotations

import dataclasses
import functools
import xml.etree.ElementTree as ET
from typing import Any

import numpy as np
import pinocchio as pin

from pa_osc.core.arguments import real_vector
from pa_osc.core.urdf_checks import (
    Transmission,
    check_horizontal,
    check_inertia,
    check_xml,
    find_ee_frame,
    find_passive_joint,
    parse_transmissions,
    validate_chain,
)
from pa_osc.errors import ModelError, preview

__all__ = ["RobotModel", "Terms", "Transmission", "inverse_inertia"]

_LOCAL_WORLD_ALIGNED = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def _readonly(array: np.ndarray) -> np.ndarray:
    array = np.array(array, dtype=float, copy=True)
    array.flags.writeable = False
    return array


def inverse_inertia(M: np.ndarray) -> np.ndarray:
    """M⁻¹ from a Cholesky factorization of M itself: M = L Lᵀ, M⁻¹ = L⁻ᵀ L⁻¹.

    A pure function of M (exactly symmetric; no Pinocchio data involved), so it reads
    the same whenever and wherever it is called.

    Raises:
        ModelError: M is not symmetric positive definite.
    """
    try:
        L_inv = np.linalg.inv(np.linalg.cholesky(M))
    except np.linalg.LinAlgError:
        raise ModelError(
            "the inertia matrix is not positive definite at this state; check q and the "
            "link inertias (every link needs positive mass and izz)"
        ) from None
    return L_inv.T.dot(L_inv)


@dataclasses.dataclass(frozen=True)
class Terms:
    """Everything the controllers need at one state, from one Pinocchio pass.

    Attributes:
        q: joint angles in [rad], shape (N,).
        dq: joint velocities in [rad/s], shape (N,).
        M: inertia matrix in [kg·m²], (N, N), symmetric.
        C: Coriolis matrix with Ṁ = C + Cᵀ, (N, N).
        x: end-effector position (x, y) in the base frame in [m], (2,).
        Jx: translational Jacobian ∂x/∂q in [m/rad], (2, N).
        dJx: its time derivative along q̇, (2, N).

    Derived on first access (``functools.cached_property``, pure functions of the fields,
    so they read the same whenever they are read, and a copy or pickle computes them
    the same way): :attr:`h` = C q̇, :attr:`Mdot` = C + Cᵀ and :attr:`Minv` = M⁻¹ (from
    a Cholesky factorization of M, :func:`inverse_inertia`). Nothing here refers to a
    Pinocchio model or data. Arrays are read-only when built by :meth:`RobotModel.terms`.
    """

    q: np.ndarray
    dq: np.ndarray
    M: np.ndarray
    C: np.ndarray
    x: np.ndarray
    Jx: np.ndarray
    dJx: np.ndarray

    @functools.cached_property
    def h(self) -> np.ndarray:
        """Coriolis/centrifugal vector C(q, q̇) q̇ in [N·m], (N,), read-only."""
        h = self.C.dot(self.dq)
        h.setflags(write=False)
        return h

    @functools.cached_property
    def Mdot(self) -> np.ndarray:
        """Time derivative of M along q̇, C + Cᵀ, (N, N), read-only."""
        C = self.C
        Mdot = C + C.T
        Mdot.setflags(write=False)
        return Mdot

    @functools.cached_property
    def Minv(self) -> np.ndarray:
        """Inverse inertia M⁻¹ in [1/(kg·m²)], (N, N), symmetric, read-only."""
        Minv = inverse_inertia(self.M)
        Minv.setflags(write=False)
        return Minv

    @property
    def n(self) -> int:
        """Number of joints N."""
        return int(self.q.shape[0])

    def __getstate__(self) -> dict[str, np.ndarray]:
        # the fields only: the derived values are recomputed (identically) after a copy
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    def __setstate__(self, state: dict[str, np.ndarray]) -> None:
        # a copy is as read-only as the original (pickle hands back writeable arrays)
        for name, value in state.items():
            if isinstance(value, np.ndarray):
                value.setflags(write=False)
            object.__setattr__(self, name, value)


class RobotModel:
    """A planar, horizontal PA^(N-1) arm loaded into Pinocchio from URDF text.

    :class:`pa_osc.Robot` adds the loaders (robot configs, URDF files); every load is
    validated (serial revolute chain, parallel axes, no work by gravity, exactly
    one passive joint and it first).

    Attributes:
        n: number of joints N (≥ 3).
        urdf: the URDF XML text.
        model: the ``pinocchio.Model``.
        torque_limits: ``(u_min, u_max)``, each of length N−1, in [N·m].
        joint_names: names of the N joints, base to tip.
        ee_frame: name of the end-effector frame.
        config: the :class:`pa_osc.RobotConfig` it came from, or None for a foreign URDF.
        transmissions: the URDF's ``<transmission>`` elements.
    """

    def __init__(
        self,
        urdf: str,
        *,
        passive_joint: str | None = None,
        ee_frame: str | None = None,
        config: Any = None,
        source: str = "URDF",
    ) -> None:
        self.urdf = urdf
        self.config = config
        self.source = source
        try:
            root = ET.fromstring(urdf)
        except ET.ParseError as exc:
            raise ModelError(f"{source}: not well-formed XML ({exc}); fix the URDF text") from exc
        if root.tag != "robot":
            raise ModelError(f"{source}: the root element is <{root.tag}>, a URDF needs <robot>")
        check_xml(root, source)
        try:
            self.model = pin.buildModelFromXML(urdf)
        except Exception as exc:  # urdfdom/Pinocchio raise RuntimeError, ValueError, ...
            raise ModelError(
                f"{source}: Pinocchio cannot read this URDF ({exc}); the parser's details "
                "are printed on stderr: check the element it names"
            ) from exc
        self.transmissions = parse_transmissions(root)
        validate_chain(self.model, source)
        self.joint_names = tuple(self.model.names[1:])
        self.n = self.model.nv
        self._shape = (self.n,)
        self.passive_joint = find_passive_joint(self.model, passive_joint, source)
        self.ee_frame = find_ee_frame(self.model, ee_frame, source)
        self._ee_id = self.model.getFrameId(self.ee_frame)
        effort = np.asarray(self.model.effortLimit, dtype=float)[1:]
        self.torque_limits = (_readonly(-effort), _readonly(effort))
        self._B = np.vstack([np.zeros((1, self.n - 1)), np.eye(self.n - 1)])
        self._B.flags.writeable = False
        self.data = self.model.createData()
        check_horizontal(self.model, source)
        check_inertia(self.model, source)

    # ------------------------------------------------------------------ queries
    @property
    def B(self) -> np.ndarray:
        """Actuation matrix [0; I], shape (N, N−1), read-only."""
        return self._B

    @property
    def name(self) -> str:
        """The URDF robot name."""
        return str(self.model.name)

    def terms(self, q: np.ndarray, dq: np.ndarray, *, inverse_inertia: bool = False) -> Terms:
        """M, C, x, Jx, J̇x at (q, q̇) in one Pinocchio pass; h, Ṁ and M⁻¹ derived from them.

        Args:
            q: joint angles in [rad], shape (N,), finite.
            dq: joint velocities in [rad/s], shape (N,), finite.
            inverse_inertia: compute M⁻¹ now rather than on first access; the value
                is the same either way (see :attr:`Terms.Minv`).

        Raises:
            ModelError: q or q̇ has the wrong shape or a non-finite entry.
        """
        q, dq = self.check_state(q, dq)
        M, C, x, Jx, dJx = self.pinocchio_pass(self.data, q, dq)
        x = x[:2].copy()  # the translation is a view into the data
        for array in (q, dq, M, C, x, Jx, dJx):
            array.setflags(write=False)
        terms = Terms(q, dq, M, C, x, Jx, dJx)
        if inverse_inertia:
            _ = terms.Minv
        return terms

    def check_state(self, q: Any, dq: Any) -> tuple[np.ndarray, np.ndarray]:
        """(q, q̇) as fresh float arrays of shape (N,), or ModelError naming the shape.

        Args:
            q: joint angles in [rad].
            dq: joint velocities in [rad/s].
        """
        if np.iscomplexobj(q) or np.iscomplexobj(dq):  # the imaginary part would be dropped
            raise ModelError(f"q and dq must be real, got q = {preview(q)}, dq = {preview(dq)}")
        try:
            q = np.array(q, dtype=float)
            dq = np.array(dq, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ModelError(
                f"q and dq must be arrays of {self.n} numbers (shape ({self.n},)): {exc}"
            ) from None
        if q.shape != self._shape or dq.shape != self._shape:
            raise ModelError(
                f"q and dq must have shape ({self.n},) for this {self.n}-joint arm, got "
                f"{q.shape} and {dq.shape}; pass one angle [rad] and one velocity [rad/s] "
                "per joint"
            )
        if not (np.isfinite(q).all() and np.isfinite(dq).all()):
            raise ModelError(
                f"q and dq must be finite, got q = {q.tolist()} rad, dq = {dq.tolist()} "
                "rad/s; the state diverged or a sensor reading is missing"
            )
        return q, dq

    def pinocchio_pass(
        self, data: Any, q: np.ndarray, dq: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The Pinocchio calls behind :meth:`terms` on ``data``: M, C, x, Jx, J̇x.

        ``crba`` fills M (Pinocchio's Python binding returns it symmetrized, as a
        copy); ``computeCoriolisMatrix`` runs the one forward pass that leaves the
        joint placements, ``data.J`` and ``data.dJ`` behind, so the frame Jacobian
        and its time variation are read from it without a second kinematics pass
        (``computeJointJacobiansTimeVariation`` would redo the same work). M, C, Jx
        and J̇x are fresh arrays; x is the (3,) translation of the end-effector frame,
        a view into ``data`` (copy what you keep).

        Args:
            data: a ``pinocchio.Data`` of :attr:`model` (the caller's: not reentrant).
            q: joint angles in [rad], (N,) float array.
            dq: joint velocities in [rad/s], (N,) float array.
        """
        model, ee = self.model, self._ee_id
        M = pin.crba(model, data, q)
        C = pin.computeCoriolisMatrix(model, data, q, dq)
        x = pin.updateFramePlacement(model, data, ee).translation
        Jx = pin.getFrameJacobian(model, data, ee, _LOCAL_WORLD_ALIGNED)[:2]
        dJx = pin.getFrameJacobianTimeVariation(model, data, ee, _LOCAL_WORLD_ALIGNED)[:2]
        return M, C, x, Jx, dJx

    @property
    def ee_frame_id(self) -> int:
        """Pinocchio frame index of :attr:`ee_frame`."""
        return int(self._ee_id)

    def ee_position(self, q: np.ndarray) -> np.ndarray:
        """End-effector (x, y) in the base frame in [m] at joint angles ``q`` [rad]."""
        q = real_vector(q, "q", self.n, unit="rad")
        pin.framesForwardKinematics(self.model, self.data, q)
        return np.array(self.data.oMf[self._ee_id].translation[:2])

    def joint_positions(self, q: np.ndarray) -> np.ndarray:
        """(x, y) of every joint and of the tip in [m], shape (N+1, 2)."""
        pin.framesForwardKinematics(self.model, self.data, real_vector(q, "q", self.n, unit="rad"))
        points = [self.data.oMi[j].translation[:2] for j in range(1, self.model.njoints)]
        points.append(self.data.oMf[self._ee_id].translation[:2])
        return np.array(points)

    def reach(self) -> tuple[float, float]:
        """Inner and outer radius in [m] of the workspace annulus, from the link lengths.

        The outer radius is the sum of the lengths; the inner is max(0, 2 L_max − ΣL).
        """
        lengths = self.link_lengths()
        total = float(np.sum(lengths))
        return max(0.0, 2 * float(np.max(lengths)) - total), total

    def link_lengths(self) -> np.ndarray:
        """Joint-to-joint (and last joint to tip) distances in [m], shape (N,)."""
        points = self.joint_positions(np.zeros(self.n))
        return np.linalg.norm(np.diff(points, axis=0), axis=1)

    def summary(self) -> str:
        """A few lines describing the model: joints, limits, masses, reach."""
        u_max = self.torque_limits[1]
        masses = [self.model.inertias[j].mass for j in range(1, self.model.njoints)]
        inner, outer = self.reach()
        convention = self.config.convention if self.config else "from URDF"
        lines = [
            f"robot {self.name}: N = {self.n} joints (PA^{self.n - 1}), convention {convention}",
            f"  passive joint: {self.passive_joint}; end-effector frame: {self.ee_frame}",
            "  joints:        " + ", ".join(self.joint_names),
            "  |u| limits:    " + ", ".join(f"{u:g}" for u in u_max) + " N·m",
            "  link masses:   " + ", ".join(f"{m:g}" for m in masses) + " kg",
            "  link lengths:  " + ", ".join(f"{v:g}" for v in self.link_lengths()) + " m",
            f"  reach:         {inner:g} m ≤ |x| ≤ {outer:g} m",
            "  transmissions: "
            + (
                ", ".join(f"{t.joint}→{t.actuator} (×{t.reduction:g})" for t in self.transmissions)
                or "none"
            ),
        ]
        return "\n".join(lines)

    def __repr__(self) -> str:
        return f"Robot(name={self.name!r}, n={self.n}, ee_frame={self.ee_frame!r})"
