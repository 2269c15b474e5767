"""Plant simulation (ABA + RK4), closed-loop runs and the Rollout record."""

from pa_osc.simulation.compensation import FrictionFeedForward
from pa_osc.simulation.integration import (
    AUTO,
    GroupPlant,
    IntegrationReport,
    IntegrationWarning,
    Integrator,
    NonFiniteStateError,
)
from pa_osc.simulation.plant import Friction, Plant
from pa_osc.simulation.rollout import CHANNELS, Rollout
from pa_osc.simulation.rollout_buffer import RolloutBuffer
from pa_osc.simulation.simulate import (
    SimulationFailedWarning,
    SingularityWarning,
    simulate,
    singular_stall,
)

__all__ = [
    "AUTO",
    "CHANNELS",
    "Friction",
    "FrictionFeedForward",
    "GroupPlant",
    "IntegrationReport",
    "IntegrationWarning",
    "Integrator",
    "NonFiniteStateError",
    "Plant",
    "Rollout",
    "RolloutBuffer",
    "SimulationFailedWarning",
    "SingularityWarning",
    "simulate",
    "singular_stall",
]
