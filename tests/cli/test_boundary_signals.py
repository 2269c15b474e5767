"""One signal policy: SIGINT, SIGTERM, SIGHUP end a command with one line, 128 + n, and
whatever was computed saved. The signals are real (``os.kill`` of this process, from
inside the work), so the handlers ``pa-osc`` installs are the ones under test."""

from __future__ import annotations

import json
import os
import signal
from pathlib import Path
from typing import Any

import pytest

from pa_osc import Rollout
from pa_osc.cli import main


def _kill_on_call(
    monkeypatch: pytest.MonkeyPatch, owner: Any, name: str, call: int, signum: int
) -> None:
    """Make ``owner.name`` send ``signum`` to this process on its ``call``-th call."""
    original = getattr(owner, name)
    count = {"n": 0}

    def wrapped(*args: Any, **kwargs: Any) -> Any:
        count["n"] += 1
        if count["n"] == call:
            os.kill(os.getpid(), signum)
        return original(*args, **kwargs)

    monkeypatch.setattr(owner, name, wrapped)


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT, signal.SIGHUP])
def test_simulate_saves_the_rows_computed_and_exits_128_plus_n(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, capsys: pytest.CaptureFixture[str], signum: int
) -> None:
    from pa_osc.core.controller import OperationalSpaceController as Controller

    _kill_on_call(monkeypatch, Controller, "torques", 200, signum)
    out = tmp_path / "run.npz"
    code = main(["simulate", "pa2_stabilization", "--out", str(out), "--no-progress"])
    err = capsys.readouterr().err
    assert code == 128 + signum, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert f"stopped by {signal.Signals(signum).name}" in err and str(out) in err
    saved = Rollout.load(out)
    assert 190 <= len(saved) <= 201  # the rows before the signal, none lost, none invented
    assert saved.meta["stopped"].startswith(signal.Signals(signum).name)
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL  # the handlers are restored


def test_a_cyclic_simulation_keeps_its_rows_too(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import importlib

    module = importlib.import_module("pa_osc.simulation.simulate")  # the module, not simulate()
    _kill_on_call(monkeypatch, module, "_group_row", 30, signal.SIGTERM)
    out = tmp_path / "space.npz"
    code = main(["simulate", "space_planar_track", "--out", str(out), "--no-progress"])
    err = capsys.readouterr().err
    assert code == 143, err
    assert len(err.splitlines()) == 1 and "stopped by SIGTERM" in err
    assert 29 <= len(Rollout.load(out)) <= 30


def test_the_library_raises_interrupted_with_the_partial_rollout(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import pa_osc
    from pa_osc.core.controller import OperationalSpaceController as Controller
    from pa_osc.signals import Interrupted

    _kill_on_call(monkeypatch, Controller, "torques", 100, signal.SIGINT)
    scenario = pa_osc.Scenario.from_yaml("pa2_stabilization")
    # Python's own SIGINT handler, whatever an earlier test in the session left installed
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(Interrupted) as caught:
            pa_osc.simulate(scenario)
    finally:
        signal.signal(signal.SIGINT, previous)
    assert caught.value.signum == signal.SIGINT
    assert 95 <= len(caught.value.partial) <= 101
    assert isinstance(caught.value, KeyboardInterrupt)  # a script's Ctrl-C still stops it


def test_campaign_reports_and_writes_the_cases_run(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from pa_osc.tools import campaign

    _kill_on_call(monkeypatch, campaign, "_run_seed", 3, signal.SIGHUP)
    out = tmp_path / "campaign.json"
    code = main(["campaign", "--cases", "10", "--json", str(out)])
    captured = capsys.readouterr()
    assert code == 128 + signal.SIGHUP, captured.err
    stopped = [line for line in captured.err.splitlines() if "stopped by" in line]
    assert stopped == [f"pa-osc campaign: stopped by SIGHUP after 2 of 10 cases; they are in {out}"]
    assert json.loads(out.read_text())["cases"] == 2
    assert "Traceback" not in captured.err


def test_paper_stops_with_one_line(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from pa_osc.tools import paper

    _kill_on_call(monkeypatch, paper, "run_case", 1, signal.SIGTERM)
    code = main(["paper", "--no-progress", "--workers", "1"])
    err = capsys.readouterr().err
    assert code == 143, err
    assert err.strip().splitlines() == [err.strip()] and "stopped by SIGTERM after 0 of" in err


def test_any_command_stopped_before_its_work_exits_with_one_line(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from pa_osc.config import scenario

    _kill_on_call(monkeypatch, scenario.Scenario, "from_mapping", 1, signal.SIGTERM)
    assert main(["simulate", "pa2_stabilization"]) == 143
    err = capsys.readouterr().err
    assert err == "pa-osc simulate: stopped by SIGTERM\n"
