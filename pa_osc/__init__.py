"""pa_osc: operational-space control of planar PA^(N-1) underactuated manipulators.

The modelling layer (:class:`Robot`, :func:`project`) follows Chu et al., ICRA 2021,
with the corrections recorded in docs/mathematics.md. Nothing heavy runs at import time.
"""

from pa_osc.config.friction import JointFriction
from pa_osc.config.robot import Robot
from pa_osc.config.robot_params import RobotConfig
from pa_osc.config.scenario import Scenario
from pa_osc.core.model import Terms
from pa_osc.core.projection import ProjectedState, project
from pa_osc.errors import ConfigError, ModelError, PaOscError, QPError, RolloutError, TargetError
from pa_osc.simulation import Plant, Rollout, simulate

__version__ = "0.2.0"

__all__ = [
    "ConfigError",
    "JointFriction",
    "ModelError",
    "PaOscError",
    "Plant",
    "ProjectedState",
    "QPError",
    "Robot",
    "RobotConfig",
    "Rollout",
    "RolloutError",
    "Scenario",
    "TargetError",
    "Terms",
    "project",
    "simulate",
]
