"""Any URDF replayed in Meshcat: its meshes, a floating base, the end-effector trace.

:func:`build_model_replay_scene` needs only a plain description of a run — the URDF,
where its meshes live, the times ``t`` and Pinocchio configurations ``q`` (T, nq) and
the root joint — so any producer of such runs can be replayed: a space manipulator on
a free-flying base (free flyer: q = x, y, z, qx, qy, qz, qw, joints…), a planar base
(planar joint: q = x, y, cos θ, sin θ, joints…) or a fixed base. It returns the same
:class:`~pa_osc.viz.meshcat_scene.ReplayScene` as the PA^(N-1) replays, so
:func:`~pa_osc.viz.write_replay_html`, :func:`~pa_osc.viz.serve_replay` and
:func:`~pa_osc.viz.show_replay` take it as they are.

What is drawn, under ``/meshcat/pa_osc``:

* ``visuals/<geometry name>``: one node per URDF ``<visual>`` (one Pinocchio geometry
  object), animated at its world pose ``oMg`` (``forwardKinematics`` then
  ``updateGeometryPlacements`` at every keyframe); its ``part_<k>`` children hold the
  mesh data (one per colour of the mesh file) or the primitive shape;
* ``trace/chunk_<k>``: the end-effector path (``ee_frame``) as an orange 3-D line that
  grows as the replay plays;
* ``base_path``: the path of the floating base's origin, a grey line.

Keyframes sample ``q`` at the replay rate with Pinocchio's ``interpolate`` (on the
configuration manifold: the free flyer's quaternion stays a unit quaternion).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from pa_osc.config.budget import HTML_BASE_BYTES, MAX_FRAMES, MAX_HTML_BYTES, replay_frames
from pa_osc.errors import ConfigError
from pa_osc.viz.mesh_visuals import MeshPart, RobotVisuals, ShapePart, load_robot_visuals
from pa_osc.viz.meshcat_scene import (
    FIELD_OF_VIEW_DEG,
    MAX_TRACE_CHUNKS,
    TARGET_RGB,
    TIP_RGB,
    TRACE_RGB,
    ReplayScene,
)
from pa_osc.viz.scene_commands import (
    ROOT,
    SceneCommands,
    animation_clip,
    animation_command,
    animation_track,
    draw_scale_bar,
    hide_world_axes,
    pose_clip,
    require_meshcat,
    reveal_clips,
    rgb_int,
    rot_x,
    scale_length,
    set_readout,
    set_tip_marker,
    translation,
)

__all__ = ["BASE_PATH_RGB", "MAX_TRACE_POINTS", "MODEL_LEGEND", "build_model_replay_scene"]

BASE_PATH_RGB = 0x7A7A7A
GRID_CELL = 0.5
"""The cell of Meshcat's ground grid before scaling [m]."""
MAX_TRACE_POINTS = 4000
"""The end-effector trace keeps at most about this many of the run's samples."""
BYTES_PER_VISUAL_FRAME = 150
"""One visual's keyframe in the page [bytes] (as the PA^(N-1) budget's per-link cost)."""
MODEL_LEGEND = (
    "meshes from the URDF, <b style='color:#c9a000'>yellow</b>: tip, "
    "<b style='color:#1fa33a'>green</b>: target, <b style='color:#f08c1e'>orange</b>: "
    "end-effector trace, <b style='color:#7a7a7a'>grey</b>: base path, black bar: scale, "
    "grid: the ground under the run &middot; Open Controls &rarr; Animations: play / "
    "pause / time"
)


