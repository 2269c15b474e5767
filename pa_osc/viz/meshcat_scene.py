"""A rollout as a Meshcat scene: the arm from its URDF visuals, target, trace, animation.

The scene is a list of Meshcat viewer commands (the msgpack messages the browser
viewer executes), built without any server: the same list feeds the live server
(:mod:`pa_osc.viz.server`) and the self-contained HTML file
(:mod:`pa_osc.viz.html_export`).

What is drawn, under ``/meshcat/pa_osc``:

* ``robot/<link>/visual_<k>``: every ``<visual>`` box, cylinder and sphere of the URDF
  with its material colour (the template draws links blue, the passive joint red,
  motors grey, the tip yellow). A URDF without visuals gets grey bars joint to joint.
* ``robot/<child of the passive joint>/passive_ring``: a translucent red disc around
  the passive joint, so it stands out whatever the URDF's colours.
* ``target``: a green sphere at ``x_des``, animated when the reference moves, and
  ``target_path``, the desired path as a green line, for tracking runs.
* ``trace/chunk_<k>``: the end-effector path as an orange line that grows as the
  replay plays (each chunk turns visible at its start time).

The animation holds one keyframe per replay frame: link poses from Pinocchio's
forward kinematics at joint angles interpolated from the rollout. It plays ``speed``
times faster than simulated time; the Meshcat controls (Open Controls → Animations)
give play, pause, reset, a time scrubber and a time-scale slider.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from pa_osc.errors import ConfigError, RolloutError

if TYPE_CHECKING:
    from pa_osc.config.robot import Robot
    from pa_osc.simulation.rollout import Rollout

__all__ = [
    "INSTALL_HINT",
    "ROOT",
    "ReplayScene",
    "Visual",
    "build_replay_scene",
    "parse_visuals",
    "require_meshcat",
]

INSTALL_HINT = "the Meshcat viewer needs meshcat: pip install 'pa_osc[viz]'"
ROOT = "/meshcat/pa_osc"
"""Scene path under which everything pa_osc draws lives."""

TARGET_RGB = 0x1FA33A
TRACE_RGB = 0xF08C1E
PASSIVE_RGB = 0xE0261A
FALLBACK_LINK_RGB = 0x808080
MAX_TRACE_CHUNKS = 60
FIELD_OF_VIEW_DEG = 75.0  # the Meshcat viewer's default perspective camera


def require_meshcat() -> Any:
    """Import and return the ``meshcat`` package, or raise ImportError with the install hint."""
    try:
        import meshcat
        import meshcat.geometry
    except ImportError as exc:  # pragma: no cover - exercised only without the extra
        raise ImportError(INSTALL_HINT) from exc
    return meshcat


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


def _pose(origin: ET.Element | None) -> np.ndarray:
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


def parse_visuals(urdf: str) -> tuple[Visual, ...]:
    """The box, cylinder and sphere visuals of a URDF, with their material colours.

    Mesh visuals are skipped (a replay file must stay self-contained); a visual
    without a colour is drawn light grey.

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
            r, g, b, a = _floats(color.get("rgba"), 4, 1.0)
            named[material.get("name", "")] = (r, g, b, a)
    visuals = []
    for link in root.findall("link"):
        for visual in link.findall("visual"):
            geometry = visual.find("geometry")
            if geometry is None or len(geometry) == 0:
                continue
            shape = geometry[0]
            if shape.tag == "box":
                size: tuple[float, ...] = tuple(_floats(shape.get("size"), 3))
            elif shape.tag == "cylinder":
                size = (float(shape.get("radius", 0)), float(shape.get("length", 0)))
            elif shape.tag == "sphere":
                size = (float(shape.get("radius", 0)),)
            else:
                continue
            rgba = (0.8, 0.8, 0.8, 1.0)
            used = visual.find("material")
            if used is not None:
                inline = used.find("color")
                if inline is not None:
                    r, g, b, a = _floats(inline.get("rgba"), 4, 1.0)
                    rgba = (r, g, b, a)
                else:
                    rgba = named.get(used.get("name", ""), rgba)
            visuals.append(
                Visual(
                    link=link.get("name", ""),
                    kind=shape.tag,
                    size=size,
                    origin=_pose(visual.find("origin")),
                    rgba=rgba,
                )
            )
    return tuple(visuals)


