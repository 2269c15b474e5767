"""Damaged sweep results: a truncated chunk is set aside and recomputed; misuse is refused."""

from __future__ import annotations

from pathlib import Path

import pytest

from pa_osc.cli import main
from pa_osc.errors import ConfigError, PaOscError
from pa_osc.sweep import SweepSpec, load_results, run_sweep, write_report
from pa_osc.sweep.results import DamagedChunkWarning

pytestmark = pytest.mark.needs("pandas", "pyarrow")

SPEC = """\
base: {base}
name: damaged
seed: 3
overrides: {{duration: 0.4, dt: 0.005, substeps: 1}}
random:
  count: 6
  target: {{annulus: {{margin: 0.2}}}}
"""


@pytest.fixture()
def spec_path(tmp_path: Path, repo_root: Path) -> Path:
    path = tmp_path / "spec.yaml"
    base = repo_root / "configs" / "scenarios" / "pa2_stabilization.yaml"
    path.write_text(SPEC.format(base=base))
    return path


def truncate(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def chunks(out: Path) -> list[Path]:
    return sorted(out.glob("part-*.parquet"))


def test_truncated_chunk_is_quarantined_and_its_rows_recomputed(
    spec_path: Path, tmp_path: Path
) -> None:
    spec = SweepSpec.from_yaml(spec_path)
    out = tmp_path / "results.parquet"
    run_sweep(spec, out, workers=1, max_rows=4, flush_rows=2, progress=False)
    first, _ = chunks(out)
    assert len(load_results(out)) == 4
    truncate(first)
    with pytest.warns(DamagedChunkWarning, match=r"damaged .*moved it to .*\.parquet\.bad"):
        summary = run_sweep(spec, out, workers=1, progress=False)
    assert (out / f"{first.name}.bad").is_file() and not first.exists()
    assert summary.skipped == 2  # only the intact chunk counted
    assert summary.computed == spec.rows - 2 and summary.complete
    frame = load_results(out)
    assert sorted(frame["row"]) == list(range(spec.rows))


def test_truncated_complete_table_is_recomputed(spec_path: Path, tmp_path: Path) -> None:
    spec = SweepSpec.from_yaml(spec_path)
    out = tmp_path / "results.parquet"
    assert run_sweep(spec, out, workers=1, progress=False).complete
    truncate(out / "data.parquet")
    with pytest.warns(DamagedChunkWarning, match="data.parquet is damaged"):
        summary = run_sweep(spec, out, workers=1, progress=False)
    assert summary.skipped == 0 and summary.computed == spec.rows and summary.complete
    assert sorted(load_results(out)["row"]) == list(range(spec.rows))


def test_report_on_a_damaged_table_warns_on_stderr_in_one_line(
    spec_path: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "results.parquet"
    run_sweep(
        SweepSpec.from_yaml(spec_path), out, workers=1, max_rows=4, flush_rows=2, progress=False
    )
    truncate(chunks(out)[0])
    png = tmp_path / "report.png"
    assert main(["sweep", "report", str(out), "--out", str(png)]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert err[0].startswith("pa-osc sweep: warning: ")
    assert "damaged" in err[0] and "a rerun of the sweep recomputes them" in err[0]
    assert png.read_bytes()[:4] == b"\x89PNG"
    # the rerun through the CLI says so too, then completes
    assert main(["sweep", str(spec_path), "--out", str(out), "--no-progress"]) == 0
    assert len(load_results(out)) == 6


def test_damaged_metadata_names_the_fix(spec_path: Path, tmp_path: Path) -> None:
    out = tmp_path / "results.parquet"
    spec = SweepSpec.from_yaml(spec_path)
    run_sweep(spec, out, workers=1, max_rows=1, progress=False)
    (out / "_sweep.json").write_text('{"key": "abc", "colu')
    with pytest.raises(ConfigError, match=r"_sweep.json is damaged.*--fresh"):
        run_sweep(spec, out, workers=1, progress=False)
    with pytest.raises(ConfigError, match="--fresh"):
        load_results(out)
    assert run_sweep(spec, out, workers=1, progress=False, fresh=True).complete


def test_report_of_a_spec_says_what_it_expects(
    spec_path: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code = main(["sweep", "report", str(spec_path), "--out", str(tmp_path / "r.png")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert "is a YAML file, not sweep results" in err[0]
    assert "wants the results directory a run wrote" in err[0]
    junk = tmp_path / "junk.parquet"
    junk.write_bytes(b"not parquet at all")
    with pytest.raises(PaOscError, match="not a readable Parquet file"):
        load_results(junk)


def test_library_refuses_negative_limits_and_tolerances(spec_path: Path, tmp_path: Path) -> None:
    spec = SweepSpec.from_yaml(spec_path)
    with pytest.raises(ConfigError, match=r"--limit\) must be ≥ 0, got -1"):
        run_sweep(spec, tmp_path / "a", max_rows=-1, progress=False)
    with pytest.raises(ConfigError, match="not a Dask scheduler address"):
        run_sweep(spec, tmp_path / "a", scheduler="banana", progress=False)
    assert not (tmp_path / "a").exists()  # refused before anything was written
    out = tmp_path / "b"
    run_sweep(spec, out, workers=1, max_rows=1, progress=False)
    with pytest.raises(ConfigError, match=r"tolerance must be a final error > 0 \[m\], got -1"):
        write_report(out, tmp_path / "r.png", tolerance=-1.0)
