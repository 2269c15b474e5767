"""Plant simulation (ABA + RK4), closed-loop runs and the Rollout record."""

from pa_osc.simulation.plant import Friction, Plant
from pa_osc.simulation.rollout import CHANNELS, Rollout, RolloutBuffer
from pa_osc.simulation.simulate import SingularityWarning, simulate, singular_stall

__all__ = [
    "CHANNELS",
    "Friction",
    "Plant",
    "Rollout",
    "RolloutBuffer",
    "SingularityWarning",
    "simulate",
    "singular_stall",
]
