"""The rules every schema shares, each written once: named ranges and shared checks.

Magnitudes are bounded where the dynamics stay finite in double precision and the
inertia matrix keeps a meaningful smallest eigenvalue (the model refuses an M(q) whose
smallest eigenvalue is below 1e-12 of its largest; docs/mathematics.md, "The system
and its constraint"). The bounds are far beyond any real arm and far inside overflow,
so a value out of range is refused naming its key rather than surfacing later as a
singular matrix:

=====================  ==============================  ==========
quantity               allowed                         unit
=====================  ==============================  ==========
link mass              (0, 1e6]                        kg
link length            (0, 1e3]                        m
link COM               [0, length]                     m
link inertia (COM, z)  (0, 1e12]                       kg·m²
torque limit           (0, 1e6]                        N·m
reduction              (0, 1e4]                        —
gains Kp, Kd, k0, kv   entries in [−1e6, 1e6],         N/m, N·s/m
                       diagonals ≥ 0
QP weight r            (0, 1e8]                        —
joint friction         [0, 1e6]                        N·m·s/rad (viscous),
                                                       N·m (Coulomb)
angles                 [−1e4, 1e4]                     rad
velocities             [−1e6, 1e6]                     rad/s
durations              (0, 1e6]                        s
=====================  ==============================  ==========

Booleans and strings are never numbers (see :mod:`pa_osc.config.coerce`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pa_osc.config.coerce import FieldError, Range, number
from pa_osc.core.laws import gain_matrix
from pa_osc.errors import ConfigError, preview

__all__ = [
    "ANGLE",
    "COM",
    "DURATION",
    "FRICTION",
    "GAIN",
    "GAIN_ENTRY",
    "INERTIA",
    "LENGTH",
    "MASS",
    "MAX_GAIN",
    "MAX_TORQUE",
    "QP_WEIGHT",
    "REDUCTION",
    "TORQUE_LIMIT",
    "VELOCITY",
    "check_gain",
    "gain",
    "joint_count",
]

MAX_MASS = 1e6
"""Largest link mass in [kg]."""
MAX_LENGTH = 1e3
"""Largest link length in [m]."""
MAX_INERTIA = 1e12
"""Largest link inertia about its COM in [kg·m²] (a 1e6 kg rod of 1e3 m is 8e10)."""
MAX_TORQUE = 1e6
"""Largest torque limit in [N·m]."""
MAX_GAIN = 1e6
"""Largest magnitude of a gain entry (Kp in [N/m], Kd in [N·s/m], k0, kv in [1/s])."""

MASS = Range(0.0, MAX_MASS, low_open=True, unit="kg", fix="give the link mass in [kg]")
LENGTH = Range(0.0, MAX_LENGTH, low_open=True, unit="m", fix="give the link length in [m]")
INERTIA = Range(
    0.0,
    MAX_INERTIA,
    low_open=True,
    unit="kg·m²",
    fix="give the moment of inertia about the COM in [kg·m²] (a rod: m L² / 12)",
)
TORQUE_LIMIT = Range(
    0.0,
    MAX_TORQUE,
    low_open=True,
    unit="N·m",
    fix="give the positive magnitude: it bounds |u| of each motor",
)
REDUCTION = Range(
    0.0,
    1e4,
    low_open=True,
    fix="give the positive ratio n (τ_joint = n τ_motor); a reversed motor is a direction",
)
GAIN = Range(0.0, MAX_GAIN, fix="give a gain ≥ 0")
GAIN_ENTRY = Range(-MAX_GAIN, MAX_GAIN, fix="give gain entries of magnitude ≤ 1e6")
QP_WEIGHT = Range(0.0, 1e8, low_open=True, fix="give the QP weight r > 0")
ANGLE = Range(-1e4, 1e4, unit="rad")
VELOCITY = Range(-1e6, 1e6, unit="rad/s")
DURATION = Range(0.0, 1e6, low_open=True, unit="s", fix="give a time > 0 in [s]")
COM = Range(
    -MAX_LENGTH,
    MAX_LENGTH,
    unit="m",
    fix="give the centre of mass in the link frame [m]: x along the link, y beside it",
)
"""Each coordinate of a link's COM in its frame: any finite value of magnitude ≤ 1e3 m."""
FRICTION = Range(0.0, 1e6, fix="give a friction coefficient ≥ 0")
"""A viscous [N·m·s/rad] or Coulomb [N·m] joint friction coefficient (robot and rig configs)."""


def joint_count(n: int, where: str) -> None:
    """A PA^(N-1) arm has N ≥ 3 joints (N = 2 is the Pendubot-like case the method excludes)."""
    if n < 3:
        raise FieldError(
            where,
            f"a PA^(N-1) arm needs N ≥ 3 links, got N = {n}; add links (N = 2 is the "
            "non-controllable Pendubot-like case the method excludes)",
        )


def gain(value: Any, where: str) -> np.ndarray:
    """A 2×2 gain from a number (k I), a pair (diagonal) or a 2×2 matrix.

    Numbers and the diagonal pair are in :data:`GAIN` (≥ 0, ≤ 1e6); a full matrix has
    entries in :data:`GAIN_ENTRY` (its positive semi-definiteness is checked by
    :func:`pa_osc.core.laws.gain_matrix`).

    Returns:
        the values as an array of shape (), (2,) or (2, 2), for ``gain_matrix``.
    """
    shape_fix = "write a number, two numbers [kx, ky] or a 2×2 matrix [[a, b], [c, d]]"
    if isinstance(value, np.ndarray) and value.dtype != object:
        array = value
        items: Any = value.tolist()
    else:
        items = value
        try:
            array = np.array(value, dtype=object)
        except ValueError:
            array = np.empty(0, dtype=object)
    if array.shape == ():
        return np.array(number(items, where, GAIN))
    if array.shape == (2,) and not any(isinstance(v, (list, tuple)) for v in items):
        return np.array([number(v, f"{where}[{i}]", GAIN) for i, v in enumerate(items)])
    if array.shape == (2, 2):
        return np.array(
            [
                [number(v, f"{where}[{i}][{j}]", GAIN_ENTRY) for j, v in enumerate(row)]
                for i, row in enumerate(items)
            ]
        )
    raise FieldError(where, f"expected a gain, got {preview(value)}; {shape_fix}")


def check_gain(value: Any, where: str) -> np.ndarray:
    """:func:`gain`, then the core's PSD check, as a read-only 2×2 matrix."""
    coerced = gain(value, where)
    try:
        return gain_matrix(coerced, where)
    except ConfigError as exc:
        raise FieldError(
            where,
            f"must be positive semi-definite, got {coerced.tolist()}; give a symmetric "
            f"matrix with eigenvalues ≥ 0 ({exc})",
        ) from None


COMPENSATION_ERROR = 0.01
"""e_c of the friction feed-forward in [m] by default (rigs and scenarios): in full below a
task error of 1 cm, none above 2 cm (:mod:`pa_osc.simulation.compensation`)."""
COMPENSATION_ERROR_RANGE = Range(
    0.0, 10.0, low_open=True, unit="m", fix="give e_c > 0, e.g. 0.01 (null: always in full)"
)
