"""``pa-osc rig``: run, check and emulate the hardware rig (``configs/rigs/*.yaml``).

* ``pa-osc rig check RIG.yaml [--emulate]`` — read every encoder, ping every motor.
* ``pa-osc rig run RIG.yaml --target X,Y [--duration S] [--bus socketcan|virtual]
  [--log out.npz] [--dry-run] [--emulate [--stepped]]`` — the fixed-rate loop.
* ``pa-osc rig emulate RIG.yaml [--bus …] [--channel …]`` — the emulated rig alone,
  answering on a CAN bus as the VESCs do.
* ``pa-osc rig plan RIG.yaml --target X,Y | --task FILE.yaml [--q0 a,b,c] [--figure F]
  [--html H]`` — the preflight alone, the planned run drawn.
* ``pa-osc rig recover LOG.npz.partial [--out LOG.npz]`` — the rows a crashed run had
  flushed to its journal, as a log.
* ``pa-osc rig excite RIG.yaml --duration S --log excite.npz [--emulate]`` — an
  identification run (:mod:`pa_osc.cli.rig_excite`).

Exit codes: 0 clean, 1 fault (motors stopped, log saved), 2 refused before anything was
commanded (bad arguments or config, unwritable log, failed pre-flight check), 3 refused
by preflight (the run simulated on the model would leave the envelope, stall or end beyond
the tolerance; nothing was commanded), 128 + the
signal number when SIGINT (130, Ctrl-C), SIGTERM (143) or SIGHUP (129) stopped it — each
takes the same path: zero current to every motor, the log saved with the signal in it.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from pa_osc.cli.rig_args import (
    OneLineErrors,
    add_bus,
    add_emulation,
    add_request,
    floats,
    seconds,
    silence,
)
from pa_osc.cli.rig_emulate import emulate_command  # `rig emulate`; it lived here
from pa_osc.cli.rig_excite import register as register_excite
from pa_osc.errors import ConfigError


def register(subparsers: Any) -> None:
    """Add the ``rig`` subcommand with ``run``, ``check`` and ``emulate``."""
    parser = subparsers.add_parser(
        "rig",
        help="drive the hardware rig (or its emulated twin)",
        description="Run the operational-space controller on a PA² rig: VESC motors on CAN, "
        "AS5047D encoders on SPI. See docs/hardware.md.",
    )
    rig_sub = parser.add_subparsers(
        dest="rig_command", metavar="ACTION", required=True, parser_class=OneLineErrors
    )

    run = rig_sub.add_parser(
        "run",
        help="stabilize the end effector at a target",
        description="Fixed-rate loop: sensors → PD law + QP (limits from the rig's envelope) → "
        "currents. Any fault, Ctrl-C, SIGTERM or SIGHUP sends zero current first; the log is "
        "always saved (and flushed to LOG.npz.partial during the run). Negative targets: "
        "--target=-0.1,0.2",
    )
    add_bus(run)
    add_request(run)
    run.add_argument(
        "--no-preflight",
        action="store_true",
        help="do not simulate the run on the model first (a refused run exits 3 otherwise)",
    )
    run.add_argument("--log", type=Path, help="log file (.npz; default rig-run-<time>.npz)")
    run.add_argument(
        "--dry-run", action="store_true", help="read the sensors, print what it would command"
    )
    run.add_argument(
        "--skip-check", action="store_true", help="skip the pre-flight check before running"
    )
    run.add_argument(
        "--no-realtime",
        action="store_true",
        help="do not ask for real-time scheduling (SCHED_FIFO) and locked memory",
    )
    add_emulation(run)
    run.add_argument(
        "--emulate-silence",
        type=silence,
        metavar="TARGET@T",
        help="fault injection: the twin's TARGET (CAN id, 'encoders' or 'all') stops answering "
        "at T seconds",
    )
    run.set_defaults(func=run_command)

    check = rig_sub.add_parser(
        "check", help="pre-flight: read every encoder, ping every motor", description=None
    )
    add_bus(check)
    add_emulation(check)
    check.set_defaults(func=check_command)

    emulate = rig_sub.add_parser(
        "emulate",
        help="run the emulated rig alone on a CAN bus",
        description="The rig twin (plant + friction + 14-bit encoders + VESC nodes) answering "
        "on a CAN bus, e.g. --bus socketcan --channel vcan0 or --bus udp_multicast, until "
        "Ctrl-C or --duration.",
    )
    add_bus(emulate)
    emulate.add_argument("--duration", type=seconds, help="stop after this many seconds")
    emulate.add_argument("--q0", type=floats, help="initial joint angles [rad], a,b,c")
    emulate.add_argument("--no-friction", action="store_true", help="friction-free twin")
    emulate.add_argument(
        "--no-realtime",
        action="store_true",
        help="do not ask for SCHED_FIFO and locked memory (by default the twin's thread asks, "
        "so that a loaded host cannot starve the device, as it cannot starve a real VESC)",
    )
    emulate.set_defaults(func=emulate_command)

    plan = rig_sub.add_parser(
        "plan",
        help="preflight only: simulate the run on the rig's model and draw it",
        description="The preflight of `rig run` without the rig: from --q0 (default the "
        "twin's pose) the run is simulated with the rig's envelope, torque box, loop rate, "
        "gains and friction estimate; a far step is replaced by a minimum-jerk or planned "
        "move when one passes. Exit 0 when it passes, 3 when refused.",
    )
    plan.add_argument("config", type=Path, help="rig config YAML (configs/rigs/*.yaml)")
    add_request(plan)
    plan.add_argument("--q0", type=floats, help="start joint angles [rad], a,b,c")
    plan.add_argument("--figure", type=Path, help="draw the planned run (.png, .svg, .pdf)")
    plan.add_argument("--html", type=Path, help="write an HTML replay of the planned run")
    plan.set_defaults(func=_plan)

    recover = rig_sub.add_parser(
        "recover",
        help="turn the journal of a crashed run (LOG.npz.partial) into a log",
        description="A run flushes its rows to LOG.npz.partial while it records; after a "
        "crash (kill -9, power loss) this writes them as a log that `pa-osc view` replays.",
    )
    recover.add_argument("journal", type=Path, help="the journal (LOG.npz.partial)")
    recover.add_argument("--out", type=Path, help="the log to write (default: LOG.npz)")
    recover.set_defaults(func=recover_command)
    register_excite(rig_sub)
    from pa_osc.cli.rig_identify import register_identify  # pa-osc rig identify

    register_identify(rig_sub)


def _plan(args: argparse.Namespace) -> int:
    from pa_osc.cli.rig_preflight import plan_command

    return plan_command(args)


def _load(args: argparse.Namespace) -> Any:
    from pa_osc.config.rig import load_rig

    return load_rig(args.config)


def _session(args: argparse.Namespace, config: Any) -> Any:
    from pa_osc.hardware.session import open_session

    emulate = bool(getattr(args, "emulate", False))
    if getattr(args, "stepped", False) and not emulate:
        raise ConfigError("--stepped needs --emulate (lock-step runs against the twin only)")
    emulator = config.emulator.without_friction() if getattr(args, "no_friction", False) else None
    if args.q0 is not None and len(args.q0) != config.n:
        raise ConfigError(f"--q0 needs {config.n} joint angles, got {len(args.q0)}")
    return open_session(
        config,
        remote_emulator=bool(getattr(args, "remote_emulator", False)),
        emulate=emulate,
        stepped=bool(getattr(args, "stepped", False)),
        interface=args.bus,
        channel=args.channel,
        q0=args.q0,
        emulator=emulator,
    )


def _stopped(signum: int, when: str) -> int:
    import signal

    print(
        f"pa-osc rig: stopped by {signal.Signals(signum).name} {when}; nothing was commanded",
        file=sys.stderr,
    )
    return 128 + signum


def check_command(args: argparse.Namespace) -> int:
    """``pa-osc rig check``: print one line per device; exit 0 if all answered, else 2."""
    from pa_osc.signals import StopSignal, stop_on_signals

    config = _load(args)
    with stop_on_signals():
        try:
            with _session(args, config) as session:
                report = session.runner.check()
        except StopSignal as stop:
            return _stopped(stop.signum, "during the check")
    for line in report.lines:
        print(line)
    for problem in report.problems:
        print(f"PROBLEM: {problem}", file=sys.stderr)
    print("rig check: OK" if report.ok else f"rig check: {len(report.problems)} problem(s)")
    return 0 if report.ok else 2


def _check_silence(args: argparse.Namespace, config: Any) -> None:
    if args.emulate_silence is None:
        return
    if not args.emulate:
        raise ConfigError("--emulate-silence needs --emulate (it silences the emulated rig)")
    target, _ = args.emulate_silence
    ids = [m.can_id for m in config.motors]
    if isinstance(target, int) and target not in ids:
        raise ConfigError(
            f"--emulate-silence {target}@…: {config.source or 'the rig'} has VESC CAN ids "
            f"{', '.join(map(str, ids))}; give one of them, 'encoders' or 'all'"
        )


def run_command(args: argparse.Namespace) -> int:
    """``pa-osc rig run``: check, run, report; the exit code says how it ended."""
    from pa_osc.cli.rig_preflight import requested_task
    from pa_osc.hardware.preflight import check_duration, check_target
    from pa_osc.hardware.rig_log import check_log_path
    from pa_osc.signals import StopSignal, stop_on_signals

    config = _load(args)
    _check_silence(args, config)
    task, args.law, args.duration = requested_task(args, config)  # before the bus is opened
    args.target = tuple(task.reference(args.duration).x)
    check_target(config, args.target)
    check_duration(config, args.duration)
    args.request = task
    log = check_log_path(args.log or Path(time.strftime("rig-run-%Y%m%d-%H%M%S.npz")))
    with stop_on_signals() as scope:
        try:
            result = _run(args, config, log, scope)
        except StopSignal as stop:  # before the loop: the runner handles its own
            return _stopped(stop.signum, "before the run")
    if isinstance(result, int):
        return result
    print(result.timing.summary())
    where = f"log saved to {result.log_path}" if result.log_path else "NO LOG SAVED"
    print(f"final error {result.final_error():.4g} m (from the encoders); {where}")
    if not args.request.is_setpoint:
        from pa_osc.cli.rig_preflight import tracking_line

        print(tracking_line(result.rollout))
    return report_end(result, "run")


def report_end(result: Any, what: str) -> int:
    """Print the warnings and the fault of a finished rig ``what`` (run, excite); its exit code."""
    if result.log_note:
        print(f"WARNING: {result.log_note}", file=sys.stderr)
    if result.zero_failures:
        print(
            "WARNING: zero current did not reach: " + "; ".join(result.zero_failures),
            file=sys.stderr,
        )
    if result.fault is not None:
        fault = result.fault
        print(
            f"pa-osc rig {what}: FAULT ({fault.kind}) at {fault.device}: {fault}; zero current "
            "was sent to every motor",
            file=sys.stderr,
        )
    return result.exit_code


def _run(args: argparse.Namespace, config: Any, log: Path, scope: Any) -> Any:
    """Open the session, check, run; an int is an early exit code.

    Once the run has returned, later signals are only recorded (``scope``): the motors are
    stopped and the log saved, what is left is closing the bus and the report.
    """
    from pa_osc.hardware.planning import EXIT_REFUSED

    with _session(args, config) as session:
        refused = preflight_check(session, args, "run")
        if refused is not None:
            return refused
        run_task, law = args.request, args.law
        if args.no_preflight:
            print(
                "WARNING: --no-preflight: the run was not simulated on the model first",
                file=sys.stderr,
            )
        elif not args.dry_run:
            plan = _preflight(session, config, run_task, args.duration, law)
            if not plan.ok:
                print(plan.refusal(), file=sys.stderr)
                return EXIT_REFUSED
            run_task, law = plan.accepted.task, plan.accepted.law
        if args.emulate_silence is not None:
            target, when = args.emulate_silence
            session.twin.silence(target, at=session.clock.now() + when)
        mode = "dry run" if args.dry_run else "run"
        where = (
            "emulated rig"
            if args.emulate
            else f"{session.bus.bus.__class__.__name__} ({session.channel or config.bus.channel})"
        )
        print(
            f"rig {mode} on the {where}: target ({args.target[0]:+.4f}, {args.target[1]:+.4f}) m "
            f"for {args.duration:g} s at {config.loop_rate:g} Hz",
            flush=True,
        )
        result = session.runner.run(
            args.target,
            args.duration,
            dry_run=args.dry_run,
            log_path=log,
            meta={"emulated": bool(args.emulate), "law": law},
            realtime_priority=not args.no_realtime,
            task=run_task,
            law=law,
        )
        scope.deferring += 1
    return result


def preflight_check(session: Any, args: argparse.Namespace, command: str) -> int | None:
    """The rig check before motion (unless --skip-check): an exit code if it fails, else None."""
    from pa_osc.signals import StopSignal

    if args.skip_check:
        return None
    try:
        report = session.runner.check(realtime_priority=not args.no_realtime)
    except StopSignal as stop:
        return _stopped(stop.signum, "during the pre-flight check")
    if report.ok:
        return None
    for problem in report.problems:
        print(f"PROBLEM: {problem}", file=sys.stderr)
    print(f"pa-osc rig {command}: pre-flight check failed; nothing was commanded", file=sys.stderr)
    return 2


def _preflight(session: Any, config: Any, task: Any, duration: float, law: str) -> Any:
    """Read the start from the encoders (nothing is commanded) and plan the run from it."""
    from pa_osc.cli.rig_preflight import preflight

    plan = preflight(config, start_pose(session, config), task, duration, law)
    catch_up(session, plan.elapsed)
    return plan


def start_pose(session: Any, config: Any) -> Any:
    """The joint angles [rad] the encoders read now (nothing is commanded)."""
    from pa_osc.hardware.mapping import TurnTracker

    session.bus.poll()  # the newest samples
    reading = session.encoders.read()
    return TurnTracker([j.encoder for j in config.joints]).angles(reading.counts)


def catch_up(session: Any, elapsed: float) -> None:
    """After ``elapsed`` [s] of model runs: let a threaded twin catch up, read fresh frames."""
    if not session.clock.stepped:
        # the model run held the interpreter: a twin in this process (a thread) has to
        # catch up with the wall clock before the loop starts, or the loop starts late
        session.clock.wait_until(session.clock.now() + min(0.5, elapsed))
    session.bus.poll()  # what arrived while the model ran: the loop starts on fresh frames


def recover_command(args: argparse.Namespace) -> int:
    """``pa-osc rig recover``: write the rows of a journal as a log."""
    from pa_osc.config.outputs import check_output
    from pa_osc.hardware.journal import read_journal
    from pa_osc.hardware.rig_log import check_log_path

    name = str(args.journal)
    default = Path(name.removesuffix(".partial")) if name.endswith(".partial") else None
    out = args.out or default
    if out is None:
        raise ConfigError(
            f"{args.journal} does not end in .partial; say where to write: --out LOG.npz"
        )
    check_output(out, what="--out", inputs=(args.journal,))
    check_log_path(out, what="--out")
    rollout = read_journal(args.journal)
    rollout.save(out)
    span = float(rollout.t[-1] - rollout.t[0]) if len(rollout) else 0.0
    print(f"recovered {len(rollout)} steps ({span:.3g} s) from {args.journal} into {out}")
    return 0
