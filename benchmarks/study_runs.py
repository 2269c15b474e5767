"""The runs of the identification study on a rig's emulated twin.

Each step is what a rig builder runs by hand: ``pa-osc rig excite`` (as a subprocess,
through the CLI's safety path and preflight), the fit of ``pa-osc rig identify`` (the
library calls the command makes), ``rig run --task`` tracking and the PD set-point trials
of the convergence table (tests/hardware/test_hardware_convergence.py), all on the lock-stepped
twin, with the error measured on the twin's true angles.
"""

from __future__ import annotations

import copy
import subprocess
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from pa_osc.config.io import load_yaml_mapping
from pa_osc.config.rig import RigConfig, load_rig
from pa_osc.errors import PaOscError

__all__ = [
    "EXACT_COUNTS",
    "TRIALS",
    "Identified",
    "excite",
    "identify_log",
    "rig_variant",
    "stabilize",
    "track",
    "tracking_error",
]

EXACT_COUNTS = 2147483647
"""counts_per_turn of the "noise-free" encoders (2³¹ − 1: 3 nrad a count)."""

TRIALS: tuple[tuple[tuple[float, float, float], tuple[float, float]], ...] = (
    ((1.542, 2.089, 0.906), (-0.3754, 0.1227)),
    ((-2.869, 0.546, -1.163), (-0.4363, -0.2705)),
    ((2.605, -0.891, 0.387), (-0.3559, 0.2536)),
    ((-2.071, -0.472, -1.855), (-0.2548, -0.188)),
    ((1.419, 1.335, -1.001), (-0.232, 0.4272)),
    ((2.669, -0.45, 1.475), (-0.4221, 0.226)),
    ((1.496, 1.899, 2.175), (-0.1167, -0.0725)),
    ((0.38, -1.576, -2.016), (0.0151, -0.0402)),
    ((-2.635, 1.556, -1.011), (-0.0736, -0.4226)),
    ((1.948, -1.896, 1.219), (0.1076, 0.3397)),
    ((0.35, 1.96, 0.553), (0.0542, 0.2562)),
    ((2.044, -1.174, -1.486), (0.0637, 0.2393)),
    ((-0.068, -2.01, 1.378), (0.1757, -0.284)),
    ((2.863, -1.657, 2.0), (-0.0699, 0.315)),
    ((0.983, -0.73, -0.624), (0.303, 0.1307)),
    ((0.74, 1.339, -1.418), (0.2375, 0.3948)),
    ((1.246, -1.426, 1.718), (0.2645, 0.3279)),
    ((2.513, -1.958, -1.898), (0.0704, 0.092)),
    ((1.955, -0.516, -1.154), (-0.006, 0.5108)),
    ((2.094, 1.426, 0.824), (-0.3021, 0.0757)),
)
"""The 20 (q0 [rad], target [m]) pairs of the rig convergence table (PA² rig)."""


def rig_variant(
    rig: Path,
    out: Path,
    *,
    robot: Path | None = None,
    exact_encoders: bool = False,
    compensate: bool | None = None,
) -> Path:
    """A copy of the rig config ``rig`` written to ``out``, with its paths made absolute.

    Args:
        robot: the controller's robot config instead of the rig's (the twin's true plant
            stays ``emulator.plant``; without one, the rig's robot becomes the plant).
        exact_encoders: encoders of :data:`EXACT_COUNTS` counts and no latencies.
        compensate: ``controller.friction_compensation`` (None: as in ``rig``).
    """
    data = copy.deepcopy(dict(load_yaml_mapping(rig)))
    base = rig.resolve().parent
    data["robot"] = str((base / data["robot"]).resolve())
    emulator = dict(data.get("emulator") or {})
    plant = emulator.get("plant")
    emulator["plant"] = str((base / plant).resolve()) if plant else data["robot"]
    if robot is not None:
        data["robot"] = str(robot.resolve())
    if exact_encoders:
        for joint in data["joints"].values():
            joint["encoder"]["counts_per_turn"] = EXACT_COUNTS
        emulator["encoder_latency"] = emulator["command_latency"] = 0.0
    data["emulator"] = emulator
    if compensate is not None:
        data["controller"] = {**data["controller"], "friction_compensation": compensate}
    out.write_text(yaml.safe_dump(data, sort_keys=False))
    load_rig(out)  # refused here, with the cause, rather than in the middle of the study
    return out


def excite(rig: Path, log: Path, duration: float) -> str:
    """``pa-osc rig excite RIG --emulate --stepped --no-realtime``; its output.

    Raises:
        PaOscError: the command failed (its message attached).
    """
    flags = ["--emulate", "--stepped", "--no-realtime", "--duration", f"{duration:g}"]
    command = [sys.executable, "-m", "pa_osc", "rig", "excite", str(rig), *flags, "--log", str(log)]
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise PaOscError(
            f"pa-osc rig excite {rig} failed (exit {done.returncode}): "
            f"{done.stderr.strip() or done.stdout.strip()}"
        )
    return done.stdout


