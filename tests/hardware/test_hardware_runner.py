"""The rig runner against the emulated rig: safety paths, pre-flight check, dry run, log.

Every run is lock-step (simulated time, deterministic); times below are simulated times
read from the run, never the wall clock.
"""

from __future__ import annotations

import signal
import uuid
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from pa_osc.config.rig import RigConfig, load_rig
from pa_osc.errors import QPError
from pa_osc.hardware import vesc
from pa_osc.hardware.clock import Clock
from pa_osc.hardware.loop import RigRunner
from pa_osc.hardware.session import RigSession, open_session
from pa_osc.hardware.transport import VescBus
from pa_osc.simulation import Rollout

can = pytest.importorskip("can")

RIG = Path(__file__).resolve().parents[2] / "configs" / "rigs" / "pa2_rig.yaml"
Q0 = [-2.071, -0.472, -1.855]
TARGET = [-0.2548, -0.188]


@pytest.fixture(scope="module")
def config() -> RigConfig:
    return load_rig(RIG)


class Recorder:
    """An independent node on the bus that records every frame in order."""

    def __init__(self, channel: str) -> None:
        self.bus = can.Bus(interface="virtual", channel=channel)

    def frames(self) -> list[vesc.Frame]:
        out = []
        while (message := self.bus.recv(timeout=0.0)) is not None:
            frame = vesc.from_message(message)
            if frame is not None:
                out.append(frame)
        return out

    def set_currents(self) -> list[vesc.SetCurrent]:
        values = [vesc.decode(f) for f in self.frames()]
        return [v for v in values if isinstance(v, vesc.SetCurrent)]


@pytest.fixture
def session(config: RigConfig) -> Iterator[tuple[RigSession, Recorder]]:
    channel = f"test-runner-{uuid.uuid4().hex}"
    with open_session(config, emulate=True, stepped=True, q0=Q0, channel=channel) as rig:
        recorder = Recorder(channel)
        yield rig, recorder
        recorder.bus.shutdown()


def _assert_zero_is_last(commands: list[vesc.SetCurrent], ids: tuple[int, ...]) -> None:
    for cid in ids:
        mine = [c for c in commands if c.controller_id == cid]
        assert mine, f"no SET_CURRENT to {cid}"
        assert mine[-1].current == 0.0
        assert any(c.current != 0.0 for c in mine[:-1])  # it was driving before


def _assert_log_loads(path: Path, result: Any) -> Rollout:
    log = Rollout.load(path)
    assert len(log) == len(result.rollout) > 0
    assert log.meta["source"] == "rig"
    assert log.meta["robot_urdf"].lstrip().startswith("<?xml")
    assert log.meta["ee_frame"] == "ee"
    assert log.extra["counts"].shape == (len(log), 3)
    assert log.extra["current_cmd"].shape == (len(log), 2)
    np.testing.assert_array_equal(log.err, result.rollout.err)
    return log


