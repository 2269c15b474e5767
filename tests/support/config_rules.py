"""Shared by the config-rule tests: the shipped config paths and the refusal check."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from pa_osc import ConfigError, PaOscError

ROOT = Path(__file__).resolve().parents[2]
ROBOTS = ROOT / "configs" / "robots"
PA2_STAB = ROOT / "configs" / "scenarios" / "pa2_stabilization.yaml"
PA3_STAB = ROOT / "configs" / "scenarios" / "pa3_stabilization.yaml"
RIG = ROOT / "configs" / "rigs" / "pa2_rig.yaml"
ROD: dict[str, Any] = {"mass": 1.0, "length": 1.0, "com": 0.5, "inertia": 0.08}


def refused(call: Any, *fragments: str) -> str:
    """Run ``call``; it must raise a ConfigError (a PaOscError) containing every fragment."""
    with pytest.raises(ConfigError) as info:
        call()
    assert isinstance(info.value, PaOscError)
    message = str(info.value)
    for fragment in fragments:
        assert fragment in message, message
    return message
