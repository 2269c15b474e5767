"""``pa-osc rig emulate``: the emulated rig alone, answering on a CAN bus as the VESCs do."""

from __future__ import annotations

import argparse
from typing import Any

from pa_osc.errors import ConfigError

__all__ = ["emulate_command"]


def emulate_command(args: argparse.Namespace) -> int:
    """``pa-osc rig emulate``: the twin on a bus until Ctrl-C or --duration."""
    import numpy as np

    from pa_osc.config.rig import load_rig
    from pa_osc.hardware.clock import WallClock
    from pa_osc.hardware.emulator import RigTwin
    from pa_osc.hardware.realtime import realtime
    from pa_osc.hardware.session import default_channel
    from pa_osc.hardware.transport import open_bus
    from pa_osc.signals import StopSignal, stop_on_signals

    config = load_rig(args.config)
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
    with stop_on_signals():
        twin.start(clock)
        try:
            # a device is not starved by its host's load: the twin's thread asks for
            # SCHED_FIFO (one above this thread, which only prints) where permitted
            with realtime(twin.thread_ids(), enabled=not args.no_realtime) as status:
                if not args.no_realtime:
                    print(f"scheduling: {status.describe()}", flush=True)
                _serve(twin, clock, args.duration)
        except StopSignal as stop:
            print(f"emulated rig stopped ({stop})")
        finally:
            twin.stop()
            bus.shutdown()
    return 0


def _serve(twin: Any, clock: Any, duration: float | None) -> None:
    """Print the twin's state once a second until ``duration`` [s] (None: a signal)."""
    end = None if duration is None else clock.now() + duration
    while end is None or clock.now() < end:
        now = clock.now()
        clock.wait_until(min(now + 1.0, end) if end is not None else now + 1.0)
        q = ", ".join(f"{v:+.3f}" for v in twin.q)
        currents = ", ".join(f"{c:+.2f}" for c in twin.motor_currents())
        print(f"t={clock.now():7.2f} s q=[{q}] rad currents=[{currents}] A", flush=True)
