"""Sweeps: spec parsing, per-row determinism, metrics, the local pool, resume, CLI, report."""

from __future__ import annotations

import json
import math
import os
import signal
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from pa_osc.cli import main
from pa_osc.errors import ConfigError
from pa_osc.sweep import (
    AXES,
    SweepSpec,
    annulus_grid,
    columns,
    load_results,
    run_row,
    run_sweep,
    settle_time,
)

# columns that legitimately differ between two runs of the same rows
VOLATILE = ["wall_time", "cpu_time", "worker", "run_id"]


def write_spec(tmp_path: Path, repo_root: Path, body: str, name: str = "spec.yaml") -> Path:
    """A sweep spec over the PA² stabilization case, short and coarse."""
    base = repo_root / "configs" / "scenarios" / "pa2_stabilization.yaml"
    path = tmp_path / name
    path.write_text(f"base: {base}\n{body}")
    return path


TINY = """\
name: tiny
seed: 7
overrides: {duration: 0.6, dt: 0.005, substeps: 1}
grid:
  variant:
    - {name: pd, law: pd}
    - {name: id, law: id, kp: 25, kd: 10}
random:
  count: 3
  target: {annulus: {margin: 0.2}}
"""


@pytest.fixture()
def tiny_spec(tmp_path: Path, repo_root: Path) -> SweepSpec:
    return SweepSpec.from_yaml(write_spec(tmp_path, repo_root, TINY))


# ---------------------------------------------------------------- spec parsing
def test_spec_rows_and_values_are_deterministic(tiny_spec: SweepSpec) -> None:
    assert tiny_spec.rows == 6
    seed, values = tiny_spec.row_values(4)
    again = SweepSpec.from_payload(json.loads(json.dumps(tiny_spec.to_payload())))
    assert again.row_values(4) == (seed, values)
    assert values["variant"] == "id" and values["kp"] == 25.0 and values["law"] == "id"
    radius = math.hypot(*values["target"])
    assert 0.2 <= radius <= 2.8
    # different rows draw different targets, the grid varies slowest
    assert tiny_spec.row_values(3)[1]["target"] != values["target"]
    assert [tiny_spec.row_values(i)[1]["variant"] for i in range(6)] == ["pd"] * 3 + ["id"] * 3
    assert tiny_spec.key == again.key


def test_spec_unknown_key_names_file_and_key(tmp_path: Path, repo_root: Path) -> None:
    path = write_spec(tmp_path, repo_root, "name: bad\ngrid: {kpp: [1, 2]}\n")
    with pytest.raises(ConfigError, match=r"spec\.yaml: grid: unknown key 'kpp'; allowed") as err:
        SweepSpec.from_yaml(path)
    assert "kp" in str(err.value)


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ("grid: {convention: [y_up]}\n", r"'y_up' is not one of standard, y_cw, y_ccw"),
        ("grid: {r: [1]}\nrandom: {r: {uniform: [1, 2]}}\n", "in both grid and random"),
        ("random: {kp: {normal: [1, 2]}}\n", "unknown distribution 'normal'"),
        ("grid: {q0: [[1, 2]]}\n", "expected 3 numbers, got 2"),
        ("random: {count: 0}\n", "count must be a whole number ≥ 1"),
        ("grid: {mass_error: [-1.5]}\n", "relative errors must be > -1"),
        ("random: {r: {log_uniform: [0, 2]}}\n", "bounds must be > 0"),
    ],
)
def test_spec_rejects_bad_values(tmp_path: Path, repo_root: Path, body: str, message: str) -> None:
    path = write_spec(tmp_path, repo_root, "name: bad\n" + body)
    with pytest.raises(ConfigError, match=message):
        SweepSpec.from_yaml(path)


def test_axes_cover_the_issue() -> None:
    for axis in ("q0", "target", "kp", "kd", "r", "mode", "convention", "mass_error"):
        assert axis in AXES
    for axis in ("length_error", "inertia_error", "viscous", "coulomb"):
        assert axis in AXES


