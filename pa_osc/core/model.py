"""The Pinocchio model of a PA^(N-1) arm: validation, B, limits, and all terms in one pass."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from pa_osc.errors import ModelError

__all__ = ["RobotModel", "Terms", "Transmission"]

_REVOLUTE_JOINTS = ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned")
_PLANAR_TOL = 1e-9
_LOCAL_WORLD_ALIGNED = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def _readonly(array: np.ndarray) -> np.ndarray:
    array = np.array(array, dtype=float, copy=True)
    array.flags.writeable = False
    return array


@dataclass(frozen=True, init=False)
class Terms:
    """Everything the controllers need at one state, from one Pinocchio pass.

    Attributes:
        q: joint angles in [rad], shape (N,).
        dq: joint velocities in [rad/s], shape (N,).
        M: inertia matrix in [kg·m²], (N, N), symmetric.
        h: Coriolis/centrifugal vector C(q, q̇) q̇ in [N·m], (N,).
        C: Coriolis matrix with Ṁ = C + Cᵀ, (N, N).
        Mdot: time derivative of M along q̇, (N, N).
        x: end-effector position (x, y) in the base frame in [m], (2,).
        Jx: translational Jacobian ∂x/∂q in [m/rad], (2, N).
        dJx: its time derivative along q̇, (2, N).
        Minv: inverse inertia M⁻¹ in [1/(kg·m²)], (N, N), symmetric.

    :meth:`Robot.terms` computes h and Ṁ from C, and M⁻¹ with Pinocchio's
    ``computeMinverse`` (unless asked for it at once), each on first access (a law that
    needs none of them does not pay for them); they read the same either way. Pickling
    or copying takes every field, deferred ones included.
    """

    q: np.ndarray
    dq: np.ndarray
    M: np.ndarray
    h: np.ndarray
    C: np.ndarray
    Mdot: np.ndarray
    x: np.ndarray
    Jx: np.ndarray
    dJx: np.ndarray
    Minv: np.ndarray

    def __init__(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        M: np.ndarray,
        h: np.ndarray,
        C: np.ndarray,
        Mdot: np.ndarray,
        x: np.ndarray,
        Jx: np.ndarray,
        dJx: np.ndarray,
        Minv: np.ndarray,
    ) -> None:
        # written straight into __dict__: the same frozen instance the generated
        # __init__ builds through object.__setattr__, field by field, at twice the cost
        self.__dict__.update(q=q, dq=dq, M=M, h=h, C=C, Mdot=Mdot, x=x, Jx=Jx, dJx=dJx, Minv=Minv)

    def __getattr__(self, name: str) -> np.ndarray:
        # called only for attributes not in __dict__: h, Mdot and Minv deferred by
        # Robot.terms (which leaves C, q and the Pinocchio model and data behind)
        fields = self.__dict__
        if name == "h" and "C" in fields:
            value = fields["C"].dot(fields["dq"])
        elif name == "Mdot" and "C" in fields:
            C = fields["C"]
            value = C + C.T
        elif name == "Minv" and "_pinocchio" in fields:
            model, data = fields.pop("_pinocchio")
            value = pin.computeMinverse(model, data, fields["q"])  # a fresh, symmetric array
        else:
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        value.setflags(write=False)
        fields[name] = value
        return value

    def __getstate__(self) -> dict[str, np.ndarray]:
        # pickle and copy take the fields, deferred ones computed: the Pinocchio model
        # and data behind a pending M⁻¹ are not part of the value
        return {name: getattr(self, name) for name in self.__dataclass_fields__}

    @property
    def n(self) -> int:
        """Number of joints N."""
        return int(self.q.shape[0])


@dataclass(frozen=True)
class Transmission:
    """A ros-style ``<transmission>``: joint → actuator with a mechanical reduction."""

    name: str
    joint: str
    actuator: str
    reduction: float


def _parse_transmissions(root: ET.Element) -> tuple[Transmission, ...]:
    found = []
    for element in root.findall("transmission"):
        joint = element.find("joint")
        actuator = element.find("actuator")
        if joint is None or actuator is None:
            continue
        reduction_text = actuator.findtext("mechanicalReduction") or "1"
        try:
            reduction = float(reduction_text)
        except ValueError:
            raise ModelError(
                f"transmission {element.get('name', '')!r}: <mechanicalReduction> "
                f"{reduction_text!r} is not a number; give the joint/actuator ratio"
            ) from None
        found.append(
            Transmission(
                name=element.get("name", ""),
                joint=joint.get("name", ""),
                actuator=actuator.get("name", ""),
                reduction=reduction,
            )
        )
    return tuple(found)


def _check_xml(root: ET.Element, source: str) -> None:
    """Catch the URDF mistakes urdfdom reports only on stderr, naming the element."""
    links = {link.get("name") for link in root.findall("link")}
    if not links:
        raise ModelError(f"{source}: the URDF has no <link> elements; describe the arm's links")
    for joint in root.findall("joint"):
        name = joint.get("name")
        for tag in ("parent", "child"):
            element = joint.find(tag)
            link = None if element is None else element.get("link")
            if link not in links:
                raise ModelError(
                    f"{source}: joint {name!r} names {tag} link {link!r}, which is not defined; "
                    f"define it or fix the name (links are {', '.join(sorted(map(str, links)))})"
                )
        limit = joint.find("limit")
        effort = None if limit is None else limit.get("effort")
        if effort is not None:
            try:
                value = float(effort)
            except ValueError:
                value = math.nan
            if not value >= 0:
                raise ModelError(
                    f"{source}: joint {name!r} has <limit effort={effort!r}>; the effort is a "
                    "torque magnitude in [N·m]: give a positive number (0 marks the passive joint)"
                )


def _describe_joint(kind: str) -> str:
    """A URDF-level name for a Pinocchio joint model short name."""
    if "RUB" in kind or "Unbounded" in kind:
        return "continuous"
    if kind.startswith("JointModelP"):
        return "prismatic"
    if "Planar" in kind:
        return "planar"
    if "FreeFlyer" in kind:
        return "floating"
    return "not a revolute joint"


def _joint_hint(kind: str) -> str:
    if _describe_joint(kind) == "continuous":
        return (
            " (Pinocchio turns a continuous joint into a cos/sin pair, so q has N+1 entries: "
            "declare it type='revolute' with wide <limit lower upper>)"
        )
    return ": make it type='revolute' or 'fixed'"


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
        _check_xml(root, source)
        try:
            self.model = pin.buildModelFromXML(urdf)
        except Exception as exc:  # urdfdom/Pinocchio raise RuntimeError, ValueError, ...
            raise ModelError(
                f"{source}: Pinocchio cannot read this URDF ({exc}); the parser's details "
                "are printed on stderr: check the element it names"
            ) from exc
        self.transmissions = _parse_transmissions(root)
        self._validate_chain()
        self.joint_names = tuple(self.model.names[1:])
        self.n = self.model.nv
        self._shape = (self.n,)
        self.passive_joint = self._find_passive_joint(passive_joint)
        self.ee_frame = self._find_ee_frame(ee_frame)
        self._ee_id = self.model.getFrameId(self.ee_frame)
        effort = np.asarray(self.model.effortLimit, dtype=float)[1:]
        self.torque_limits = (_readonly(-effort), _readonly(effort))
        self._B = np.vstack([np.zeros((1, self.n - 1)), np.eye(self.n - 1)])
        self._B.flags.writeable = False
        self.data = self.model.createData()
        self._check_horizontal()
        self._check_inertia()

    # --------------------------------------------------------------- validation
    def _validate_chain(self) -> None:
        model, source = self.model, self.source
        if model.njoints - 1 == 0:
            raise ModelError(
                f"{source}: the URDF has no movable joints; a PA^(N-1) arm needs N ≥ 3"
            )
        for jid in range(1, model.njoints):
            kind = model.joints[jid].shortname()
            if kind not in _REVOLUTE_JOINTS:
                raise ModelError(
                    f"{source}: joint {model.names[jid]!r} is {_describe_joint(kind)} "
                    f"({kind}), not revolute; a PA^(N-1) chain has revolute joints only"
                    f"{_joint_hint(kind)}"
                )
            if model.parents[jid] != jid - 1:
                raise ModelError(
                    f"{source}: joint {model.names[jid]!r} hangs off "
                    f"{model.names[model.parents[jid]]!r}, so the chain is not serial; "
                    "a PA^(N-1) arm is one unbranched chain from the base"
                )
        n = model.nv
        if n < 3:
            raise ModelError(
                f"{source}: the chain has N = {n} joints; a PA^(N-1) arm needs N ≥ 3 "
                "(one passive joint and at least two motors)"
            )
        data = model.createData()
        rng = np.random.default_rng(0)
        q = rng.uniform(-np.pi, np.pi, n)
        pin.computeJointJacobians(model, data, q)
        axes = np.array(data.J[3:6, :]).T  # world-frame rotation axis of each joint
        reference = axes[0] / np.linalg.norm(axes[0])
        for jid, axis in enumerate(axes[1:], start=2):
            if np.linalg.norm(np.cross(reference, axis)) > _PLANAR_TOL:
                raise ModelError(
                    f"{source}: the axis of joint {model.names[jid]!r} is not parallel to the "
                    f"axis of {model.names[1]!r}, so the chain is not planar; "
                    "every joint of a PA^(N-1) arm turns about the same (vertical) axis"
                )

    def _check_horizontal(self) -> None:
        # x and Jx are the (x, y) rows of the base frame, so the common joint axis
        # must be the base z axis; a chain turning about x or y is not horizontal even
        # where gravity happens to do no work (e.g. every COM on the axis)
        pin.computeJointJacobians(self.model, self.data, pin.neutral(self.model))
        axis = np.array(self.data.J[3:6, 0])
        axis = axis / np.linalg.norm(axis)
        if np.linalg.norm(np.cross(axis, [0.0, 0.0, 1.0])) > _PLANAR_TOL:
            raise ModelError(
                f"{self.source}: the joint axes point along "
                f"({axis[0]:.3g}, {axis[1]:.3g}, {axis[2]:.3g}) in the base frame, not along "
                "its z axis, so the plane of motion is not the horizontal (x, y) plane; "
                "give every joint <axis xyz='0 0 ±1'> (gravity along −z)"
            )
        model = pin.Model(self.model)  # a copy: the check sets its own gravity
        if np.linalg.norm(model.gravity.linear) == 0:
            model.gravity.linear = np.array([0.0, 0.0, -9.81])
        data = model.createData()
        scale = max(1.0, float(sum(inertia.mass for inertia in model.inertias)))
        rng = np.random.default_rng(1)
        for _ in range(3):
            q = rng.uniform(-np.pi, np.pi, self.n)
            g = pin.computeGeneralizedGravity(model, data, q)
            if np.max(np.abs(g)) > 1e-9 * scale:
                raise ModelError(
                    f"{self.source}: gravity does work on this chain "
                    f"(|g(q)| = {np.max(np.abs(g)):.3g} N·m at a random q), so the plane of "
                    "motion is not horizontal; the joint axes must be parallel to gravity "
                    "(URDF axes ±z with gravity along −z)"
                )

    def _check_inertia(self) -> None:
        model = self.model
        for jid in range(1, model.njoints):
            inertia = model.inertias[jid]
            if not inertia.mass >= 0:
                raise ModelError(
                    f"{self.source}: the body moved by joint {model.names[jid]!r} has mass "
                    f"{inertia.mass:g} kg; masses must be ≥ 0: fix its <inertial><mass>"
                )
        rng = np.random.default_rng(2)
        M = pin.crba(model, self.data, rng.uniform(-np.pi, np.pi, self.n))
        M = np.triu(M) + np.triu(M, 1).T
        eigenvalues = np.linalg.eigvalsh(M)
        if not eigenvalues[0] > 1e-12 * max(1.0, eigenvalues[-1]):
            masses = ", ".join(f"{model.inertias[j].mass:g}" for j in range(1, model.njoints))
            raise ModelError(
                f"{self.source}: the inertia matrix is not positive definite "
                f"(smallest eigenvalue {eigenvalues[0]:.3g} kg·m²); some link has no mass or "
                f"rotational inertia beyond its joint (masses {masses} kg): give every link "
                "an <inertial> with positive mass and izz"
            )

    def _find_passive_joint(self, requested: str | None) -> str:
        names = self.joint_names
        if requested is not None:
            if requested not in names:
                raise ModelError(
                    f"{self.source}: passive joint {requested!r} does not exist; "
                    f"joints are {', '.join(names)}"
                )
            passive = [requested]
        else:
            effort = np.asarray(self.model.effortLimit, dtype=float)
            passive = [name for name, e in zip(names, effort, strict=True) if e == 0.0]
            if not passive:
                raise ModelError(
                    f"{self.source}: no passive joint: every joint has a nonzero "
                    '<limit effort>; mark the passive first joint with effort="0" '
                    "or pass passive_joint="
                )
            if len(passive) > 1:
                raise ModelError(
                    f"{self.source}: {len(passive)} joints have effort 0 ({', '.join(passive)}), "
                    "but a PA^(N-1) arm has exactly one passive joint, the first; "
                    "give the active joints their torque limits"
                )
        if passive[0] != names[0]:
            raise ModelError(
                f"{self.source}: the passive joint {passive[0]!r} is not the first joint "
                f"({names[0]!r}); this package handles arms whose base joint is the passive one"
            )
        effort = np.asarray(self.model.effortLimit, dtype=float)[1:]
        for name, e in zip(names[1:], effort, strict=True):
            if not e > 0:
                raise ModelError(
                    f"{self.source}: active joint {name!r} has torque limit {e}; "
                    "give every active joint a positive <limit effort>"
                )
        return passive[0]

    def _find_ee_frame(self, requested: str | None) -> str:
        frames = [frame.name for frame in self.model.frames]
        if requested is not None:
            if requested not in frames:
                raise ModelError(
                    f"{self.source}: end-effector frame {requested!r} does not exist; "
                    f"frames are {', '.join(frames)}"
                )
            return requested
        if "ee" in frames:
            return "ee"
        last_joint = self.model.njoints - 1
        on_tip = [f.name for f in self.model.frames if f.parentJoint == last_joint]
        return on_tip[-1]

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
        """M, h, C, Ṁ, x, Jx, J̇x and M⁻¹ at (q, q̇), in one Pinocchio pass.

        Args:
            q: joint angles in [rad], shape (N,).
            dq: joint velocities in [rad/s], shape (N,).
            inverse_inertia: compute M⁻¹ now (for a law that reads it) rather than on
                first access; the value is the same either way.
        """
        q = np.array(q, dtype=float)  # own copies: they are handed out read-only
        dq = np.array(dq, dtype=float)
        if q.shape != self._shape or dq.shape != self._shape:
            raise ValueError(f"q and dq must have shape ({self.n},), got {q.shape} and {dq.shape}")
        M, C, x, Jx, dJx = self._pinocchio_pass(q, dq)
        for array in (q, dq, M, C, x, Jx, dJx):
            array.setflags(write=False)
        # h = C q̇, Ṁ = C + Cᵀ and (unless computed now) M⁻¹ follow on first access
        terms = Terms.__new__(Terms)
        fields = terms.__dict__
        fields.update(q=q, dq=dq, M=M, C=C, x=x, Jx=Jx, dJx=dJx)
        if inverse_inertia:
            # after the Jacobian reads: computeMinverse runs a pass of its own on the data
            Minv = pin.computeMinverse(self.model, self.data, q)
            Minv.setflags(write=False)
            fields["Minv"] = Minv
        else:
            fields["_pinocchio"] = (self.model, self.data)
        return terms

    def _pinocchio_pass(
        self, q: np.ndarray, dq: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The Pinocchio calls behind :meth:`terms`: M, C, x, Jx, J̇x as fresh arrays.

        ``crba`` fills M (Pinocchio's Python binding returns it symmetrized, as a
        copy); ``computeCoriolisMatrix`` runs the one forward pass that leaves the
        joint placements, ``data.J`` and ``data.dJ`` behind, so the frame Jacobian
        and its time variation are read from it without a second kinematics pass
        (``computeJointJacobiansTimeVariation`` would redo the same work).
        """
        model, data, ee = self.model, self.data, self._ee_id
        M = pin.crba(model, data, q)
        C = pin.computeCoriolisMatrix(model, data, q, dq)
        x = pin.updateFramePlacement(model, data, ee).translation[:2].copy()
        Jx = pin.getFrameJacobian(model, data, ee, _LOCAL_WORLD_ALIGNED)[:2]
        dJx = pin.getFrameJacobianTimeVariation(model, data, ee, _LOCAL_WORLD_ALIGNED)[:2]
        return M, C, x, Jx, dJx

    def ee_position(self, q: np.ndarray) -> np.ndarray:
        """End-effector (x, y) in the base frame in [m] at joint angles ``q`` [rad]."""
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        return np.array(self.data.oMf[self._ee_id].translation[:2])

    def joint_positions(self, q: np.ndarray) -> np.ndarray:
        """(x, y) of every joint and of the tip in [m], shape (N+1, 2)."""
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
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
