"""The URDF and chain checks behind :class:`~pa_osc.core.model.RobotModel`.

A PA^(N-1) arm is a serial chain of N ≥ 3 revolute joints about one vertical axis
(horizontal plane: gravity does no work), the first joint passive (effort 0) and the
others actuated, with a positive-definite inertia matrix (docs/mathematics.md, "The system and its
constraint"). Each check raises :class:`~pa_osc.errors.ModelError` naming the element at fault
and the fix; the XML checks catch the mistakes urdfdom reports only on stderr.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from pa_osc.errors import ModelError

__all__ = [
    "Transmission",
    "check_horizontal",
    "check_inertia",
    "check_xml",
    "find_ee_frame",
    "find_passive_joint",
    "parse_transmissions",
    "validate_chain",
]

_REVOLUTE_JOINTS = ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned")
_PLANAR_TOL = 1e-9


@dataclass(frozen=True)
class Transmission:
    """A ros-style ``<transmission>``: joint → actuator with a mechanical reduction."""

    name: str
    joint: str
    actuator: str
    reduction: float


def parse_transmissions(root: ET.Element) -> tuple[Transmission, ...]:
    """The ``<transmission>`` elements with a joint and an actuator, in document order."""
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


def check_xml(root: ET.Element, source: str) -> None:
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


def validate_chain(model: pin.Model, source: str) -> None:
    """A serial chain of N ≥ 3 revolute joints about parallel axes, or ModelError."""
    if model.njoints - 1 == 0:
        raise ModelError(f"{source}: the URDF has no movable joints; a PA^(N-1) arm needs N ≥ 3")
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


def check_horizontal(model: pin.Model, source: str) -> None:
    """The common joint axis is the base z axis and gravity does no work, or ModelError."""
    # x and Jx are the (x, y) rows of the base frame, so the common joint axis
    # must be the base z axis; a chain turning about x or y is not horizontal even
    # where gravity happens to do no work (e.g. every COM on the axis)
    data = model.createData()
    pin.computeJointJacobians(model, data, pin.neutral(model))
    axis = np.array(data.J[3:6, 0])
    axis = axis / np.linalg.norm(axis)
    if np.linalg.norm(np.cross(axis, [0.0, 0.0, 1.0])) > _PLANAR_TOL:
        raise ModelError(
            f"{source}: the joint axes point along "
            f"({axis[0]:.3g}, {axis[1]:.3g}, {axis[2]:.3g}) in the base frame, not along "
            "its z axis, so the plane of motion is not the horizontal (x, y) plane; "
            "give every joint <axis xyz='0 0 ±1'> (gravity along −z)"
        )
    model = pin.Model(model)  # a copy: the check sets its own gravity
    if np.linalg.norm(model.gravity.linear) == 0:
        model.gravity.linear = np.array([0.0, 0.0, -9.81])
    data = model.createData()
    scale = max(1.0, float(sum(inertia.mass for inertia in model.inertias)))
    rng = np.random.default_rng(1)
    for _ in range(3):
        q = rng.uniform(-np.pi, np.pi, model.nv)
        g = pin.computeGeneralizedGravity(model, data, q)
        if np.max(np.abs(g)) > 1e-9 * scale:
            raise ModelError(
                f"{source}: gravity does work on this chain "
                f"(|g(q)| = {np.max(np.abs(g)):.3g} N·m at a random q), so the plane of "
                "motion is not horizontal; the joint axes must be parallel to gravity "
                "(URDF axes ±z with gravity along −z)"
            )


def check_inertia(model: pin.Model, source: str) -> None:
    """Masses ≥ 0 and M(q) positive definite at a random q, or ModelError."""
    for jid in range(1, model.njoints):
        inertia = model.inertias[jid]
        if not inertia.mass >= 0:
            raise ModelError(
                f"{source}: the body moved by joint {model.names[jid]!r} has mass "
                f"{inertia.mass:g} kg; masses must be ≥ 0: fix its <inertial><mass>"
            )
    rng = np.random.default_rng(2)
    M = pin.crba(model, model.createData(), rng.uniform(-np.pi, np.pi, model.nv))
    M = np.triu(M) + np.triu(M, 1).T
    eigenvalues = np.linalg.eigvalsh(M)
    if not eigenvalues[0] > 1e-12 * max(1.0, eigenvalues[-1]):
        masses = ", ".join(f"{model.inertias[j].mass:g}" for j in range(1, model.njoints))
        raise ModelError(
            f"{source}: the inertia matrix is not positive definite "
            f"(smallest eigenvalue {eigenvalues[0]:.3g} kg·m²); some link has no mass or "
            f"rotational inertia beyond its joint (masses {masses} kg): give every link "
            "an <inertial> with positive mass and izz"
        )


def find_passive_joint(model: pin.Model, requested: str | None, source: str) -> str:
    """The passive joint: ``requested``, or the one joint with effort 0; it must be first."""
    names = tuple(model.names[1:])
    if requested is not None:
        if requested not in names:
            raise ModelError(
                f"{source}: passive joint {requested!r} does not exist; "
                f"joints are {', '.join(names)}"
            )
        passive = [requested]
    else:
        effort = np.asarray(model.effortLimit, dtype=float)
        passive = [name for name, e in zip(names, effort, strict=True) if e == 0.0]
        if not passive:
            raise ModelError(
                f"{source}: no passive joint: every joint has a nonzero "
                '<limit effort>; mark the passive first joint with effort="0" '
                "or pass passive_joint="
            )
        if len(passive) > 1:
            raise ModelError(
                f"{source}: {len(passive)} joints have effort 0 ({', '.join(passive)}), "
                "but a PA^(N-1) arm has exactly one passive joint, the first; "
                "give the active joints their torque limits"
            )
    if passive[0] != names[0]:
        raise ModelError(
            f"{source}: the passive joint {passive[0]!r} is not the first joint "
            f"({names[0]!r}); this package handles arms whose base joint is the passive one"
        )
    effort = np.asarray(model.effortLimit, dtype=float)[1:]
    for name, e in zip(names[1:], effort, strict=True):
        if not e > 0:
            raise ModelError(
                f"{source}: active joint {name!r} has torque limit {e}; "
                "give every active joint a positive <limit effort>"
            )
    return passive[0]


def find_ee_frame(model: pin.Model, requested: str | None, source: str) -> str:
    """The end-effector frame: ``requested``, else ``ee``, else the last frame on the tip."""
    frames = [frame.name for frame in model.frames]
    if requested is not None:
        if requested not in frames:
            raise ModelError(
                f"{source}: end-effector frame {requested!r} does not exist; "
                f"frames are {', '.join(frames)}"
            )
        return requested
    if "ee" in frames:
        return "ee"
    last_joint = model.njoints - 1
    on_tip = [f.name for f in model.frames if f.parentJoint == last_joint]
    return on_tip[-1]
