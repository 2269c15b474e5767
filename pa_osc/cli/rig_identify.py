"""``pa-osc rig identify LOG.npz [LOG.npz …] --rig RIG.yaml -o identified.yaml``.

Estimates the arm's base dynamic parameters and its joint friction from rig logs (the
excitation of ``pa-osc rig excite``, or any run that moved every joint), prints the fit
and writes a robot config with physically consistent link parameters and the friction.
Exit 0 when written; 2 on every refused input (a missing or foreign file, a log of
another arm, an unwritable output); 1 when the logs or the fit cannot be trusted (a run a
fault or a signal stopped, too short, too little excitation, a fit that explains too
little of the torque, negative friction, link parameters on their bounds), unless
``--force`` writes it anyway with the warnings in its header. See
docs/identification.md.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from pa_osc.errors import ConfigError

__all__ = ["identify_command", "register_identify"]

# the library's defaults, repeated so that `pa-osc --help` does not load SciPy (a test
# checks that they agree with pa_osc.identification's)
DEFAULT_CUTOFF = 10.0  # filtering.DEFAULT_CUTOFF [Hz]
MAX_CONDITION = 1000.0  # fit.MAX_CONDITION
DEFAULT_BOUND = 0.5  # physical.DEFAULT_BOUND
MAX_RESIDUAL = 0.2  # report.MAX_RESIDUAL
EXIT_REFUSED = 1


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text!r}")
    return value


def _non_negative(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"must be a number ≥ 0, got {text!r}")
    return value


def register_identify(rig_sub: Any) -> None:
    """Add ``identify`` to the ``pa-osc rig`` actions."""
    parser = rig_sub.add_parser(
        "identify",
        help="identify the arm's dynamics and friction from rig logs",
        description="Least squares on the base parameters of Pinocchio's joint-torque "
        "regressor plus viscous and Coulomb friction per joint (the passive joint's zero "
        "torque included); velocities and accelerations by a zero-phase Butterworth "
        "low-pass and central differences. Prints the fit and writes a robot config with "
        "the fitted masses, COMs and inertias (lengths kept) and the friction.",
    )
    parser.add_argument("logs", type=Path, nargs="+", metavar="LOG", help="rig logs (.npz)")
    parser.add_argument("--rig", type=Path, required=True, help="the rig config the logs ran")
    parser.add_argument(
        "-o", "--out", type=Path, required=True, help="the identified robot config (.yaml)"
    )
    parser.add_argument(
        "--cutoff",
        type=_positive,
        default=DEFAULT_CUTOFF,
        help=f"zero-phase low-pass cutoff [Hz] (default {DEFAULT_CUTOFF:g})",
    )
    parser.add_argument(
        "--current",
        choices=("cmd", "meas"),
        default="cmd",
        help="commanded (1 mA steps) or VESC-reported (0.1 A steps) currents (default cmd)",
    )
    parser.add_argument(
        "--delay",
        type=_non_negative,
        help="latency [s] from an angle sample to its torque, or for a log with the real "
        "times from a command's send time to its torque (default: the rig config's "
        "emulator.encoder_latency + emulator.command_latency, or the command latency "
        "alone for a log with the real times; for emulated logs each rounded up to "
        "emulator.physics_dt)",
    )
    parser.add_argument(
        "--coulomb-smoothing",
        type=_non_negative,
        help="v_s [rad/s] of the Coulomb model c·tanh(q̇/v_s), 0 for sign "
        "(default: the rig config's emulator.friction.smoothing)",
    )
    parser.add_argument(
        "--max-condition",
        type=_positive,
        default=MAX_CONDITION,
        help=f"refuse logs whose base regressor is worse conditioned (default {MAX_CONDITION:g})",
    )
    parser.add_argument(
        "--bound",
        type=_positive,
        default=DEFAULT_BOUND,
        help="fitted masses and inertias within ±BOUND of the rig's estimate, COMs within "
        f"±BOUND·length (default {DEFAULT_BOUND:g})",
    )
    parser.add_argument(
        "--max-residual",
        type=_positive,
        default=MAX_RESIDUAL,
        help="refuse a fit whose residual torque RMS exceeds this share of a driven joint's "
        f"measured RMS (default {MAX_RESIDUAL:g})",
    )
    parser.add_argument(
        "--force",
        action="store_true",
        help="write the robot config even when the logs or the fit cannot be trusted "
        "(the warnings go into its header)",
    )
    parser.set_defaults(func=identify_command)


def identify_command(args: argparse.Namespace) -> int:
    """``pa-osc rig identify``: fit, print, write the robot config."""
    from pa_osc.config.outputs import check_output, write_with_fallback
    from pa_osc.config.rig import load_rig
    from pa_osc.identification import logs as rig_logs
    from pa_osc.identification.fit import ExcitationError, identify
    from pa_osc.identification.physical import fit_links
    from pa_osc.identification.report import config_text, fit_lines, physical_lines, problems

    out = check_output(
        args.out, what="-o", suffixes=(".yaml", ".yml"), inputs=(args.rig, *args.logs)
    )
    config = load_rig(args.rig)
    estimate = config.robot.config
    if estimate is None:
        raise ConfigError(
            f"{args.rig}: its robot is a URDF, not a robot config; identification writes a "
            "robot config, so give the rig a `robot: ROBOT.yaml`"
        )
    if not 0 < args.bound < 1:
        raise ConfigError(f"--bound {args.bound:g} must lie in (0, 1), e.g. 0.5 for ±50 %")
    smoothing = (
        config.emulator.friction_smoothing
        if args.coulomb_smoothing is None
        else args.coulomb_smoothing
    )
    model = config.robot.model
    lengths = [link.length for link in estimate.links]
    logs = [rig_logs.read_rig_log(path, args.current) for path in args.logs]
    for log in logs:
        rig_logs.check_robot(log, model, str(args.rig))
    warnings = rig_logs.log_problems(logs)
    if warnings and not args.force:
        return _refuse(warnings)
    delay = args.delay
    if delay is None:
        emulated = all(log.meta.get("emulated") for log in logs)
        if len({log.timed for log in logs}) > 1:
            raise ConfigError(
                "some logs carry the real sample and send times and some do not, so no "
                "one --delay suits them; identify them apart, or give --delay"
            )
        delay = rig_logs.default_delay(config.emulator, emulated, logs[0].timed)
    parts, truths = [], []
    for log in logs:
        parts.append(
            rig_logs.samples(
                log, config.motors, cutoff=args.cutoff, smoothing=smoothing, delay=delay
            )
        )
        truths.append(rig_logs.truth_parameters(log.meta, lengths))
    data = rig_logs.stack(parts)
    print(
        f"zero-phase Butterworth (order 4) at {args.cutoff:g} Hz; torque {1e3 * delay:g} ms "
        f"after its angle; {args.current} currents; Coulomb c·tanh(q̇ / {smoothing:g} rad/s)"
    )
    try:  # with --force only a rank-deficient regressor stops the fit
        result = identify(
            model,
            data.q,
            data.dq,
            data.ddq,
            data.tau,
            smoothing=smoothing,
            max_condition=_LARGEST if args.force else args.max_condition,
            sign=data.sign,
        )
    except ExcitationError as exc:
        return _refuse([*warnings, str(exc)])
    truth = (
        truths[0]
        if truths[0] is not None and all(t is not None and (t == truths[0]).all() for t in truths)
        else None
    )
    base_truth = result.base.of(truth) if truth is not None else None
    if base_truth is not None:
        note = _length_note(rig_logs.truth_lengths(logs[0].meta), lengths)
        if note:
            print(note)
    for line in fit_lines(result, base_truth):
        print(line)
    fit = fit_links(result.base, result.estimate, estimate.links, bound=args.bound)
    for line in physical_lines(fit):
        print(line)
    warnings += problems(
        result,
        fit,
        max_condition=args.max_condition,
        max_residual=args.max_residual,
        bound=args.bound,
    )
    if warnings and not args.force:
        return _refuse(warnings)
    for warning in warnings:
        print(f"WARNING (--force): {warning}")
    text = config_text(estimate, fit, result, [str(p) for p in args.logs], warnings)
    written = write_with_fallback(out, text.encode())
    if not written.fell_back:  # a fallback is reported by pa_osc.cli.main
        print(f"wrote {written.path}")
    return 0


_LARGEST = sys.float_info.max
"""The condition limit under --force: only an infinite one (rank deficient) refuses."""


def _refuse(warnings: list[str]) -> int:
    """Print why nothing was written (each cause with its fix) and return exit code 1."""
    print(
        "pa-osc rig identify: refused, nothing written: "
        + ("; ".join(warnings) if len(warnings) == 1 else "")
        + "".join(f"\n  - {w}" for w in warnings if len(warnings) > 1)
        + "\n(give --force to write it anyway, with these warnings in its header)",
        file=sys.stderr,
    )
    return EXIT_REFUSED


def _length_note(true: list[float] | None, lengths: list[float]) -> str | None:
    """A note when the twin's true link lengths differ from the model's (None if equal)."""
    if true is None or len(true) != len(lengths):
        return None
    gap = max(abs(a - b) for a, b in zip(true, lengths, strict=True))
    if gap <= 1e-9:
        return None
    return (
        f"note: link lengths are taken as known (the model's {', '.join(f'{v:g}' for v in lengths)}"
        f" m); the truth's ({', '.join(f'{v:g}' for v in true)} m) differ by up to "
        f"{1e3 * gap:.3g} mm, so the inertial errors vs truth include that"
    )
