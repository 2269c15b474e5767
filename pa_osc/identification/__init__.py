"""Identification of a PA^(N-1) arm's dynamics and joint friction from rig logs.

* :mod:`.regressor` — Pinocchio's joint-torque regressor with viscous and Coulomb
  friction columns per joint (the passive one included);
* :mod:`.base` — the base (identifiable) parameters, numerically (QR with pivoting);
* :mod:`.fit` — weighted least squares on them, standard deviations, the refusal of a
  poorly excited log (:class:`ExcitationError`);
* :mod:`.physical` — back to masses, COMs and inertias within bounds;
* :mod:`.filtering` — velocities and accelerations by zero-phase filtering;
* :mod:`.logs` — rig logs (plain ``.npz``) as samples, currents as joint torques;
* :mod:`.report` — the printed fit and the identified robot config's YAML.

Sits beside :mod:`pa_osc.simulation` in the layers: it uses the config, the core and
Pinocchio/SciPy, never the hardware package. Not imported by ``import pa_osc`` (SciPy
takes most of a second to load): ``from pa_osc.identification import identify``.
"""

from pa_osc.identification.base import RANK_TOLERANCE, BaseParameters, base_parameters
from pa_osc.identification.filtering import DEFAULT_CUTOFF, Derivatives, differentiate, lowpass
from pa_osc.identification.fit import (
    MAX_CONDITION,
    ExcitationError,
    Identification,
    condition_number,
    identify,
)
from pa_osc.identification.logs import (
    CURRENTS,
    RigLog,
    Samples,
    check_robot,
    joint_torques,
    read_rig_log,
    samples,
    stack,
    truth_parameters,
)
from pa_osc.identification.physical import DEFAULT_BOUND, PhysicalFit, fit_links, link_parameters
from pa_osc.identification.regressor import (
    INERTIAL_NAMES,
    dynamic_parameters,
    friction_columns,
    link_dynamic_parameters,
    parameter_names,
    regressor,
)
from pa_osc.identification.report import config_text, fit_lines, physical_lines

__all__ = [
    "CURRENTS",
    "DEFAULT_BOUND",
    "DEFAULT_CUTOFF",
    "INERTIAL_NAMES",
    "MAX_CONDITION",
    "RANK_TOLERANCE",
    "BaseParameters",
    "Derivatives",
    "ExcitationError",
    "Identification",
    "PhysicalFit",
    "RigLog",
    "Samples",
    "base_parameters",
    "check_robot",
    "condition_number",
    "config_text",
    "differentiate",
    "dynamic_parameters",
    "fit_lines",
    "fit_links",
    "friction_columns",
    "identify",
    "joint_torques",
    "link_dynamic_parameters",
    "link_parameters",
    "lowpass",
    "parameter_names",
    "physical_lines",
    "read_rig_log",
    "regressor",
    "samples",
    "stack",
    "truth_parameters",
]
