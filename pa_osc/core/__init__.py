"""The control core: model, projection, tasks, laws, torque QP and the controller.

Pure computation on Pinocchio and ProxQP: no YAML, no files or paths, no argparse and
no optional dependency. Everything above it (configs, simulation, hardware, viewer,
command line) imports from here; nothing here imports from above.
"""

from pa_osc.core.controller import ControlStep, OperationalSpaceController
from pa_osc.core.laws import InverseDynamicsLaw, Law, PDLaw, gain_matrix
from pa_osc.core.model import RobotModel, Terms, inverse_inertia
from pa_osc.core.objectives import JointRangeObjective
from pa_osc.core.projection import ProjectedState, project, projector, sigma_min
from pa_osc.core.qp import (
    QP_MODES,
    QPResult,
    QPSettings,
    TorqueQP,
    TorqueQPProblem,
    proxqp_solver,
)
from pa_osc.core.step_work import StepArrays, StepDiagnostics
from pa_osc.core.tasks import (
    CallableTask,
    Reference,
    SetPoint,
    Sinusoid,
    Task,
    Waypoints,
    check_reachable,
)
from pa_osc.core.urdf_checks import Transmission

__all__ = [
    "QP_MODES",
    "CallableTask",
    "ControlStep",
    "InverseDynamicsLaw",
    "JointRangeObjective",
    "Law",
    "OperationalSpaceController",
    "PDLaw",
    "ProjectedState",
    "QPResult",
    "QPSettings",
    "Reference",
    "RobotModel",
    "SetPoint",
    "Sinusoid",
    "StepArrays",
    "StepDiagnostics",
    "Task",
    "Terms",
    "TorqueQP",
    "TorqueQPProblem",
    "Transmission",
    "Waypoints",
    "check_reachable",
    "gain_matrix",
    "inverse_inertia",
    "project",
    "projector",
    "proxqp_solver",
    "sigma_min",
]
