"""The xacro step: a :class:`RobotConfig` → URDF text, cached by content.

The template ``pa_arm.urdf.xacro`` ships inside the package (``pa_osc/data/urdf``) and is
found with :mod:`importlib.resources`, so a wheel works outside the source tree. It nests
its macros only log2(N) deep, so any N renders; loading the result is what limits N
(see :data:`MAX_JOINTS`).
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import re
import tempfile
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING

import yaml

from pa_osc.config.io import atomic_write_text
from pa_osc.errors import ConfigError

if TYPE_CHECKING:
    from pa_osc.config.robot_params import RobotConfig

__all__ = ["MAX_JOINTS", "pinocchio_data_bytes", "render_urdf", "template_path", "write_urdf"]

MAX_JOINTS = 300
"""Largest N that ``pa-osc urdf`` generates and loads: Pinocchio's ``Data`` for an N-joint
chain holds N×N×N derivative tensors, about 1.2 GB at N = 300 (measured), growing as N³."""


def pinocchio_data_bytes(n: int) -> int:
    """Estimated size in [bytes] of one Pinocchio ``Data`` of an N-joint chain (≈ 6 N³ doubles)."""
    return 48 * n**3


def template_path() -> Path:
    """Path of the xacro template ``pa_arm.urdf.xacro``, shipped as package data."""
    path = Path(str(resources.files("pa_osc") / "data" / "urdf" / "pa_arm.urdf.xacro"))
    if not path.is_file():
        raise ConfigError(
            f"the xacro template {path} is missing from the installed pa_osc; "
            "reinstall the package (pip install --force-reinstall pa_osc)"
        )
    return path


def _cache_dir() -> Path:
    root = os.environ.get("PA_OSC_CACHE") or os.environ.get("XDG_CACHE_HOME")
    base = Path(root) if root else Path.home() / ".cache"
    return (base if os.environ.get("PA_OSC_CACHE") else base / "pa_osc") / "urdf"


def _content_key(config: RobotConfig) -> str:
    digest = hashlib.sha256()
    digest.update(template_path().read_bytes())
    digest.update(yaml.safe_dump(config.xacro_params(), sort_keys=True).encode())
    digest.update(config.name.encode())
    return digest.hexdigest()[:20]


def render_urdf(config: RobotConfig, *, use_cache: bool = True) -> str:
    """URDF text of ``config`` through the xacro template, cached by content.

    The cache key hashes the template and the parameters, so editing either
    regenerates; the cache lives in ``$PA_OSC_CACHE`` or ``~/.cache/pa_osc/urdf``.
    """
    key = _content_key(config)
    # the name is free text: keep it from reaching outside the cache directory
    stem = re.sub(r"[^A-Za-z0-9_.-]", "_", config.name).lstrip(".") or "robot"
    cached = _cache_dir() / f"{stem}-{key}.urdf"
    if use_cache and cached.is_file():
        return cached.read_text()
    import xacro  # deferred: only needed when a URDF is generated

    with tempfile.TemporaryDirectory() as tmp:
        params = Path(tmp) / "params.yaml"
        params.write_text(yaml.safe_dump(config.xacro_params()))
        try:
            document = xacro.process_file(str(template_path()), mappings={"params": str(params)})
        except Exception as exc:  # xacro raises its own XacroException and plain errors
            detail = " ".join(str(exc).split())  # xacro's context comes on several lines
            raise ConfigError(
                f"xacro failed on {template_path()}: {detail}; check the robot config's values"
            ) from exc
    document.documentElement.setAttribute("name", config.name)
    text = document.toprettyxml(indent="  ")
    if use_cache:
        # a read-only home is no reason to fail: the URDF is still returned
        with contextlib.suppress(OSError):
            atomic_write_text(cached, text)
    return text


def write_urdf(config: RobotConfig, path: str | os.PathLike[str]) -> Path:
    """Render ``config`` and write it to ``path`` atomically."""
    return atomic_write_text(path, render_urdf(config))
