"""Moved to :mod:`pa_osc.config.rig` (loading) and :mod:`pa_osc.config.rig_specs` (specs).

Kept so that existing imports keep working; new code imports from :mod:`pa_osc.config.rig`.
"""

from pa_osc.config.rig import (
    BUS_INTERFACES,
    ENCODER_SOURCES,
    BusSpec,
    ControllerSpec,
    EmulatorSpec,
    EncoderSpec,
    JointSpec,
    MotorSpec,
    RigConfig,
    SafetySpec,
    load_rig,
)

__all__ = [
    "BUS_INTERFACES",
    "ENCODER_SOURCES",
    "BusSpec",
    "ControllerSpec",
    "EmulatorSpec",
    "EncoderSpec",
    "JointSpec",
    "MotorSpec",
    "RigConfig",
    "SafetySpec",
    "load_rig",
]
