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


# ---------------------------------------------------------------- overlays
# What every replay draws besides the robot, the same in the live viewer and the offline
# page: a time readout (and a line of the run's state) written by the page's script from
# the property :data:`READOUT_PROPERTY` of the root node, a scale bar, no world axes
# (Meshcat's red x axis at the base read as the start of the trace), and markers above
# the target.

READOUT_PROPERTY = "pa_osc_readout"  # the viewer lower-cases property names
"""The root node's property holding the readout: ``t0`` [s], ``speed``, ``fps`` and
``lines`` (one text per keyframe, shown after ``t = … s``)."""
TIP_ORDER = 2 * ON_TOP_ORDER
"""three.js ``renderOrder`` of the tip marker: drawn after (above) the target."""
SCALE_RGB = 0x222222


def scale_length(extent: float) -> float:
    """A round length (1, 2 or 5 × 10^k m) of about a quarter of ``extent`` [m]."""
    if not (math.isfinite(extent) and extent > 0):
        return 1.0
    quarter = extent / 4
    power = 10.0 ** math.floor(math.log10(quarter))
    return max(f * power for f in (1.0, 2.0, 5.0) if f * power <= quarter)


def set_readout(
    scene: SceneCommands, t0: float, speed: float, fps: float, lines: Sequence[str]
) -> None:
    """The page's readout: ``t = … s`` at the played time, then the frame's line."""
    value = {"t0": float(t0), "speed": float(speed), "fps": float(fps), "lines": list(lines)}
    scene.set_property(tuple(p for p in ROOT.split("/") if p), READOUT_PROPERTY, value)


def hide_world_axes(scene: SceneCommands) -> None:
    """Hide Meshcat's world axes (their red x axis reads as a trace at the base)."""
    scene.set_property(("Axes",), "visible", False)


def draw_scale_bar(
    scene: SceneCommands, length: float, start: Sequence[float], thickness: float
) -> None:
    """A dark bar of ``length`` [m] along +x from ``start`` (x, y, z) [m], with end ticks,
    drawn on top; the readout names its length."""
    from meshcat import geometry as g

    material = g.MeshBasicMaterial(color=SCALE_RGB)
    x, y, z = (float(v) for v in start)
    scene.set_object(
        "scale_bar/length", g.Box([length, thickness, thickness]), material, on_top=True
    )
    scene.set_transform("scale_bar/length", translation([x + length / 2, y, z]))
    for k, at in enumerate((x, x + length)):
        tick = g.Box([thickness, 4 * thickness, thickness])
        scene.set_object(f"scale_bar/tick_{k}", tick, material, on_top=True)
        scene.set_transform(f"scale_bar/tick_{k}", translation([at, y, z]))


def set_band(
    scene: SceneCommands, path: str, points: np.ndarray, color: int, width: float, z: float
) -> None:
    """A solid flat band of ``width`` [m] along the polyline ``points`` (K, 2) [m] at
    height ``z``, drawn on top: a path that stays visible whatever the line width WebGL
    allows (one pixel)."""
    from meshcat import geometry as g

    pts = np.asarray(points, dtype=float)[:, :2]
    keep = np.r_[True, np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-12]
    pts = pts[keep]
    if len(pts) < 2:
        return
    segment = np.diff(pts, axis=0)
    segment /= np.linalg.norm(segment, axis=1, keepdims=True)
    before = np.vstack([segment[:1], segment])  # the unit direction into each vertex
    after = np.vstack([segment, segment[-1:]])  # and out of it
    tangent = before + after
    norm = np.linalg.norm(tangent, axis=1, keepdims=True)
    turning = norm[:, 0] < 1e-6  # the path reverses here: take the way out
    tangent[turning], norm[turning] = after[turning], 1.0
    tangent /= norm
    normal = np.column_stack([-tangent[:, 1], tangent[:, 0]]) * (width / 2)
    left, right = pts + normal, pts - normal
    vertices = np.zeros((2 * len(pts), 3))
    vertices[0::2, :2], vertices[1::2, :2], vertices[:, 2] = left, right, z
    faces = []
    for k in range(len(pts) - 1):
        a, b, c, d = 2 * k, 2 * k + 1, 2 * k + 2, 2 * k + 3
        faces += [[a, b, c], [b, d, c]]
    mesh = g.TriangularMeshGeometry(vertices, np.asarray(faces))
    scene.set_object(path, mesh, g.MeshBasicMaterial(color=color, side=2), on_top=True)


def set_tip_marker(scene: SceneCommands, radius: float, color: int) -> None:
    """A sphere ``tip_marker`` drawn after the target (the tip converges onto it)."""
    from meshcat import geometry as g

    scene.set_object("tip_marker", g.Sphere(radius), g.MeshBasicMaterial(color=color), on_top=True)
    scene.commands[-1]["object"]["object"]["renderOrder"] = TIP_ORDER
