"""From a rollout file to the inputs of a model replay (any URDF, floating base, meshes).

A rollout is replayed by :func:`pa_osc.viz.model_scene.build_model_replay_scene`, not
by the PA^(N-1) drawing, when its meta says how its base moves (``root_joint``). The
keys read (see :func:`replay_inputs`):

* meta ``robot_urdf``: the URDF text (or the path of a ``.urdf`` file);
* meta ``root_joint``: ``"free"``, ``"planar"`` or ``"fixed"`` — its presence marks a
  model replay;
* meta ``package_dirs``: folders holding the packages ``package://`` mesh names refer
  to (optional: where example-robot-data is installed, and those that exist of the
  ones given);
* meta ``ee_frame``: the frame whose path is traced (optional);
* ``t`` (T,) [s] and ``q`` (T, nq): Pinocchio configurations (root coordinates first).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from pa_osc.errors import RolloutError
from pa_osc.viz.mesh_visuals import ROOT_JOINTS, default_package_dirs

if TYPE_CHECKING:
    from pa_osc.simulation.rollout import Rollout
    from pa_osc.viz.meshcat_scene import ReplayScene

__all__ = ["ModelReplayInputs", "build_rollout_model_scene", "is_model_rollout", "replay_inputs"]


class ModelReplayInputs(NamedTuple):
    """What :func:`~pa_osc.viz.model_scene.build_model_replay_scene` needs of a run.

    Attributes:
        urdf: the URDF text (or a path).
        package_dirs: folders for ``package://`` mesh names.
        t: (T,) times [s].
        q: (T, nq) Pinocchio configurations.
        root_joint: ``"free"``, ``"planar"`` or None (fixed base).
        ee_frame: the traced frame, or None.
    """

    urdf: str
    package_dirs: list[Path]
    t: np.ndarray
    q: np.ndarray
    root_joint: str | None
    ee_frame: str | None


def is_model_rollout(rollout: Rollout) -> bool:
    """Whether ``rollout``'s meta names a root joint (a model replay, meshes and all)."""
    return "root_joint" in rollout.meta


def replay_inputs(rollout: Rollout) -> ModelReplayInputs:
    """The model-replay inputs stored in ``rollout`` (keys in the module docstring).

    Package dirs that do not exist on this machine are dropped and those of the
    installed example-robot-data added, so a rollout recorded elsewhere still finds
    its meshes.

    Raises:
        RolloutError: ``robot_urdf`` is missing or ``root_joint`` is not one of
            'free', 'planar', 'fixed'.
    """
    meta = rollout.meta
    urdf = meta.get("robot_urdf")
    if not urdf:
        raise RolloutError(
            "this rollout has no 'robot_urdf' in its meta, so the robot cannot be drawn; "
            "record the URDF text as meta robot_urdf"
        )
    root = meta.get("root_joint")
    if root is not None and root not in ROOT_JOINTS:
        raise RolloutError(
            f"meta root_joint {root!r} is not one of {', '.join(ROOT_JOINTS)}; record the "
            "root joint the model was built with ('fixed' for none)"
        )
    given = meta.get("package_dirs") or []
    if isinstance(given, str):
        given = [given]
    dirs = [Path(d) for d in given if Path(d).is_dir()]
    dirs += [d for d in default_package_dirs() if d not in dirs]
    return ModelReplayInputs(
        urdf=str(urdf),
        package_dirs=dirs,
        t=np.asarray(rollout.t, dtype=float),
        q=np.asarray(rollout.q, dtype=float),
        root_joint=None if root == "fixed" else root,
        ee_frame=meta.get("ee_frame") or None,
    )


def build_rollout_model_scene(
    rollout: Rollout, *, fps: float = 30.0, speed: float = 1.0, play: bool = True
) -> ReplayScene:
    """The model replay of ``rollout`` (:func:`replay_inputs`, then the scene).

    Raises:
        RolloutError: the rollout's meta lacks what :func:`replay_inputs` reads.
        ConfigError: as :func:`~pa_osc.viz.model_scene.build_model_replay_scene`.
    """
    from pa_osc.viz.model_scene import build_model_replay_scene

    inputs = replay_inputs(rollout)
    scenario: Any = rollout.meta.get("scenario")
    scene = build_model_replay_scene(
        inputs.urdf,
        inputs.package_dirs,
        inputs.t,
        inputs.q,
        root_joint=inputs.root_joint,
        ee_frame=inputs.ee_frame,
        fps=fps,
        speed=speed,
        play=play,
        target=_target(rollout),
        lines=_state_lines(rollout),
    )
    if not scenario:
        return scene
    from dataclasses import replace

    return replace(scene, title=f"{scenario}: {scene.title}")


def _target(rollout: Rollout) -> Any:
    """The rollout's target ``x_des`` (T, d) [m], or None when it has none."""
    x_des = getattr(rollout, "x_des", None)
    if x_des is None or len(x_des) != len(rollout.t):
        return None
    return np.asarray(x_des, dtype=float)


def _state_lines(rollout: Rollout) -> list[str] | None:
    """Per sample: where the base is and the task error (the passive coordinates'
    state; their momentum is zero by construction, see ``centroidal_momentum``)."""
    pose = rollout.extra.get("base_pose") if hasattr(rollout, "extra") else None
    err = np.asarray(rollout.err, dtype=float)
    if pose is None or len(pose) != len(rollout.t):
        return None
    momentum = rollout.extra.get("centroidal_momentum")
    lines = []
    for k in range(len(rollout.t)):
        text = f"base at ({pose[k, 0]:+.3f}, {pose[k, 1]:+.3f}, {pose[k, 2]:+.3f}) m"
        if momentum is not None and len(momentum) == len(rollout.t):
            text += f", |momentum| {float(np.max(np.abs(momentum[k]))):.1e}"
        lines.append(f"{text} · ‖e‖ = {err[k]:.1e} m")
    return lines
