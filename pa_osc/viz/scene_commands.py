"""Meshcat viewer commands as plain mappings, and the poses they carry.

:class:`SceneCommands` collects ``set_object`` / ``set_transform`` / ``set_property``
commands under the pa_osc root path (:data:`ROOT`), lowered to the dictionaries the
browser viewer executes (msgpack-encoded later). Needs meshcat (:func:`require_meshcat`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = [
    "INSTALL_HINT",
    "ON_TOP_ORDER",
    "ROOT",
    "SceneCommands",
    "animation_clip",
    "animation_command",
    "animation_track",
    "draw_on_top",
    "pose_clip",
    "require_meshcat",
    "reveal_clips",
    "rgb_int",
    "rot_x",
    "translation",
]

INSTALL_HINT = "the Meshcat viewer needs meshcat: pip install 'pa_osc[viz]'"
ROOT = "/meshcat/pa_osc"
"""Scene path under which everything pa_osc draws lives."""


def require_meshcat() -> Any:
    """Import and return the ``meshcat`` package, or raise ImportError with the install hint."""
    try:
        import meshcat
        import meshcat.geometry
    except ImportError as exc:  # pragma: no cover - exercised only without the extra
        raise ImportError(INSTALL_HINT) from exc
    return meshcat


def rgb_int(rgba: Sequence[float]) -> int:
    """A colour with components in [0, 1] as the ``0xRRGGBB`` integer three.js takes."""
    r, g, b = (round(255 * min(max(c, 0.0), 1.0)) for c in rgba[:3])
    return (r << 16) | (g << 8) | b


def rot_x(angle: float) -> np.ndarray:
    """The 4×4 rotation by ``angle`` [rad] about x."""
    c, s = math.cos(angle), math.sin(angle)
    pose = np.eye(4)
    pose[1:3, 1:3] = [[c, -s], [s, c]]
    return pose


def translation(xyz: Sequence[float]) -> np.ndarray:
    """The 4×4 translation by ``xyz`` [m]."""
    pose = np.eye(4)
    pose[:3, 3] = xyz
    return pose


class SceneCommands:
    """An ordered list of viewer commands under :data:`ROOT` (paths relative to it)."""

    def __init__(self) -> None:
        require_meshcat()
        from meshcat.path import Path

        self.commands: list[dict[str, Any]] = []
        self._root = Path(tuple(p for p in ROOT.split("/") if p))

    def set_object(self, path: str, geometry: Any, material: Any, *, on_top: bool = False) -> None:
        """Put a meshcat ``geometry`` with ``material`` at ``path``.

        ``on_top`` draws it over everything else (see :func:`draw_on_top`).
        """
        from meshcat.commands import SetObject

        command = SetObject(geometry, material, self._root.append(path)).lower()
        self.commands.append(draw_on_top(command) if on_top else command)

    def set_line(
        self,
        path: str,
        points_xy: np.ndarray,
        color: int,
        width: float = 2,
        *,
        on_top: bool = False,
    ) -> None:
        """A polyline through ``points_xy`` (K, 2) [m], just above the grid.

        ``on_top`` draws it over everything else (see :func:`draw_on_top`).
        """
        from meshcat import geometry as g
        from meshcat.commands import SetObject

        points = np.zeros((3, points_xy.shape[0]), dtype=np.float32)
        points[:2] = points_xy.T
        points[2] = 0.004 if on_top else 0.002  # just above the grid
        line = g.Line(g.PointsGeometry(points), g.LineBasicMaterial(color=color, linewidth=width))
        command = SetObject(line, path=self._root.append(path)).lower()
        self.commands.append(draw_on_top(command) if on_top else command)

    def set_polyline(self, path: str, points: np.ndarray, color: int, width: float = 2) -> None:
        """A polyline through ``points`` (K, 3) [m] in the world frame."""
        from meshcat import geometry as g
        from meshcat.commands import SetObject

        vertices = np.ascontiguousarray(np.asarray(points, dtype=np.float32).T)
        line = g.Line(g.PointsGeometry(vertices), g.LineBasicMaterial(color=color, linewidth=width))
        self.commands.append(SetObject(line, path=self._root.append(path)).lower())

    def set_dots(
        self, path: str, points_xy: np.ndarray, color: int, size: float, *, on_top: bool = False
    ) -> None:
        """Round dots of diameter ``size`` [m] at ``points_xy`` (K, 2) [m], above the grid.

        Unlike a line (WebGL draws lines one pixel wide whatever their ``linewidth``),
        dots keep their size on screen. ``on_top`` as for :meth:`set_line`.
        """
        from meshcat import geometry as g
        from meshcat.commands import SetObject

        points = np.zeros((3, points_xy.shape[0]), dtype=np.float32)
        points[:2] = points_xy.T
        points[2] = 0.004 if on_top else 0.002
        rgb = np.array([(color >> 16) & 255, (color >> 8) & 255, color & 255], dtype=np.float32)
        colours = np.repeat((rgb / 255.0)[:, None], points.shape[1], axis=1)
        dots = g.Points(g.PointsGeometry(points, colours), g.PointsMaterial(size=size))
        command = SetObject(dots, path=self._root.append(path)).lower()
        self.commands.append(draw_on_top(command) if on_top else command)

    def set_transform(self, path: str, matrix: np.ndarray) -> None:
        """Place ``path`` at the 4×4 pose ``matrix``."""
        from meshcat.commands import SetTransform

        pose = np.asarray(matrix, dtype=float)
        self.commands.append(SetTransform(pose, self._root.append(path)).lower())

    def set_property(self, absolute_path: Sequence[str], name: str, value: Any) -> None:
        """Set a property of a viewer object outside :data:`ROOT` (camera, background)."""
        from meshcat.commands import SetProperty
        from meshcat.path import Path

        self.commands.append(SetProperty(name, value, Path(tuple(absolute_path))).lower())

    def append(self, command: dict[str, Any]) -> None:
        """Add an already-lowered command (e.g. ``set_animation``)."""
        self.commands.append(command)


ON_TOP_ORDER = 10
"""three.js ``renderOrder`` of objects drawn on top (the default is 0)."""


def draw_on_top(command: dict[str, Any]) -> dict[str, Any]:
    """A lowered ``set_object`` command changed to draw over everything else.

    Its materials ignore the depth buffer (``depthTest`` and ``depthWrite`` off) and the
    object renders after the others (``renderOrder`` :data:`ON_TOP_ORDER`), so neither
    the grid, the trace nor the arm hides it. Returns the same (changed) mapping.
    """
    for material in command["object"]["materials"]:
        material["depthTest"] = False
        material["depthWrite"] = False
    command["object"]["object"]["renderOrder"] = ON_TOP_ORDER
    return command


def animation_clip(path: str, fps: float, tracks: list[dict[str, Any]]) -> dict[str, Any]:
    """One object's clip in a ``set_animation`` command (``path`` absolute)."""
    return {"path": path, "clip": {"fps": float(fps), "name": "default", "tracks": tracks}}


