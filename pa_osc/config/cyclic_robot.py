"""Robot configs for cyclic robots: any URDF on a fixed, planar or free-flying base.

Schema (``configs/robots/*.yaml``; a file with a ``base`` key is a cyclic robot)::

    name: space_ur5
    description: free text
    urdf: space_planar3.urdf          # relative to this file, or:
    example_robot_data: ur5           # ur5 | panda (the optional extra `robots`)
    base: free                        # fixed | planar | free
    passive_joints: []                # URDF joints without a motor (base: fixed needs one)
    ee_frame: tool0                   # default: ee, tool0, or the last frame
    task_dim: 3                       # 2 (x, y) or 3; default 2 for planar, else 3
    base_body:                        # the satellite, added to the URDF's root body
      mass: 200.0                     # [kg]
      inertia: [20, 20, 20]           # [kg·m²]: a number, 3 principal moments or 3×3
      com: [0, 0, 0]                  # [m] in the root frame (optional)
    torque_limit: 10.0                # optional [N·m], one or one per motor: replaces the
                                      # URDF's <limit effort> (which may then be missing)

Floating bases (``planar``, ``free``) fly with gravity off. :func:`load_cyclic_robot`
returns a :class:`~pa_osc.core.cyclic_model.CyclicRobotModel`.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from pa_osc.config.coerce import (
    FieldError,
    Range,
    check_keys,
    located,
    mapping,
    number,
    one_of,
    text,
    vector,
)
from pa_osc.config.io import load_yaml_mapping, read_text, relative_path
from pa_osc.config.reference import resolve
from pa_osc.config.rules import MASS, MAX_INERTIA, MAX_LENGTH, TORQUE_LIMIT
from pa_osc.core.cyclic_checks import BASES
from pa_osc.core.cyclic_model import CyclicRobotModel
from pa_osc.errors import ConfigError, ModelError

__all__ = [
    "EXAMPLE_ROBOTS",
    "cyclic_robot_from_mapping",
    "example_robot_urdf",
    "is_cyclic_robot_file",
    "load_cyclic_robot",
]

EXAMPLE_ROBOTS = {
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "tool0"),
    "panda": ("panda_description/urdf/panda.urdf", "panda_hand"),
}
"""example-robot-data robots by name: (URDF path under ``robots/``, default ee frame)."""

_REQUIRED = ("name", "base")
_OPTIONAL = (
    "description",
    "urdf",
    "example_robot_data",
    "passive_joints",
    "ee_frame",
    "task_dim",
    "base_body",
    "torque_limit",
)


def _example_robot_data_share() -> Path:
    """The ``share`` folder holding ``example-robot-data/robots`` (package:// root)."""
    try:
        import example_robot_data  # the Python package of older releases

        return Path(example_robot_data.getModelPath("ur_description/urdf/ur5_robot.urdf")).parent
    except (ImportError, AttributeError, ValueError, OSError):
        pass
    from importlib import metadata

    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError:
        raise ConfigError(
            "example_robot_data: the package example-robot-data is not installed; "
            "install the optional extra: pip install 'pa_osc[robots]'"
        ) from None
    share = Path(str(dist.locate_file("cmeel.prefix/share")))
    if not (share / "example-robot-data" / "robots").is_dir():
        raise ConfigError(
            f"example_robot_data: no robots folder under {share}; reinstall "
            "example-robot-data (pip install --force-reinstall example-robot-data)"
        )
    return share


def example_robot_urdf(name: str) -> tuple[Path, Path, str]:
    """(URDF file, package folder for ``package://`` meshes, default ee frame) of ``name``.

    Raises:
        ConfigError: an unknown name, or example-robot-data missing (with the install hint).
    """
    if name not in EXAMPLE_ROBOTS:
        raise ConfigError(
            f"example_robot_data: {name!r} is not one of {', '.join(EXAMPLE_ROBOTS)}; give one"
        )
    share = _example_robot_data_share()
    relative, ee = EXAMPLE_ROBOTS[name]
    path = share / "example-robot-data" / "robots" / relative
    if not path.is_file():
        raise ConfigError(f"example_robot_data: {path} is missing; reinstall example-robot-data")
    return path, share, ee


def is_cyclic_robot_file(path: str | os.PathLike[str]) -> bool:
    """True for a robot YAML with a ``base`` key (a cyclic robot), False for a PA^(N-1) one."""
    path = Path(path)
    if path.suffix.lower() not in (".yaml", ".yml") or not path.is_file():
        return False
    return "base" in load_yaml_mapping(path)


_INERTIA_ENTRY = Range(
    -MAX_INERTIA, MAX_INERTIA, unit="kg·m²", fix="give the 3×3 inertia about the COM [kg·m²]"
)
_BASE_INERTIA = Range(
    0.0,
    MAX_INERTIA,
    low_open=True,
    unit="kg·m²",
    fix="give the base body's moment(s) of inertia about its COM in [kg·m²]",
)
_BASE_COM = Range(
    -MAX_LENGTH, MAX_LENGTH, unit="m", fix="give the COM as [x, y, z] in [m] in the root frame"
)


def _inertia(value: Any) -> float | tuple[Any, ...]:
    """A number, three principal moments or a 3×3 matrix (rows of 3 numbers)."""
    if isinstance(value, (list, tuple)) and any(isinstance(r, (list, tuple)) for r in value):
        if len(value) != 3:
            raise FieldError(
                "inertia", f"a 3×3 matrix needs 3 rows, got {len(value)}; give 3 rows of 3"
            )
        return tuple(
            vector(row, f"inertia[{i}]", _INERTIA_ENTRY, length=3) for i, row in enumerate(value)
        )
    if isinstance(value, (list, tuple)):
        return vector(value, "inertia", _BASE_INERTIA, length=3)
    return number(value, "inertia", _BASE_INERTIA)


def _base_body(value: Any) -> dict[str, Any]:
    body = mapping(value, "base_body", required=("mass",), optional=("inertia", "com"))
    with located("", "base_body"):
        mass = number(body["mass"], "mass", MASS)
        inertia = _inertia(body.get("inertia", 1.0))
        com = body.get("com")
        if com is not None:
            com = vector(com, "com", _BASE_COM, length=3)
    return {"base_mass": mass, "base_inertia": inertia, "base_com": com}


def _torque_limit(value: Any) -> float | tuple[float, ...]:
    """One max |u| for every motor or a list (its length is checked by the model)."""
    if isinstance(value, (list, tuple)):
        return vector(value, "torque_limit", TORQUE_LIMIT)
    return number(value, "torque_limit", TORQUE_LIMIT)


def cyclic_robot_from_mapping(
    data: Mapping[str, Any], *, base_dir: Path | None = None, source: str = "robot"
) -> CyclicRobotModel:
    """Validate a parsed cyclic robot config and load its model (see the module docstring).

    Raises:
        ConfigError: a bad key or value (naming the file and key).
        ModelError: the URDF/base/passive-joint combination is refused (cause and fix).
    """
    check_keys(data, required=_REQUIRED, optional=_OPTIONAL, where=source)
    with located(source):
        text(data["name"], "name", empty=False)
        base = one_of(data["base"], BASES, "base")
        if ("urdf" in data) == ("example_robot_data" in data):
            raise ConfigError(
                "give exactly one of 'urdf' (a file) or 'example_robot_data' (a name)"
            )
        package_dirs: list[str] = []
        ee_frame = data.get("ee_frame")
        if "urdf" in data:
            path = relative_path(data["urdf"], base_dir)
            package_dirs.append(str(path.parent))
        else:
            path, share, default_ee = example_robot_urdf(str(data["example_robot_data"]))
            package_dirs.append(str(share))
            ee_frame = ee_frame or default_ee
        urdf = read_text(path, what="URDF file")
        passive = data.get("passive_joints") or []
        if not isinstance(passive, Sequence) or isinstance(passive, str):
            raise ConfigError(f"passive_joints: expected a list of joint names, got {passive!r}")
        body = _base_body(data["base_body"]) if "base_body" in data else {}
        task_dim = data.get("task_dim")
        if task_dim is not None and task_dim not in (2, 3):
            raise ConfigError(f"task_dim: must be 2 or 3, got {task_dim!r}")
        limits = _torque_limit(data["torque_limit"]) if "torque_limit" in data else None
    try:
        robot = CyclicRobotModel(
            urdf,
            base=base,
            passive_joints=[str(p) for p in passive],
            ee_frame=None if ee_frame is None else str(ee_frame),
            task_dim=task_dim,
            source=source,
            urdf_path=str(path),
            package_dirs=package_dirs,
            torque_limits=limits,
            **body,
        )
    except ModelError as exc:
        raise ModelError(str(exc) if source in str(exc) else f"{source}: {exc}") from None
    return robot


def load_cyclic_robot(path: str | os.PathLike[str]) -> CyclicRobotModel:
    """Load a cyclic robot config file, or a shipped one by name (see the module docstring)."""
    path = resolve(path, "robots")
    return cyclic_robot_from_mapping(
        load_yaml_mapping(path), base_dir=path.parent, source=str(path)
    )
