"""``pa-osc rig excite``: a run designed for identification, through the safety path of ``rig run``.

``pa-osc rig excite RIG.yaml --duration S --log excite.npz [--emulate [--stepped]]
[--period P] [--harmonics K] [--bandwidth B] [--seed N]``: open the rig (or its twin), run
the pre-flight device check, read the start from the encoders, design windowed Fourier
references on the active joints (:mod:`pa_osc.hardware.excitation_plan`) that pass the
model preflight inside the envelope and the torque box, print the regressor's condition
number along the planned run, then track them with the joint-space PD in the rig loop
(:meth:`pa_osc.hardware.loop.RigRunner.run`: staleness, envelope, signals, zero current
first on any fault, the log journaled and saved atomically). The log is a rig log
(:mod:`pa_osc.hardware.rig_log`) with ``meta["excitation"]`` (the reference and the
gains); ``pa-osc rig identify`` reads it. Exit codes as ``rig run`` (3: refused by
preflight, nothing was commanded).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from pa_osc.cli.arguments import bounded_float, bounded_int
from pa_osc.cli.rig_args import add_bus, add_emulation, seconds

__all__ = ["excite_command", "register"]


def register(rig_sub: Any) -> None:
    """Add ``rig excite`` to the ``rig`` subcommands."""
    excite = rig_sub.add_parser(
        "excite",
        help="run a trajectory designed for identification and log it",
        description="Periodic joint-space references (windowed Fourier series, Swevers) on the "
        "active joints, tracked by a joint-space PD, chosen inside the safety envelope and "
        "torque box by the model preflight; prints the regressor's condition number. Same "
        "safety path as `rig run`. The log feeds `pa-osc rig identify`.",
    )
    add_bus(excite)
    excite.add_argument("--duration", type=seconds, required=True, help="run length [s] (e.g. 20)")
    excite.add_argument("--log", type=Path, help="log file (.npz; default rig-excite-<time>.npz)")
    excite.add_argument(
        "--period",
        type=bounded_float(0.0, "the fundamental's period in [s]"),
        default=3.0,
        help="period of the fundamental [s] (default 3)",
    )
    excite.add_argument(
        "--harmonics",
        type=bounded_int(1, "harmonics per active joint"),
        default=3,
        help="harmonics per active joint (default 3; disjoint between joints)",
    )
    excite.add_argument(
        "--bandwidth",
        type=bounded_float(0.0, "the joint PD's bandwidth in [Hz]"),
        default=4.0,
        help="the joint PD's bandwidth [Hz] (default 4: Kp = M_jj ω², Kd = 2 ω M_jj)",
    )
    excite.add_argument(
        "--seed", type=bounded_int(0, "the phases' seed"), default=0, help="phases' seed"
    )
    excite.add_argument(
        "--skip-check", action="store_true", help="skip the pre-flight check before running"
    )
    excite.add_argument(
        "--no-realtime", action="store_true", help="do not ask for real-time scheduling"
    )
    add_emulation(excite)
    excite.set_defaults(func=excite_command)


def excite_command(args: argparse.Namespace) -> int:
    """``pa-osc rig excite``: check, plan, run, report; the exit code says how it ended."""
    from pa_osc.cli.rig import _load, _stopped, report_end
    from pa_osc.hardware.preflight import check_duration
    from pa_osc.hardware.rig_log import check_log_path
    from pa_osc.signals import StopSignal, stop_on_signals

    config = _load(args)
    check_duration(config, args.duration)
    log = check_log_path(args.log or Path(time.strftime("rig-excite-%Y%m%d-%H%M%S.npz")))
    with stop_on_signals() as scope:
        try:
            result = _excite(args, config, log, scope)
        except StopSignal as stop:
            return _stopped(stop.signum, "before the run")
    if isinstance(result, int):
        return result
    print(result.timing.summary())
    where = f"log saved to {result.log_path}" if result.log_path else "NO LOG SAVED"
    print(f"{tracking(result.rollout)}; {where}")
    return report_end(result, "excite")


def tracking(rollout: Any) -> str:
    """``joint tracking RMS …``: how the active joints followed their references."""
    import numpy as np

    meta = rollout.meta.get("excitation")
    if not len(rollout) or not meta:
        return "no steps logged"
    from pa_osc.hardware.excitation import FourierExcitation

    spec = {k: meta[k] for k in ("start", "period", "duration", "ramp")}
    reference = FourierExcitation(
        amplitudes=tuple(map(tuple, meta["amplitudes"])),
        phases=tuple(map(tuple, meta["phases"])),
        **spec,
    )
    q_d = reference.reference(np.asarray(rollout.t))[0]
    rms = np.sqrt(np.mean((q_d - np.asarray(rollout.q)[:, 1:]) ** 2, axis=0))
    travel = np.ptp(np.asarray(rollout.q), axis=0)
    return (
        "joint tracking RMS ["
        + ", ".join(f"{v * 1e3:.1f}" for v in rms)
        + "] mrad (active joints); travel ["
        + ", ".join(f"{v:.2f}" for v in travel)
        + "] rad (all joints)"
    )


def _excite(args: argparse.Namespace, config: Any, log: Path, scope: Any) -> Any:
    """Open the session, check, plan, run; an int is an early exit code."""
    from pa_osc.cli.rig import _session, catch_up, preflight_check, start_pose
    from pa_osc.hardware.excitation_plan import plan_excitation
    from pa_osc.hardware.planning import EXIT_REFUSED

    with _session(args, config) as session:
        refused = preflight_check(session, args, "excite")
        if refused is not None:
            return refused
        q0 = start_pose(session, config)
        plan = plan_excitation(
            config, q0, args.duration, period=args.period, harmonics=args.harmonics,
            bandwidth=args.bandwidth, seed=args.seed,
        )  # fmt: skip
        if not plan.ok:
            print(f"preflight: refused the excitation: {plan.reason}", file=sys.stderr)
            return EXIT_REFUSED
        print(describe(plan, config))
        catch_up(session, plan.elapsed)
        excitation = plan.excitation
        assert excitation is not None
        meta = {
            "emulated": bool(args.emulate),
            "law": "joint_pd",
            "excitation": excitation.as_dict(),
            "joint_kp": plan.kp.tolist(),
            "joint_kd": plan.kd.tolist(),
            "condition_number": plan.condition,
        }
        target = tuple(config.robot.ee_position(q0))
        result = session.runner.run(
            target,
            args.duration,
            log_path=log,
            meta=meta,
            realtime_priority=not args.no_realtime,
            controller=plan.controller(config),
        )
        scope.deferring += 1
    return result


def describe(plan: Any, config: Any) -> str:
    """What the plan is: the preflight, the amplitudes, the gains and the condition number."""
    v = plan.verdict
    excitation = plan.excitation
    assert v is not None and excitation is not None  # an accepted plan
    amplitude = [sum(row) for row in excitation.amplitudes]
    names = [j.name for j in config.joints[1:]]
    return "\n".join(
        [
            f"preflight: OK in {plan.elapsed:.2f} s ({plan.checked} model run(s)): peak "
            f"torque {v.peak_torque * 100:.0f} % of the box, the envelope kept",
            f"excitation: period {excitation.period:g} s, ramps {excitation.ramp:g} s, "
            + ", ".join(f"{n} ±{a:.2f} rad" for n, a in zip(names, amplitude, strict=True))
            + f" ({plan.scale * 100:.0f} % of the room); joint PD Kp ["
            + ", ".join(f"{k:.3g}" for k in plan.kp)
            + "] N·m/rad, Kd ["
            + ", ".join(f"{k:.3g}" for k in plan.kd)
            + "] N·m·s/rad",
            f"regressor condition number {plan.condition:.3g} over {plan.base_count} base "
            "columns along the planned run (model; inertial + viscous + Coulomb columns "
            "scaled to unit norm, a simple estimate: `rig identify` computes its own)",
        ]
    )
