"""The preflight side of ``pa-osc rig``: the requested task, ``rig plan``, and the refusal.

* :func:`requested_task` turns ``--target X,Y`` or ``--task FILE.yaml`` into a task and a law.
* :func:`preflight` plans the run from the measured start; a refusal is printed as lines
  beginning ``preflight:`` and the caller exits :data:`~pa_osc.hardware.planning.EXIT_REFUSED`.
* :func:`plan_command` is ``pa-osc rig plan``: only the preflight, from ``--q0`` or the
  twin's default pose, and the planned run drawn (``--figure``, ``--html``).

A task file holds a scenario ``task:`` section (``setpoint``, ``sinusoid``, ``waypoints``;
docs/scenarios.md) and optionally ``law: pd | id`` and ``duration`` [s]; a bare task
mapping (``type: …``) is accepted too.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from pa_osc.errors import ConfigError

__all__ = ["plan_command", "preflight", "requested_task", "tracking_line"]

_TASK_FILE_KEYS = ("task", "law", "duration", "description")


def load_task_file(path: Path) -> tuple[Any, str | None, float | None]:
    """(task, law or None, duration or None) from a task YAML file."""
    from pa_osc.config.io import load_yaml_mapping
    from pa_osc.config.scenario_sections import parse_task
    from pa_osc.hardware.preflight_model import LAWS

    data = load_yaml_mapping(path)
    if "task" not in data and "type" not in data:
        raise ConfigError(
            f"{path}: a task file needs a task: section (type setpoint, sinusoid or "
            "waypoints), e.g. configs/tasks/pa2_rig_sinusoid.yaml"
        )
    if "task" not in data:
        return parse_task(data, f"{path}"), None, None
    unknown = sorted(set(data) - set(_TASK_FILE_KEYS))
    if unknown:
        raise ConfigError(
            f"{path}: unknown key(s) {', '.join(unknown)}; a task file has "
            f"{', '.join(_TASK_FILE_KEYS)}"
        )
    law = data.get("law")
    if law is not None and law not in LAWS:
        raise ConfigError(f"{path}: law {law!r} is not one of {', '.join(LAWS)}; give one of them")
    duration = data.get("duration")
    if duration is not None and not (isinstance(duration, (int, float)) and duration > 0):
        raise ConfigError(f"{path}: duration must be a positive number of seconds")
    return parse_task(data["task"], f"{path}: task"), law, duration


def requested_task(args: argparse.Namespace, config: Any) -> tuple[Any, str, float]:
    """(task, law, duration) from ``--target`` / ``--task``, ``--law``, ``--duration``.

    Raises:
        ConfigError: neither or both of --target and --task, or a bad task file.
        TargetError: the task leaves the workspace annulus.
    """
    import numpy as np

    from pa_osc.core.tasks import SetPoint, check_reachable

    if (args.target is None) == (args.task is None):
        raise ConfigError("give either --target X,Y or --task FILE.yaml (one of them)")
    law, duration = args.law, args.duration
    if args.task is not None:
        task, file_law, file_duration = load_task_file(args.task)
        law = law or file_law
        duration = duration or file_duration
    else:
        task = SetPoint(np.asarray(args.target, dtype=float))
    duration = duration or 10.0
    check_reachable(task, config.robot.reach(), duration)
    return task, law or "pd", float(duration)


def preflight(config: Any, q0: Any, task: Any, duration: float, law: str, **kw: Any) -> Any:
    """:func:`~pa_osc.hardware.planning.plan_run`, its note printed; the :class:`Plan`."""
    from pa_osc.hardware.planning import plan_run

    plan = plan_run(config, q0, task, duration, law=law, **kw)
    v = plan.accepted
    if v is not None:
        print(
            f"preflight: OK in {plan.elapsed:.2f} s ({plan.checked} model run(s)): the model "
            f"ends {v.final_error * 1e3:.1f} mm from the target (tolerance "
            f"{config.preflight.tolerance * 1e3:g} mm), peak torque {v.peak_torque * 100:.0f} % "
            "of the box"
        )
        if not v.task.is_setpoint:
            print(
                f"preflight: tracking error over the last half {v.max_error_last_half * 1e3:.1f} "
                "mm at most (model)"
            )
        if plan.note:
            print(f"preflight: {plan.note}")
    return plan


def plan_command(args: argparse.Namespace) -> int:
    """``pa-osc rig plan``: preflight only, from ``--q0`` or the twin's pose; draw the run."""
    import numpy as np

    from pa_osc.config.outputs import check_output
    from pa_osc.config.rig import load_rig
    from pa_osc.hardware.planning import EXIT_REFUSED

    config = load_rig(args.config)
    if args.q0 is not None and len(args.q0) != config.n:
        raise ConfigError(f"--q0 needs {config.n} joint angles, got {len(args.q0)}")
    for path, suffixes in ((args.figure, (".png", ".svg", ".pdf")), (args.html, (".html",))):
        if path is not None:
            check_output(path, what="--figure" if suffixes[0] == ".png" else "--html",
                         suffixes=suffixes)  # fmt: skip
    task, law, duration = requested_task(args, config)
    q0 = np.asarray(args.q0 if args.q0 is not None else config.emulator.q0, dtype=float)
    plan = preflight(config, q0, task, duration, law, record=True)
    if not plan.ok:
        print(plan.refusal(), file=sys.stderr)
        return EXIT_REFUSED
    rollout: Any = plan.accepted.rollout if plan.accepted is not None else None
    if args.figure is not None:
        from pa_osc.viz import plot_rollout

        plot_rollout(rollout, args.figure, title=f"planned run on {config.source}")
        print(f"figure written to {args.figure}")
    if args.html is not None:
        from pa_osc.viz import write_replay_html

        write_replay_html(rollout, args.html, robot=config.robot)
        print(f"replay written to {args.html}")
    return 0


def tracking_line(rollout: Any) -> str:
    """``tracking error over the last half: max … rms …`` of a run's log ("" if empty)."""
    import numpy as np

    if len(rollout) < 2:
        return ""
    half = np.asarray(rollout.err[len(rollout) // 2 :], dtype=float)
    return (
        f"tracking error over the last half ({float(rollout.t[len(rollout) // 2]):.1f} s on): "
        f"max {float(np.max(half)) * 1e3:.2f} mm, "
        f"rms {float(np.sqrt(np.mean(half**2))) * 1e3:.2f} mm"
    )
