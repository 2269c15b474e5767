"""``python -m benchmarks.identification_study``: identification on the twin, side by side.

On a rig's emulated twin (default ``configs/rigs/pa2_rig_twin.yaml``, whose true plant is
off from the estimate by up to ±20 % and has friction):

1. ``rig excite`` twice, with noise-free encoders (2³¹ counts, no latency) and with the
   twin's own (14-bit, 0.5 ms old, 0.2 ms command latency), then ``rig identify`` on each:
   the base parameters' and the friction's errors against the truth;
2. ID tracking of a task file (default ``configs/tasks/pa2_rig_sinusoid.yaml``) with the
   estimated, the identified (14-bit) and the true model: RMS and max of the true
   tracking error over the run's last half;
3. PD stabilization over the convergence table's trials (:data:`~benchmarks.study_runs.TRIALS`)
   with the estimated model, and with the identified one without and with friction
   compensation: median and max of the true final error, the count below 3 mm.

Prints the result as Markdown tables. ``--quick``: shorter runs and trials 1 and 4 only
(a smoke test, not the numbers). See docs/identification.md.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from benchmarks.study_runs import (
    TRIALS,
    Identified,
    excite,
    identify_log,
    rig_variant,
    stabilize,
    track,
)
from pa_osc.errors import PaOscError

__all__ = [
    "COMPENSATED",
    "PAPER_ERROR",
    "QUICK",
    "StudyOptions",
    "StudyResult",
    "format_study",
    "main",
    "run_study",
]

_ROOT = Path(__file__).resolve().parents[1]
PAPER_ERROR = 3e-3
"""The paper's rig final error [m] (~3 mm), the bar of the PD trials."""


@dataclass(frozen=True)
class StudyOptions:
    """What the study runs.

    Attributes:
        rig: the twin's rig config (its robot: the estimate; ``emulator.plant``: the truth).
        task: the tracking task file.
        excite_duration: ``rig excite --duration`` [s].
        track_duration: the tracking run [s] (None: the task file's).
        trials: the PD trials (1-based indices of ``TRIALS``).
        trial_duration: each PD trial [s].
    """

    rig: Path = _ROOT / "configs" / "rigs" / "pa2_rig_twin.yaml"
    task: Path = _ROOT / "configs" / "tasks" / "pa2_rig_sinusoid.yaml"
    excite_duration: float = 20.0
    track_duration: float | None = None
    trials: tuple[int, ...] = tuple(range(1, len(TRIALS) + 1))
    trial_duration: float = 5.0


COMPENSATED = " + friction compensation"
QUICK = {"excite_duration": 9.0, "track_duration": 4.0, "trials": (1, 4), "trial_duration": 3.0}


@dataclass(frozen=True)
class StudyResult:
    """The study's numbers.

    Attributes:
        identified: ``{"noise-free": ..., "14-bit": ...}`` identifications.
        tracking: ``{model: (RMS, max)}`` [m] for "estimated", "identified", "true", and
            the last two with :data:`COMPENSATED` (their friction fed forward).
        stabilization: ``{case: final errors [m]}`` per PD trial.
        options: what ran; elapsed: wall time [s].
    """

    identified: dict[str, Identified]
    tracking: dict[str, tuple[float, float]]
    stabilization: dict[str, np.ndarray]
    options: StudyOptions
    elapsed: float


def run_study(
    options: StudyOptions, workdir: Path, out: Callable[[str], None] = print
) -> StudyResult:
    """Run the study's three parts in ``workdir`` (rig variants, logs, identified configs).

    Raises:
        PaOscError: a step failed (a refused excitation or log, a faulted run).
    """
    start = time.perf_counter()
    rig = options.rig
    plant = _plant(rig)
    identified = {}
    for name, exact in (("noise-free", True), ("14-bit", False)):
        variant = rig_variant(rig, workdir / f"rig_{_slug(name)}.yaml", exact_encoders=exact)
        log = workdir / f"excite_{_slug(name)}.npz"
        out(f"[{time.perf_counter() - start:5.0f} s] rig excite ({name} encoders) ...")
        excite(variant, log, options.excite_duration)
        identified[name] = identify_log(variant, log, workdir / f"identified_{_slug(name)}.yaml")
    models = {"estimated": None, "identified": identified["14-bit"].robot, "true": plant}
    tracking = {}
    for compensate in (False, True):
        for name, robot in models.items():
            if compensate and robot is None:
                continue  # the estimate has no friction to compensate
            label = name + (COMPENSATED if compensate else "")
            out(f"[{time.perf_counter() - start:5.0f} s] tracking with the {label} model ...")
            variant = rig_variant(
                rig, workdir / f"rig_track_{_slug(label)}.yaml", robot=robot, compensate=compensate
            )
            tracking[label] = track(variant, options.task, options.track_duration)
    cases = {
        "estimated, no compensation": (None, False),
        "identified, no compensation": (models["identified"], False),
        "identified, compensation": (models["identified"], True),
    }
    stabilization = {}
    for name, (robot, compensate) in cases.items():
        out(f"[{time.perf_counter() - start:5.0f} s] PD trials, {name} ...")
        variant = rig_variant(
            rig, workdir / f"rig_pd_{_slug(name)}.yaml", robot=robot, compensate=compensate
        )
        stabilization[name] = stabilize(variant, options.trials, options.trial_duration)
    return StudyResult(identified, tracking, stabilization, options, time.perf_counter() - start)


