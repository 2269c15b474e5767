"""Moved to :mod:`pa_osc.config.rig`.

Kept so that existing imports keep working; new code imports from :mod:`pa_osc.config.rig`.
"""

from pa_osc.config.rig import (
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