def _rgb_int(rgba: Sequence[float]) -> int:
    r, g, b = (round(255 * min(max(c, 0.0), 1.0)) for c in rgba[:3])
    return (r << 16) | (g << 8) | b


@dataclass(frozen=True)
class ReplayScene:
    """Meshcat viewer commands that draw and animate one rollout.

    Attributes:
        commands: the commands as plain mappings, in the order the viewer runs them.
        duration: playback length in [s] (simulated time / speed).
        frames: number of animation keyframes.
        title: a one-line description (scenario name, N, duration).
    """

    commands: tuple[dict[str, Any], ...]
    duration: float
    frames: int
    title: str

    def messages(self) -> list[bytes]:
        """The commands msgpack-encoded, as the Meshcat websocket and HTML page expect."""
        import umsgpack

        return [umsgpack.packb(command) for command in self.commands]

    def paths(self) -> list[str]:
        """Scene paths touched by ``set_object`` commands (handy in tests and debugging)."""
        return [c["path"] for c in self.commands if c["type"] == "set_object"]


def _robot_for(rollout: Rollout, robot: Robot | None) -> Robot:
    if robot is not None:
        return robot
    from pa_osc.config.robot import Robot

    urdf = rollout.meta.get("robot_urdf")
    if not urdf:
        raise RolloutError(
            "this rollout has no 'robot_urdf' in its meta, so the arm cannot be drawn; "
            "record it with pa_osc.simulate (or set meta robot_urdf=robot.urdf), or pass robot="
        )
    return Robot.from_urdf(str(urdf), ee_frame=rollout.meta.get("ee_frame") or None)


def _sample(rollout: Rollout, times: np.ndarray, channel: np.ndarray) -> np.ndarray:
    return np.column_stack(
        [np.interp(times, rollout.t, channel[:, j]) for j in range(channel.shape[1])]
    )


