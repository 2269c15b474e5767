"""Robot configs and :class:`Robot`, the model with its loaders.

The robot configs themselves (``configs/robots/*.yaml``: :class:`RobotConfig`,
:class:`LinkParams`) live in :mod:`pa_osc.config.robot_params` and are re-exported here.
:class:`Robot` is :class:`pa_osc.core.model.RobotModel` (URDF text in, Pinocchio model
out) with the loaders that read files: :meth:`Robot.from_config` renders a config
through the xacro template (:mod:`pa_osc.config.urdf`), or loads a floating-base config
(a ``base:`` key, :mod:`pa_osc.config.cyclic_robot`); :meth:`Robot.from_urdf` reads a
URDF file or text.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any, overload

from pa_osc.config.io import read_text
from pa_osc.config.robot_params import CONVENTIONS, LinkParams, RobotConfig
from pa_osc.config.urdf import render_urdf
from pa_osc.core.cyclic_model import CyclicRobotModel
from pa_osc.core.model import RobotModel
from pa_osc.errors import ModelError

__all__ = ["CONVENTIONS", "LinkParams", "Robot", "RobotConfig"]


class Robot(RobotModel):
    """A PA^(N-1) arm: :class:`~pa_osc.core.model.RobotModel` with its loaders.

    Build one with :meth:`from_config`, :meth:`uniform` or :meth:`from_urdf`.
    """

    @classmethod
    def from_config(cls, path_or_config: str | os.PathLike[str] | RobotConfig) -> Robot:
        """Load ``configs/robots/*.yaml`` (or a :class:`RobotConfig`) through xacro."""
        if isinstance(path_or_config, RobotConfig):
            config = path_or_config
        else:
            config = RobotConfig.from_yaml(path_or_config)
        return cls(render_urdf(config), config=config, source=config.source or config.name)

    @classmethod
    def uniform(cls, n: int, **kwargs: Any) -> Robot:
        """N identical slender rods: see :meth:`RobotConfig.uniform`."""
        return cls.from_config(RobotConfig.uniform(n, **kwargs))

    @overload
    @classmethod
    def from_urdf(
        cls,
        path_or_xml: str | os.PathLike[str],
        passive_joint: str | None = None,
        ee_frame: str | None = None,
    ) -> Robot: ...

    @overload
    @classmethod
    def from_urdf(
        cls,
        path_or_xml: str | os.PathLike[str],
        passive_joint: str | None = None,
        ee_frame: str | None = None,
        *,
        base: str,
        passive_joints: Sequence[str] | None = None,
        task_dim: int | None = None,
        base_mass: float | None = None,
        base_inertia: Any = None,
        base_com: Any = None,
        package_dirs: Sequence[str] = (),
    ) -> Robot | CyclicRobotModel: ...

    @classmethod
    def from_urdf(
        cls,
        path_or_xml: str | os.PathLike[str],
        passive_joint: str | None = None,
        ee_frame: str | None = None,
        *,
        base: str = "fixed",
        passive_joints: Sequence[str] | None = None,
        task_dim: int | None = None,
        base_mass: float | None = None,
        base_inertia: Any = None,
        base_com: Any = None,
        package_dirs: Sequence[str] = (),
    ) -> Robot | CyclicRobotModel:
        """Load a URDF file or XML text.

        With ``base="fixed"`` and at most one passive joint this is a PA^(N-1) arm, a
        :class:`Robot` (as before). Any other combination (``base="planar"`` or
        ``"free"``, or several passive joints) returns a
        :class:`~pa_osc.core.cyclic_model.CyclicRobotModel` (docs/mathematics.md,
        "Cyclic passive coordinates").

        Args:
            path_or_xml: a path to a ``.urdf`` file, or the XML text itself.
            passive_joint: name of the passive joint; by default the one joint whose
                ``<limit effort>`` is 0.
            ee_frame: end-effector frame; by default ``ee`` if present, else the
                last frame of the chain (cyclic: ``ee``, ``tool0`` or the last frame).
            base: ``"fixed"``, ``"planar"`` or ``"free"``: the root joint.
            passive_joints: names of passive joints (a cyclic robot; the base's
                coordinates are passive too).
            task_dim: 2 or 3 (cyclic robots; default 2 for planar, 3 otherwise).
            base_mass: the satellite body's mass [kg], added to the root body.
            base_inertia: its inertia [kg·m²] (a number, 3 moments or 3×3).
            base_com: its centre of mass in the root frame [m].
            package_dirs: folders holding the ``package://`` meshes (for viewers).

        Raises:
            ModelError: the path or text is empty, a folder, unreadable, or not a
                valid URDF for the combination; the message names the cause and the fix.
        """
        passive = list(passive_joints or [])
        if passive_joint is not None and passive_joints is not None:
            raise ModelError("give passive_joint or passive_joints, not both")
        if base == "fixed" and len(passive) <= 1 and base_mass is None:
            urdf, source = cls._read_urdf(path_or_xml)
            name = passive[0] if passive else passive_joint
            return cls(urdf, passive_joint=name, ee_frame=ee_frame, source=source)
        if passive_joint is not None:
            passive = [passive_joint]
        urdf, source = cls._read_urdf(path_or_xml)
        path = None if source == "URDF" else source
        dirs = tuple(package_dirs) or ((str(Path(path).parent),) if path else ())
        return CyclicRobotModel(
            urdf,
            base=base,
            passive_joints=passive,
            ee_frame=ee_frame,
            task_dim=task_dim,
            base_mass=base_mass,
            base_inertia=base_inertia,
            base_com=base_com,
            source=source,
            urdf_path=path,
            package_dirs=dirs,
        )

    @staticmethod
    def _read_urdf(path_or_xml: str | os.PathLike[str]) -> tuple[str, str]:
        """(URDF text, source name) from a path or the XML itself."""
        text = str(path_or_xml)
        if not text.strip():
            raise ModelError("empty path or text: give a URDF file or its XML")
        if text.lstrip().startswith("<"):
            return text, "URDF"
        path = Path(text)
        return read_text(path, what="URDF file (or give its XML)", error=ModelError), str(path)