def _checked_inputs(
    visuals: RobotVisuals, t: np.ndarray, q: np.ndarray, fps: float, speed: float
) -> tuple[np.ndarray, np.ndarray]:
    for name, value in (("fps", fps), ("speed", speed)):
        if not (math.isfinite(value) and value > 0):
            raise ConfigError(f"replay {name} must be a positive number, got {value!r}")
    model = visuals.model
    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float)
    if t.ndim != 1 or t.shape[0] == 0:
        raise ConfigError(f"t must be a non-empty (T,) array of times [s], got shape {t.shape}")
    if q.ndim != 2 or q.shape != (t.shape[0], model.nq):
        root = visuals.root_joint or "fixed"
        raise ConfigError(
            f"q must be (T, nq) = ({t.shape[0]}, {model.nq}) for this URDF on a {root} "
            f"base, got shape {q.shape}; q is Pinocchio's configuration "
            f"({_layout(visuals.root_joint)}, then the joints)"
        )
    if not (np.isfinite(t).all() and np.isfinite(q).all()):
        raise ConfigError("t and q must be finite; cut the run before its first NaN row")
    if t.shape[0] > 1 and not (np.diff(t) > 0).all():
        raise ConfigError("t must be strictly increasing")
    import pinocchio as pin

    normalized = np.array([pin.normalize(model, row) for row in q])
    off = np.max(np.abs(normalized - q), axis=1)
    if off.max() > 1e-3:
        row = int(np.argmax(off))
        raise ConfigError(
            f"q row {row} is not a valid configuration (the root's "
            f"{_layout(visuals.root_joint)} part is off the unit norm by {off[row]:.3g}); "
            "store Pinocchio's q as the integrator gives it"
        )
    return t, normalized


def _layout(root_joint: str | None) -> str:
    if root_joint == "free":
        return "x, y, z [m], qx, qy, qz, qw"
    if root_joint == "planar":
        return "x, y [m], cos θ, sin θ"
    return "no base coordinates"


def _sample(model: Any, t: np.ndarray, q: np.ndarray, times: np.ndarray) -> np.ndarray:
    """q at ``times`` by Pinocchio's interpolation between the bracketing samples."""
    import pinocchio as pin

    rows = []
    for time in times:
        k = int(np.clip(np.searchsorted(t, time, side="right") - 1, 0, len(t) - 1))
        if k == len(t) - 1 or time <= t[k]:
            rows.append(q[k])
            continue
        alpha = (time - t[k]) / (t[k + 1] - t[k])
        rows.append(q[k + 1] if alpha >= 1.0 else pin.interpolate(model, q[k], q[k + 1], alpha))
    return np.array(rows)


def _draw_visuals(scene: SceneCommands, visuals: RobotVisuals) -> None:
    from meshcat import geometry as g

    for visual in visuals.visuals:
        for k, part in enumerate(visual.parts):
            path = f"visuals/{visual.name}/part_{k}"
            material = g.MeshPhongMaterial(
                color=rgb_int(part.rgba), opacity=part.rgba[3], transparent=part.rgba[3] < 1
            )
            pose = np.eye(4)
            if isinstance(part, MeshPart):
                shape: Any = g.TriangularMeshGeometry(part.vertices, part.faces)
            elif part.kind == "box":
                shape = g.Box(list(part.size))
            elif part.kind in ("cylinder", "capsule"):
                radius, length = part.size
                if part.kind == "capsule":
                    length += 2 * radius  # drawn as the cylinder that holds it
                shape = g.Cylinder(length, radius)
                pose = rot_x(math.pi / 2)  # three.js cylinders run along y, URDF's z
            else:
                shape = g.Sphere(part.size[0])
            scene.set_object(path, shape, material)
            scene.set_transform(path, pose)


def _extent(visuals: RobotVisuals) -> float:
    """The largest distance of any drawn point from its visual's frame origin [m]."""
    radii = [0.0]
    for visual in visuals.visuals:
        for part in visual.parts:
            if isinstance(part, MeshPart):
                radii.append(float(np.max(np.linalg.norm(part.vertices, axis=1))))
            elif isinstance(part, ShapePart):
                radii.append(float(np.linalg.norm(part.size)))
    return max(radii)


