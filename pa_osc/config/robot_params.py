"""Robot configs: validated value objects for PA^(N-1) arms (:class:`RobotConfig`).

A robot config (``configs/robots/*.yaml``) names a PA^(N-1) arm::

    name: pa2
    convention: y_ccw          # standard | y_cw | y_ccw
    torque_limit: 10.0         # [N·m], one number or one per active joint
    links:                     # one entry per link; joint 1 is passive
      - {mass: 1.0, length: 1.0, com: 0.5, inertia: 0.0833333}
      - {mass: 1.0, length: 1.0, com: [0.4, 0.05], inertia: 0.0833333}

``com`` is the centre of mass in the link frame [m] (origin at the link's joint, x along
the link): a number on the axis, ``[x, y]`` beside it; any finite values, behind the joint
or beyond the end too.

Optional keys: ``reduction`` (one number or one per active joint, default 1),
``position_limit`` [rad] (default 100), ``velocity_limit`` [rad/s] (default 100),
``width`` [m] of the drawn links (default 0.05), ``description`` (free text), and
``friction`` per joint, base to tip (default none; :mod:`pa_osc.config.friction`)::

    friction:
      viscous: [0.001, 0.001, 0.001]   # [N·m·s/rad], N values or one number for all
      coulomb: [0.005, 0.005, 0.005]   # [N·m], N values or one number for all

:meth:`RobotConfig.to_mapping` and :meth:`RobotConfig.to_yaml` write a config back in the
form the loader reads.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pa_osc.config.coerce import (
    FieldError,
    Range,
    check_keys,
    integer,
    located,
    mapping,
    number,
    one_of,
    per_joint,
    text,
    vector,
)
from pa_osc.config.friction import FRICTION_KEYS, JointFriction
from pa_osc.config.io import atomic_write_text, load_yaml_mapping
from pa_osc.config.reference import resolve
from pa_osc.config.rules import (
    COM,
    INERTIA,
    LENGTH,
    MASS,
    REDUCTION,
    TORQUE_LIMIT,
    joint_count,
)
from pa_osc.errors import ConfigError

__all__ = ["CONVENTIONS", "LinkParams", "RobotConfig"]

CONVENTIONS = ("standard", "y_cw", "y_ccw")
"""Where joint 1's zero points and which way is positive (docs/mathematics.md, Conventions)."""


@dataclass(frozen=True)
class LinkParams:
    """Inertial and geometric parameters of one link (ranges: :mod:`pa_osc.config.rules`).

    The link frame has its origin at the link's joint and its x axis along the link
    (towards the next joint); z is the joint axis.

    Attributes:
        mass: link mass in [kg], in (0, 1e6].
        length: distance from this link's joint to the next joint (or the tip) in [m],
            in (0, 1e3].
        com: x of the centre of mass in the link frame [m] (along the link): any finite
            value of magnitude ≤ 1e3, behind the joint (< 0) or beyond the end
            (> length) too. The constructor also takes the pair ``[x, y]`` (the YAML
            form of an off-axis COM) and splits it into ``com`` and ``com_y``.
        inertia: moment of inertia about the COM, about z, in [kg·m²], in (0, 1e12].
        com_y: y of the centre of mass in the link frame [m] (beside the axis; default 0).
    """

    mass: float
    length: float
    com: float
    inertia: float
    com_y: float = 0.0

    def __post_init__(self) -> None:
        # store plain floats: numpy scalars would not survive the YAML dump for xacro
        with located("link"):
            for name, rule in (("mass", MASS), ("length", LENGTH), ("inertia", INERTIA)):
                object.__setattr__(self, name, number(getattr(self, name), name, rule))
            com: Any = self.com
            if isinstance(com, (list, tuple)):
                if self.com_y != 0.0:
                    raise FieldError(
                        "com", f"got com = {com!r} and com_y = {self.com_y!r}; give y once"
                    )
                x, y = vector(com, "com", COM, length=2)
            else:
                x, y = number(com, "com", COM), number(self.com_y, "com_y", COM)
            object.__setattr__(self, "com", x)
            object.__setattr__(self, "com_y", y)

    @property
    def com_xy(self) -> tuple[float, float]:
        """The centre of mass (x, y) in the link frame [m]."""
        return (self.com, self.com_y)

    def to_mapping(self) -> dict[str, Any]:
        """The YAML mapping of the link: ``com`` a number on the axis, else ``[x, y]``."""
        com: float | list[float] = self.com if self.com_y == 0.0 else [self.com, self.com_y]
        return {"mass": self.mass, "length": self.length, "com": com, "inertia": self.inertia}

    @classmethod
    def uniform_rod(cls, mass: float = 1.0, length: float = 1.0) -> LinkParams:
        """A slender uniform rod: COM at mid-length, I = m L² / 12."""
        with located("link"):
            mass, length = number(mass, "mass", MASS), number(length, "length", LENGTH)
        return cls(mass=mass, length=length, com=length / 2, inertia=mass * length**2 / 12)