def test_annulus_grid_stays_inside() -> None:
    points = np.array(annulus_grid((0.5, 3.0), spacing=0.25, margin=0.1))
    radius = np.hypot(points[:, 0], points[:, 1])
    assert radius.min() >= 0.6 - 1e-9 and radius.max() <= 2.9 + 1e-9
    assert len(points) == len({tuple(p) for p in points.tolist()})
    # roughly the annulus area over the cell area
    expected = math.pi * (2.9**2 - 0.6**2) / 0.25**2
    assert abs(len(points) - expected) < 0.1 * expected
    with pytest.raises(ConfigError, match="leave no targets"):
        annulus_grid((0.0, 1.0), spacing=0.2, margin=1.0)


def test_settle_time_enters_and_stays() -> None:
    t = np.arange(6.0)
    assert settle_time(t, np.array([5, 0.5, 2, 0.5, 0.1, 0.0]), 1.0) == 3.0
    assert settle_time(t, np.zeros(6), 1.0) == 0.0
    assert math.isnan(settle_time(t, np.array([5, 0.5, 0.1, 0.1, 0.1, 2.0]), 1.0))


# ------------------------------------------------------------------ one row
def test_row_metrics_mismatch_and_convention(tmp_path: Path, repo_root: Path) -> None:
    body = """\
name: rows
overrides: {duration: 0.6, dt: 0.005}
grid:
  convention: [y_cw, y_ccw]
  mass_error: [0.0, 0.3]
  viscous: [0.0, 0.5]
"""
    spec = SweepSpec.from_yaml(write_spec(tmp_path, repo_root, body))
    payload = spec.to_payload()
    rows = [run_row(payload, i) for i in range(spec.rows)]
    assert all(row["ok"] for row in rows), [row["error"] for row in rows]
    assert set(rows[0]) == set(columns(3))
    nominal, heavy, sticky = rows[0], rows[2], rows[1]
    assert nominal["convention"] == "y_cw" and rows[4]["convention"] == "y_ccw"
    # same q0, other convention: another posture
    assert abs(nominal["x0_x"] - rows[4]["x0_x"]) > 0.1
    # the controller does not know the plant's mass or friction: the runs differ
    assert heavy["mass_error_1"] == pytest.approx(0.3)
    assert heavy["final_error"] != pytest.approx(nominal["final_error"], rel=1e-6)
    assert sticky["viscous"] == 0.5
    assert sticky["final_error"] != pytest.approx(nominal["final_error"], rel=1e-6)
    # friction dissipates the passive momentum: p1 is no longer conserved
    assert sticky["max_abs_p1"] > 100 * nominal["max_abs_p1"]
    assert nominal["max_abs_p1"] < 1e-6
    # deterministic: the same row again gives the same numbers
    again = run_row(payload, 0)
    for key in set(nominal) - set(VOLATILE):
        assert again[key] == nominal[key] or (
            again[key] != again[key] and nominal[key] != nominal[key]
        )
    assert 0.0 <= nominal["saturated_frac"] <= 1.0
    assert nominal["max_abs_u"] <= 10.0 + 1e-9
    assert nominal["min_sigma"] <= nominal["final_sigma"] + 1e-12


def test_failing_rollout_is_recorded_not_dropped(tmp_path: Path, repo_root: Path) -> None:
    body = (
        "name: fails\noverrides: {duration: 0.2, dt: 0.005}\n"
        "grid: {target: [[1.5, -1.0], [9, 0]]}\n"
    )
    spec = SweepSpec.from_yaml(write_spec(tmp_path, repo_root, body))
    good, bad = (run_row(spec.to_payload(), i) for i in range(2))
    assert good["ok"] and good["error"] == ""
    assert not bad["ok"]
    assert (
        bad["error"].startswith("TargetError:") and "outside the reachable annulus" in bad["error"]
    )
    assert bad["row"] == 1 and bad["seed"] >= 0 and math.isnan(bad["final_error"])