def _frame_id(model: Any, ee_frame: str) -> int:
    if not model.existFrame(ee_frame):
        names = [str(f.name) for f in model.frames if f.name != "universe"]
        raise ConfigError(
            f"ee_frame {ee_frame!r} is not a frame of this URDF; its frames are {', '.join(names)}"
        )
    return int(model.getFrameId(ee_frame))


def _ee_points(model: Any, q: np.ndarray, frame: int) -> np.ndarray:
    import pinocchio as pin

    data = model.createData()
    points = []
    for row in q:
        pin.forwardKinematics(model, data, row)
        points.append(np.array(pin.updateFramePlacement(model, data, frame).translation))
    return np.array(points)


def _place_camera(scene: SceneCommands, points: np.ndarray, margin: float) -> np.ndarray:
    """Frame every point (K, 3) [m] of the run; return the scene's offset [m].

    Meshcat's orbit controls look at the world origin, so the scene moves instead: the
    middle of the run's points goes over the origin, its lowest point onto the ground
    grid (z = 0), and the camera looks obliquely at the origin from far enough to see
    every point.
    """
    low, high = points.min(axis=0), points.max(axis=0)
    offset = np.array([-(low[0] + high[0]) / 2, -(low[1] + high[1]) / 2, -low[2]])
    scene.set_property(tuple(p for p in ROOT.split("/") if p), "position", offset.tolist())
    points = points + offset
    radius = float(np.max(np.linalg.norm(points, axis=1))) + margin
    distance = 1.1 * radius / math.sin(math.radians(FIELD_OF_VIEW_DEG / 2))
    direction = np.array([1.0, -1.3, 0.9]) / np.linalg.norm([1.0, -1.3, 0.9])
    x, y, z = distance * direction
    # /Cameras/default/rotated has three.js' y up: our (x, y, z) is its (x, z, −y)
    scene.set_property(("Cameras", "default", "rotated", "<object>"), "position", [x, z, -y])
    scene.set_property(("Background",), "visible", False)  # the page paints a gradient
    return offset