def test_clean_run_logs_the_rollout_format(session, tmp_path: Path) -> None:
    rig, recorder = session
    result = rig.runner.run(TARGET, 1.0, log_path=tmp_path / "run.npz")
    assert result.fault is None
    assert result.exit_code == 0
    log = _assert_log_loads(tmp_path / "run.npz", result)
    assert len(log) == 500
    # counts in the log are the raw 14-bit readings and agree with the logged angles
    assert np.all((log.extra["counts"] >= 0) & (log.extra["counts"] < 16384))
    # the logged measured current follows the command (one status period behind)
    np.testing.assert_allclose(
        log.extra["current_meas"][-1], log.extra["current_cmd"][-2], atol=0.06
    )
    # the end of a run also stops the motors
    _assert_zero_is_last(recorder.set_currents(), (23, 24))
    assert log.meta["timing"]["steps"] == 500
    assert result.timing.mode == "stepped"
    assert result.timing.overruns == 0
    # torques never left the rig's envelope
    assert np.all(np.abs(log.u) <= np.array([0.3, 0.1]) + 1e-9)
    # what the encoders said is within a count or so of the truth (latency 0.5 ms)
    assert np.max(np.abs(log.q - log.extra["q_true"])) < 0.02
    # the real times: each joint's sample was taken encoder_latency before the step woke,
    # and the commands went out at the step's time (lock-step: no time passes in a step)
    latency = rig.config.emulator.encoder_latency
    assert log.extra["sample_t"].shape == (len(log), 3)
    expected = np.repeat(log.t[:, None] - latency, 3, axis=1)
    np.testing.assert_allclose(log.extra["sample_t"][1:], expected[1:], atol=1e-9)
    assert np.all(log.extra["sample_t"][0] == 0.0)  # at t = 0 there is no older sample
    np.testing.assert_array_equal(log.extra["send_t"], log.t)
    # and the twin received each one then (on its own time axis, the loop's + t0)
    arrived = np.array([c.t for c in rig.twin.received if c.can_id == 23])[:400]
    np.testing.assert_allclose(arrived, log.extra["send_t"][:400] + arrived[0], atol=1e-9)


@pytest.mark.parametrize(
    ("silent", "device"),
    [(24, "VESC CAN id 24"), ("encoders", "encoder joint1 (emulated channel 0)")],
)
def test_silent_device_stops_the_run_within_one_period(
    session, tmp_path: Path, config: RigConfig, silent: Any, device: str
) -> None:
    rig, recorder = session
    t_silent = 0.5
    rig.twin.silence(silent, at=t_silent)
    result = rig.runner.run(TARGET, 2.0, log_path=tmp_path / "fault.npz")
    rig.twin.service_bus()  # the twin hears the last frames at the time they were sent
    assert result.exit_code != 0
    assert result.fault is not None
    assert result.fault.kind == "stale"
    assert device in str(result.fault)
    assert device in result.fault.device
    assert "silent" in str(result.fault)
    _assert_zero_is_last(recorder.set_currents(), (23, 24))
    # the zero command went out within one control period of the staleness timeout
    zeros = [c for c in rig.twin.received if c.current == 0.0]
    t_zero = zeros[-1].t
    assert t_zero > t_silent + config.staleness_timeout - config.emulator.status_period - 1e-9
    assert t_zero <= t_silent + config.staleness_timeout + config.period + 1e-9
    assert result.fault.t == pytest.approx(t_zero)
    log = _assert_log_loads(tmp_path / "fault.npz", result)
    assert log.t[-1] < t_zero  # the log runs up to the fault
    assert log.meta["fault"]["kind"] == "stale"
    # the evidence: how old the sample was against the timeout, and the step's deadline
    evidence = log.meta["fault"]["evidence"]
    assert evidence["age"] > evidence["timeout"] == config.staleness_timeout
    assert evidence["step"] == len(log)
    assert evidence["late_by"] == 0.0  # lock-step: the loop itself was never late


def test_envelope_violation_stops_the_run(config: RigConfig, tmp_path: Path) -> None:
    tight = replace(
        config, safety=replace(config.safety, velocity_limit=(20.0, 25.0, 0.5))
    )  # joint 3 may not move faster than 0.5 rad/s
    channel = f"test-env-{uuid.uuid4().hex}"
    with open_session(tight, emulate=True, stepped=True, q0=Q0, channel=channel) as rig:
        recorder = Recorder(channel)
        result = rig.runner.run(TARGET, 2.0, log_path=tmp_path / "env.npz")
        commands = recorder.set_currents()
        recorder.bus.shutdown()
    assert result.exit_code == 1
    assert result.fault is not None and result.fault.kind == "envelope"
    assert "joint3" in str(result.fault)
    assert "safety.velocity_limit.joint3" in str(result.fault)
    assert abs(result.fault.evidence["dq"]) > result.fault.evidence["limit"] == 0.5
    _assert_zero_is_last(commands, (23, 24))
    log = _assert_log_loads(tmp_path / "env.npz", result)
    assert abs(log.dq[-1, 2]) <= 0.5  # the violating sample is not a logged step


