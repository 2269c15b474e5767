"""Robot configs and :class:`Robot`, the model with its loaders.

The robot configs themselves (``configs/robots/*.yaml``: :class:`RobotConfig`,
:class:`LinkParams`) live in :mod:`pa_osc.config.robot_params`.
:class:`Robot` is :class:`pa_osc.core.model.RobotModel` (URDF text in, Pinocchio model
out) with the loaders that read files: :meth:`Robot.from_config` renders a PA^(N-1)
config through the xacro template (:mod:`pa_osc.config.urdf`), or loads a URDF-based
config (a ``base:`` key, the schema below); :meth:`Robot.from_urdf` reads a URDF file or
text.

URDF-based robot configs (any URDF on a fixed, planar or free-flying base)::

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

Floating bases (``planar``, ``free``) fly with gravity off.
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
from pa_osc.config.robot_params import RobotConfig
from pa_osc.config.rules import MASS, MAX_INERTIA, MAX_LENGTH, TORQUE_LIMIT
from pa_osc.config.urdf import render_urdf
from pa_osc.core.cyclic_checks import BASES
from pa_osc.core.model import RobotModel
from pa_osc.errors import ConfigError, ModelError

__all__ = ["EXAMPLE_ROBOTS", "Robot", "example_robot_urdf", "names_a_base"]


class Robot(RobotModel):
    """:class:`~pa_osc.core.model.RobotModel` with its loaders (robot configs, URDF files).

    Build one with :meth:`from_config`, :meth:`uniform` or :meth:`from_urdf`.
    """

    @classmethod
    def from_config(cls, path_or_config: str | os.PathLike[str] | RobotConfig) -> Robot:
        """Load a robot config file, a shipped one by name (``"pa2"``), or a :class:`RobotConfig`.

        A PA^(N-1) config (``links``) is rendered through xacro; a URDF-based one (a
        ``base`` key, the module docstring's schema) loads its URDF on that base.

        Raises:
            ConfigError: a bad key or value (naming the file and key).
            ModelError: the URDF/base/passive-joint combination is refused (cause and fix).
        """
        if isinstance(path_or_config, RobotConfig):
            config = path_or_config
        else:
            path = resolve(path_or_config, "robots")  # a file, or a shipped config's name
            if names_a_base(path):
                return _robot_from_mapping(
                    load_yaml_mapping(path), base_dir=path.parent, source=str(path)
                )
            config = RobotConfig.from_yaml(path)
        return cls(render_urdf(config), config=config, source=config.source or config.name)

    @classmethod
    def uniform(cls, n: int, **kwargs: Any) -> Robot:
        """N identical slender rods: see :meth:`RobotConfig.uniform`."""
        return cls.from_config(RobotConfig.uniform(n, **kwargs))

    @classmethod
    def from_urdf(
        cls,
        path_or_xml: str | os.PathLike[str],
        passive_joint: str | None = None,
        ee_frame: str | None = None,
        *,
        base: str = "fixed",
        passive_joints: Sequence[str] | None = None,
        task_dim: int | None = None,
        base_mass: float | None = None,
        base_inertia: Any = None,
        base_com: Any = None,
        package_dirs: Sequence[str] = (),
    ) -> Robot:
        """Load a URDF file or XML text.

        With ``base="fixed"``, at most one passive joint and no base body, the URDF must
        be a PA^(N-1) arm (the ``"arm"`` checks of :class:`~pa_osc.core.model.RobotModel`);
        any other combination (``base="planar"`` or ``"free"``, or several passive joints)
        is checked as a robot with cyclic passive coordinates (docs/mathematics.md,
        "Cyclic passive coordinates"). Either way the result is a :class:`Robot`.

        Args:
            path_or_xml: a path to a ``.urdf`` file, or the XML text itself.
            passive_joint: name of the passive joint; by default the one joint whose
                ``<limit effort>`` is 0.
            ee_frame: end-effector frame; by default ``ee`` if present, else the
                last frame of the chain (cyclic: ``ee``, ``tool0`` or the last frame).
            base: ``"fixed"``, ``"planar"`` or ``"free"``: the root joint.
            passive_joints: names of passive joints (the base's coordinates are
                passive too).
            task_dim: 2 or 3 (default 2 for an arm or a planar base, 3 otherwise).
            base_mass: the satellite body's mass [kg], added to the root body.
            base_inertia: its inertia [kg·m²] (a number, 3 moments or 3×3).
            base_com: its centre of mass in the root frame [m].
            package_dirs: folders holding the ``package://`` meshes (for viewers).

        Raises:
            ModelError: the path or text is empty, a folder, unreadable, or not a
                valid URDF for the combination; the message names the cause and the fix.
        """
        if passive_joint is not None and passive_joints is not None:
            raise ModelError("give passive_joint or passive_joints, not both")
        passive = [passive_joint] if passive_joint is not None else list(passive_joints or [])
        urdf, source = cls._read_urdf(path_or_xml)
        arm = base == "fixed" and len(passive) <= 1 and base_mass is None
        path = None if source == "URDF" else source
        dirs = tuple(package_dirs) or ((str(Path(path).parent),) if path else ())
        return cls(
            urdf,
            base=base,
            passive_joints=passive or None,
            ee_frame=ee_frame,
            task_dim=task_dim,
            base_mass=base_mass,
            base_inertia=base_inertia,
            base_com=base_com,
            checks="arm" if arm else "cyclic",
            source=source,
            urdf_path=path,
            package_dirs=dirs,
        )

    @staticmethod
    def _read_urdf(path_or_xml: str | os.PathLike[str]) -> tuple[str, str]:
        """(URDF text, source name) from a path or the XML itself."""
        text = str(path_or_xml)
        if not text.strip():
            raise ModelError("empty path or text: give a URDF file or its XML")
        if text.lstrip().startswith("<"):
            return text, "URDF"
        path = Path(text)
        return read_text(path, what="URDF file (or give its XML)", error=ModelError), str(path)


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


def names_a_base(path: str | os.PathLike[str]) -> bool:
    """True for a robot YAML with a ``base`` key (a URDF-based config), False for a PA^(N-1) one."""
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


def _robot_from_mapping(
    data: Mapping[str, Any], *, base_dir: Path | None = None, source: str = "robot"
) -> Robot:
    """Validate a parsed URDF-based robot config (a ``base`` key) and load its model.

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
        robot = Robot(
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