def build_model_replay_scene(
    urdf: str | Path,
    package_dirs: Sequence[str | Path] | None,
    t: np.ndarray,
    q: np.ndarray,
    *,
    root_joint: str | None = None,
    ee_frame: str | None = None,
    fps: float = 30.0,
    speed: float = 1.0,
    play: bool = True,
    title: str | None = None,
    target: np.ndarray | None = None,
    lines: Sequence[str] | None = None,
) -> ReplayScene:
    """The Meshcat commands that replay configurations ``q`` of the robot ``urdf``.

    Args:
        urdf: the URDF text, or the path of a ``.urdf`` file.
        package_dirs: folders that hold the packages its ``package://`` mesh names
            refer to (None: where example-robot-data is installed).
        t: (T,) sample times [s], strictly increasing.
        q: (T, nq) Pinocchio configurations: the root joint's coordinates first
            (free flyer: x, y, z [m], qx, qy, qz, qw; planar: x, y [m], cos θ, sin θ),
            then the joint angles [rad] in the model's order.
        root_joint: ``"free"``, ``"planar"``, or ``"fixed"`` / None for a fixed base.
        ee_frame: the frame whose path is drawn as the trace (None: no trace).
        fps: keyframes per second of playback [1/s].
        speed: playback speed relative to simulated time.
        play: start playing as soon as the viewer has the scene.
        title: the page's caption (default: the robot's name, base and duration).
        target: the task's target at the times ``t``, (T, 3) or (T, 2) [m] (a planar
            target is drawn at the trace's height), drawn as a green sphere that moves
            along its path; None: no target.
        lines: the readout's text after ``t = … s``, one per sample of ``t``
            (default: where the base is).

    Raises:
        ConfigError: a mesh file is missing (naming it and the package dirs searched) or
            unreadable; ``q`` does not fit the model; ``ee_frame`` is not a frame; or
            the replay would exceed the frame or file-size budget (with an fps that fits).
    """
    import pinocchio as pin

    require_meshcat()
    from meshcat import geometry as g

    visuals = load_robot_visuals(urdf, package_dirs, root_joint)
    model, geometry = visuals.model, visuals.geometry
    t, q = _checked_inputs(visuals, t, q, fps, speed)
    span = float(t[-1] - t[0])
    frames = replay_frames(span, fps, speed)
    per_frame = len(visuals.visuals) * BYTES_PER_VISUAL_FRAME
    fixed_bytes = HTML_BASE_BYTES + 4 * visuals.mesh_bytes() // 3  # base64 in the page
    if frames > MAX_FRAMES or fixed_bytes + frames * per_frame > MAX_HTML_BYTES:
        most = min(MAX_FRAMES, max(2, (MAX_HTML_BYTES - fixed_bytes) // max(per_frame, 1)))
        raise ConfigError(
            f"replay fps {fps:g} over {span:g} s at speed {speed:g} makes {frames} frames "
            f"of {len(visuals.visuals)} visuals, more than fits ({most} frames, "
            f"{MAX_HTML_BYTES // 2**20} MB); give fps = {(most - 1) * speed / span:.3g} or less"
        )
    times = np.linspace(t[0], t[-1], frames)
    keys = _sample(model, t, q, times)

    data, geometry_data = model.createData(), pin.GeometryData(geometry)
    poses: list[list[np.ndarray]] = [[] for _ in visuals.visuals]
    base_points = []
    for row in keys:
        pin.forwardKinematics(model, data, row)
        pin.updateGeometryPlacements(model, data, geometry, geometry_data)
        for j, visual in enumerate(visuals.visuals):
            poses[j].append(np.array(geometry_data.oMg[visual.index].homogeneous))
        base_points.append(np.array(data.oMi[1].translation) if model.njoints > 1 else np.zeros(3))

    scene = SceneCommands()
    _draw_visuals(scene, visuals)
    for j, visual in enumerate(visuals.visuals):
        scene.set_transform(f"visuals/{visual.name}", poses[j][0])
    reach = [np.zeros((1, 3)), *(p[:, :3, 3] for p in map(np.array, poses))]
    chunk_starts: list[float] = []
    if ee_frame:
        frame = _frame_id(model, ee_frame)
        every = max(1, len(t) // MAX_TRACE_POINTS)
        rows = np.unique(np.r_[np.arange(0, len(t), every), len(t) - 1])
        trace_t, trace = t[rows], _ee_points(model, q[rows], frame)
        chunks = min(MAX_TRACE_CHUNKS, max(1, frames - 1))
        bounds = np.linspace(t[0], t[-1], chunks + 1)
        for c in range(chunks):
            lo = int(np.searchsorted(trace_t, bounds[c], side="left"))
            hi = int(np.searchsorted(trace_t, bounds[c + 1], side="right"))
            segment = trace[max(0, lo - 1) : max(hi, lo + 1)]
            if segment.shape[0] < 2:
                segment = np.vstack([segment, segment])
            scene.set_polyline(f"trace/chunk_{c:02d}", segment, TRACE_RGB, width=3)
        chunk_starts = [float(b) for b in bounds[:-1]]
        reach.append(trace)
    if visuals.root_joint is not None:
        scene.set_polyline("base_path", np.array(base_points), BASE_PATH_RGB)
    size = 0.03 * max(_extent(visuals), 0.1)
    tip = _ee_points(model, keys, _frame_id(model, ee_frame)) if ee_frame else None
    goal = _target_points(target, t, times, tip)
    if goal is not None:
        target_material = g.MeshBasicMaterial(color=TARGET_RGB)
        scene.set_object("target", g.Sphere(2 * size), target_material, on_top=True)
        scene.set_transform("target", translation(goal[0]))
        reach.append(goal)
    if tip is not None:
        set_tip_marker(scene, size, TIP_RGB)
        scene.set_transform("tip_marker", translation(tip[0]))
    offset = _place_camera(scene, np.vstack(reach), 0.5 * _extent(visuals))
    points = np.vstack(reach) + offset
    bar = scale_length(float(np.ptp(points[:, :2], axis=0).max()) or 1.0)
    corner = (points[:, 0].min() - offset[0], points[:, 1].min() - offset[1] - 2 * size, 0.0)
    draw_scale_bar(scene, bar, (corner[0], corner[1], -offset[2]), size / 2)
    hide_world_axes(scene)
    # Meshcat's ground grid has 0.5 m cells over 20 m: scaled, one cell per scale bar
    grid = bar / GRID_CELL
    scene.set_property(("Grid",), "scale", [grid, grid, grid])
    base_xyz = np.array(base_points)
    if lines is None:
        text = [f"base at ({b[0]:+.3f}, {b[1]:+.3f}, {b[2]:+.3f}) m" for b in base_xyz]
    else:
        index = np.clip(np.searchsorted(t, times), 0, len(t) - 1)
        text = [str(lines[k]) for k in index]
    set_readout(scene, t[0], speed, fps, [f"{line} · scale bar {bar:g} m" for line in text])

    if frames > 1:
        extra = _moving_clips(times, t[0], speed, fps, goal, tip)
        scene.append(_animation(visuals, poses, times, t[0], speed, fps, chunk_starts, play, extra))
    base = {"free": "a free-flying base", "planar": "a planar floating base"}.get(
        visuals.root_joint or "", "a fixed base"
    )
    caption = title or f"{model.name} on {base}, {span:.3g} s simulated"
    if speed != 1.0 and title is None:
        caption += f", played at {speed:g}x"
    return ReplayScene(
        commands=tuple(scene.commands),
        duration=span / speed,
        frames=frames,
        title=caption,
        legend=MODEL_LEGEND,
    )


def _animation(
    visuals: RobotVisuals,
    poses: list[list[np.ndarray]],
    times: np.ndarray,
    t0: float,
    speed: float,
    fps: float,
    chunk_starts: list[float],
    play: bool,
    extra: list[dict[str, Any]],
) -> dict[str, Any]:
    """The ``set_animation`` command: every visual's pose, the trace's visibility, and
    the ``extra`` clips (target, tip marker)."""
    frame_index = [float(v) for v in (times - t0) / speed * fps]  # in [frames]
    animations = [
        pose_clip(f"{ROOT}/visuals/{visual.name}", fps, frame_index, track_poses)
        for visual, track_poses in zip(visuals.visuals, poses, strict=True)
    ]
    chunk_frames = [(start - t0) / speed * fps for start in chunk_starts]
    return animation_command(animations + reveal_clips(ROOT, fps, chunk_frames) + extra, play)


def _target_points(
    target: np.ndarray | None, t: np.ndarray, times: np.ndarray, tip: np.ndarray | None
) -> np.ndarray | None:
    """The target at the keyframe ``times`` as (F, 3) [m], or None."""
    if target is None:
        return None
    goal = np.asarray(target, dtype=float)
    goal = goal.reshape(len(t), -1) if goal.ndim == 2 else np.tile(goal, (len(t), 1))
    columns = [np.interp(times, t, goal[:, j]) for j in range(min(goal.shape[1], 3))]
    if len(columns) == 2:  # a planar task: at the tip's height
        columns.append(tip[:, 2] if tip is not None else np.zeros(len(times)))
    return np.column_stack(columns)


def _moving_clips(
    times: np.ndarray,
    t0: float,
    speed: float,
    fps: float,
    goal: np.ndarray | None,
    tip: np.ndarray | None,
) -> list[dict[str, Any]]:
    frame_index = [float(v) for v in (times - t0) / speed * fps]
    clips = []
    for name, points in (("target", goal), ("tip_marker", tip)):
        if points is not None and float(np.ptp(points, axis=0).max()) > 1e-9:
            values = [[float(v) for v in p] for p in points]
            track = animation_track(".position", "vector3", frame_index, values)
            clips.append(animation_clip(f"{ROOT}/{name}", fps, [track]))
    return clips