def test_ctrl_c_stops_the_run(session, tmp_path: Path) -> None:
    rig, recorder = session

    def press_ctrl_c(k: int, t: float) -> None:
        if k == 100:
            signal.raise_signal(signal.SIGINT)  # what the terminal does on Ctrl-C

    result = rig.runner.run(TARGET, 2.0, log_path=tmp_path / "int.npz", on_step=press_ctrl_c)
    assert result.exit_code == 130
    assert result.fault is not None and result.fault.kind == "signal"
    assert "Ctrl-C" in str(result.fault)
    assert result.fault.evidence["signal"] == "SIGINT"
    _assert_zero_is_last(recorder.set_currents(), (23, 24))
    log = _assert_log_loads(tmp_path / "int.npz", result)
    assert len(log) == 101
    assert log.meta["fault"]["kind"] == "signal"
    assert log.meta["fault"]["evidence"]["signum"] == signal.SIGINT


class _FailingController:
    def __init__(self, inner: Any, at: int) -> None:
        self.inner, self.at, self.calls = inner, at, 0

    def reset(self) -> None:
        self.inner.reset()

    def step(self, t: float, q: np.ndarray, dq: np.ndarray) -> Any:
        self.calls += 1
        if self.calls > self.at:
            raise QPError("ProxQP: primal infeasible (test)", status="PROXQP_PRIMAL_INFEASIBLE")
        return self.inner.step(t, q, dq)


def test_qp_failure_stops_the_run(session, tmp_path: Path, monkeypatch) -> None:
    rig, recorder = session
    make = rig.runner.make_controller
    monkeypatch.setattr(
        rig.runner, "make_controller", lambda tgt: _FailingController(make(tgt), 50)
    )
    result = rig.runner.run(TARGET, 2.0, log_path=tmp_path / "qp.npz")
    assert result.exit_code == 1
    assert result.fault is not None and result.fault.kind == "qp"
    assert "primal infeasible" in str(result.fault)
    _assert_zero_is_last(recorder.set_currents(), (23, 24))
    assert len(_assert_log_loads(tmp_path / "qp.npz", result)) == 50


def test_unexpected_exception_names_the_place(session, tmp_path: Path) -> None:
    rig, recorder = session

    def broken(k: int, t: float) -> None:
        if k == 10:
            raise ZeroDivisionError("boom")

    result = rig.runner.run(TARGET, 1.0, log_path=tmp_path / "exc.npz", on_step=broken)
    assert result.exit_code == 1
    assert result.fault is not None and result.fault.kind == "exception"
    text = str(result.fault)
    assert "ZeroDivisionError" in text and "boom" in text
    assert "test_hardware_runner.py" in text  # where it happened
    assert "on_step" in text  # which stage of the loop
    _assert_zero_is_last(recorder.set_currents(), (23, 24))
    assert len(_assert_log_loads(tmp_path / "exc.npz", result)) == 11


def test_dry_run_commands_nothing(session, tmp_path: Path) -> None:
    rig, recorder = session
    lines: list[str] = []
    rig.runner.out = lines.append
    result = rig.runner.run(TARGET, 0.5, dry_run=True, log_path=tmp_path / "dry.npz")
    assert result.fault is None
    commands = recorder.set_currents()
    assert commands and all(c.current == 0.0 for c in commands)  # only the final zero
    assert lines and all("would command" in line for line in lines)
    assert "VESC 23" in lines[0] and "VESC 24" in lines[0]
    np.testing.assert_allclose(rig.twin.q, Q0, atol=1e-9)  # the arm did not move
    log = Rollout.load(tmp_path / "dry.npz")
    assert log.meta["dry_run"] is True
    assert np.any(log.u != 0)  # it did compute torques
    assert np.all(np.isnan(log.extra["send_t"]))  # and sent none


