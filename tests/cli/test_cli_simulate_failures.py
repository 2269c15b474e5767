"""pa-osc simulate when things go wrong: outputs refused first, a run too big for memory,
a failed or diverging run (exit 1 with the time), the honest summary of a short run."""

from __future__ import annotations

import dataclasses
import importlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from pa_osc import Rollout
from pa_osc.cli import main
from pa_osc.cli.simulate import rollout_bytes, summary_lines
from pa_osc.config.scenario import Scenario
from pa_osc.errors import QPError
from pa_osc.simulation import RolloutBuffer

simulate_module = importlib.import_module("pa_osc.simulation.simulate")  # the module


@pytest.fixture(scope="module")
def short(reference_scenario: Callable[[str], Scenario]) -> Rollout:
    """A real 0.2 s run of the PA² stabilization case."""
    return simulate_module.simulate(
        reference_scenario("pa2_stabilization").with_overrides(duration=0.2)
    )


def fake_simulate(monkeypatch: pytest.MonkeyPatch, result: Rollout | Exception, steps: int = 0):
    """simulate() replaced: advance the plant ``steps`` times, then return or raise ``result``."""
    calls: list[Scenario] = []

    def fake(scenario: Scenario, *, plant: Any = None, **_: Any) -> Rollout:
        calls.append(scenario)
        q, dq = scenario.q0.copy(), np.zeros(scenario.robot.n)
        for _ in range(steps):
            q, dq = plant.step(q, dq, np.zeros(scenario.robot.n - 1), scenario.dt)
        if isinstance(result, Exception):
            raise result
        return result

    monkeypatch.setattr(simulate_module, "simulate", fake)
    return calls


