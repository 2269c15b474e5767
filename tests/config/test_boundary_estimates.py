"""One resource estimate before any work: refused with the estimate and the limit."""

from __future__ import annotations

from pathlib import Path

import pytest

from pa_osc.cli import main
from pa_osc.config import budget
from pa_osc.config.budget import check_memory, check_time, duration_text, size_text
from pa_osc.errors import ConfigError


def _sweep(tmp_path: Path, configs_dir: Path, extra: str, spacing: str = "0.3") -> Path:
    text = (configs_dir / "sweeps" / "pa2_workspace.yaml").read_text()
    text = text.replace("../scenarios/", f"{configs_dir / 'scenarios'}/")
    text = text.replace("spacing: 0.3", f"spacing: {spacing}")
    path = tmp_path / "spec.yaml"
    path.write_text(text + extra)
    return path


def test_the_checks_name_the_estimate_and_the_limit(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(budget, "MEMORY_LIMIT", 2**30)
    check_memory(2**29, what="x", fix="y")
    with pytest.raises(ConfigError, match=r"x needs about 2 GiB of memory \(over the 1 GiB"):
        check_memory(2**31, what="x", fix="y")
    check_time(86400.0, what="x", fix="y")
    with pytest.raises(ConfigError, match="at least 1 years of computing"):
        check_time(365 * 86400.0, what="x", fix="y")
    assert size_text(179 * 2**30) == "179 GiB" and duration_text(5400) == "1.5 h"


def test_a_trillion_random_rows_are_refused_up_front(
    tmp_path: Path, configs_dir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = _sweep(tmp_path, configs_dir, "random:\n  count: 1000000000000\n")
    out = tmp_path / "results"
    assert main(["sweep", str(spec), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "rows needs about" in err and "PiB of memory" in err and "--limit" in err
    assert not out.exists()  # refused before any work


def test_a_sweep_too_long_to_run_is_refused_with_its_time(
    tmp_path: Path,
    configs_dir: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(budget, "TIME_LIMIT", 86400.0)  # the check, not the default limit
    spec = _sweep(tmp_path, configs_dir, "").read_text()
    spec = spec.replace("duration: 10.0", "duration: 100000.0")
    path = tmp_path / "long.yaml"
    path.write_text(spec)
    assert main(["sweep", str(path), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert "rollouts of 2e+07 steps" in err and "of computing (over the 1 days" in err


def test_a_fine_lattice_is_refused_before_it_is_built(
    tmp_path: Path, configs_dir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = _sweep(tmp_path, configs_dir, "", spacing="0.0000001")
    assert main(["sweep", str(spec), "--out", str(tmp_path / "r")]) == 2
    assert "lattice points: it needs about" in capsys.readouterr().err


def test_simulate_keeps_its_estimate(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", "pa2_stabilization", "--duration", "1e6"]) == 2
    err = capsys.readouterr().err
    assert "1e+09 steps, a 179 GiB rollout" in err and "give --duration" in err
