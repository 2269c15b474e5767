"""SIGTERM and SIGHUP on ``pa-osc rig run`` take the Ctrl-C path, seen from outside.

Three processes: ``pa-osc rig run --emulate --stepped`` (the loop and its twin) on a
python-can ``udp_multicast`` bus, an independent listener process on the same multicast
group that records every SET_CURRENT frame, and this test, which sends a real signal to
the rig process once the listener has seen it drive the motors. The run is on the
lock-step clock: the signal path is the same as in real time, and no load on the machine
can make a sensor look stale before the motors are driven (30 s of simulated time; the
signal comes once the listener has seen 25 commands to each motor, long before the end).
The listener must then see a zero-current frame as the last command to every motor, the
process must exit with 128 + the signal number, and the saved log must name the signal.

Every wait is bounded by a pipe read or a process timeout; nothing sleeps.
"""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from pa_osc.simulation import Rollout

pytest.importorskip("can")
pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")

ROOT = Path(__file__).resolve().parents[2]
RIG = ROOT / "configs" / "rigs" / "pa2_rig.yaml"
MOTORS = (23, 24)

# An independent node: joins the group, says "ready", prints every SET_CURRENT as JSON,
# says "driving" once every motor has had 25 non-zero commands, and ends once the bus,
# after it has spoken, is silent for 2 s (the twin stops broadcasting when the rig process
# ends), or after 60 s in all.
LISTENER = """
import json, sys, time, can
from pa_osc.hardware import vesc
bus = can.Bus(interface="udp_multicast", channel=sys.argv[1])
print("ready", flush=True)
heard, driving, end = False, False, time.monotonic() + 60
nonzero = {int(i): 0 for i in sys.argv[2].split(",")}
while time.monotonic() < end:
    message = bus.recv(timeout=2.0 if heard else 1.0)
    if message is None:
        if heard:
            break
        continue
    heard = True
    frame = vesc.from_message(message)
    if frame is None or frame.command != vesc.Command.SET_CURRENT:
        continue
    value = vesc.decode(frame)
    if value.current != 0.0 and value.controller_id in nonzero:
        nonzero[value.controller_id] += 1
    if not driving and min(nonzero.values()) >= 25:
        driving = True
        print("driving", flush=True)
    print(json.dumps([value.controller_id, value.current]), flush=True)
bus.shutdown()
"""


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    return env


def _read_until(process: subprocess.Popen[str], wanted: str) -> list[str]:
    """Lines of ``process``'s stdout up to the one containing ``wanted`` (bounded by EOF)."""
    assert process.stdout is not None
    lines = []
    for line in process.stdout:
        lines.append(line)
        if wanted in line:
            return lines
    process.wait(timeout=30)
    err = process.stderr.read() if process.stderr is not None else ""
    raise AssertionError(f"{wanted!r} never came (exit {process.returncode}): {lines[-5:]} {err}")


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP, signal.SIGINT])
def test_a_signal_stops_the_motors_saves_the_log_and_exits_128_plus_n(
    tmp_path: Path, signum: int
) -> None:
    group = f"239.{random.randint(1, 254)}.{random.randint(1, 254)}.{random.randint(1, 254)}"
    log = tmp_path / "sig.npz"
    listener = subprocess.Popen(
        [sys.executable, "-c", LISTENER, group, ",".join(map(str, MOTORS))],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=_env(),
    )
    rig = None
    try:
        _read_until(listener, "ready")
        rig = subprocess.Popen(
            [sys.executable, "-m", "pa_osc", "rig", "run", str(RIG), "--target=-0.2548,-0.188",
             "--q0=-2.071,-0.472,-1.855", "--emulate", "--stepped", "--bus", "udp_multicast",
             "--channel", group, "--duration", "30", "--log", str(log),
             "--no-preflight"],  # a stepped twin is silent while the model runs
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=_env(),
        )  # fmt: skip
        _read_until(rig, "rig run on the emulated rig")
        before = _read_until(listener, "driving")  # the motors are being commanded
        rig.send_signal(signum)
        out, err = rig.communicate(timeout=30)
        after, _ = listener.communicate(timeout=30)
    finally:
        for process in (rig, listener):
            if process is not None and process.poll() is None:
                process.kill()
                process.wait(timeout=10)
    name = signal.Signals(signum).name
    assert rig.returncode == 128 + signum, err
    assert "Traceback" not in err
    assert f"interrupted by {name}" in err and "zero current was sent to every motor" in err
    lines = [*before, *after.splitlines()]
    commands = [json.loads(line) for line in lines if line.startswith("[")]
    for can_id in MOTORS:
        mine = [current for cid, current in commands if cid == can_id]
        assert any(c != 0.0 for c in mine), f"VESC {can_id} was never driven"
        assert mine[-1] == 0.0, f"the last command to VESC {can_id} was {mine[-1]} A"
    saved = Rollout.load(log)
    assert len(saved) > 0
    assert saved.meta["fault"]["kind"] == "signal"
    assert saved.meta["fault"]["evidence"]["signal"] == name
    assert saved.meta["fault"]["evidence"]["signum"] == signum
    assert not Path(f"{log}.partial").exists()  # the journal goes once the log is saved
    assert f"log saved to {log}" in out


def test_the_first_signal_raises_later_ones_wait_and_the_handlers_come_back() -> None:
    from pa_osc.hardware.safety import classify
    from pa_osc.signals import StopSignal, stop_on_signals

    before = signal.getsignal(signal.SIGTERM)
    with stop_on_signals() as scope:
        assert scope.installed
        with pytest.raises(StopSignal) as caught:
            signal.raise_signal(signal.SIGTERM)
        assert caught.value.signum == signal.SIGTERM
        signal.raise_signal(signal.SIGHUP)  # the run is already stopping: recorded only
        assert scope.received == [signal.SIGTERM, signal.SIGHUP]
        assert scope.raised == signal.SIGTERM
    assert signal.getsignal(signal.SIGTERM) is before
    fault, code = classify(caught.value, "waiting for the period", 1.5)
    assert code == 143 and fault.kind == "signal" and fault.t == 1.5
    assert fault.evidence == {
        "signal": "SIGTERM",
        "signum": 15,
        "stage": "waiting for the period",
    }


def test_a_signal_while_stopping_is_recorded_not_raised() -> None:
    from pa_osc.signals import stop_on_signals

    with stop_on_signals() as scope:
        scope.deferring += 1  # what the loop does first when it stops
        signal.raise_signal(signal.SIGINT)
        assert scope.received == [signal.SIGINT] and scope.raised is None
