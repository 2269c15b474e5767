"""pa-osc simulate and pa-osc paper end to end, and the README's first example."""

from __future__ import annotations

import os
import re
import shutil
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from pa_osc import Rollout
from pa_osc.cli import main
from pa_osc.tools.paper import CaseResult, format_comparison, run_cases


def test_simulate_prints_summary_and_writes_rollout_and_figure(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], scenario_path: Callable[[str], Path]
) -> None:
    out, plot = tmp_path / "run.npz", tmp_path / "fig.png"
    code = main(
        [
            "simulate",
            str(scenario_path("pa2_stabilization")),
            "--duration",
            "2",
            "--out",
            str(out),
            "--plot",
            str(plot),
            "--no-progress",
        ]
    )
    text = capsys.readouterr().out
    assert code == 0
    for needle in (
        "error: start",
        "final",
        "max |u| / limit",
        "max |p1| drift",
        "min σ(J)",
        "control step: median",
    ):
        assert needle in text
    rollout = Rollout.load(out)
    assert rollout.t[-1] == pytest.approx(2.0)
    assert plot.stat().st_size > 10_000
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    final = float(re.search(r"final ([0-9.e+-]+) m", text).group(1))  # type: ignore[union-attr]
    assert final == pytest.approx(rollout.final_error(), rel=1e-3)


def test_simulate_reports_bad_scenario_as_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], configs_dir: Path
) -> None:
    bad = tmp_path / "bad.yaml"
    text = (configs_dir / "scenarios" / "pa2_stabilization.yaml").read_text()
    text = text.replace("law: pd", "lawz: pd")
    bad.write_text(text.replace("../robots/", str(configs_dir / "robots") + "/"))
    code = main(["simulate", str(bad), "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2
    assert "unknown key 'lawz'" in err
    assert str(bad) in err


def test_paper_cases_run_and_compare(tmp_path: Path, configs_dir: Path) -> None:
    """Shortened copies of two cases through run_cases with two processes."""
    for name in ("pa2_stabilization", "pa2_tracking"):
        text = (configs_dir / "scenarios" / f"{name}.yaml").read_text()
        text = text.replace("duration: 20.0", "duration: 6.0")
        text = text.replace("../robots/", str(configs_dir / "robots") + "/")
        (tmp_path / f"{name}.yaml").write_text(text)
    results = run_cases(tmp_path, ["pa2_stabilization", "pa2_tracking"], workers=2)
    by_name = {r.name: r for r in results}
    assert by_name["pa2_stabilization"].metric == "final_error"
    assert by_name["pa2_tracking"].metric == "max_error_last_5s"
    assert by_name["pa2_stabilization"].value < by_name["pa2_stabilization"].start_error / 100
    assert all(r.torques_in_limits for r in results)
    assert all(r.max_abs_p1 < 1e-8 for r in results)
    table = format_comparison(results)
    assert "| pa2_stabilization | final ‖e‖ | 2.60e-05 m |" in table  # one format: .2e
    assert "pa3_tracking" not in table


def test_comparison_marks_missed_goals() -> None:
    common = dict(
        error_at_10s=0.0,
        start_error=1.0,
        max_abs_u=(1.0,),
        limits=(10.0,),
        max_abs_p1=0.0,
        joints_in_range=None,
    )
    met = CaseResult("pa3_stabilization_exact", "final_error", 1e-6, 4.64e-4, **common)
    missed = CaseResult("pa3_stabilization", "final_error", 1e-3, 4.64e-4, **common)
    saturating = CaseResult(
        "pa3_stabilization_kv",
        "final_error",
        1e-6,
        4.64e-4,
        **{**common, "max_abs_u": (10.5,)},
    )
    assert met.meets_goal and not missed.meets_goal and not saturating.meets_goal
    row = next(
        line
        for line in format_comparison([missed, met, saturating]).splitlines()
        if line.startswith("| pa3_stabilization")
    )
    assert row.count("✗") == 2 and row.count("✓") == 1


def test_readme_first_example_runs(tmp_path: Path, repo_root: Path) -> None:
    """The README's first Python block, run as written from a copy of the repo's configs."""
    readme = (repo_root / "README.md").read_text()
    block = re.search(r"```python\n(.*?)```", readme, re.S)
    assert block is not None
    shutil.copytree(repo_root / "configs", tmp_path / "configs")
    cwd = Path.cwd()
    os.chdir(tmp_path)
    try:
        namespace: dict[str, object] = {}
        exec(compile(block.group(1), "README.md", "exec"), namespace)
    finally:
        os.chdir(cwd)
    rollout = Rollout.load(tmp_path / "out" / "run.npz")
    assert rollout.final_error() < 2.6e-5
    u = np.asarray(namespace["u"])
    assert u.shape == (2,)
    assert np.all(np.abs(u) <= 10.0)


def test_simulate_finds_a_shipped_scenario_by_name_from_any_directory(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)  # no configs/ here
    code = main(
        ["simulate", "pa2_stabilization", "--duration", "0.2", "--out", "run.npz", "--no-progress"]
    )
    assert code == 0, capsys.readouterr().err
    rollout = Rollout.load(tmp_path / "run.npz")
    assert rollout.meta["scenario"] == "pa2_stabilization"
    assert rollout.t[-1] == pytest.approx(0.2)


def test_an_unknown_scenario_name_lists_the_shipped_ones(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    code = main(["simulate", "pa2_stabilisation", "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2
    assert "no shipped scenario of that name" in err
    assert "pa2_stabilization" in err and "pa3_tracking" in err
