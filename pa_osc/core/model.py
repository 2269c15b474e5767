"""The robot model: base, passive set S, actuation B, limits, and all terms at a state in one pass.

One :class:`RobotModel` for a fixed, planar or free base (the PA^(N-1) arm is the fixed
base with joint 1 passive). The load-time checks live in :mod:`pa_osc.core.urdf_checks`
(the PA^(N-1) arm's) and :mod:`pa_osc.core.cyclic_checks` (any robot's passive set).
"""

from __future__ import annotations

import dataclasses
import functools
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from pa_osc.core.arguments import real_vector
from pa_osc.core.cyclic_checks import (
    BASES,
    check_cyclic,
    check_passive_dynamics,
    check_unforced,
    torque_limit_override,
)
from pa_osc.core.urdf_checks import (
    check_horizontal,
    check_inertia,
    check_xml,
    find_ee_frame,
    find_passive_joint,
    parse_transmissions,
    validate_chain,
)
from pa_osc.errors import ModelError, preview

__all__ = ["RobotModel", "Terms", "inverse_inertia"]

_LOCAL_WORLD_ALIGNED = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_ROOT_JOINTS = {"planar": pin.JointModelPlanar, "free": pin.JointModelFreeFlyer}
_BASE_DOF = {"fixed": 0, "planar": 3, "free": 6}
_BASE_NQ = {"fixed": 0, "planar": 4, "free": 7}  # planar: x, y, cos θ, sin θ; free: xyz, quaternion


