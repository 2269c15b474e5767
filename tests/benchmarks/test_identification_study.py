"""``python -m benchmarks.identification_study``: excite → identify → track → stabilize.

The quick run (short excitations and runs, trials 1 and 4) checks that every part runs on
the twin and that its numbers are the ones the table prints; the full run's numbers are in
docs/identification.md.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from benchmarks import identification_study as study
from benchmarks.study_runs import EXACT_COUNTS, TRIALS, rig_variant
from pa_osc import ConfigError

pytest.importorskip("can")

ROOT = Path(__file__).resolve().parents[2]
TWIN = ROOT / "configs" / "rigs" / "pa2_rig_twin.yaml"


def test_the_trials_are_the_convergence_tables() -> None:
    from tests.hardware.test_hardware_convergence import TRIALS as TABLE

    assert [(list(q0), list(x)) for q0, x in TRIALS] == TABLE


def test_rig_variant_makes_paths_absolute_and_encoders_exact(tmp_path: Path) -> None:
    true = ROOT / "configs" / "robots" / "pa2_rig_true.yaml"  # a robot config with friction:
    path = rig_variant(
        TWIN, tmp_path / "exact.yaml", robot=true, exact_encoders=True, compensate=True
    )
    data = yaml.safe_load(path.read_text())
    assert Path(data["robot"]).is_absolute() and Path(data["emulator"]["plant"]).is_file()
    assert {j["encoder"]["counts_per_turn"] for j in data["joints"].values()} == {EXACT_COUNTS}
    assert data["emulator"]["encoder_latency"] == data["emulator"]["command_latency"] == 0.0
    assert data["controller"]["friction_compensation"] is True
    with pytest.raises(ConfigError, match=r"controller\.friction_compensation"):
        rig_variant(TWIN, tmp_path / "estimate.yaml", compensate=True)  # no friction: key


def test_quick_study_runs_and_prints_its_numbers(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    options = study.StudyOptions(**study.QUICK)  # type: ignore[arg-type]
    result = study.run_study(options, tmp_path, out=lambda _: None)
    free, bits = result.identified["noise-free"], result.identified["14-bit"]
    assert free.worst(("Izz", "mx", "my")) < 0.02  # the 2 % bar, noise-free
    assert bits.worst(("Izz", "mx", "my")) < 0.05  # 14-bit encoders and latency
    assert (tmp_path / "identified_14_bit.yaml").is_file()
    assert set(result.tracking) == {
        "estimated",
        "identified",
        "true",
        *(m + study.COMPENSATED for m in ("identified", "true")),
    }
    for rms, peak in result.tracking.values():
        assert 0 < rms <= peak < 0.05
    for errors in result.stabilization.values():
        assert errors.shape == (2,) and np.isfinite(errors).all()
    text = study.format_study(result)
    assert "| `Izz_1R` |" in text and "| identified, compensation |" in text
    ratio = result.tracking["identified"][0] / result.tracking["true"][0]
    assert f"| {ratio:.2f} |" in text
    compensated = 1e3 * result.stabilization["identified, compensation"]
    assert f"{np.nanmax(compensated):.2f}" in text


def test_a_rig_without_a_true_plant_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    code = study.main(["--quick", "--rig", str(ROOT / "configs" / "rigs" / "pa2_rig.yaml")])
    assert code == 2
    assert "no emulator.plant" in capsys.readouterr().err
