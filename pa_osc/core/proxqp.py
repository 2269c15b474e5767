"""The ProxQP dense solver of the torque QP, configured in one place.

:class:`~pa_osc.core.qp.TorqueQP` solves with it and :mod:`pa_osc.tools.bench` times the
same one as the floor.
"""

from __future__ import annotations

from typing import Any

import proxsuite

from pa_osc.core.qp_values import QPSettings

__all__ = ["proxqp_solver"]


def proxqp_solver(n_active: int, settings: QPSettings) -> Any:
    """A ProxQP dense solver for N−1 variables with box constraints and ``settings``.

    The one place the torque QP's solver is configured (tolerances, iteration cap,
    warm start from the previous result); :mod:`pa_osc.tools.bench` times the same one.

    Args:
        n_active: number of motors N−1.
        settings: the QP settings.
    """
    solver = proxsuite.proxqp.dense.QP(n_active, 0, 0, True)
    solver_settings = solver.settings
    solver_settings.eps_abs = settings.eps_abs
    solver_settings.eps_rel = settings.eps_rel
    solver_settings.max_iter = int(settings.max_iter)
    solver_settings.verbose = False
    if settings.warm_start:
        solver_settings.initial_guess = (
            proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        )
    return solver
