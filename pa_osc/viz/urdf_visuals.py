"""The shapes a URDF draws: its ``<visual>`` boxes, cylinders and spheres with colours.

Pure XML reading (no meshcat, no Pinocchio): :func:`parse_visuals` turns the URDF text
into :class:`Visual` records that :mod:`pa_osc.viz.arm_drawing` places in the scene.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from pa_osc.errors import ConfigError

__all__ = ["DEFAULT_RGBA", "Visual", "parse_visuals"]

DEFAULT_RGBA = (0.8, 0.8, 0.8, 1.0)
"""The colour of a visual that names none (light grey)."""


@dataclass(frozen=True)
class Visual:
    """One URDF ``<visual>``: a primitive shape fixed in a link frame.

    Attributes:
        link: name of the link the visual belongs to.
        kind: ``"box"``, ``"cylinder"`` or ``"sphere"``.
        size: box (x, y, z) lengths, cylinder (radius, length) or sphere (radius,), in [m].
        origin: 4×4 pose of the shape in the link frame (URDF ``<origin>``).
        rgba: colour, components in [0, 1].
    """

    link: str
    kind: str
    size: tuple[float, ...]
    origin: np.ndarray
    rgba: tuple[float, float, float, float]


def _floats(text: str | None, count: int, default: float = 0.0) -> list[float]:
    if not text:
        return [default] * count
    values = [float(v) for v in text.split()]
    if len(values) != count:
        raise ConfigError(f"URDF: expected {count} numbers, got {text!r}")
    return values


def _rgba(text: str | None) -> tuple[float, float, float, float]:
    r, g, b, a = _floats(text, 4, 1.0)
    return (r, g, b, a)


def _pose(origin: ET.Element | None) -> np.ndarray:
    """The 4×4 pose of a URDF ``<origin xyz=… rpy=…>`` (identity when absent)."""
    xyz = _floats(origin.get("xyz") if origin is not None else None, 3)
    roll, pitch, yaw = _floats(origin.get("rpy") if origin is not None else None, 3)
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    pose = np.eye(4)
    pose[:3, :3] = rz @ ry @ rx  # URDF rpy: fixed-axis roll, then pitch, then yaw
    pose[:3, 3] = xyz
    return pose


def _size(shape: ET.Element) -> tuple[float, ...] | None:
    """The size of a primitive shape element, or None for a mesh or unknown shape."""
    if shape.tag == "box":
        return tuple(_floats(shape.get("size"), 3))
    if shape.tag == "cylinder":
        return (float(shape.get("radius", 0)), float(shape.get("length", 0)))
    if shape.tag == "sphere":
        return (float(shape.get("radius", 0)),)
    return None


def parse_visuals(urdf: str) -> tuple[Visual, ...]:
    """The box, cylinder and sphere visuals of a URDF, with their material colours.

    Mesh visuals are skipped (a replay file must stay self-contained); a visual
    without a colour is drawn light grey (:data:`DEFAULT_RGBA`).

    Args:
        urdf: the URDF text.

    Raises:
        ConfigError: the URDF text is not well-formed XML.
    """
    try:
        root = ET.fromstring(urdf)
    except ET.ParseError as exc:
        raise ConfigError(f"URDF: not well-formed XML ({exc})") from exc
    named: dict[str, tuple[float, float, float, float]] = {}
    for material in root.iter("material"):
        color = material.find("color")
        if material.get("name") and color is not None:
            named[material.get("name", "")] = _rgba(color.get("rgba"))
    visuals = []
    for link in root.findall("link"):
        for visual in link.findall("visual"):
            geometry = visual.find("geometry")
            if geometry is None or len(geometry) == 0:
                continue
            size = _size(geometry[0])
            if size is None:
                continue
            rgba = DEFAULT_RGBA
            used = visual.find("material")
            if used is not None:
                inline = used.find("color")
                if inline is not None:
                    rgba = _rgba(inline.get("rgba"))
                else:
                    rgba = named.get(used.get("name", ""), rgba)
            visuals.append(
                Visual(
                    link=link.get("name", ""),
                    kind=geometry[0].tag,
                    size=size,
                    origin=_pose(visual.find("origin")),
                    rgba=rgba,
                )
            )
    return tuple(visuals)
