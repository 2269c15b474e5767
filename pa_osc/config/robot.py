"""Robot configs (validated value objects) and :class:`Robot`, the model with its loaders.

A robot config (``configs/robots/*.yaml``) names a PA^(N-1) arm::

    name: pa2
    convention: y_ccw          # standard | y_cw | y_ccw
    torque_limit: 10.0         # [N·m], one number or one per active joint
    links:                     # one entry per link; joint 1 is passive
      - {mass: 1.0, length: 1.0, com: 0.5, inertia: 0.0833333}

Optional keys: ``reduction`` (one number or one per active joint, default 1),
``position_limit`` [rad] (default 100), ``velocity_limit`` [rad/s] (default 100),
``width`` [m] of the drawn links (default 0.05), ``description`` (free text).

:class:`Robot` is :class:`pa_osc.core.model.RobotModel` (URDF text in, Pinocchio model
out) with the loaders that read files: :meth:`Robot.from_config` renders a config
through the xacro template (:mod:`pa_osc.config.urdf`), :meth:`Robot.from_urdf` reads
a URDF file or text.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pa_osc.config.io import check_keys, load_yaml_mapping, positive_float
from pa_osc.config.urdf import render_urdf
from pa_osc.core.model import RobotModel
from pa_osc.errors import ConfigError, ModelError

__all__ = ["CONVENTIONS", "LinkParams", "Robot", "RobotConfig"]

CONVENTIONS = ("standard", "y_cw", "y_ccw")
"""Where joint 1's zero points and which way is positive (docs/mathematics.md, Conventions)."""


@dataclass(frozen=True)
class LinkParams:
    """Inertial and geometric parameters of one link.

    Attributes:
        mass: link mass in [kg].
        length: distance from this link's joint to the next joint (or the tip) in [m].
        com: distance of the centre of mass along the link's x axis in [m].
        inertia: moment of inertia about the COM, about z, in [kg·m²].
    """

    mass: float
    length: float
    com: float
    inertia: float

    def __post_init__(self) -> None:
        # store plain floats: numpy scalars would not survive the YAML dump for xacro
        for name in ("mass", "length", "inertia"):
            value = positive_float(getattr(self, name), where=f"link {name}")
            object.__setattr__(self, name, value)
        try:
            com = float(self.com)
        except (TypeError, ValueError):
            raise ConfigError(f"link com: expected a number, got {self.com!r}") from None
        if not math.isfinite(com):
            raise ConfigError(f"link com: must be finite, got {self.com!r}")
        object.__setattr__(self, "com", com)

    @classmethod
    def uniform_rod(cls, mass: float = 1.0, length: float = 1.0) -> LinkParams:
        """A slender uniform rod: COM at mid-length, I = m L² / 12."""
        return cls(mass=mass, length=length, com=length / 2, inertia=mass * length**2 / 12)


def _per_joint(
    value: Any, count: int, *, where: str, allow_zero: bool = False
) -> tuple[float, ...]:
    if isinstance(value, (list, tuple)):
        if len(value) != count:
            raise ConfigError(
                f"{where}: give one number or exactly {count} (one per active joint), "
                f"got {len(value)}"
            )
        items = list(value)
    else:
        items = [value] * count
    return tuple(
        positive_float(item, where=f"{where}[{i}]", allow_zero=allow_zero)
        for i, item in enumerate(items)
    )


_ROBOT_REQUIRED = ("name", "convention", "torque_limit", "links")
_ROBOT_OPTIONAL = ("reduction", "position_limit", "velocity_limit", "width", "description")
_LINK_KEYS = ("mass", "length", "com", "inertia")