def test_outputs_are_refused_before_the_scenario_is_run(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    calls = fake_simulate(monkeypatch, RuntimeError("must not run"))
    for flag, name, phrase in (
        ("--plot", "f.xyz", "not one of .png, .svg, .pdf"),
        ("--out", "r.csv", "not one of .npz"),
        ("--html", "r.htm", "not one of .html"),
    ):
        assert main(["simulate", "pa2_stabilization", flag, str(tmp_path / name)]) == 2
        assert phrase in capsys.readouterr().err
    (tmp_path / "dir.npz").mkdir()
    assert main(["simulate", "pa2_stabilization", "--out", str(tmp_path / "dir.npz")]) == 2
    assert "is a folder" in capsys.readouterr().err
    assert calls == []


def test_rollout_bytes_bounds_the_buffer_simulate_allocates() -> None:
    for n in (3, 10):
        buffer = RolloutBuffer(1000, n)
        real = sum(array.nbytes for array in buffer._arrays.values())
        estimate = rollout_bytes(1000, n)
        assert real <= estimate <= 1.25 * real  # int32 and bool columns count as 8 bytes


def test_a_run_too_big_for_memory_is_refused_with_the_estimate(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    calls = fake_simulate(monkeypatch, RuntimeError("must not run"))
    assert main(["simulate", "pa2_stabilization", "--duration", "1e6"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    need = rollout_bytes(10**9 + 1, 3) / 2**30
    assert f"1e+09 steps, a {need:.3g} GiB rollout" in err
    assert "give --duration" in err and "or a larger dt" in err
    assert calls == []


def test_an_exception_in_the_run_exits_1_naming_the_time_and_the_cause(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    fake_simulate(monkeypatch, QPError("the torque QP did not solve; raise qp.max_iter"), 250)
    assert main(["simulate", "pa2_stabilization", "--no-progress"]) == 1
    captured = capsys.readouterr()
    assert captured.err.strip() == (
        "pa-osc simulate: error: the run failed at t = 0.25 s: QPError: the torque QP did not "
        "solve; raise qp.max_iter"
    )
    assert "Traceback" not in captured.err


def test_a_rollout_that_failed_is_saved_and_exits_1(
    monkeypatch: pytest.MonkeyPatch,
    short: Rollout,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    q = np.array(short.q)
    q[150:] = np.nan
    error = {"type": "QPError", "message": "the torque QP did not solve", "t": 0.15}
    failed = dataclasses.replace(short, q=q, meta={**short.meta, "error": error})
    fake_simulate(monkeypatch, failed)
    out = tmp_path / "failed.npz"
    assert main(["simulate", "pa2_stabilization", "--out", str(out), "--no-progress"]) == 1
    captured = capsys.readouterr()
    assert captured.err.strip().splitlines() == [
        "pa-osc simulate: error: the run failed at t = 0.15 s: QPError: the torque QP did not solve"
    ]
    assert "149 steps of" in captured.out  # the summary of the finite rows
    assert f"wrote {out}" in captured.out
    assert Rollout.load(out).meta["error"] == error


def test_a_diverging_run_gets_a_warning(
    monkeypatch: pytest.MonkeyPatch, short: Rollout, capsys: pytest.CaptureFixture[str]
) -> None:
    rows = len(short)
    err = np.linspace(0.1, 1.0, rows)
    diverging = dataclasses.replace(short, err=err, saturated=np.ones((rows, 2), dtype=bool))
    fake_simulate(monkeypatch, diverging)
    assert main(["simulate", "pa2_stabilization", "--no-progress"]) == 0
    assert "  warning: the run diverged: ‖e‖ grew from 0.1 m" in capsys.readouterr().out
    fake_simulate(monkeypatch, short)
    assert main(["simulate", "pa2_stabilization", "--no-progress"]) == 0
    assert "diverged" not in capsys.readouterr().out


def test_the_summary_says_when_the_error_was_read(short: Rollout) -> None:
    assert "at the end (0.2 s)" in summary_lines(short)[1]
    assert "at 10 s" not in summary_lines(short)[1]
    rows = 2001  # 20 s at 10 ms
    buffer = RolloutBuffer(rows, 3)
    for k in range(rows):
        row = {name: getattr(short, name)[0] for name in ("q", "dq", "u", "tau_osc", "x")}
        buffer.append(
            t=0.01 * k,
            err=1.0 / (1 + k),
            x_des=np.zeros(2),
            p1=0.0,
            sigma_min=0.5,
            qp_iters=1,
            qp_status=0,
            saturated=np.zeros(2, dtype=bool),
            step_time=1e-5,
            **row,
        )
    long = buffer.freeze(meta=short.meta)
    line = summary_lines(long)[1]
    assert f"at 10 s {1.0 / 1001:.3e} m" in line


def test_a_figure_or_rollout_that_cannot_be_written_at_the_end_goes_to_the_temp_dir(
    monkeypatch: pytest.MonkeyPatch,
    short: Rollout,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    import pa_osc.config.outputs as outputs

    fake_simulate(monkeypatch, short)

    def full_disk(path: Any, payload: bytes) -> Path:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(outputs, "atomic_write_bytes", full_disk)
    out, plot = tmp_path / "r.npz", tmp_path / "f.png"
    args = ["simulate", "pa2_stabilization", "--out", str(out), "--plot", str(plot)]
    assert main([*args, "--no-progress"]) == 1  # the results are not where they were asked
    text = capsys.readouterr().err
    lines = [line for line in text.splitlines() if "could not write" in line]
    assert len(lines) == 2 and all("No space left on device" in line for line in lines)
    assert str(out) in lines[0] and str(plot) in lines[1]
    saved = Path(lines[0].rsplit(" is in ", 1)[1].removesuffix(" instead"))
    figure = Path(lines[1].rsplit(" is in ", 1)[1].removesuffix(" instead"))
    try:
        assert Rollout.load(saved).final_error() == short.final_error()
        assert figure.read_bytes()[:4] == b"\x89PNG"
    finally:
        saved.unlink(missing_ok=True)
        figure.unlink(missing_ok=True)
    assert not out.exists() and not plot.exists()
