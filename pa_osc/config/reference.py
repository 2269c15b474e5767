"""The reference configs shipped inside the package, found by name.

The robot, scenario, rig and sweep files of the paper's cases live in
``pa_osc/data/configs/<kind>/`` (a source checkout links them as ``configs/``), so
``pa-osc simulate pa2_stabilization`` works from any directory after ``pip install``.
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

from pa_osc.errors import ConfigError

__all__ = ["KINDS", "reference_dir", "reference_names", "resolve"]

KINDS = ("robots", "scenarios", "rigs", "sweeps")
"""The folders of ``configs/``."""


def reference_dir(kind: str) -> Path:
    """The folder of the shipped ``kind`` configs (one of :data:`KINDS`)."""
    if kind not in KINDS:
        raise ConfigError(f"config kind {kind!r} is not one of {', '.join(KINDS)}")
    return Path(str(resources.files("pa_osc") / "data" / "configs" / kind))


def reference_names(kind: str) -> tuple[str, ...]:
    """Names (file stems) of the shipped ``kind`` configs, sorted."""
    return tuple(sorted(path.stem for path in reference_dir(kind).glob("*.yaml")))


def resolve(path_or_name: str | os.PathLike[str], kind: str) -> Path:
    """A config file: an existing path as given, else the shipped config of that name.

    Args:
        path_or_name: a path to a YAML file, or a reference name such as
            ``pa2_stabilization`` (with or without ``.yaml``).
        kind: which folder names are looked up in (one of :data:`KINDS`).

    Raises:
        ConfigError: neither a file nor a shipped name; the message lists the names.
    """
    if not str(path_or_name).strip():
        raise ConfigError(
            f"an empty path: give a {kind[:-1]} YAML file or one of: "
            f"{', '.join(reference_names(kind))}"
        )
    path = Path(path_or_name)
    if path.exists() and not path.is_dir():  # a FIFO or a device: the reader names it
        return path
    name = path.name[: -len(".yaml")] if path.name.endswith(".yaml") else path.name
    if path.parent == Path(".") or path.parent == Path(f"configs/{kind}"):
        candidate = reference_dir(kind) / f"{name}.yaml"
        if candidate.is_file():
            return candidate
    if path.is_dir():
        raise ConfigError(f"{path}: is a directory; give a {kind[:-1]} YAML file or name")
    raise ConfigError(
        f"{path}: cannot read the file (no such file, and no shipped {kind[:-1]} of that "
        f"name); check the path: give a path to a YAML file or one of: "
        f"{', '.join(reference_names(kind))}"
    )
