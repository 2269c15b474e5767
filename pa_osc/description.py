"""Moved: robot configs to :mod:`pa_osc.config.robot`, xacro to :mod:`pa_osc.config.urdf`.

The YAML loading and atomic writes are in :mod:`pa_osc.config.io`.

Kept so that existing imports keep working; new code imports from the module named here.
"""

from pa_osc.config.io import atomic_write_bytes, atomic_write_text, check_keys, load_yaml_mapping
from pa_osc.config.robot import CONVENTIONS, LinkParams, RobotConfig
from pa_osc.config.urdf import render_urdf, template_path, write_urdf

__all__ = [
    "CONVENTIONS",
    "LinkParams",
    "RobotConfig",
    "atomic_write_bytes",
    "atomic_write_text",
    "check_keys",
    "load_yaml_mapping",
    "render_urdf",
    "template_path",
    "write_urdf",
]