_ROBOT_REQUIRED = ("name", "convention", "torque_limit", "links")
_ROBOT_OPTIONAL = (
    "reduction",
    "position_limit",
    "velocity_limit",
    "width",
    "description",
    "friction",
)
_LINK_KEYS = ("mass", "length", "com", "inertia")

_POSITION_LIMIT = Range(0.0, 1e6, low_open=True, unit="rad")
_VELOCITY_LIMIT = Range(0.0, 1e6, low_open=True, unit="rad/s")
_WIDTH = Range(0.0, 1e3, low_open=True, unit="m", fix="give the drawn link thickness in [m]")


@dataclass(frozen=True)
class RobotConfig:
    """A validated robot config: N links, joint 1 passive, joints 2..N driven.

    The constructor checks every invariant (the YAML loader only maps keys to
    fields), so ``RobotConfig(...)`` and a YAML file obey the same rules. Messages
    name the YAML key (``torque_limit``, ``reduction``).

    Attributes:
        name: robot name, also the URDF robot name.
        convention: one of :data:`CONVENTIONS`.
        links: one :class:`LinkParams` per link (N ≥ 3).
        torque_limits: max |u| of each active joint in [N·m], length N−1, each in
            (0, 1e6]; one number is given to every active joint.
        reductions: mechanical reduction of each active joint (``<transmission>``),
            each in (0, 1e4]; one number for all; empty means 1.
        position_limit: URDF joint position limit in [rad] (symmetric), > 0.
        velocity_limit: URDF joint velocity limit in [rad/s], > 0.
        width: drawn link thickness in [m], > 0.
        description: free text.
        source: the file the config came from, if any.
        friction: viscous and Coulomb friction per joint (the passive joint first), the
            model's; None (the default) means none, stored as :meth:`JointFriction.zero`.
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
    friction: JointFriction | None = None

    def __post_init__(self) -> None:
        with located(self.source or "robot config"):
            text(self.name, "name", empty=False)
            one_of(self.convention, CONVENTIONS, "convention")
            links = tuple(self.links) if isinstance(self.links, (list, tuple)) else None
            if links is None or not all(isinstance(link, LinkParams) for link in links):
                raise FieldError("links", f"expected LinkParams, one per link, got {self.links!r}")
            object.__setattr__(self, "links", links)
            joint_count(len(links), "links")
            active = len(links) - 1
            limits = per_joint(
                self.torque_limits,
                active,
                "torque_limit",
                TORQUE_LIMIT,
                first_joint=2,
                what="active joint",
            )
            object.__setattr__(self, "torque_limits", limits)
            reductions = per_joint(
                1.0 if self.reductions == () else self.reductions,
                active,
                "reduction",
                REDUCTION,
                first_joint=2,
                what="active joint",
            )
            object.__setattr__(self, "reductions", reductions)
            for name, rule in (
                ("position_limit", _POSITION_LIMIT),
                ("velocity_limit", _VELOCITY_LIMIT),
                ("width", _WIDTH),
            ):
                object.__setattr__(self, name, number(getattr(self, name), name, rule))
            text(self.description, "description")
            friction = JointFriction.zero(len(links)) if self.friction is None else self.friction
            if not isinstance(friction, JointFriction) or friction.n != len(links):
                raise FieldError(
                    "friction",
                    f"expected a JointFriction with {len(links)} joints (one per link), "
                    f"got {self.friction!r}",
                )
            object.__setattr__(self, "friction", friction)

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
        """N identical slender rods (1 kg, 1 m, 10 N·m by default: the paper's simulations)."""
        with located("RobotConfig.uniform"):
            joint_count(integer(n, "n"), "n")
        return cls(
            name=name or f"pa{n - 1}_uniform",
            convention=convention,
            links=tuple(LinkParams.uniform_rod(mass, length) for _ in range(n)),
            torque_limits=torque_limit,  # type: ignore[arg-type]  # one for every joint
        )

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], *, source: str = "robot config") -> RobotConfig:
        """Validate a parsed YAML mapping; errors name ``source`` and the key."""
        if isinstance(data, Mapping) and data.get("base") in ("fixed", "planar", "free"):
            raise ConfigError(
                f"{source}: a floating-base robot config (it has a 'base' key), not a "
                "PA^(N-1) one; load it with pa_osc.Robot.from_config(path), or name it "
                "in a scenario's robot: key"
            )
        check_keys(data, required=_ROBOT_REQUIRED, optional=_ROBOT_OPTIONAL, where=source)
        raw_links = data["links"]
        if not isinstance(raw_links, list) or not raw_links:
            raise ConfigError(
                f"{source}: links: expected a list with one mapping per link "
                f"({', '.join(_LINK_KEYS)}), got {raw_links!r}"
            )
        links = []
        for i, raw in enumerate(raw_links):
            mapping(raw, f"{source}: links[{i}]", required=_LINK_KEYS)
            with located(source, f"links[{i}]"):
                links.append(LinkParams(**raw))
        friction = None
        if "friction" in data:
            where = f"{source}: friction"
            mapping(data["friction"], where, optional=FRICTION_KEYS)
            with located(source, "friction"):
                friction = JointFriction.from_mapping(data["friction"], len(links), where)
        with located(source):
            return cls(
                name=data["name"],
                convention=data["convention"],
                links=tuple(links),
                torque_limits=data["torque_limit"],
                reductions=data.get("reduction", 1.0),
                position_limit=data.get("position_limit", 100.0),
                velocity_limit=data.get("velocity_limit", 100.0),
                width=data.get("width", 0.05),
                description=data.get("description", ""),
                source=source,
                friction=friction,
            )

    @classmethod
    def from_yaml(cls, path: str | os.PathLike[str]) -> RobotConfig:
        """Load and validate a robot config file, or a shipped one by name."""
        path = resolve(path, "robots")
        return cls.from_mapping(load_yaml_mapping(path), source=str(path))

    def to_mapping(self) -> dict[str, Any]:
        """The YAML mapping :meth:`from_mapping` reads back to an equal config.

        ``friction`` is written only when some coefficient is non-zero (absent means none).
        """
        data: dict[str, Any] = {
            "name": self.name,
            "convention": self.convention,
            "torque_limit": list(self.torque_limits),
            "reduction": list(self.reductions),
            "position_limit": self.position_limit,
            "velocity_limit": self.velocity_limit,
            "width": self.width,
        }
        if self.description:
            data["description"] = self.description
        data["links"] = [lk.to_mapping() for lk in self.links]
        assert self.friction is not None  # set in __post_init__
        if not self.friction.is_zero():
            data["friction"] = self.friction.to_mapping()
        return data

    def to_yaml(self, path: str | os.PathLike[str], *, header: str = "") -> Path:
        """Write the config to ``path`` atomically (check the path first: ``check_output``).

        Args:
            path: the ``.yaml`` file.
            header: comment lines put on top (each as a YAML comment), e.g. where the
                numbers came from.

        Returns:
            The path written.
        """
        import yaml

        comment = "".join(f"# {line}".rstrip() + "\n" for line in header.splitlines())
        body = yaml.safe_dump(self.to_mapping(), sort_keys=False, allow_unicode=True)
        return atomic_write_text(path, comment + body)

    def xacro_params(self) -> dict[str, Any]:
        """The parameter mapping the xacro template reads (``params:=FILE``)."""
        return {
            "convention": self.convention,
            "links": [{**lk.to_mapping(), "com": lk.com, "com_y": lk.com_y} for lk in self.links],
            "efforts": [0.0, *self.torque_limits],
            "reductions": list(self.reductions),
            "position_limit": self.position_limit,
            "velocity_limit": self.velocity_limit,
            "width": self.width,
        }
