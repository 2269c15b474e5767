"""The checks behind :class:`~pa_osc.core.model.RobotModel` (any robot's passive set).

The projection of docs/mathematics.md, "Cyclic passive coordinates", needs passive
coordinates that are *cyclic* (the inertia matrix M does not depend on them) and
*unforced* (no gravity, spring or friction acts on them). Each check tests this
numerically at seeded random configurations and raises
:class:`~pa_osc.errors.ModelError` naming the cause and the fix.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from pa_osc.errors import ModelError

__all__ = [
    "BASES",
    "CYCLIC_TOL",
    "check_cyclic",
    "check_passive_dynamics",
    "check_unforced",
    "random_configurations",
    "torque_limit_override",
]

BASES = ("fixed", "planar", "free")
"""Root joints: ``fixed`` (the URDF's root is the world), ``planar`` (Pinocchio's planar
joint: x, y and the angle about z) and ``free`` (a free flyer, 6 coordinates)."""

CYCLIC_TOL = 1e-9
"""Relative change of M (or of the gravity torque, in [N·m] per kg·m) under a change of
the passive coordinates above which they are refused."""

_SAMPLES = 6
_SPRING_ATTRIBUTES = ("damping", "friction", "spring_stiffness", "spring_reference", "stiffness")


def random_configurations(
    model: pin.Model, count: int = _SAMPLES, seed: int = 0
) -> list[np.ndarray]:
    """``count`` seeded configurations: the neutral one moved by random velocities in [−π, π].

    Unlike ``pinocchio.randomConfiguration`` this needs no finite position limits
    (a floating base has none).
    """
    rng = np.random.default_rng(seed)
    neutral = pin.neutral(model)
    return [
        pin.integrate(model, neutral, rng.uniform(-np.pi, np.pi, model.nv)) for _ in range(count)
    ]


def check_passive_dynamics(root: ET.Element, passive_joints: Sequence[str], source: str) -> None:
    """Refuse a passive joint whose URDF ``<dynamics>`` gives damping, friction or a spring.

    Raises:
        ModelError: naming the joint, the attribute and the fix.
    """
    for joint in root.iter("joint"):
        name = joint.get("name", "")
        if name not in passive_joints:
            continue
        for dynamics in joint.iter("dynamics"):
            for key in _SPRING_ATTRIBUTES:
                value = dynamics.get(key)
                if value is None:
                    continue
                try:
                    nonzero = float(value) != 0.0
                except ValueError:
                    nonzero = True
                if nonzero:
                    raise ModelError(
                        f'{source}: passive joint {name!r} has <dynamics {key}="{value}">: '
                        "a force on a passive coordinate changes its momentum, which the "
                        f"projection holds at zero; remove {key} from the joint (or set it "
                        "to 0), or make the joint actuated"
                    )


def _passive_velocity(nv: int, passive: Sequence[int], values: np.ndarray) -> np.ndarray:
    delta = np.zeros(nv)
    delta[list(passive)] = values
    return delta


def check_cyclic(
    model: pin.Model,
    data: pin.Data,
    passive: Sequence[int],
    names: Sequence[str],
    source: str,
    tol: float = CYCLIC_TOL,
) -> float:
    """Refuse passive coordinates that M depends on; return the largest relative change seen.

    At seeded random configurations q, the passive coordinates are moved by a random
    step (``pinocchio.integrate`` with a velocity that is non-zero only on them, so a
    floating base moves on its group) and ‖M(q′) − M(q)‖ / ‖M(q)‖ is compared with
    ``tol``.

    Raises:
        ModelError: naming the coordinates, the change and the fix.
    """
    rng = np.random.default_rng(1)
    worst = 0.0
    for q in random_configurations(model):
        M = pin.crba(model, data, q).copy()
        step = _passive_velocity(model.nv, passive, rng.uniform(-2.0, 2.0, len(passive)))
        M_moved = pin.crba(model, data, pin.integrate(model, q, step))
        change = float(np.linalg.norm(M_moved - M) / np.linalg.norm(M))
        worst = max(worst, change)
        if change > tol:
            raise ModelError(
                f"{source}: the passive coordinates ({', '.join(names)}) are not cyclic: "
                f"the inertia matrix changes by {change:.2e} (relative) when they move, so "
                "their momentum is not conserved; make the passive joint the first joint of "
                "a fixed-base chain whose axis is a symmetry axis, or use base: planar / "
                "free with every joint actuated"
            )
    return worst


def check_unforced(
    model: pin.Model,
    data: pin.Data,
    passive: Sequence[int],
    names: Sequence[str],
    source: str,
    tol: float = CYCLIC_TOL,
) -> float:
    """Refuse passive coordinates on which gravity does work; return the largest torque seen.

    The generalized gravity g(q) (``computeGeneralizedGravity``) must vanish on the
    passive rows at seeded random configurations (relative to the total weight times
    a length of 1 m, in [N·m]).

    Raises:
        ModelError: naming the coordinate, the torque and the fix.
    """
    weight = sum(model.inertias[j].mass for j in range(1, model.njoints)) * float(
        np.linalg.norm(model.gravity.linear)
    )
    if weight == 0.0:
        return 0.0
    worst = 0.0
    for q in random_configurations(model):
        g = pin.computeGeneralizedGravity(model, data, q)
        for index, name in zip(passive, names, strict=True):
            torque = abs(float(g[index]))
            worst = max(worst, torque)
            if torque > tol * weight:
                raise ModelError(
                    f"{source}: gravity does work on the passive coordinate {name!r} "
                    f"({torque:.3g} N·m at a random configuration): its momentum is not "
                    "conserved (a vertical arm); make its axis parallel to gravity (a "
                    "horizontal arm), or use base: planar / free, where gravity is off "
                    "(a space robot)"
                )
    return worst


def torque_limit_override(
    override: float | Sequence[float], names: Sequence[str], source: str
) -> np.ndarray:
    """The given max |u| of each motor (one number for all or one per motor), (m,).

    Raises:
        ModelError: not one number or exactly one per motor, or not all finite and > 0.
    """
    m = len(names)
    try:
        limits = np.array(override, dtype=float)
    except (TypeError, ValueError):
        limits = np.array([np.nan])
    if limits.ndim == 0:
        limits = np.full(m, float(limits))
    if limits.shape != (m,) or not (np.isfinite(limits).all() and (limits > 0).all()):
        raise ModelError(
            f"{source}: torque limits (torque_limit in the config) must be one number > 0 or "
            f"exactly {m}, one per motor ({', '.join(names)}) [N·m], got {override!r}; give "
            f"one or {m} positive numbers"
        )
    return limits
