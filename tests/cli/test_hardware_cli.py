"""``pa-osc rig run|check|emulate`` end to end against the emulated rig."""

from __future__ import annotations

import copy
import sys
import uuid
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from pa_osc.cli import main
from pa_osc.hardware import vesc
from pa_osc.hardware.timing import MISSED_KEPT
from pa_osc.simulation import Rollout

can = pytest.importorskip("can")

ROOT = Path(__file__).resolve().parents[2]
RIG = ROOT / "configs" / "rigs" / "pa2_rig.yaml"
TARGET = "--target=-0.2548,-0.188"
Q0 = "-2.071,-0.472,-1.855"


def _rig_yaml(tmp_path: Path, edit: Any = None) -> Path:
    data = yaml.safe_load(RIG.read_text())
    data["robot"] = str(ROOT / "configs" / "robots" / "pa2_rig.yaml")
    if edit is not None:
        edit(data)
    path = tmp_path / "rig.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_rig_run_emulated_stepped(tmp_path: Path, capsys) -> None:
    log = tmp_path / "run.npz"
    code = main(
        [
            "rig",
            "run",
            str(RIG),
            TARGET,
            "--duration",
            "2",
            "--emulate",
            "--stepped",
            f"--q0={Q0}",
            "--log",
            str(log),
            "--no-preflight",  # 2 s end 10 mm off: preflight refuses it (its own tests)
        ]
    )
    out = capsys.readouterr().out
    assert code == 0
    assert "loop (stepped): 1000 steps" in out
    assert "overruns 0" in out
    assert f"log saved to {log}" in out
    rollout = Rollout.load(log)
    assert rollout.meta["source"] == "rig"
    assert rollout.meta["emulated"] is True
    assert rollout.err[-1] < rollout.err[0]


def test_rig_run_emulated_realtime(tmp_path: Path, capsys) -> None:
    # wall-clock loop with the twin in its own thread; a generous staleness timeout keeps
    # a loaded test machine from faulting, the numbers are only reported
    path = _rig_yaml(tmp_path, lambda d: d.update(staleness_timeout=0.25))
    code = main(
        [
            "rig",
            "run",
            str(path),
            TARGET,
            "--duration",
            "0.4",
            "--emulate",
            f"--q0={Q0}",
            "--log",
            str(tmp_path / "rt.npz"),
        ]
    )
    out = capsys.readouterr().out
    assert code == 0
    assert "loop (realtime)" in out and "jitter rms" in out and "overruns" in out
    log = Rollout.load(tmp_path / "rt.npz")
    timing = log.meta["timing"]
    assert timing["mode"] == "realtime"
    # an overrun skips periods rather than bursting, so a loaded machine logs fewer steps
    assert 0 < timing["steps"] == len(log) <= 200
    assert np.all(np.diff(log.t) > 0)
    assert log.t[-1] <= 0.4
    # the report agrees with the log: the rate is the logged steps over their span, and
    # the step after each missed deadline starts no earlier than the late work ended
    span = log.t[-1] - log.t[0]
    assert timing["achieved_rate"] == pytest.approx((len(log) - 1) / span, rel=1e-6)
    assert timing["jitter_max"] >= timing["jitter_rms"]
    assert min(timing["overruns"], MISSED_KEPT) == len(timing["missed"])
    for missed in timing["missed"]:
        if missed["step"] < len(log):
            assert log.t[missed["step"]] >= missed["deadline"] + missed["late_by"] - 1e-9


def test_rig_run_silent_motor_exits_nonzero_naming_it(tmp_path: Path, capsys) -> None:
    log = tmp_path / "fault.npz"
    code = main(
        [
            "rig",
            "run",
            str(RIG),
            TARGET,
            "--duration",
            "2",
            "--emulate",
            "--stepped",
            f"--q0={Q0}",
            "--log",
            str(log),
            "--emulate-silence",
            "24@0.3",
            "--no-preflight",  # the loop's fault path is under test, not the plan
        ]
    )
    err = capsys.readouterr().err
    assert code == 1
    assert "FAULT (stale)" in err
    assert "motor joint3 (VESC CAN id 24)" in err
    assert "zero current was sent to every motor" in err
    rollout = Rollout.load(log)
    assert rollout.meta["fault"]["kind"] == "stale"
    assert 0.3 < rollout.t[-1] < 0.35


