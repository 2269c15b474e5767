"""A rollout as a Meshcat scene: the arm, target, trace, camera and the animation.

The scene is a list of Meshcat viewer commands (the msgpack messages the browser
viewer executes), built without any server: the same list feeds the live server
(:mod:`pa_osc.viz.server`) and the self-contained HTML file
(:mod:`pa_osc.viz.html_export`).

What is drawn, under ``/meshcat/pa_osc``:

* ``robot/…``: the arm from its URDF visuals and the passive ring
  (:mod:`pa_osc.viz.arm_drawing`);
* ``target``: a green sphere at ``x_des``, animated when the reference moves, and
  ``target_path``, the desired path as a green line, for tracking runs; both are drawn
  on top of everything (depth test off, a later render order);
* ``trace/chunk_<k>``: the end-effector path as an orange line that grows as the
  replay plays (each chunk turns visible at its start time).

The animation holds one keyframe per replay frame: link poses from Pinocchio's
forward kinematics at joint angles interpolated from the rollout. It plays ``speed``
times faster than simulated time; the Meshcat controls (Open Controls → Animations)
give play, pause, reset, a time scrubber and a time-scale slider.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from pa_osc.config.budget import MAX_FRAMES, fit_fps, replay_frames
from pa_osc.errors import ConfigError, RolloutError
from pa_osc.viz.arm_drawing import ArmDrawing, draw_arm
from pa_osc.viz.scene_commands import (
    INSTALL_HINT,
    ROOT,
    SceneCommands,
    animation_command,
    draw_scale_bar,
    hide_world_axes,
    pose_clip,
    require_meshcat,
    reveal_clips,
    scale_length,
    set_band,
    set_readout,
    set_tip_marker,
    translation,
)
from pa_osc.viz.scene_commands import animation_clip as _clip
from pa_osc.viz.scene_commands import animation_track as _track
from pa_osc.viz.urdf_visuals import Visual, parse_visuals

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

TARGET_RGB = 0x1FA33A
TRACE_RGB = 0xF08C1E
TIP_RGB = 0xF2C40F
TIP_SIZE = 0.8
"""Radius of the tip marker in link widths: inside the target's, so a converged tip
shows as a yellow dot in a green ring."""
TARGET_SIZE = 1.6
"""Radius of the target sphere in link widths."""
PATH_DOTS = 150
"""About this many green dots mark the desired path of a tracking run."""
MAX_TRACE_CHUNKS = 60
FIELD_OF_VIEW_DEG = 75.0  # the Meshcat viewer's default perspective camera


@dataclass(frozen=True)
class ReplayScene:
    """Meshcat viewer commands that draw and animate one rollout.

    Attributes:
        commands: the commands as plain mappings, in the order the viewer runs them.
        duration: playback length in [s] (simulated time / speed).
        frames: number of animation keyframes.
        title: a one-line description (scenario name, N, duration).
        legend: what the colours mean, as HTML for the page's caption ('' for the
            PA^(N-1) legend).
    """

    commands: tuple[dict[str, Any], ...]
    duration: float
    frames: int
    title: str
    legend: str = ""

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


def _draw_trace(scene: SceneCommands, rollout: Rollout, frames: int) -> list[float]:
    """The end-effector path in chunks; return each chunk's start time [s]."""
    t0, t1 = float(rollout.t[0]), float(rollout.t[-1])
    x = np.asarray(rollout.x, dtype=float)
    chunks = min(MAX_TRACE_CHUNKS, max(1, frames - 1))
    bounds = np.linspace(t0, t1, chunks + 1)
    for c in range(chunks):
        lo = int(np.searchsorted(rollout.t, bounds[c], side="left"))
        hi = int(np.searchsorted(rollout.t, bounds[c + 1], side="right"))
        segment = x[max(0, lo - 1) : max(hi, lo + 1)]
        if segment.shape[0] < 2:
            segment = np.vstack([segment, segment])
        scene.set_line(f"trace/chunk_{c:02d}", segment, TRACE_RGB)
    return [float(b) for b in bounds[:-1]]