@dataclass(frozen=True)
class Identified:
    """One identification against the truth.

    Attributes:
        names: the base parameters' names, (r,).
        estimate: β̂, (r,).
        truth: the true β, (r,).
        condition: the base regressor's condition number.
        robot: the written robot config (links and friction).
    """

    names: tuple[str, ...]
    estimate: np.ndarray
    truth: np.ndarray
    condition: float
    robot: Path

    def error(self, k: int) -> float:
        """The relative error of β̂_k (absolute, in SI units, where the truth is 0)."""
        truth = float(self.truth[k])
        diff = float(self.estimate[k]) - truth
        return diff / abs(truth) if truth != 0.0 else diff

    def worst(self, prefixes: Sequence[str]) -> float:
        """max |relative error| over the parameters named with one of ``prefixes``."""
        return max(
            abs(self.error(k))
            for k, name in enumerate(self.names)
            if name.split("_")[0] in prefixes and self.truth[k] != 0.0
        )


def identify_log(rig: Path, log: Path, out: Path) -> Identified:
    """``pa-osc rig identify LOG --rig RIG -o OUT`` with its defaults, and the truth.

    Raises:
        PaOscError: the log is refused (too little excitation, no truth recorded, ...).
    """
    from pa_osc.config.outputs import write_with_fallback
    from pa_osc.identification import logs as rig_logs
    from pa_osc.identification.filtering import DEFAULT_CUTOFF
    from pa_osc.identification.fit import identify
    from pa_osc.identification.physical import fit_links
    from pa_osc.identification.report import config_text

    config = load_rig(rig)
    estimate = config.robot.config
    if estimate is None:
        raise PaOscError(f"{rig}: the study needs a rig whose robot is a robot config")
    smoothing = config.emulator.friction_smoothing
    data = rig_logs.read_rig_log(log, "cmd")
    delay = rig_logs.default_delay(config.emulator, emulated=True, timed=data.timed)
    rig_logs.check_robot(data, config.robot.model, str(rig))
    samples = rig_logs.samples(
        data, config.motors, cutoff=DEFAULT_CUTOFF, smoothing=smoothing, delay=delay
    )
    truth = rig_logs.truth_parameters(data.meta, [link.length for link in estimate.links])
    if truth is None:
        raise PaOscError(f"{log}: no true plant recorded; record the log on the emulated twin")
    result = identify(config.robot.model, samples.q, samples.dq, samples.ddq, samples.tau,
                      smoothing=smoothing, sign=samples.sign)  # fmt: skip
    fit = fit_links(result.base, result.estimate, estimate.links)
    write_with_fallback(out, config_text(estimate, fit, result, [str(log)]).encode())
    return Identified(
        result.names, np.asarray(result.estimate), result.base.of(truth), result.condition, out
    )


def _true_error(session: Any, rollout: Any) -> np.ndarray:
    """‖x_des − x_true‖ [m] per step, the tip of the twin's true plant at its true angles."""
    robot = session.twin.plant.robot
    q_true = np.asarray(rollout.extra["q_true"])
    tips = np.array([robot.ee_position(q) for q in q_true])
    return np.asarray(np.linalg.norm(np.asarray(rollout.x_des) - tips, axis=1))


def tracking_error(
    rig: Path, task_file: Path, duration: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(t [s], true tracking error [m]) per step of a ``rig run --task`` on the twin.

    The task file's law and duration (``duration`` overrides it), from the rig's
    ``emulator.q0``, on the lock-stepped twin.

    Raises:
        PaOscError: the run faulted.
    """
    from pa_osc.config.scenario_sections import parse_task
    from pa_osc.hardware.session import open_session

    spec = load_yaml_mapping(task_file)
    task = parse_task(spec["task"], f"{task_file}: task")
    law, seconds = spec.get("law", "id"), float(duration or spec.get("duration", 10.0))
    config: RigConfig = load_rig(rig)
    with open_session(config, emulate=True, stepped=True) as session:
        target = tuple(task.reference(seconds).x)
        result = session.runner.run(target, seconds, task=task, law=law)
        if result.fault is not None:
            raise PaOscError(f"tracking on {rig} faulted: {result.fault}")
        err = _true_error(session, result.rollout)
    return np.asarray(result.rollout.t), err


def track(rig: Path, task_file: Path, duration: float | None = None) -> tuple[float, float]:
    """(RMS, max) [m] of the true tracking error over the last half of
    :func:`tracking_error`'s run."""
    t, err = tracking_error(rig, task_file, duration)
    last = t >= t[-1] / 2
    return float(np.sqrt(np.mean(err[last] ** 2))), float(np.max(err[last]))


def stabilize(rig: Path, trials: Sequence[int], duration: float) -> np.ndarray:
    """The true final error [m] of the PD set-point trials (1-based indices of
    :data:`TRIALS`), ``duration`` [s] each; NaN for a faulted run."""
    from pa_osc.hardware.session import open_session

    config = load_rig(rig)
    errors = []
    for index in trials:
        q0, target = TRIALS[index - 1]
        with open_session(config, emulate=True, stepped=True, q0=q0) as session:
            result = session.runner.run(target, duration)
            tip = session.twin.ee_position()
        errors.append(np.nan if result.fault else float(np.linalg.norm(tip - np.asarray(target))))
    return np.asarray(errors)
