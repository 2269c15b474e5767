"""A robot whose k passive coordinates are cyclic: a free-floating base, or named passive joints.

:class:`CyclicRobotModel` loads any URDF into Pinocchio with a ``fixed``, ``planar`` or
``free`` root joint (docs/mathematics.md, "Cyclic passive coordinates"). The passive
velocity coordinates are the base's (planar: 3, free: 6) followed by the named passive
joints; S selects them (k rows of the identity), B selects the others (the motors).
Configuration and velocity differ in size for a floating base (``nq`` ≠ ``nv``:
Pinocchio's quaternion or (cos, sin) pair); every velocity-space quantity here has
``nv`` entries. Floating bases fly in space: gravity is set to zero. Every load is
validated by :mod:`pa_osc.core.cyclic_checks`.

The PA^(N-1) arms of :class:`~pa_osc.core.model.RobotModel` are the case k = 1 with a
fixed base; that class keeps its own fast path.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from pa_osc.core.cyclic_checks import (
    BASES,
    check_cyclic,
    check_passive_dynamics,
    check_unforced,
    torque_limit_override,
)
from pa_osc.core.model import Terms, inverse_inertia
from pa_osc.errors import ModelError

__all__ = ["CyclicRobotModel", "CyclicTerms"]

_LOCAL_WORLD_ALIGNED = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_ROOT_JOINTS = {"planar": pin.JointModelPlanar, "free": pin.JointModelFreeFlyer}
_BASE_DOF = {"fixed": 0, "planar": 3, "free": 6}
_BASE_NQ = {"fixed": 0, "planar": 4, "free": 7}  # planar: x, y, cos θ, sin θ; free: xyz, quaternion


def _readonly(array: Any) -> np.ndarray:
    out = np.array(array, dtype=float, copy=True)
    out.setflags(write=False)
    return out


class CyclicTerms(Terms):
    """:class:`~pa_osc.core.model.Terms` of a cyclic robot: q has ``nq`` entries, the rest ``nv``.

    Attributes (besides those of Terms):
        q: configuration, (nq,) (a floating base's position [m] and orientation first).
        dq: velocity v, (nv,) (a floating base's in its own frame, Pinocchio's convention).
        x: end-effector position in the world frame [m], (d,) (d = 2 or 3).
        Jx: its Jacobian, (d, nv), in LOCAL_WORLD_ALIGNED: ẋ = Jx v.
    """

    @property
    def n(self) -> int:
        """Number of velocity coordinates nv."""
        return int(self.dq.shape[0])


class CyclicRobotModel:
    """Any URDF with cyclic, unforced passive coordinates, loaded into Pinocchio.

    Args:
        urdf: the URDF XML text.
        base: ``"fixed"``, ``"planar"`` or ``"free"`` (the root joint).
        passive_joints: names of passive URDF joints (after the base's coordinates).
        ee_frame: end-effector frame; default ``ee``, ``tool0`` or the last frame.
        task_dim: 2 (x, y: planar tasks) or 3; default 2 for a planar base, else 3.
        base_mass: mass [kg] added to the root body (the satellite), or None.
        base_inertia: its rotational inertia about its centre of mass [kg·m²]: a number
            (isotropic), three (principal) or a 3×3 matrix.
        base_com: its centre of mass in the root frame [m], (3,); default the origin.
        source: what to call the model in messages (a file name).
        urdf_path: the file the URDF came from, if any (for viewers: mesh paths).
        package_dirs: folders that hold the ``package://`` meshes, for viewers.
        torque_limits: max |u| of each motor [N·m]: one number for all or one per
            actuated coordinate (in B's column order); None takes the URDF's
            ``<limit effort>``, which every motor then needs.

    Raises:
        ModelError: a bad base, an unknown or non-1-DoF passive joint, nothing passive,
            a passive joint with damping or a spring, non-cyclic passive coordinates,
            gravity doing work on them, an actuated joint without an effort limit (and no
            ``torque_limits``), bad ``torque_limits``, or a massless or malformed floating
            base body; each message names the cause and the fix.
    """

    def __init__(
        self,
        urdf: str,
        *,
        base: str = "free",
        passive_joints: Sequence[str] = (),
        ee_frame: str | None = None,
        task_dim: int | None = None,
        base_mass: float | None = None,
        base_inertia: Any = None,
        base_com: Any = None,
        source: str = "URDF",
        urdf_path: str | None = None,
        package_dirs: Sequence[str] = (),
        torque_limits: float | Sequence[float] | None = None,
    ) -> None:
        if base not in BASES:
            raise ModelError(f"{source}: base {base!r} is not one of {', '.join(BASES)}; give one")
        self.urdf, self.base, self.source = urdf, base, source
        self.urdf_path = urdf_path
        self.package_dirs = tuple(str(p) for p in package_dirs)
        try:
            root = ET.fromstring(urdf)
        except ET.ParseError as exc:
            raise ModelError(f"{source}: not well-formed XML ({exc}); fix the URDF text") from exc
        check_passive_dynamics(root, passive_joints, source)
        try:
            if base == "fixed":
                self.model = pin.buildModelFromXML(urdf)
            else:
                self.model = pin.buildModelFromXML(urdf, _ROOT_JOINTS[base]())
        except Exception as exc:  # urdfdom/Pinocchio raise RuntimeError, ValueError, ...
            raise ModelError(f"{source}: Pinocchio cannot read this URDF ({exc}); fix it") from exc
        model = self.model
        if base != "fixed":
            model.gravity = pin.Motion.Zero()  # a space robot: nothing pulls the base
            self._attach_base_body(base_mass, base_inertia, base_com)
        elif base_mass is not None:
            raise ModelError(
                f"{source}: base_mass is given for a fixed base; a base body needs base: "
                "planar or free (or drop base_body)"
            )
        self.nq, self.nv = int(model.nq), int(model.nv)
        self.task_dim = task_dim or (2 if base == "planar" else 3)
        if self.task_dim not in (2, 3):
            raise ModelError(f"{source}: task_dim must be 2 or 3, got {task_dim!r}")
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
        self.passive = tuple(passive)
        self.passive_names = tuple(names)
        self.actuated = tuple(i for i in range(self.nv) if i not in set(passive))
        self.k = len(self.passive)
        self.data = model.createData()
        self._check_inertia()
        check_cyclic(model, self.data, self.passive, self.passive_names, source)
        check_unforced(model, self.data, self.passive, self.passive_names, source)
        self.ee_frame = self._find_ee_frame(ee_frame)
        self._ee_id = model.getFrameId(self.ee_frame)
        self._set_actuation(torque_limits)

    # ---------------------------------------------------------------- loading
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

    # ---------------------------------------------------------------- queries
    @property
    def n(self) -> int:
        """Number of velocity coordinates nv (the size of M)."""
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

    def check_state(self, q: Any, v: Any) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) as fresh float arrays of shapes (nq,) and (nv,), or ModelError."""
        q, v = np.array(q, dtype=float), np.array(v, dtype=float)
        if q.shape != (self.nq,) or v.shape != (self.nv,):
            raise ModelError(
                f"q and v must have shapes ({self.nq},) and ({self.nv},) for this robot, "
                f"got {q.shape} and {v.shape}; a floating base has more configuration than "
                "velocity coordinates"
            )
        if not (np.isfinite(q).all() and np.isfinite(v).all()):
            raise ModelError("q and v must be finite; the state diverged or a reading is missing")
        return q, v

    def terms(self, q: Any, v: Any) -> CyclicTerms:
        """M, C, x, Jx, J̇x at (q, v) in one Pinocchio pass (read-only arrays)."""
        q, v = self.check_state(q, v)
        model, data, ee, d = self.model, self.data, self._ee_id, self.task_dim
        M = pin.crba(model, data, q)
        C = pin.computeCoriolisMatrix(model, data, q, v)
        x = pin.updateFramePlacement(model, data, ee).translation[:d].copy()
        Jx = pin.getFrameJacobian(model, data, ee, _LOCAL_WORLD_ALIGNED)[:d]
        dJx = pin.getFrameJacobianTimeVariation(model, data, ee, _LOCAL_WORLD_ALIGNED)[:d]
        arrays = [np.array(a, dtype=float) for a in (q, v, M, C, x, Jx, dJx)]
        for array in arrays:
            array.setflags(write=False)
        return CyclicTerms(*arrays)

    def inverse_inertia(self, M: np.ndarray) -> np.ndarray:
        """M⁻¹ by Cholesky (:func:`~pa_osc.core.model.inverse_inertia`)."""
        return inverse_inertia(M)

    def ee_position(self, q: Any) -> np.ndarray:
        """End-effector position [m] in the world, (task_dim,)."""
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        return np.array(self.data.oMf[self._ee_id].translation[: self.task_dim])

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
        """A few lines: base, coordinates, passive and actuated joints, limits, masses."""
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

    def __repr__(self) -> str:
        return f"CyclicRobotModel(name={self.name!r}, base={self.base!r}, nv={self.nv}, k={self.k})"