def build_replay_scene(
    rollout: Rollout,
    *,
    fps: float = 30.0,
    speed: float = 1.0,
    robot: Robot | None = None,
    play: bool = True,
) -> ReplayScene:
    """The Meshcat commands that replay ``rollout``.

    Args:
        rollout: the run to replay; its meta must hold ``robot_urdf`` unless ``robot``
            is given (``ee_frame`` is used when present).
        fps: keyframes per second of playback, in [1/s].
        speed: playback speed relative to simulated time (2 plays twice as fast).
        robot: the arm to draw, instead of the one in the rollout's meta.
        play: start playing as soon as the viewer has the scene.

    Raises:
        ConfigError: ``fps`` or ``speed`` is not positive and finite.
        RolloutError: the rollout is empty or does not say which arm it ran.
    """
    for name, value in (("fps", fps), ("speed", speed)):
        if not (math.isfinite(value) and value > 0):
            raise ConfigError(f"replay {name} must be a positive number, got {value!r}")
    if len(rollout) == 0:
        raise RolloutError("the rollout has no samples: nothing to replay")
    require_meshcat()
    import pinocchio as pin
    from meshcat import geometry as g
    from meshcat.commands import SetObject, SetProperty, SetTransform
    from meshcat.path import Path

    robot = _robot_for(rollout, robot)
    if robot.n != rollout.n:
        raise RolloutError(
            f"the rollout has {rollout.n} joints but its robot has {robot.n}; "
            "pass the robot it was recorded with"
        )
    root = Path(tuple(p for p in ROOT.split("/") if p))
    commands: list[dict[str, Any]] = []

    def set_object(path: str, geometry: Any, material: Any) -> None:
        commands.append(SetObject(geometry, material, root.append(path)).lower())

    def set_line(path: str, points_xy: np.ndarray, color: int) -> None:
        points = np.zeros((3, points_xy.shape[0]), dtype=np.float32)
        points[:2] = points_xy.T
        points[2] = 0.002  # just above the grid
        commands.append(
            SetObject(
                g.Line(g.PointsGeometry(points), g.LineBasicMaterial(color=color, linewidth=2)),
                path=root.append(path),
            ).lower()
        )

    def set_transform(path: str, matrix: np.ndarray) -> None:
        commands.append(SetTransform(np.asarray(matrix, dtype=float), root.append(path)).lower())

    # ------------------------------------------------------------ the arm, static
    model = robot.model
    data = model.createData()
    link_frames = {
        frame.name: fid
        for fid, frame in enumerate(model.frames)
        if frame.type == pin.FrameType.BODY
    }
    visuals = [v for v in parse_visuals(robot.urdf) if v.link in link_frames]
    widths = [min(v.size[1:]) for v in visuals if v.kind == "box"]
    scale = float(robot.reach()[1])
    width = float(np.median(widths)) if widths else 0.04 * scale
    if visuals:
        counts: dict[str, int] = {}
        for visual in visuals:
            k = counts.get(visual.link, 0)
            counts[visual.link] = k + 1
            path = f"robot/{visual.link}/visual_{k}"
            pose = visual.origin
            if visual.kind == "box":
                shape: Any = g.Box(list(visual.size))
            elif visual.kind == "cylinder":
                shape = g.Cylinder(visual.size[1], visual.size[0])
                pose = pose @ _rot_x(math.pi / 2)  # three.js cylinders run along y, URDF's z
            else:
                shape = g.Sphere(visual.size[0])
            material = g.MeshPhongMaterial(color=_rgb_int(visual.rgba), opacity=visual.rgba[3])
            set_object(path, shape, material)
            set_transform(path, pose)
    else:  # a foreign URDF without visuals: grey bars from each joint to the next
        points = robot.joint_positions(np.zeros(robot.n))
        for i in range(robot.n):
            length = float(np.linalg.norm(points[i + 1] - points[i]))
            link_name = _child_link(robot, i)
            path = f"robot/{link_name}/bar"
            set_object(
                path, g.Box([length, width, width]), g.MeshPhongMaterial(color=FALLBACK_LINK_RGB)
            )
            set_transform(path, _translation([length / 2, 0.0, 0.0]))
    passive_link = _child_link(robot, 0)
    ring = f"robot/{passive_link}/passive_ring"
    set_object(
        ring,
        g.Cylinder(0.4 * width, 2.6 * width),
        g.MeshPhongMaterial(color=PASSIVE_RGB, opacity=0.45),
    )
    set_transform(ring, _rot_x(math.pi / 2))
    animated_links = sorted({v.link for v in visuals} | {passive_link}, key=_link_order(model))
    if not visuals:
        animated_links = [_child_link(robot, i) for i in range(robot.n)]

    # ------------------------------------------------------------ sampling in time
    t0, t1 = float(rollout.t[0]), float(rollout.t[-1])
    duration = (t1 - t0) / speed
    frames = max(2, math.ceil(duration * fps) + 1) if t1 > t0 else 1
    times = np.linspace(t0, t1, frames)
    q = _sample(rollout, times, np.asarray(rollout.q))
    x = np.asarray(rollout.x, dtype=float)
    x_des = np.asarray(rollout.x_des, dtype=float)
    x_des_frames = _sample(rollout, times, x_des)

    poses: dict[str, list[np.ndarray]] = {name: [] for name in animated_links}
    reach_points = [np.zeros(2)]
    for k in range(frames):
        pin.framesForwardKinematics(model, data, q[k])
        for name in animated_links:
            poses[name].append(np.array(data.oMf[link_frames[name]].homogeneous))
        if k % max(1, frames // 50) == 0 or k == frames - 1:
            reach_points.extend(robot.joint_positions(q[k]))
    for name in animated_links:
        set_transform(f"robot/{name}", poses[name][0])

    # ------------------------------------------------------------ target and trace
    target_radius = 1.1 * width
    set_object("target", g.Sphere(target_radius), g.MeshPhongMaterial(color=TARGET_RGB))
    set_transform("target", _translation([*x_des[0], 0.0]))
    moving_target = float(np.ptp(x_des, axis=0).max()) > 1e-9
    if moving_target:
        set_line("target_path", x_des, TARGET_RGB)
    chunks = min(MAX_TRACE_CHUNKS, max(1, frames - 1))
    bounds = np.linspace(t0, t1, chunks + 1)
    chunk_starts = []
    for c in range(chunks):
        lo = int(np.searchsorted(rollout.t, bounds[c], side="left"))
        hi = int(np.searchsorted(rollout.t, bounds[c + 1], side="right"))
        segment = x[max(0, lo - 1) : max(hi, lo + 1)]
        if segment.shape[0] < 2:
            segment = np.vstack([segment, segment])
        set_line(f"trace/chunk_{c:02d}", segment, TRACE_RGB)
        chunk_starts.append(bounds[c])

    # ------------------------------------------------------------ camera, background
    # Meshcat's orbit controls always look at the world origin (the passive joint), so
    # the camera goes straight above it, high enough to see every point of the run.
    # It lives in /Cameras/default/rotated, whose y axis is our z; the small offset
    # along our −y keeps +y of the plane pointing up on the screen.
    reach_points.extend(x_des)
    half = float(np.max(np.abs(np.asarray(reach_points)))) * 1.12 + 2 * width
    height = half / math.tan(math.radians(FIELD_OF_VIEW_DEG / 2))
    commands.append(
        SetProperty(
            "position",
            [0.0, height, 0.01 * height],
            Path(("Cameras", "default", "rotated", "<object>")),
        ).lower()
    )
    # The page paints a light gradient behind a transparent canvas (the viewer's own
    # gradient texture renders black under software WebGL).
    commands.append(SetProperty("visible", False, Path(("Background",))).lower())

    # ------------------------------------------------------------ the animation
    if frames > 1:
        animations: list[dict[str, Any]] = []
        frame_index = [float(v) for v in (times - t0) / speed * fps]  # in [frames]
        for name in animated_links:
            positions, quaternions = [], []
            for pose in poses[name]:
                positions.append([float(v) for v in pose[:3, 3]])
                quat = pin.Quaternion(pose[:3, :3])
                quaternions.append([float(quat.x), float(quat.y), float(quat.z), float(quat.w)])
            animations.append(
                _clip(
                    f"{ROOT}/robot/{name}",
                    fps,
                    [
                        _track(".position", "vector3", frame_index, positions),
                        _track(".quaternion", "quaternion", frame_index, quaternions),
                    ],
                )
            )
        if moving_target:
            positions = [[float(a), float(b), 0.0] for a, b in x_des_frames]
            animations.append(
                _clip(
                    f"{ROOT}/target",
                    fps,
                    [_track(".position", "vector3", frame_index, positions)],
                )
            )
        for c, start in enumerate(chunk_starts):
            if c == 0:
                continue
            frame = (start - t0) / speed * fps
            animations.append(
                _clip(
                    f"{ROOT}/trace/chunk_{c:02d}",
                    fps,
                    [_track(".visible", "boolean", [0.0, frame], [False, True])],
                )
            )
        commands.append(
            {
                "type": "set_animation",
                "path": "",
                "animations": animations,
                "options": {"play": bool(play), "repetitions": 1},
            }
        )
    name = str(rollout.meta.get("scenario") or robot.name)
    title = f"{name}: PA^{robot.n - 1} (N = {robot.n}), {t1 - t0:.3g} s simulated"
    if speed != 1.0:
        title += f", played at {speed:g}x"
    return ReplayScene(commands=tuple(commands), duration=duration, frames=frames, title=title)


def _clip(path: str, fps: float, tracks: list[dict[str, Any]]) -> dict[str, Any]:
    return {"path": path, "clip": {"fps": float(fps), "name": "default", "tracks": tracks}}


def _track(name: str, kind: str, frames: Sequence[float], values: Sequence[Any]) -> dict[str, Any]:
    return {
        "name": name,
        "type": kind,
        "keys": [{"time": float(f), "value": v} for f, v in zip(frames, values, strict=True)],
    }


def _child_link(robot: Robot, joint_index: int) -> str:
    """Name of the URDF link that joint ``joint_index`` (0-based) moves."""
    model = robot.model
    jid = joint_index + 1
    for frame in model.frames:
        if frame.parentJoint == jid and frame.type.name == "BODY":
            return str(frame.name)
    raise RolloutError(f"joint {model.names[jid]!r} moves no link the viewer can draw")


def _link_order(model: Any) -> Any:
    index = {frame.name: fid for fid, frame in enumerate(model.frames)}
    return lambda name: index.get(name, 0)


def _rot_x(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    pose = np.eye(4)
    pose[1:3, 1:3] = [[c, -s], [s, c]]
    return pose


def _translation(xyz: Sequence[float]) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, 3] = xyz
    return pose