def _slug(name: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in name)


def _plant(rig: Path) -> Path:
    from pa_osc.config.io import load_yaml_mapping

    emulator = load_yaml_mapping(rig).get("emulator") or {}
    if not emulator.get("plant"):
        raise PaOscError(
            f"{rig}: no emulator.plant; the study needs a twin whose true plant differs from "
            "the model (e.g. configs/rigs/pa2_rig_twin.yaml)"
        )
    return (rig.resolve().parent / emulator["plant"]).resolve()


def _error(value: float, truth: float) -> str:
    return f"{100 * value:+.2f} %" if truth != 0.0 else f"{value:+.1e} (true 0)"


def format_study(result: StudyResult) -> str:
    """The study as Markdown: identification, tracking, stabilization."""
    o = result.options
    free, bits = result.identified["noise-free"], result.identified["14-bit"]
    lines = [
        f"Identification (`rig excite` {o.excite_duration:g} s on the twin, `rig identify` "
        f"defaults; condition number {free.condition:.3g} / {bits.condition:.3g}):",
        "",
        "| base parameter | true | error, noise-free encoders | error, 14-bit + latency |",
        "|---|---|---|---|",
    ]
    for k, name in enumerate(free.names):
        truth = float(free.truth[k])
        lines.append(
            f"| `{name}` | {truth:.4g} | {_error(free.error(k), truth)} "
            f"| {_error(bits.error(k), truth)} |"
        )
    inertial, friction = ("Izz", "mx", "my"), ("fv", "fc")
    lines += [
        f"| **largest, inertial** | | {100 * free.worst(inertial):.2f} % "
        f"| {100 * bits.worst(inertial):.2f} % |",
        f"| **largest, friction** | | {100 * free.worst(friction):.2f} % "
        f"| {100 * bits.worst(friction):.2f} % |",
        "",
        f"ID tracking of `{o.task.name}` (true error over the last half of the run):",
        "",
        "| model | RMS [mm] | max [mm] | RMS / true model's |",
        "|---|---|---|---|",
    ]
    for name, (rms, peak) in result.tracking.items():
        true_rms = result.tracking["true" + (COMPENSATED if COMPENSATED in name else "")][0]
        lines.append(f"| {name} | {1e3 * rms:.3f} | {1e3 * peak:.3f} | {rms / true_rms:.2f} |")
    lines += [
        "",
        f"PD stabilization, {len(o.trials)} trials of {o.trial_duration:g} s (true final error):",
        "",
        "| model | median [mm] | max [mm] | below 3 mm |",
        "|---|---|---|---|",
    ]
    for name, errors in result.stabilization.items():
        e = 1e3 * errors
        below = int(np.sum(errors < PAPER_ERROR))
        lines.append(f"| {name} | {np.nanmedian(e):.2f} | {np.nanmax(e):.2f} | {below}/{len(e)} |")
    lines += ["", "per trial [mm]:", ""]
    lines.append("| trial | " + " | ".join(str(i) for i in o.trials) + " |")
    lines.append("|---|" + "---|" * len(o.trials))
    for name, errors in result.stabilization.items():
        lines.append(f"| {name} | " + " | ".join(f"{1e3 * v:.2f}" for v in errors) + " |")
    lines += ["", f"({result.elapsed:.0f} s)"]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the study and print its tables; 0 on success, 2 on a refused step."""
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.identification_study",
        description="excite → identify → tracking and PD stabilization on the twin, "
        "with the estimated, identified and true models, as Markdown tables",
    )
    defaults = StudyOptions()
    parser.add_argument("--rig", type=Path, default=defaults.rig, help="the twin's rig config")
    parser.add_argument("--task", type=Path, default=defaults.task, help="the tracking task")
    parser.add_argument("--quick", action="store_true", help="short runs, trials 1 and 4")
    parser.add_argument("--workdir", type=Path, help="keep the logs and configs here")
    args = parser.parse_args(argv)
    extra = QUICK if args.quick else {}
    options = StudyOptions(rig=args.rig, task=args.task, **extra)  # type: ignore[arg-type]
    try:
        if args.workdir is not None:
            args.workdir.mkdir(parents=True, exist_ok=True)
            result = run_study(options, args.workdir, out=_stderr)
        else:
            with tempfile.TemporaryDirectory(prefix="pa_osc_study_") as tmp:
                result = run_study(options, Path(tmp), out=_stderr)
    except PaOscError as exc:
        print(f"identification_study: {exc}", file=sys.stderr)
        return 2
    print(format_study(result))
    return 0


def _stderr(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


if __name__ == "__main__":
    raise SystemExit(main())