def _place_camera(scene: SceneCommands, points: np.ndarray, width: float) -> None:
    """Look straight down on the plane from high enough to see every point (K, 2) [m].

    Meshcat's orbit controls always look at the world origin (the passive joint), so the
    camera goes straight above it. It lives in /Cameras/default/rotated, whose y axis is
    our z; the small offset along our −y keeps +y of the plane pointing up on the screen.
    """
    half = float(np.max(np.abs(points))) * 1.12 + 2 * width
    height = half / math.tan(math.radians(FIELD_OF_VIEW_DEG / 2))
    camera = ("Cameras", "default", "rotated", "<object>")
    scene.set_property(camera, "position", [0.0, height, 0.01 * height])
    # The page paints a light gradient behind a transparent canvas (the viewer's own
    # gradient texture renders black under software WebGL).
    scene.set_property(("Background",), "visible", False)


def _animation(
    arm: ArmDrawing,
    poses: dict[str, list[np.ndarray]],
    frame_index: list[float],
    fps: float,
    target_frames: np.ndarray | None,
    tip_frames: np.ndarray,
    chunk_frames: list[float],
    play: bool,
) -> dict[str, Any]:
    """The ``set_animation`` command: link poses, the moving target, the tip marker,
    trace visibility."""
    animations = [
        pose_clip(f"{ROOT}/robot/{name}", fps, frame_index, poses[name]) for name in arm.links
    ]
    tip = [[float(a), float(b), 0.0] for a, b in tip_frames]
    animations.append(
        _clip(f"{ROOT}/tip_marker", fps, [_track(".position", "vector3", frame_index, tip)])
    )
    if target_frames is not None:
        positions = [[float(a), float(b), 0.0] for a, b in target_frames]
        track = _track(".position", "vector3", frame_index, positions)
        animations.append(_clip(f"{ROOT}/target", fps, [track]))
    animations += reveal_clips(ROOT, fps, chunk_frames)
    return animation_command(animations, play)