# ------------------------------------------------------------- local pool
@pytest.mark.needs("pandas", "pyarrow")
def test_local_pool_sweep_writes_a_pandas_table(tiny_spec: SweepSpec, tmp_path: Path) -> None:
    out = tmp_path / "results.parquet"
    summary = run_sweep(tiny_spec, out, workers=2, progress=False)
    assert summary.complete and summary.computed == 6 and summary.failed == 0
    import pandas as pd

    frame = pd.read_parquet(out)  # pandas alone reads the dataset directory
    assert sorted(frame["row"]) == list(range(6))
    assert frame["ok"].all()
    assert (out / "data.parquet").is_file() and not list(out.glob("part-*"))
    assert len(frame["worker"].unique()) >= 1
    # the pool computes what a serial call computes
    serial = run_row(tiny_spec.to_payload(), 4)
    pooled = frame.set_index("row").loc[4]
    assert pooled["final_error"] == serial["final_error"]
    assert pooled["settle_time"] == serial["settle_time"] or (
        math.isnan(pooled["settle_time"]) and math.isnan(serial["settle_time"])
    )
    # rerunning a complete sweep computes nothing
    again = run_sweep(tiny_spec, out, workers=2, progress=False)
    assert again.computed == 0 and again.skipped == 6 and again.complete


@pytest.mark.needs("pandas", "pyarrow")
def test_interrupted_sweep_resumes_without_recomputing(
    tiny_spec: SweepSpec, tmp_path: Path
) -> None:
    out = tmp_path / "results.parquet"
    seen: list[int] = []

    class InterruptError(Exception):
        pass

    def stop_after_two(row: Any) -> None:
        seen.append(int(row["row"]))
        if len(seen) == 2:
            raise InterruptError

    with pytest.raises(InterruptError):
        run_sweep(tiny_spec, out, workers=1, progress=False, flush_rows=1, on_row=stop_after_two)
    first = load_results(out)
    assert sorted(first["row"]) == sorted(seen)  # what finished is on disk
    assert first["run_id"].nunique() == 1

    summary = run_sweep(tiny_spec, out, workers=2, progress=False, max_rows=1)
    assert summary.computed == 1 and not summary.complete
    summary = run_sweep(tiny_spec, out, workers=2, progress=False)
    assert summary.skipped == 3 and summary.computed == 3 and summary.complete
    final = load_results(out)
    assert sorted(final["row"]) == list(range(6))  # every row exactly once
    by_row = final.set_index("row")
    for row in seen:  # the interrupted run's rows were not recomputed
        assert by_row.loc[row, "run_id"] == first["run_id"].iloc[0]
    assert final["run_id"].nunique() == 3


@pytest.mark.needs("pandas", "pyarrow")
def test_results_of_another_spec_are_refused(
    tiny_spec: SweepSpec, tmp_path: Path, repo_root: Path
) -> None:
    out = tmp_path / "results.parquet"
    run_sweep(tiny_spec, out, workers=1, progress=False, max_rows=1)
    other = SweepSpec.from_yaml(
        write_spec(tmp_path, repo_root, TINY.replace("seed: 7", "seed: 8"), "b.yaml")
    )
    with pytest.raises(ConfigError, match=r"holds results of another spec.*--fresh"):
        run_sweep(other, out, workers=1, progress=False)
    keep = out / "notes.txt"
    keep.write_text("not ours")
    summary = run_sweep(other, out, workers=1, progress=False, fresh=True, max_rows=1)
    assert summary.skipped == 0 and summary.computed == 1
    assert keep.read_text() == "not ours"  # --fresh removes only what a sweep wrote
    # a spec moved elsewhere is the same sweep: its rows are not recomputed
    moved = tmp_path / "moved"
    moved.mkdir()
    text = (tmp_path / "b.yaml").read_text()
    (moved / "b.yaml").write_text(text)
    again = run_sweep(
        SweepSpec.from_yaml(moved / "b.yaml"), out, workers=1, progress=False, max_rows=0
    )
    assert again.skipped == 1 and again.computed == 0


