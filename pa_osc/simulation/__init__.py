"""Plant simulation (ABA + RK4) and the Rollout record."""

from pa_osc.simulation.plant import Friction, Plant
from pa_osc.simulation.rollout import CHANNELS, Rollout, RolloutBuffer

__all__ = ["CHANNELS", "Friction", "Plant", "Rollout", "RolloutBuffer"]