def animation_track(
    name: str, kind: str, frames: Sequence[float], values: Sequence[Any]
) -> dict[str, Any]:
    """A keyframe track: property ``name`` (``.position``…) of three.js type ``kind``,
    ``values`` at ``frames`` [frames]."""
    return {
        "name": name,
        "type": kind,
        "keys": [{"time": float(f), "value": v} for f, v in zip(frames, values, strict=True)],
    }


def pose_clip(
    path: str, fps: float, frames: Sequence[float], poses: Sequence[np.ndarray]
) -> dict[str, Any]:
    """The clip moving object ``path`` through homogeneous ``poses`` (4×4) at ``frames``."""
    import pinocchio as pin

    positions, quaternions = [], []
    for pose in poses:
        positions.append([float(v) for v in pose[:3, 3]])
        quat = pin.Quaternion(pose[:3, :3])
        quaternions.append([float(quat.x), float(quat.y), float(quat.z), float(quat.w)])
    tracks = [
        animation_track(".position", "vector3", frames, positions),
        animation_track(".quaternion", "quaternion", frames, quaternions),
    ]
    return animation_clip(path, fps, tracks)


def reveal_clips(root: str, fps: float, chunk_frames: Sequence[float]) -> list[dict[str, Any]]:
    """Clips showing each trace chunk ``root/trace/chunk_NN`` (but the first) at its frame."""
    clips = []
    for c, frame in enumerate(chunk_frames):
        if c == 0:
            continue
        track = animation_track(".visible", "boolean", [0.0, frame], [False, True])
        clips.append(animation_clip(f"{root}/trace/chunk_{c:02d}", fps, [track]))
    return clips


def animation_command(animations: list[dict[str, Any]], play: bool) -> dict[str, Any]:
    """The ``set_animation`` command playing ``animations`` once (paused unless ``play``)."""
    return {
        "type": "set_animation",
        "path": "",
        "animations": animations,
        "options": {"play": bool(play), "repetitions": 1},
    }