def test_rig_dry_run_prints_what_it_would_command(tmp_path: Path, capsys) -> None:
    code = main(
        [
            "rig",
            "run",
            str(RIG),
            TARGET,
            "--duration",
            "0.3",
            "--emulate",
            "--stepped",
            f"--q0={Q0}",
            "--dry-run",
            "--log",
            str(tmp_path / "dry.npz"),
        ]
    )
    out = capsys.readouterr().out
    assert code == 0
    assert "rig dry run" in out
    assert out.count("would command") >= 2
    assert "VESC 23:" in out and " A (" in out


def test_rig_check_emulated(capsys) -> None:
    code = main(["rig", "check", str(RIG), "--emulate", "--stepped"])
    out = capsys.readouterr().out
    assert code == 0
    assert "rig check: OK" in out
    assert out.count("PING answered") == 2
    assert out.count("counts →") == 3


def _motor_on_passive(data: dict) -> None:
    data["joints"]["joint1"]["motor"] = copy.deepcopy(data["joints"]["joint2"]["motor"])
    data["joints"]["joint1"]["motor"]["can_id"] = 40


def _duplicate_id(data: dict) -> None:
    data["joints"]["joint3"]["motor"]["can_id"] = 23


def _unknown_key(data: dict) -> None:
    data["safety"]["max_torqe"] = {"joint2": 1.0}


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (_motor_on_passive, "passive joint"),
        (_duplicate_id, "CAN id 23 is already used"),
        (_unknown_key, "unknown key 'max_torqe'"),
    ],
)
def test_bad_rig_config_is_refused_before_anything_is_commanded(
    tmp_path: Path, capsys, edit: Any, message: str
) -> None:
    path = _rig_yaml(tmp_path, edit)
    channel = f"test-cli-{uuid.uuid4().hex}"
    listener = can.Bus(interface="virtual", channel=channel)
    try:
        code = main(
            [
                "rig",
                "run",
                str(path),
                TARGET,
                "--emulate",
                "--stepped",
                "--channel",
                channel,
                "--log",
                str(tmp_path / "never.npz"),
            ]
        )
        heard = []
        while (m := listener.recv(timeout=0.0)) is not None:
            heard.append(m)
    finally:
        listener.shutdown()
    err = capsys.readouterr().err
    assert code == 2
    assert str(path) in err
    assert message in err
    assert heard == []  # not a single frame reached the bus
    assert not (tmp_path / "never.npz").exists()


def test_failed_preflight_refuses_to_run(tmp_path: Path, capsys) -> None:
    # the twin starts outside the envelope: the check says so and nothing is commanded
    code = main(
        [
            "rig",
            "run",
            str(RIG),
            TARGET,
            "--emulate",
            "--stepped",
            "--q0",
            "0,2.95,0",
            "--log",
            str(tmp_path / "never.npz"),
        ]
    )
    err = capsys.readouterr().err
    assert code == 2
    assert "outside the envelope" in err and "joint2" in err
    assert "nothing was commanded" in err


def test_rig_emulate_serves_the_bus(capsys) -> None:
    channel = f"test-emulate-{uuid.uuid4().hex}"
    # udp_multicast would cross processes; the virtual bus keeps this test in-process, so the
    # command runs in a thread while this test pings it
    import threading

    host = can.Bus(interface="virtual", channel=channel)
    codes: list[int] = []
    worker = threading.Thread(
        target=lambda: codes.append(
            main(
                [
                    "rig",
                    "emulate",
                    str(RIG),
                    "--bus",
                    "virtual",
                    "--channel",
                    channel,
                    "--duration",
                    "1.0",
                    "--no-realtime",  # a thread of the test process: leave its scheduling
                ]
            )
        )
    )
    worker.start()
    try:
        status = None
        while status is None:  # bounded: recv times out after 5 s
            message = host.recv(timeout=5.0)
            assert message is not None, "the emulator never spoke"
            frame = vesc.from_message(message)
            if frame is not None and frame.command == vesc.Command.STATUS:
                status = vesc.decode(frame)
        host.send(vesc.to_message(vesc.encode_ping(23)))
        pong = None
        while pong is None:
            message = host.recv(timeout=5.0)
            assert message is not None, "no PONG"
            frame = vesc.from_message(message)
            if frame is not None and frame.command == vesc.Command.PONG:
                pong = vesc.decode(frame)
    finally:
        worker.join(timeout=10.0)
        host.shutdown()
    assert isinstance(status, vesc.Status)
    assert isinstance(pong, vesc.Pong) and pong.responder_id == 23
    assert codes == [0]
    assert "VESC ids 23, 24" in capsys.readouterr().out
    assert np.isfinite(status.current)