def test_check_reads_encoders_and_pings_motors(session, config: RigConfig) -> None:
    rig, _ = session
    report = rig.runner.check()
    assert report.ok, report.problems
    text = "\n".join(report.lines)
    for i in range(3):
        assert config.encoder_name(i, "emulated") in text
    assert "VESC CAN id 23): PING answered" in text
    assert "VESC CAN id 24): PING answered" in text
    # the encoder line shows the angle the emulator is at
    assert f"{Q0[1]:+.3f}"[:5] in text


def test_check_names_a_missing_motor(session) -> None:
    rig, _ = session
    rig.twin.silence(23)
    report = rig.runner.check()
    assert not report.ok
    assert any("VESC CAN id 23" in p and "no PONG" in p for p in report.problems)
    assert not any("VESC CAN id 24" in p for p in report.problems)


class _ScriptedClock(Clock):
    """A non-stepped clock whose time only the test moves: it lets a step "take" 5 ms."""

    stepped = False

    def __init__(self, twin: Any) -> None:
        self.t = 0.0
        self.twin = twin

    def now(self) -> float:
        return self.t

    def wait_until(self, t: float) -> None:
        if t > self.t:
            self.twin.advance_to(t)
            self.t = t


def test_an_overrun_skips_to_the_next_period_instead_of_bursting(session) -> None:
    rig, _ = session
    clock = _ScriptedClock(rig.twin)
    runner = RigRunner(
        rig.config, VescBus(rig.bus.bus, rig.config.motors, clock), rig.encoders, clock
    )

    def slow_step(k: int, t: float) -> None:
        if k == 10:
            clock.t += 0.005  # this step's work ends 3 ms after the next deadline

    result = runner.run(TARGET, 0.1, on_step=slow_step)
    assert result.fault is None
    assert result.timing.overruns == 1
    t = result.rollout.t
    period = rig.config.period
    # the report names the deadline that was missed: step 11, due at 22 ms, by 3 ms
    (missed,) = result.timing.missed
    assert (missed.step, missed.what) == (11, "overrun")
    assert missed.deadline == pytest.approx(11 * period)
    assert missed.late_by == pytest.approx(0.003)
    assert result.timing.worst is None  # every step started on its deadline
    assert t[10] == pytest.approx(10 * period)
    # the late step's successor waits for the next boundary after the work ended (25 ms →
    # 26 ms) instead of running at once to catch up
    assert t[11] == pytest.approx(13 * period)
    gaps = np.diff(t)
    assert np.allclose(np.delete(gaps, 10), period)
    assert result.timing.jitter_max == pytest.approx(0.0, abs=1e-12)


class _StarvedClock(_ScriptedClock):
    """At one deadline the process "was not scheduled": time jumps, the twin stays behind."""

    def __init__(self, twin: Any, at: float, gap: float) -> None:
        super().__init__(twin)
        self.at, self.gap = at, gap

    def wait_until(self, t: float) -> None:
        if self.at is not None and t >= self.at:
            self.at = None
            self.t = t + self.gap  # woke late; the twin's thread did not run meanwhile
            return
        super().wait_until(t)


def test_a_stale_sample_after_a_late_wake_up_names_the_missed_deadline(session) -> None:
    rig, recorder = session
    # a wall-clock run starts one period after the clock's zero (the twin catches up)
    clock = _StarvedClock(rig.twin, at=0.04 + rig.config.period, gap=0.03)
    runner = RigRunner(
        rig.config, VescBus(rig.bus.bus, rig.config.motors, clock), rig.encoders, clock
    )
    result = runner.run(TARGET, 0.2)
    assert result.fault is not None and result.fault.kind == "stale"
    text = str(result.fault)
    assert "the loop itself was late: step 20 (due at t = 0.040 s) started 30.0 ms late" in text
    assert result.fault.evidence["step"] == 20
    assert result.fault.evidence["late_by"] == pytest.approx(0.03)
    _assert_zero_is_last(recorder.set_currents(), (23, 24))
