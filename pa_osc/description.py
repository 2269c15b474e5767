"""Robot descriptions: validated robot configs, and the xacro → URDF step.

A robot config (``configs/robots/*.yaml``) names a PA^(N-1) arm::

    name: pa2
    convention: y_ccw          # standard | y_cw | y_ccw
    torque_limit: 10.0         # [N·m], one number or one per active joint
    links:                     # one entry per link; joint 1 is passive
      - {mass: 1.0, length: 1.0, com: 0.5, inertia: 0.0833333}

Optional keys: ``reduction`` (one number or one per active joint, default 1),
``position_limit`` [rad] (default 100), ``velocity_limit`` [rad/s] (default 100),
``width`` [m] of the drawn links (default 0.05), ``description`` (free text).

:func:`render_urdf` turns a config into URDF text through ``urdf/pa_arm.urdf.xacro``;
:func:`write_urdf` caches the result by content and writes it atomically.
"""

from __future__ import annotations

import contextlib
import hashlib
import math
import os
import re
import stat
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from pa_osc.errors import ConfigError

__all__ = [
    "CONVENTIONS",
    "LinkParams",
    "RobotConfig",
    "atomic_write_text",
    "load_yaml_mapping",
    "render_urdf",
    "template_path",
    "write_urdf",
]

CONVENTIONS = ("standard", "y_cw", "y_ccw")
"""Where joint 1's zero points and which way is positive (DESIGN §7)."""

_PACKAGE_ROOT = Path(__file__).resolve().parent


def template_path() -> Path:
    """Path of the xacro template ``pa_arm.urdf.xacro``.

    Looked up next to the package (source checkout) and inside it (installed wheel).
    """
    for candidate in (
        _PACKAGE_ROOT.parent / "urdf" / "pa_arm.urdf.xacro",
        _PACKAGE_ROOT / "urdf" / "pa_arm.urdf.xacro",
    ):
        if candidate.is_file():
            return candidate
    raise ConfigError(
        "the xacro template pa_arm.urdf.xacro was not found next to the pa_osc package; "
        "reinstall pa_osc from its source tree (pip install -e .)"
    )


def load_yaml_mapping(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read a YAML file whose top level is a mapping.

    Raises:
        ConfigError: the file is missing, is not valid YAML, or is not a mapping.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read the file ({exc.strerror}); check the path") from exc
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML ({exc}); fix the syntax") from exc
    if not isinstance(data, dict):
        raise ConfigError(
            f"{path}: the top level must be a mapping of keys, got {type(data).__name__}"
        )
    return data


def check_keys(
    data: Mapping[str, Any],
    *,
    required: Sequence[str],
    optional: Sequence[str] = (),
    where: str,
) -> None:
    """Refuse unknown and missing keys, naming the place, the key and the allowed keys."""
    allowed = list(required) + list(optional)
    for key in data:
        if key not in allowed:
            raise ConfigError(
                f"{where}: unknown key {key!r}; allowed keys are {', '.join(allowed)}"
            )
    for key in required:
        if key not in data:
            raise ConfigError(f"{where}: missing required key {key!r}")


def positive_float(value: Any, *, where: str, allow_zero: bool = False) -> float:
    """``value`` as a finite float > 0 (or ≥ 0), else a ConfigError naming ``where``."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{where}: expected a number, got {value!r}") from None
    if not math.isfinite(number) or number < 0 or (number == 0 and not allow_zero):
        bound = "≥ 0" if allow_zero else "> 0"
        raise ConfigError(f"{where}: must be a finite number {bound}, got {value!r}")
    return number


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


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary file and ``os.replace``."""
    return atomic_write_bytes(path, text.encode())


def _umask() -> int:
    """The process umask, read without changing it where the OS allows (Linux ≥ 4.7)."""
    with contextlib.suppress(OSError, ValueError):
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    mask = os.umask(0o022)  # elsewhere: read by setting, then restore at once
    os.umask(mask)
    return mask


def atomic_write_bytes(path: str | os.PathLike[str], payload: bytes) -> Path:
    """Write ``payload`` to ``path`` atomically: readers see the old file or the new one."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        mode = stat.S_IMODE(path.stat().st_mode)  # replacing a file keeps its permissions
    except OSError:
        mode = 0o666 & ~_umask()  # what open() would have given a new file
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            if hasattr(os, "fchmod"):  # POSIX; mkstemp creates 0600
                os.fchmod(handle.fileno(), mode)
            handle.write(payload)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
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
            raise ConfigError(f"xacro failed on {template_path()}: {exc}") from exc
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