def _state_lines(rollout: Rollout, times: np.ndarray, bar: float) -> list[str]:
    """The readout's line at each keyframe: the passive joint, its momentum, the error."""
    q1 = np.interp(times, rollout.t, np.asarray(rollout.q)[:, 0])
    p1 = np.interp(times, rollout.t, np.asarray(rollout.p1, dtype=float))
    err = np.interp(times, rollout.t, np.asarray(rollout.err, dtype=float))
    return [
        f"passive q1 = {a:+.3f} rad, p1 = {b:+.1e} kg·m²/s · ‖e‖ = {c:.1e} m · scale bar {bar:g} m"
        for a, b, c in zip(q1, p1, err, strict=True)
    ]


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

    A rollout whose meta names a ``root_joint`` (any URDF on a free, planar or fixed
    base, see :mod:`pa_osc.viz.model_replay`) is drawn with its meshes by
    :func:`pa_osc.viz.build_model_replay_scene` instead (``robot`` must then be None).

    Raises:
        ConfigError: ``fps`` or ``speed`` is not positive and finite.
        RolloutError: the rollout is empty or does not say which arm it ran.
    """
    from pa_osc.viz.model_replay import build_rollout_model_scene, is_model_rollout

    if robot is None and len(rollout) > 0 and is_model_rollout(rollout):
        return build_rollout_model_scene(rollout, fps=fps, speed=speed, play=play)
    for name, value in (("fps", fps), ("speed", speed)):
        if not (math.isfinite(value) and value > 0):
            raise ConfigError(f"replay {name} must be a positive number, got {value!r}")
    if len(rollout) == 0:
        raise RolloutError("the rollout has no samples: nothing to replay")
    require_meshcat()
    from meshcat import geometry as g

    robot = _robot_for(rollout, robot)
    if robot.n != rollout.n:
        raise RolloutError(
            f"the rollout has {rollout.n} joints but its robot has {robot.n}; "
            "pass the robot it was recorded with"
        )
    scene = SceneCommands()
    arm = draw_arm(scene, robot)

    # sampling in time: one keyframe per replay frame
    t0, t1 = float(rollout.t[0]), float(rollout.t[-1])
    duration = (t1 - t0) / speed
    frames = replay_frames(t1 - t0, fps, speed)
    if frames > MAX_FRAMES:
        best = fit_fps(t1 - t0, fps, robot.n, speed)
        raise ConfigError(
            f"replay fps {fps:g} over {t1 - t0:g} s at speed {speed:g} makes {frames} "
            f"frames, more than {MAX_FRAMES}; give fps = {best.fps:.3g} or less"
        )
    times = np.linspace(t0, t1, frames)
    q = _sample(rollout, times, np.asarray(rollout.q))
    poses = arm.link_poses(q)
    for name in arm.links:
        scene.set_transform(f"robot/{name}", poses[name][0])

    # target and trace
    x_des = np.asarray(rollout.x_des, dtype=float)
    chunk_starts = _draw_trace(scene, rollout, frames)
    # drawn after the trace and over everything (the grid, the trace, the arm): the target
    # sits where the end-effector converges, so it would otherwise vanish under them
    scene.set_object(
        "target",
        g.Sphere(TARGET_SIZE * arm.width),
        g.MeshBasicMaterial(color=TARGET_RGB),
        on_top=True,
    )
    scene.set_transform("target", translation([*x_des[0], 0.0]))
    moving_target = float(np.ptp(x_des, axis=0).max()) > 1e-9
    if moving_target:
        set_band(scene, "target_path_band", x_des, TARGET_RGB, 0.5 * arm.width, 0.003)
        scene.set_line("target_path", x_des, TARGET_RGB, width=3, on_top=True)
        every = max(1, len(x_des) // PATH_DOTS)
        dots = x_des[::every]
        scene.set_dots("target_path_dots", dots, TARGET_RGB, 0.6 * arm.width, on_top=True)

    every = max(1, frames // 50)
    shown = [k for k in range(frames) if k % every == 0 or k == frames - 1]
    reach = [np.zeros(2), *(p for k in shown for p in robot.joint_positions(q[k])), *x_des]
    _place_camera(scene, np.asarray(reach), arm.width)

    # above the target, the tip; a scale bar under the workspace; the readout
    tip = _sample(rollout, times, np.asarray(rollout.x, dtype=float))
    set_tip_marker(scene, TIP_SIZE * arm.width, TIP_RGB)
    scene.set_transform("tip_marker", translation([*tip[0], 0.0]))
    points = np.asarray(reach)
    half = float(np.max(np.abs(points))) * 1.12 + 2 * arm.width
    bar = scale_length(2 * half)
    draw_scale_bar(scene, bar, (0.9 * half - bar, -0.85 * half, 0.004), arm.width / 3)
    hide_world_axes(scene)
    set_readout(scene, t0, speed, fps, _state_lines(rollout, times, bar))

    if frames > 1:
        scene.append(
            _animation(
                arm,
                poses,
                [float(v) for v in (times - t0) / speed * fps],  # in [frames]
                fps,
                _sample(rollout, times, x_des) if moving_target else None,
                tip,
                [(start - t0) / speed * fps for start in chunk_starts],
                play,
            )
        )
    name = str(rollout.meta.get("scenario") or robot.name)
    title = f"{name}: PA^{robot.n - 1} (N = {robot.n}), {t1 - t0:.3g} s simulated"
    if speed != 1.0:
        title += f", played at {speed:g}x"
    return ReplayScene(
        commands=tuple(scene.commands), duration=duration, frames=frames, title=title
    )