def test_remote_emulator_check_and_run_over_the_bus(tmp_path: Path, capsys) -> None:
    # `pa-osc rig emulate` in another process, `pa-osc rig check/run --remote-emulator` here,
    # talking only through a udp_multicast bus: the twin is a device with its own
    # interpreter, as on a rig. It runs until this test ends it (no fixed duration that a
    # busy machine could outlast), and its first frame is awaited with a bounded read.
    import os
    import random
    import subprocess
    import sys

    path = _rig_yaml(tmp_path, lambda d: d.update(staleness_timeout=0.25))
    group = f"239.{random.randint(1, 254)}.{random.randint(1, 254)}.{random.randint(1, 254)}"
    common = ["--bus", "udp_multicast", "--channel", group]
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
    }
    listener = can.Bus(interface="udp_multicast", channel=group)
    emulator = subprocess.Popen(
        [sys.executable, "-m", "pa_osc", "rig", "emulate", str(path), *common,
         "--duration", "600", f"--q0={Q0}"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )  # fmt: skip
    try:
        first = listener.recv(timeout=60.0)  # bounded wait until the emulator speaks
        assert first is not None, "the emulator never spoke"
        remote = [*common, "--remote-emulator"]
        assert main(["rig", "check", str(path), *remote]) == 0
        log = tmp_path / "remote.npz"
        code = main(
            [
                "rig", "run", str(path), TARGET, "--duration", "0.3", "--log", str(log),
                "--no-preflight",  # the bus path is under test; preflight has its own tests
                *remote,
            ]
        )  # fmt: skip
    finally:
        emulator.terminate()
        emulator.wait(timeout=30)
        listener.shutdown()
    out = capsys.readouterr().out
    assert "rig check: OK" in out
    assert code == 0
    rollout = Rollout.load(log)
    # the encoders came over the bus: the first logged angles are the emulator's q0
    np.testing.assert_allclose(rollout.q[0], [float(v) for v in Q0.split(",")], atol=2e-3)
    assert rollout.meta["emulated"] is False


def test_rig_log_replays_with_pa_osc_view(tmp_path: Path, capsys) -> None:
    pytest.importorskip("meshcat")
    log = tmp_path / "run.npz"
    args = ["rig", "run", str(RIG), TARGET, "--duration", "0.5", "--emulate", "--stepped"]
    assert main([*args, f"--q0={Q0}", "--log", str(log)]) == 0
    html = tmp_path / "replay.html"
    assert main(["view", str(log), "--html", str(html)]) == 0
    out = capsys.readouterr().out
    assert "rig rig:pa2_rig" in out
    assert html.stat().st_size > 1000


def test_unreachable_target_is_refused_before_the_bus_is_touched(tmp_path: Path, capsys) -> None:
    channel = f"test-target-{uuid.uuid4().hex}"
    listener = can.Bus(interface="virtual", channel=channel)
    try:
        code = main(
            ["rig", "run", str(RIG), "--target", "5,5", "--emulate", "--stepped",
             "--channel", channel, "--log", str(tmp_path / "never.npz")]
        )  # fmt: skip
        heard = listener.recv(timeout=0.0)
    finally:
        listener.shutdown()
    assert code == 2
    assert "outside the reachable annulus" in capsys.readouterr().err
    assert heard is None
    assert not (tmp_path / "never.npz").exists()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="IP_MULTICAST_ALL is Linux's")
def test_a_udp_multicast_bus_hears_only_its_own_group() -> None:
    """Two rigs on two groups at once on one machine: each bus open_bus gives hears only
    its group (python-can's own socket, bound to the port on every address, hears both)."""
    import random

    from pa_osc.hardware.transport import open_bus

    def group() -> str:
        return f"239.{random.randint(1, 254)}.{random.randint(1, 254)}.{random.randint(1, 254)}"

    a, b = group(), group()
    sender = open_bus("udp_multicast", a)
    mine, other = open_bus("udp_multicast", a), open_bus("udp_multicast", b)
    raw = can.Bus(interface="udp_multicast", channel=b)
    try:
        sender.send(vesc.to_message(vesc.encode_ping(23)))
        assert mine.recv(timeout=5.0) is not None  # bounded
        assert raw.recv(timeout=1.0) is not None  # the cause: the host delivers every group
        assert other.recv(timeout=0.5) is None
    finally:
        for bus in (sender, mine, other, raw):
            bus.shutdown()