@dataclass(frozen=True)
class RobotConfig:
    """A validated robot config: N links, joint 1 passive, joints 2..N driven.

    Attributes:
        name: robot name, also the URDF robot name.
        convention: one of :data:`CONVENTIONS`.
        links: one :class:`LinkParams` per link (N ≥ 3).
        torque_limits: max |u| of each active joint in [N·m], length N−1.
        reductions: mechanical reduction of each active joint (``<transmission>``).
        position_limit: URDF joint position limit in [rad] (symmetric).
        velocity_limit: URDF joint velocity limit in [rad/s].
        width: drawn link thickness in [m].
        description: free text.
        source: the file the config came from, if any.
    """

    name: str
    convention: str
    links: tuple[LinkParams, ...]
    torque_limits: tuple[float, ...]
    reductions: tuple[float, ...] = ()
    position_limit: float = 100.0
    velocity_limit: float = 100.0
    width: float = 0.05
    description: str = ""
    source: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        where = self.source or "robot config"
        if self.convention not in CONVENTIONS:
            raise ConfigError(
                f"{where}: convention {self.convention!r} is not one of {', '.join(CONVENTIONS)}"
            )
        if len(self.links) < 3:
            raise ConfigError(
                f"{where}: a PA^(N-1) arm needs N ≥ 3 links, got {len(self.links)}; "
                "add links (N = 2 is the non-controllable Pendubot-like case the method excludes)"
            )
        if len(self.torque_limits) != self.n - 1:
            raise ConfigError(
                f"{where}: torque_limits needs {self.n - 1} entries (one per active joint), "
                f"got {len(self.torque_limits)}"
            )
        try:
            limits = tuple(float(limit) for limit in self.torque_limits)
        except (TypeError, ValueError):
            raise ConfigError(
                f"{where}: torque_limits must be numbers [N·m], got {self.torque_limits!r}"
            ) from None
        object.__setattr__(self, "torque_limits", limits)
        for i, limit in enumerate(limits):
            if not (math.isfinite(limit) and limit > 0):
                raise ConfigError(
                    f"{where}: torque_limit[{i}] = {limit} must be > 0 [N·m]: it is the "
                    f"magnitude |u| ≤ limit of joint {i + 2}; give a positive number"
                )
        if not self.reductions:
            object.__setattr__(self, "reductions", (1.0,) * (self.n - 1))
        elif len(self.reductions) != self.n - 1:
            raise ConfigError(f"{where}: reduction needs {self.n - 1} entries")
        else:
            try:
                reductions = tuple(float(value) for value in self.reductions)
            except (TypeError, ValueError):
                raise ConfigError(
                    f"{where}: reduction must be numbers, got {self.reductions!r}"
                ) from None
            for i, value in enumerate(reductions):
                if not (math.isfinite(value) and value != 0):
                    raise ConfigError(
                        f"{where}: reduction[{i}] = {value} must be a finite nonzero ratio"
                    )
            object.__setattr__(self, "reductions", reductions)
        for name in ("position_limit", "velocity_limit", "width"):
            value = positive_float(getattr(self, name), where=f"{where}: {name}")
            object.__setattr__(self, name, value)

    @property
    def n(self) -> int:
        """Number of joints N."""
        return len(self.links)

    @classmethod
    def uniform(
        cls,
        n: int,
        *,
        convention: str = "standard",
        torque_limit: float = 10.0,
        mass: float = 1.0,
        length: float = 1.0,
        name: str | None = None,
    ) -> RobotConfig:
        """N identical slender rods (DESIGN §8's assumed parameters by default)."""
        if n < 3:
            raise ConfigError(f"a PA^(N-1) arm needs N ≥ 3 joints, got n = {n}; pass n ≥ 3")
        return cls(
            name=name or f"pa{n - 1}_uniform",
            convention=convention,
            links=tuple(LinkParams.uniform_rod(mass, length) for _ in range(n)),
            torque_limits=(float(torque_limit),) * (n - 1),
        )

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], *, source: str = "robot config") -> RobotConfig:
        """Validate a parsed YAML mapping; errors name ``source`` and the key."""
        check_keys(data, required=_ROBOT_REQUIRED, optional=_ROBOT_OPTIONAL, where=source)
        raw_links = data["links"]
        if not isinstance(raw_links, list) or not raw_links:
            raise ConfigError(f"{source}: 'links' must be a list with one mapping per link")
        links = []
        for i, raw in enumerate(raw_links):
            where = f"{source}: links[{i}]"
            if not isinstance(raw, Mapping):
                raise ConfigError(f"{where}: expected a mapping with keys {', '.join(_LINK_KEYS)}")
            check_keys(raw, required=_LINK_KEYS, where=where)
            values = {
                key: positive_float(raw[key], where=f"{where}.{key}", allow_zero=key == "com")
                for key in _LINK_KEYS
            }
            links.append(LinkParams(**values))
        n = len(links)
        if n < 3:
            raise ConfigError(
                f"{source}: 'links' has {n} entries; a PA^(N-1) arm needs N ≥ 3 links"
            )
        limit = data["torque_limit"]
        if isinstance(limit, (int, float)) and not isinstance(limit, bool) and limit <= 0:
            raise ConfigError(
                f"{source}: torque_limit = {limit} must be > 0 [N·m] (it bounds |u|); "
                "give the positive magnitude"
            )
        torque_limits = _per_joint(limit, n - 1, where=f"{source}: torque_limit")
        reductions = _per_joint(data.get("reduction", 1.0), n - 1, where=f"{source}: reduction")
        return cls(
            name=str(data["name"]),
            convention=str(data["convention"]),
            links=tuple(links),
            torque_limits=torque_limits,
            reductions=reductions,
            position_limit=positive_float(
                data.get("position_limit", 100.0), where=f"{source}: position_limit"
            ),
            velocity_limit=positive_float(
                data.get("velocity_limit", 100.0), where=f"{source}: velocity_limit"
            ),
            width=positive_float(data.get("width", 0.05), where=f"{source}: width"),
            description=str(data.get("description", "")),
            source=source,
        )

    @classmethod
    def from_yaml(cls, path: str | os.PathLike[str]) -> RobotConfig:
        """Load and validate ``configs/robots/*.yaml``."""
        return cls.from_mapping(load_yaml_mapping(path), source=str(path))

    def xacro_params(self) -> dict[str, Any]:
        """The parameter mapping the xacro template reads (``params:=FILE``)."""
        return {
            "convention": self.convention,
            "links": [
                {"mass": lk.mass, "length": lk.length, "com": lk.com, "inertia": lk.inertia}
                for lk in self.links
            ],
            "efforts": [0.0, *self.torque_limits],
            "reductions": list(self.reductions),
            "position_limit": self.position_limit,
            "velocity_limit": self.velocity_limit,
            "width": self.width,
        }