def _readonly(array: Any) -> np.ndarray:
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
        q: configuration, (nq,) (joint angles in [rad] for an arm; a floating base's
            position [m] and orientation first).
        dq: velocity v, (nv,) (joint velocities in [rad/s]; a floating base's in its own
            frame, Pinocchio's convention).
        M: inertia matrix in [kg·m²], (nv, nv), symmetric.
        C: Coriolis matrix with Ṁ = C + Cᵀ, (nv, nv).
        x: end-effector position in the world (base) frame in [m], (d,) (d = 2 or 3).
        Jx: translational Jacobian in [m/rad], (d, nv), LOCAL_WORLD_ALIGNED: ẋ = Jx v.
        dJx: its time derivative along v, (d, nv).
        passive: the velocity indices of the k passive coordinates (S's rows of the
            identity); (0,) for a PA^(N-1) arm.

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
    passive: tuple[int, ...] = (0,)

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
        """Number of velocity coordinates nv (N joints for an arm)."""
        return int(self.dq.shape[0])

    def __getstate__(self) -> dict[str, Any]:
        # the fields only: the derived values are recomputed (identically) after a copy
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    def __setstate__(self, state: dict[str, Any]) -> None:
        # a copy is as read-only as the original (pickle hands back writeable arrays)
        for name, value in state.items():
            if isinstance(value, np.ndarray):
                value.setflags(write=False)
            object.__setattr__(self, name, value)


def _arm_checks(
    base: str,
    passive_joints: Sequence[str] | None,
    base_mass: float | None,
    checks: str | None,
    source: str,
) -> bool:
    """Whether the PA^(N-1) arm's checks run (``checks``, or the default for the base)."""
    if base not in BASES:
        raise ModelError(f"{source}: base {base!r} is not one of {', '.join(BASES)}; give one")
    if checks is None:
        checks = "arm" if base == "fixed" and passive_joints is None else "cyclic"
    if checks not in ("arm", "cyclic"):
        raise ModelError(f"{source}: checks must be 'arm' or 'cyclic', got {checks!r}")
    arm = checks == "arm"
    if arm and (base != "fixed" or base_mass is not None or len(passive_joints or ()) > 1):
        raise ModelError(
            f"{source}: a PA^(N-1) arm has a fixed base, no base body and one "
            "passive joint; use checks='cyclic' for other robots"
        )
    return arm


class RobotModel:
    """A robot with k passive, cyclic coordinates on a fixed, planar or free base, in Pinocchio.

    One model for every robot the package controls (docs/mathematics.md, "Projection" and
    "Cyclic passive coordinates"): the passive velocity coordinates are the base's
    (planar: 3, free: 6) followed by the named passive joints; S selects them (k rows of
    the identity) and the actuation map B the others (the motors). The PA^(N-1) arm is
    the fixed base with joint 1 passive (k = 1, S = e₁ᵀ, B = [0; I]). Configuration and
    velocity differ in size for a floating base (``nq`` ≠ ``nv``: Pinocchio's quaternion
    or (cos, sin) pair); every velocity-space quantity has ``nv`` entries. Floating bases
    fly in space: gravity is set to zero. The model (``model``) is built once; ``data``
    is its Pinocchio work space (a controller makes its own).

    Two families of load-time checks, chosen by ``checks``:

    * ``"arm"`` (the default for a fixed base without ``passive_joints``): a planar,
      horizontal PA^(N-1) arm (:mod:`pa_osc.core.urdf_checks`: serial revolute chain,
      parallel axes along z, no work by gravity, exactly one passive joint and it first);
      :attr:`planar_chain` is then True and the task is the tip's (x, y);
    * ``"cyclic"`` (any other combination): any URDF whose passive coordinates are
      cyclic and unforced (:mod:`pa_osc.core.cyclic_checks`).

    :class:`pa_osc.Robot` adds the loaders (robot configs, URDF files).

    Args:
        urdf: the URDF XML text.
        base: ``"fixed"``, ``"planar"`` or ``"free"`` (the root joint).
        passive_joints: names of passive URDF joints (after the base's coordinates); None
            on a fixed base: the one joint whose ``<limit effort>`` is 0 (a PA^(N-1) arm).
        ee_frame: end-effector frame; default ``ee``, then (arm) the last frame on the tip
            or (cyclic) ``tool0`` or the last frame.
        task_dim: 2 (x, y: planar tasks) or 3; default 2 for an arm or a planar base, else 3.
        base_mass: mass [kg] added to the root body (the satellite), or None.
        base_inertia: its rotational inertia about its centre of mass [kg·m²]: a number
            (isotropic), three (principal) or a 3×3 matrix.
        base_com: its centre of mass in the root frame [m], (3,); default the origin.
        torque_limits: max |u| of each motor [N·m]: one number for all or one per
            actuated coordinate (in B's column order); None takes the URDF's
            ``<limit effort>``, which every motor then needs.
        checks: ``"arm"`` or ``"cyclic"`` (see above); None chooses as described.
        config: the :class:`pa_osc.RobotConfig` it came from, or None.
        source: what to call the model in messages (a file name).
        urdf_path: the file the URDF came from, if any (for viewers: mesh paths).
        package_dirs: folders that hold the ``package://`` meshes, for viewers.

    Attributes:
        n: number of velocity coordinates nv (the size of M; N joints for an arm).
        nq, nv: configuration and velocity sizes.
        k: number of passive coordinates; ``passive`` their velocity indices,
            ``passive_names`` their names, ``actuated`` the others (B's columns).
        S, B: the selection (k, nv) and actuation (nv, m) matrices, read-only.
        torque_limits: ``(u_min, u_max)``, each of length m = nv − k, in [N·m].
        joint_names: names of the URDF joints, base to tip.
        passive_joint: the passive joint of a PA^(N-1) arm (None for other robots).
        transmissions: the URDF's ``<transmission>`` elements.

    Raises:
        ModelError: a URDF the chosen checks refuse; each message names the cause and
            the fix.
    """

    def __init__(
        self,
        urdf: str,
        *,
        base: str = "fixed",
        passive_joints: Sequence[str] | None = None,
        ee_frame: str | None = None,
        task_dim: int | None = None,
        base_mass: float | None = None,
        base_inertia: Any = None,
        base_com: Any = None,
        torque_limits: float | Sequence[float] | None = None,
        checks: str | None = None,
        config: Any = None,
        source: str = "URDF",
        urdf_path: str | None = None,
        package_dirs: Sequence[str] = (),
    ) -> None:
        self.urdf, self.base, self.source, self.config = urdf, base, source, config
        self.urdf_path = urdf_path
        self.package_dirs = tuple(str(p) for p in package_dirs)
        self.planar_chain = _arm_checks(base, passive_joints, base_mass, checks, source)
        try:
            root = ET.fromstring(urdf)
        except ET.ParseError as exc:
            raise ModelError(f"{source}: not well-formed XML ({exc}); fix the URDF text") from exc
        if self.planar_chain:
            self._load_arm(root, passive_joints[0] if passive_joints else None)
        else:
            self._load_cyclic(root, passive_joints or (), base_mass, base_inertia, base_com)
        self.transmissions = parse_transmissions(root)
        self.joint_names = tuple(self.model.names[1:])
        self.nq, self.nv = int(self.model.nq), int(self.model.nv)
        self.k = len(self.passive)
        self.actuated = tuple(i for i in range(self.nv) if i not in set(self.passive))
        self.task_dim = self._task_dim(task_dim)
        self.data = self.model.createData()
        if self.planar_chain:
            self.ee_frame = find_ee_frame(self.model, ee_frame, source)
        else:
            self._check_inertia()
            check_cyclic(self.model, self.data, self.passive, self.passive_names, source)
            check_unforced(self.model, self.data, self.passive, self.passive_names, source)
            self.ee_frame = self._find_ee_frame(ee_frame)
        self._ee_id = self.model.getFrameId(self.ee_frame)
        self._shape = (self.nv,)
        self._set_actuation(torque_limits)
        if self.planar_chain:
            check_horizontal(self.model, source)
            check_inertia(self.model, source)

    # ---------------------------------------------------------------- loading
    def _task_dim(self, given: int | None) -> int:
        """The task dimension: ``given``, else 2 for an arm or a planar base, else 3."""
        dim = given or (2 if self.planar_chain or self.base == "planar" else 3)
        if dim not in (2, 3) or (self.planar_chain and dim != 2):
            raise ModelError(
                f"{self.source}: task_dim must be 2 or 3 (2 for a PA^(N-1) arm), got {given!r}"
            )
        return dim

    def _build(self, urdf: str, root_joint: Any = None) -> None:
        try:
            if root_joint is None:
                self.model = pin.buildModelFromXML(urdf)
            else:
                self.model = pin.buildModelFromXML(urdf, root_joint)
        except Exception as exc:  # urdfdom/Pinocchio raise RuntimeError, ValueError, ...
            raise ModelError(
                f"{self.source}: Pinocchio cannot read this URDF ({exc}); the parser's details "
                "are printed on stderr: check the element it names"
            ) from exc

    def _load_arm(self, root: ET.Element, passive_joint: str | None) -> None:
        """The PA^(N-1) arm: a horizontal planar serial chain, joint 1 passive."""
        source = self.source
        if root.tag != "robot":
            raise ModelError(f"{source}: the root element is <{root.tag}>, a URDF needs <robot>")
        check_xml(root, source)
        self._build(self.urdf)
        validate_chain(self.model, source)
        self.passive_joint: str | None = find_passive_joint(self.model, passive_joint, source)
        self.passive: tuple[int, ...] = (0,)
        self.passive_names: tuple[str, ...] = (self.passive_joint,)

    def _load_cyclic(
        self,
        root: ET.Element,
        passive_joints: Sequence[str],
        base_mass: float | None,
        base_inertia: Any,
        base_com: Any,
    ) -> None:
        """Any URDF on the base, with ``passive_joints`` after the base's coordinates."""
        base, source = self.base, self.source
        check_passive_dynamics(root, passive_joints, source)
        self._build(self.urdf, None if base == "fixed" else _ROOT_JOINTS[base]())
        model = self.model
        if base != "fixed":
            model.gravity = pin.Motion.Zero()  # a space robot: nothing pulls the base
            self._attach_base_body(base_mass, base_inertia, base_com)
        elif base_mass is not None:
            raise ModelError(
                f"{source}: base_mass is given for a fixed base; a base body needs base: "
                "planar or free (or drop base_body)"
            )
        passive = list(range(_BASE_DOF[base]))
        names = [f"base[{i}]" for i in passive]
        for name in passive_joints:
            if not model.existJointName(name):
                joints = ", ".join(model.names[1:])
                raise ModelError(f"{source}: no joint {name!r}; the joints are {joints}")
            joint = model.joints[model.getJointId(name)]
            if joint.nv != 1:
                raise ModelError(
                    f"{source}: passive joint {name!r} has {joint.nv} velocity coordinates; "
                    "name a revolute, continuous or prismatic joint"
                )
            passive.append(int(joint.idx_v))
            names.append(name)
        if not passive:
            raise ModelError(
                f"{source}: nothing is passive (base: fixed and no passive_joints): a fully "
                "actuated arm needs no projection; name passive_joints or use base: planar / free"
            )
        self.passive_joint = None
        self.passive = tuple(passive)
        self.passive_names = tuple(names)

    def _attach_base_body(self, mass: float | None, inertia: Any, com: Any) -> None:
        """Add the satellite body to the root body (joint 1)."""
        if mass is None:
            return
        if not (np.isfinite(mass) and mass > 0):
            raise ModelError(f"{self.source}: base mass must be > 0 [kg], got {mass!r}")
        try:
            rot = np.asarray(1.0 if inertia is None else inertia, dtype=float)
            lever = np.zeros(3) if com is None else np.asarray(com, dtype=float)
        except (TypeError, ValueError):
            raise ModelError(
                f"{self.source}: base inertia and com must be numbers [kg·m², m], got "
                f"inertia {inertia!r} and com {com!r}; give numbers"
            ) from None
        if lever.shape != (3,) or not np.isfinite(lever).all():
            raise ModelError(
                f"{self.source}: base com must be 3 finite numbers (x, y, z) [m] in the root "
                f"frame, got {com!r}; give [x, y, z] (0 for a planar robot's z)"
            )
        if rot.ndim == 0:
            rot = float(rot) * np.eye(3)
        elif rot.shape == (3,):
            rot = np.diag(rot)
        if (
            rot.shape != (3, 3)
            or not np.isfinite(rot).all()
            or not np.allclose(rot, rot.T)
            or np.linalg.eigvalsh(rot)[0] <= 0
        ):
            raise ModelError(
                f"{self.source}: base inertia must be a positive number, three principal "
                f"moments or a symmetric positive-definite 3×3 matrix [kg·m²], got {inertia!r}"
            )
        self.model.inertias[1] = self.model.inertias[1] + pin.Inertia(float(mass), lever, rot)

    def _check_inertia(self) -> None:
        if self.base != "fixed" and self.model.inertias[1].mass <= 0.0:
            raise ModelError(
                f"{self.source}: the root link {self.model.names[1]!r} of the floating base "
                "has no mass; give the satellite body in the robot config (base_body: "
                "{mass, inertia}) or base_mass= / base_inertia="
            )
        M = pin.crba(self.model, self.data, pin.neutral(self.model))
        try:
            np.linalg.cholesky(M)
        except np.linalg.LinAlgError:
            raise ModelError(
                f"{self.source}: the inertia matrix is not positive definite: a body without "
                "mass or inertia; give every moving link (and the base body) positive inertia"
            ) from None

    def _find_ee_frame(self, name: str | None) -> str:
        frames = [f.name for f in self.model.frames]
        if name is not None:
            if name not in frames:
                raise ModelError(
                    f"{self.source}: no frame {name!r}; the frames include "
                    f"{', '.join(frames[-6:])}: give ee_frame"
                )
            return name
        for candidate in ("ee", "tool0"):
            if candidate in frames:
                return candidate
        return frames[-1]

    def _set_actuation(self, override: float | Sequence[float] | None) -> None:
        m = len(self.actuated)
        if m == 0:
            raise ModelError(
                f"{self.source}: no actuated coordinate is left; name fewer passive_joints"
            )
        B = np.zeros((self.nv, m))
        B[list(self.actuated), range(m)] = 1.0
        S = np.zeros((self.k, self.nv))
        S[range(self.k), list(self.passive)] = 1.0
        self.B, self.S = _readonly(B), _readonly(S)
        names = self.actuated_names
        if override is not None:
            effort = torque_limit_override(override, names, self.source)
        else:
            effort = np.asarray(self.model.effortLimit, dtype=float)[list(self.actuated)]
        bad = [n for n, e in zip(names, effort, strict=True) if not (0 < e < 1e300)]
        if bad:
            raise ModelError(
                f"{self.source}: actuated joint(s) {', '.join(bad)} have no <limit effort> > 0; "
                "give each motor its torque limit in the URDF (or torque_limit in the config), "
                "or name the joint passive"
            )
        self.torque_limits = (_readonly(-effort), _readonly(effort))

    # ------------------------------------------------------------------ queries
    @property
    def n(self) -> int:
        """Number of velocity coordinates nv (the size of M; N joints for an arm)."""
        return self.nv

    @property
    def base_nq(self) -> int:
        """Base configuration coordinates: 0 (fixed), 4 (planar: x, y, cos θ, sin θ), 7 (free)."""
        return _BASE_NQ[self.base]

    @property
    def name(self) -> str:
        """The URDF robot name."""
        return str(self.model.name)

    @property
    def actuated_names(self) -> tuple[str, ...]:
        """The joint owning each actuated velocity coordinate, in B's column order."""
        owner = {}
        for j in range(1, self.model.njoints):
            joint = self.model.joints[j]
            for i in range(joint.idx_v, joint.idx_v + joint.nv):
                owner[i] = self.model.names[j]
        return tuple(owner[i] for i in self.actuated)

    @property
    def ee_frame_id(self) -> int:
        """Pinocchio frame index of :attr:`ee_frame`."""
        return int(self._ee_id)

    def terms(self, q: Any, dq: Any, *, inverse_inertia: bool = False) -> Terms:
        """M, C, x, Jx, J̇x at (q, v) in one Pinocchio pass; h, Ṁ and M⁻¹ derived from them.

        Args:
            q: configuration, (nq,) (joint angles in [rad] for an arm), finite.
            dq: velocity v, (nv,) (joint velocities in [rad/s]), finite.
            inverse_inertia: compute M⁻¹ now rather than on first access; the value
                is the same either way (see :attr:`Terms.Minv`).

        Raises:
            ModelError: q or v has the wrong shape or a non-finite entry.
        """
        q, dq = self.check_state(q, dq)
        M, C, x, Jx, dJx = self.pinocchio_pass(self.data, q, dq)
        x = x[: self.task_dim].copy()  # the translation is a view into the data
        for array in (q, dq, M, C, x, Jx, dJx):
            array.setflags(write=False)
        terms = Terms(q, dq, M, C, x, Jx, dJx, self.passive)
        if inverse_inertia:
            _ = terms.Minv
        return terms

    def check_state(self, q: Any, dq: Any) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) as fresh float arrays of shapes (nq,) and (nv,), or ModelError naming the shape.

        Args:
            q: configuration (joint angles in [rad] for an arm).
            dq: velocity (joint velocities in [rad/s]).
        """
        if np.iscomplexobj(q) or np.iscomplexobj(dq):  # the imaginary part would be dropped
            raise ModelError(f"q and dq must be real, got q = {preview(q)}, dq = {preview(dq)}")
        try:
            q = np.array(q, dtype=float)
            dq = np.array(dq, dtype=float)
        except (TypeError, ValueError) as exc:
            shapes = f"({self.nv},)" if self.nq == self.nv else f"({self.nq},) and ({self.nv},)"
            raise ModelError(
                f"q and dq must be arrays of {self.nv} numbers (shape {shapes}): {exc}"
            ) from None
        if q.shape != (self.nq,) or dq.shape != self._shape:
            if self.planar_chain:
                raise ModelError(
                    f"q and dq must have shape ({self.n},) for this {self.n}-joint arm, got "
                    f"{q.shape} and {dq.shape}; pass one angle [rad] and one velocity [rad/s] "
                    "per joint"
                )
            raise ModelError(
                f"q and v must have shapes ({self.nq},) and ({self.nv},) for this robot, "
                f"got {q.shape} and {dq.shape}; a floating base has more configuration than "
                "velocity coordinates"
            )
        if not (np.isfinite(q).all() and np.isfinite(dq).all()):
            if self.planar_chain:
                raise ModelError(
                    f"q and dq must be finite, got q = {q.tolist()} rad, dq = {dq.tolist()} "
                    "rad/s; the state diverged or a sensor reading is missing"
                )
            raise ModelError("q and v must be finite; the state diverged or a reading is missing")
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
        and J̇x (the first ``task_dim`` rows, LOCAL_WORLD_ALIGNED: ẋ = Jx v) are fresh
        arrays; x is the (3,) translation of the end-effector frame, a view into
        ``data`` (copy what you keep).

        Args:
            data: a ``pinocchio.Data`` of :attr:`model` (the caller's: not reentrant).
            q: configuration, (nq,) float array.
            dq: velocity, (nv,) float array.
        """
        model, ee, d = self.model, self._ee_id, self.task_dim
        M = pin.crba(model, data, q)
        C = pin.computeCoriolisMatrix(model, data, q, dq)
        x = pin.updateFramePlacement(model, data, ee).translation
        Jx = pin.getFrameJacobian(model, data, ee, _LOCAL_WORLD_ALIGNED)[:d]
        dJx = pin.getFrameJacobianTimeVariation(model, data, ee, _LOCAL_WORLD_ALIGNED)[:d]
        return M, C, x, Jx, dJx

    def neutral(self, joints: Sequence[float] | None = None) -> np.ndarray:
        """The configuration (nq,) with the base at the origin and ``joints`` [rad] after it.

        Args:
            joints: the coordinates after the base's (nq − base coordinates), or None
                (Pinocchio's neutral configuration).
        """
        q = pin.neutral(self.model)
        if joints is not None:
            start = self.nq - len(joints)
            base_nq = self.base_nq
            if start != base_nq:
                raise ModelError(
                    f"{self.source}: give {self.nq - base_nq} joint coordinates after the "
                    f"base, got {len(joints)}"
                )
            q[start:] = np.asarray(joints, dtype=float)
        return q

    @property
    def _q_unit(self) -> str:
        """The unit of q in messages: [rad] for joint angles only, none with a floating base."""
        return "rad" if self.base == "fixed" else ""

    def ee_position(self, q: Any) -> np.ndarray:
        """End-effector position [m] in the world (base) frame, (task_dim,)."""
        q = real_vector(q, "q", self.nq, unit=self._q_unit)
        pin.framesForwardKinematics(self.model, self.data, q)
        return np.array(self.data.oMf[self._ee_id].translation[: self.task_dim])

    def joint_positions(self, q: Any) -> np.ndarray:
        """(x, y) of every joint and of the tip in [m], shape (joints + 1, 2)."""
        q = real_vector(q, "q", self.nq, unit=self._q_unit)
        pin.framesForwardKinematics(self.model, self.data, q)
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
        """Joint-to-joint (and last joint to tip) distances in [m] at the neutral configuration."""
        points = self.joint_positions(pin.neutral(self.model))
        return np.linalg.norm(np.diff(points, axis=0), axis=1)

    def base_pose(self, q: Any) -> np.ndarray:
        """The root body's world pose as (x, y, z, qx, qy, qz, qw), (7,) (identity if fixed)."""
        q = np.asarray(q, dtype=float)
        if self.base == "free":
            return q[:7].copy()
        if self.base == "planar":
            angle = np.arctan2(q[3], q[2])
            return np.array([q[0], q[1], 0.0, 0.0, 0.0, np.sin(angle / 2), np.cos(angle / 2)])
        return np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])

    def passive_momentum(self, q: Any, v: Any) -> np.ndarray:
        """S M v: the momenta of the passive coordinates, (k,) (the base's in its own frame)."""
        M = pin.crba(self.model, self.data, np.asarray(q, dtype=float))
        return M[list(self.passive)].dot(np.asarray(v, dtype=float))

    def centroidal_momentum(self, q: Any, v: Any) -> np.ndarray:
        """Pinocchio's centroidal momentum (linear [kg·m/s], angular [kg·m²/s]), (6,).

        ``computeCentroidalMomentum``: an algorithm independent of the projection's.
        """
        q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
        return np.array(pin.computeCentroidalMomentum(self.model, self.data, q, v).vector)

    def summary(self) -> str:
        """A few lines describing the model: joints, limits, masses (and reach for an arm)."""
        if self.planar_chain:
            return self._arm_summary()
        masses = [self.model.inertias[j].mass for j in range(1, self.model.njoints)]
        return "\n".join(
            [
                f"robot {self.name}: base {self.base}, nq = {self.nq}, nv = {self.nv}, "
                f"k = {self.k} passive coordinates",
                "  passive:   " + ", ".join(self.passive_names),
                "  actuated:  " + ", ".join(self.actuated_names),
                "  |u| limits: " + ", ".join(f"{u:g}" for u in self.torque_limits[1]) + " N·m",
                "  body masses: " + ", ".join(f"{m:.3g}" for m in masses) + " kg",
                f"  end-effector frame: {self.ee_frame} (task in {self.task_dim}-D)",
            ]
        )

    def _arm_summary(self) -> str:
        masses = [self.model.inertias[j].mass for j in range(1, self.model.njoints)]
        u_max = self.torque_limits[1]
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
        if self.planar_chain:
            return f"Robot(name={self.name!r}, n={self.n}, ee_frame={self.ee_frame!r})"
        return f"Robot(name={self.name!r}, base={self.base!r}, nv={self.nv}, k={self.k})"
