"""The arm in a Meshcat scene: its URDF visuals (or grey bars), the passive ring, poses.

:func:`draw_arm` adds the arm's static shapes under ``robot/<link>/…`` and returns an
:class:`ArmDrawing` that knows which link frames move and computes their poses by
Pinocchio's forward kinematics (:meth:`ArmDrawing.link_poses`), for the keyframes.

* ``robot/<link>/visual_<k>``: every ``<visual>`` box, cylinder and sphere of the URDF
  with its material colour (the template draws links blue, the passive joint red, motors
  grey, the tip yellow). A URDF without visuals gets grey bars joint to joint.
* ``robot/<child of the passive joint>/passive_ring``: a translucent red disc around the
  passive joint, so it stands out whatever the URDF's colours.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from pa_osc.errors import RolloutError
from pa_osc.viz.scene_commands import SceneCommands, rgb_int, rot_x, translation
from pa_osc.viz.urdf_visuals import Visual, parse_visuals

if TYPE_CHECKING:
    from pa_osc.config.robot import Robot

__all__ = ["FALLBACK_LINK_RGB", "PASSIVE_RGB", "ArmDrawing", "draw_arm"]

PASSIVE_RGB = 0xE0261A
FALLBACK_LINK_RGB = 0x808080


@dataclass(frozen=True)
class ArmDrawing:
    """What :func:`draw_arm` drew.

    Attributes:
        robot: the arm.
        links: the links whose frames the animation moves, base to tip.
        width: the typical link width in [m] (sizes the ring, target and camera margin).
    """

    robot: Robot
    links: tuple[str, ...]
    width: float

    def link_poses(self, q: np.ndarray) -> dict[str, list[np.ndarray]]:
        """The 4×4 world pose of every animated link at each row of ``q`` (K, N) [rad]."""
        import pinocchio as pin

        model = self.robot.model
        data = model.createData()
        frames = _body_frames(model)
        poses: dict[str, list[np.ndarray]] = {name: [] for name in self.links}
        for row in q:
            pin.framesForwardKinematics(model, data, row)
            for name in self.links:
                poses[name].append(np.array(data.oMf[frames[name]].homogeneous))
        return poses


def _body_frames(model: Any) -> dict[str, int]:
    import pinocchio as pin

    return {
        frame.name: fid
        for fid, frame in enumerate(model.frames)
        if frame.type == pin.FrameType.BODY
    }


def child_link(robot: Robot, joint_index: int) -> str:
    """Name of the URDF link that joint ``joint_index`` (0-based) moves."""
    model = robot.model
    jid = joint_index + 1
    for frame in model.frames:
        if frame.parentJoint == jid and frame.type.name == "BODY":
            return str(frame.name)
    raise RolloutError(f"joint {model.names[jid]!r} moves no link the viewer can draw")


def _draw_visuals(scene: SceneCommands, visuals: list[Visual]) -> None:
    from meshcat import geometry as g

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
            pose = pose @ rot_x(math.pi / 2)  # three.js cylinders run along y, URDF's z
        else:
            shape = g.Sphere(visual.size[0])
        material = g.MeshPhongMaterial(color=rgb_int(visual.rgba), opacity=visual.rgba[3])
        scene.set_object(path, shape, material)
        scene.set_transform(path, pose)


def _draw_bars(scene: SceneCommands, robot: Robot, width: float) -> None:
    """A foreign URDF without visuals: grey bars from each joint to the next."""
    from meshcat import geometry as g

    points = robot.joint_positions(np.zeros(robot.n))
    for i in range(robot.n):
        length = float(np.linalg.norm(points[i + 1] - points[i]))
        path = f"robot/{child_link(robot, i)}/bar"
        bar = g.Box([length, width, width])
        scene.set_object(path, bar, g.MeshPhongMaterial(color=FALLBACK_LINK_RGB))
        scene.set_transform(path, translation([length / 2, 0.0, 0.0]))


def draw_arm(scene: SceneCommands, robot: Robot) -> ArmDrawing:
    """Add the arm's static shapes and the passive ring to ``scene``.

    Args:
        scene: the commands to add to.
        robot: the arm (its URDF text gives the visuals).
    """
    from meshcat import geometry as g

    model = robot.model
    frames = _body_frames(model)
    visuals = [v for v in parse_visuals(robot.urdf) if v.link in frames]
    widths = [min(v.size[1:]) for v in visuals if v.kind == "box"]
    width = float(np.median(widths)) if widths else 0.04 * float(robot.reach()[1])
    if visuals:
        _draw_visuals(scene, visuals)
    else:
        _draw_bars(scene, robot, width)
    passive = child_link(robot, 0)
    ring = f"robot/{passive}/passive_ring"
    scene.set_object(
        ring,
        g.Cylinder(0.4 * width, 2.6 * width),
        g.MeshPhongMaterial(color=PASSIVE_RGB, opacity=0.45),
    )
    scene.set_transform(ring, rot_x(math.pi / 2))
    if visuals:
        order = {name: fid for fid, name in enumerate(f.name for f in model.frames)}
        links = sorted({v.link for v in visuals} | {passive}, key=lambda n: order.get(n, 0))
    else:
        links = [child_link(robot, i) for i in range(robot.n)]
    return ArmDrawing(robot=robot, links=tuple(links), width=width)