class Robot(RobotModel):
    """A PA^(N-1) arm: :class:`~pa_osc.core.model.RobotModel` with its loaders.

    Build one with :meth:`from_config`, :meth:`uniform` or :meth:`from_urdf`.
    """

    @classmethod
    def from_config(cls, path_or_config: str | os.PathLike[str] | RobotConfig) -> Robot:
        """Load ``configs/robots/*.yaml`` (or a :class:`RobotConfig`) through xacro."""
        if isinstance(path_or_config, RobotConfig):
            config = path_or_config
        else:
            config = RobotConfig.from_yaml(path_or_config)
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
    ) -> Robot:
        """Load a URDF file or XML text.

        Args:
            path_or_xml: a path to a ``.urdf`` file, or the XML text itself.
            passive_joint: name of the passive joint; by default the one joint whose
                ``<limit effort>`` is 0.
            ee_frame: end-effector frame; by default ``ee`` if present, else the
                last frame of the chain.
        """
        text = str(path_or_xml)
        if text.lstrip().startswith("<"):
            return cls(text, passive_joint=passive_joint, ee_frame=ee_frame)
        path = Path(text)
        try:
            urdf = path.read_text()
        except OSError as exc:
            raise ModelError(
                f"{path}: cannot read the URDF ({exc.strerror}); check the path"
            ) from exc
        return cls(urdf, passive_joint=passive_joint, ee_frame=ee_frame, source=str(path))
