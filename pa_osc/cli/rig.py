"""``pa-osc rig``: run, check and emulate the hardware rig (``configs/rigs/*.yaml``).

* ``pa-osc rig check RIG.yaml [--emulate]`` — read every encoder, ping every motor.
* ``pa-osc rig run RIG.yaml --target X,Y [--duration S] [--bus socketcan|virtual]
  [--log out.npz] [--dry-run] [--emulate [--stepped]]`` — the fixed-rate loop.
* ``pa-osc rig emulate RIG.yaml [--bus …] [--channel …]`` — the emulated rig alone,
  answering on a CAN bus as the VESCs do.

Exit codes: 0 clean, 1 fault (motors stopped, log saved), 2 refused before anything was
commanded (bad config, failed pre-flight check), 130 Ctrl-C.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from pa_osc.errors import ConfigError


def _pair(text: str) -> tuple[float, float]:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected X,Y in metres, got {text!r}") from None
    if len(values) != 2:
        raise argparse.ArgumentTypeError(f"expected two numbers X,Y, got {text!r}")
    return values[0], values[1]


def _floats(text: str) -> tuple[float, ...]:
    try:
        return tuple(float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated numbers, got {text!r}"
        ) from None


def _silence(text: str) -> tuple[str | int, float]:
    target, _, at = text.partition("@")
    try:
        when = float(at)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected TARGET@T (TARGET a CAN id, 'encoders' or 'all'; T in s), got {text!r}"
        ) from None
    return (int(target) if target.isdigit() else target), when


def _add_bus(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("config", type=Path, help="rig config YAML (configs/rigs/*.yaml)")
    parser.add_argument(
        "--bus",
        choices=["socketcan", "virtual", "udp_multicast"],
        help="python-can interface (default: the config's; 'virtual' with --emulate)",
    )
    parser.add_argument("--channel", help="bus channel (default: the config's, e.g. can0)")


def _add_emulation(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--emulate", action="store_true", help="run against the emulated rig in this process"
    )
    parser.add_argument(
        "--stepped",
        action="store_true",
        help="with --emulate: lock-step the twin with the loop (deterministic, faster than "
        "real time)",
    )
    parser.add_argument(
        "--q0", type=_floats, help="with --emulate: the twin's initial joint angles [rad], a,b,c"
    )
    parser.add_argument(
        "--no-friction", action="store_true", help="with --emulate: friction-free twin"
    )
    parser.add_argument(
        "--remote-emulator",
        action="store_true",
        help="the emulated rig runs in another process (`pa-osc rig emulate`) on this bus: "
        "read its encoders from the bus instead of SPI",
    )


def register(subparsers: Any) -> None:
    """Add the ``rig`` subcommand with ``run``, ``check`` and ``emulate``."""
    parser = subparsers.add_parser(
        "rig",
        help="drive the hardware rig (or its emulated twin)",
        description="Run the operational-space controller on a PA² rig: VESC motors on CAN, "
        "AS5047D encoders on SPI. See docs/hardware.md.",
    )
    rig_sub = parser.add_subparsers(dest="rig_command", metavar="ACTION", required=True)

    run = rig_sub.add_parser(
        "run",
        help="stabilize the end effector at a target",
        description="Fixed-rate loop: sensors → PD law + QP (limits from the rig's envelope) → "
        "currents. Any fault sends zero current first; the log is always saved. "
        "Negative targets: --target=-0.1,0.2",
    )
    _add_bus(run)
    run.add_argument("--target", type=_pair, required=True, help="end-effector target X,Y [m]")
    run.add_argument("--duration", type=float, default=10.0, help="run length [s] (default 10)")
    run.add_argument("--log", type=Path, help="log file (.npz; default rig-run-<time>.npz)")
    run.add_argument(
        "--dry-run", action="store_true", help="read the sensors, print what it would command"
    )
    run.add_argument(
        "--skip-check", action="store_true", help="skip the pre-flight check before running"
    )
    _add_emulation(run)
    run.add_argument(
        "--emulate-silence",
        type=_silence,
        metavar="TARGET@T",
        help="fault injection: the twin's TARGET (CAN id, 'encoders' or 'all') stops answering "
        "at T seconds",
    )
    run.set_defaults(func=run_command)

    check = rig_sub.add_parser(
        "check", help="pre-flight: read every encoder, ping every motor", description=None
    )
    _add_bus(check)
    _add_emulation(check)
    check.set_defaults(func=check_command)

    emulate = rig_sub.add_parser(
        "emulate",
        help="run the emulated rig alone on a CAN bus",
        description="The rig twin (plant + friction + 14-bit encoders + VESC nodes) answering "
        "on a CAN bus, e.g. --bus socketcan --channel vcan0 or --bus udp_multicast, until "
        "Ctrl-C or --duration.",
    )
    _add_bus(emulate)
    emulate.add_argument("--duration", type=float, help="stop after this many seconds")
    emulate.add_argument("--q0", type=_floats, help="initial joint angles [rad], a,b,c")
    emulate.add_argument("--no-friction", action="store_true", help="friction-free twin")
    emulate.set_defaults(func=emulate_command)


def _load(args: argparse.Namespace) -> Any:
    from pa_osc.config.rig import load_rig

    return load_rig(args.config)


def _session(args: argparse.Namespace, config: Any) -> Any:
    from pa_osc.hardware.runner import open_session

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


def check_command(args: argparse.Namespace) -> int:
    """``pa-osc rig check``: print one line per device; exit 0 if all answered, else 2."""
    config = _load(args)
    with _session(args, config) as session:
        report = session.runner.check()
    for line in report.lines:
        print(line)
    for problem in report.problems:
        print(f"PROBLEM: {problem}", file=sys.stderr)
    print("rig check: OK" if report.ok else f"rig check: {len(report.problems)} problem(s)")
    return 0 if report.ok else 2


def run_command(args: argparse.Namespace) -> int:
    """``pa-osc rig run``: check, run, report; the exit code says how it ended."""
    from pa_osc.hardware.runner import check_target

    config = _load(args)
    if args.emulate_silence is not None and not args.emulate:
        raise ConfigError("--emulate-silence needs --emulate")
    if not args.duration > 0:
        raise ConfigError(f"--duration must be > 0 [s], got {args.duration}")
    check_target(config, args.target)  # before the bus is opened
    log = args.log or Path(time.strftime("rig-run-%Y%m%d-%H%M%S.npz"))
    with _session(args, config) as session:
        if not args.skip_check:
            try:
                report = session.runner.check()
            except KeyboardInterrupt:
                print(
                    "pa-osc rig run: interrupted during the pre-flight check; nothing was "
                    "commanded",
                    file=sys.stderr,
                )
                return 130
            if not report.ok:
                for problem in report.problems:
                    print(f"PROBLEM: {problem}", file=sys.stderr)
                print(
                    "pa-osc rig run: pre-flight check failed; nothing was commanded",
                    file=sys.stderr,
                )
                return 2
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
            f"for {args.duration:g} s at {config.loop_rate:g} Hz"
        )
        result = session.runner.run(
            args.target,
            args.duration,
            dry_run=args.dry_run,
            log_path=log,
            meta={"emulated": bool(args.emulate)},
        )
    print(result.timing.summary())
    print(f"final error {result.final_error():.4g} m (from the encoders); log saved to {log}")
    if result.zero_failures:
        print(
            "WARNING: zero current did not reach: " + "; ".join(result.zero_failures),
            file=sys.stderr,
        )
    if result.fault is not None:
        fault = result.fault
        print(
            f"pa-osc rig run: FAULT ({fault.kind}) at {fault.device}: {fault}; zero current was "
            "sent to every motor",
            file=sys.stderr,
        )
    return result.exit_code


def emulate_command(args: argparse.Namespace) -> int:
    """``pa-osc rig emulate``: the twin on a bus until Ctrl-C or --duration."""
    import numpy as np

    from pa_osc.hardware.clock import WallClock
    from pa_osc.hardware.emulator import RigTwin
    from pa_osc.hardware.runner import default_channel
    from pa_osc.hardware.transport import open_bus

    config = _load(args)
    interface = args.bus or config.bus.interface
    channel = args.channel or (
        config.bus.channel if interface == config.bus.interface else default_channel(interface)
    )
    emulator = config.emulator.without_friction() if args.no_friction else None
    if args.q0 is not None and len(args.q0) != config.n:
        raise ConfigError(f"--q0 needs {config.n} joint angles, got {len(args.q0)}")
    bus = open_bus(interface, channel)
    clock = WallClock()
    twin = RigTwin(
        config,
        bus,
        emulator=emulator,
        q0=None if args.q0 is None else np.asarray(args.q0),
        t0=clock.now(),
        publish_encoders=True,
    )
    ids = ", ".join(str(m.can_id) for m in config.motors)
    print(
        f"emulated rig on {interface}:{channel}: VESC ids {ids}, encoders as EMU_ENCODER "
        "frames (read them with `pa-osc rig run --remote-emulator`); Ctrl-C stops"
    )
    twin.start(clock)
    try:
        end = None if args.duration is None else clock.now() + args.duration
        while end is None or clock.now() < end:
            clock.wait_until(min(clock.now() + 1.0, end) if end is not None else clock.now() + 1.0)
            q = ", ".join(f"{v:+.3f}" for v in twin.q)
            currents = ", ".join(f"{c:+.2f}" for c in twin.motor_currents())
            print(f"t={clock.now():7.2f} s q=[{q}] rad currents=[{currents}] A")
    except KeyboardInterrupt:
        print("emulated rig stopped (Ctrl-C)")
    finally:
        twin.stop()
        bus.shutdown()
    return 0