# ------------------------------------------------------------------- CLI
@pytest.mark.needs("pandas", "pyarrow")
def test_cli_runs_a_spec_and_draws_the_report(
    tmp_path: Path, repo_root: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = write_spec(tmp_path, repo_root, TINY)
    out = tmp_path / "results.parquet"
    code = main(["sweep", str(spec), "--out", str(out), "--workers", "2", "--no-progress"])
    assert code == 0
    assert "6 rollouts" in capsys.readouterr().out
    png, page = tmp_path / "report.png", tmp_path / "report.html"
    assert main(["sweep", "report", str(out), "--out", str(png), "--html", str(page)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = page.read_text()
    assert "variant=pd" in text and "variant=id" in text and "data:image/png;base64," in text
    from pa_osc.sweep.report import _draw

    fig = _draw(load_results(out), None)
    fig.canvas.draw()
    boxes = [ax.get_window_extent() for ax in fig.axes if ax.get_label() != "<colorbar>"]
    overlapping = [(a, b) for i, a in enumerate(boxes) for b in boxes[i + 1 :] if a.overlaps(b)]
    assert not overlapping  # no histogram drawn over another panel's bars
    assert sum(ax.get_xlabel() == "settling time [s]" for ax in fig.axes) == 2
    # misuse is a one-line error with exit status 2
    assert main(["sweep", "report", "--out", str(png)]) == 2
    assert "usage: pa-osc sweep report RESULTS" in capsys.readouterr().err
    assert main(["sweep", "report", str(tmp_path / "none"), "--out", str(png)]) == 2
    assert "not a sweep result" in capsys.readouterr().err


@pytest.mark.parametrize(
    "missing", ["pyarrow", pytest.param("pandas", marks=pytest.mark.needs("pyarrow"))]
)
def test_cli_without_the_sweep_extra_names_the_install(
    missing: str,
    tmp_path: Path,
    repo_root: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    spec = write_spec(tmp_path, repo_root, TINY)
    out = tmp_path / "results.parquet"
    monkeypatch.setitem(sys.modules, missing, None)  # `import missing` raises ImportError
    run = ["sweep", str(spec), "--out", str(out)]
    report = ["sweep", "report", str(out), "--out", str(tmp_path / "report.png")]
    for argv in (run, report):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert f"needs {missing}" in err and "pip install 'pa_osc[sweep]'" in err, err
        assert "Traceback" not in err
    assert not out.exists()


@pytest.mark.parametrize("name", ["pa2_workspace.yaml", "pa2_rig_trials.yaml"])
def test_reference_sweeps_load(repo_root: Path, name: str) -> None:
    spec = SweepSpec.from_yaml(repo_root / "configs" / "sweeps" / name)
    if name == "pa2_workspace.yaml":
        assert spec.rows >= 1000
        assert set(spec.grid) == {"convention", "variant", "target"}
        conventions = {spec.row_values(i)[1]["convention"] for i in (0, spec.rows - 1)}
        assert conventions == {"y_cw", "y_ccw"}
        assert spec.reach == (0.0, 3.0)
    else:
        assert spec.rows == 20 and spec.tolerance == 0.018
        draws = [spec.row_values(i)[1] for i in range(spec.rows)]
        assert all(set(values) == {"q0", "target"} for values in draws)
        q0 = np.array([values["q0"] for values in draws])
        assert np.all(np.abs(q0[:, 1:]) <= 2.5) and np.all(np.abs(q0[:, 0]) <= math.pi)
        radius = np.hypot(*np.array([values["target"] for values in draws]).T)
        assert radius.max() <= spec.reach[1] - 0.02


@pytest.mark.needs("pandas", "pyarrow")
def test_killed_pool_worker_is_replaced_and_no_row_is_lost(
    tiny_spec: SweepSpec, tmp_path: Path
) -> None:
    killed: list[int] = []

    def kill_a_pool_worker(row: Any) -> None:
        if not killed:
            pid = int(str(row["worker"]).rsplit(":", 1)[1])
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)

    out = tmp_path / "results.parquet"
    summary = run_sweep(tiny_spec, out, workers=2, progress=False, on_row=kill_a_pool_worker)
    assert killed and summary.complete and summary.failed == 0
    frame = load_results(out)
    assert sorted(frame["row"]) == list(range(tiny_spec.rows))
    assert frame["ok"].all()
    assert not frame["worker"].str.endswith(f":{killed[0]}").all()
