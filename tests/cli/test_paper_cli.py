"""`pa-osc paper`: variants chosen once each, exit status from the goals, progress, tables."""

from __future__ import annotations

import io
import re
from pathlib import Path

import pytest

from pa_osc.cli import main
from pa_osc.errors import ConfigError
from pa_osc.tools.paper import (
    CaseResult,
    available_variants,
    format_comparison,
    format_table,
    missed_cases,
    select_cases,
)

REPO = Path(__file__).resolve().parents[2]
SCENARIOS = REPO / "configs" / "scenarios"


def short_case(folder: Path, name: str, *, bound: float, source: str = "pa2_stabilization") -> None:
    """A 0.5 s copy of a shipped case, judged against ``bound`` [m]."""
    text = (SCENARIOS / f"{source}.yaml").read_text()
    text = text.replace("duration: 20.0", "duration: 0.5").replace("dt: 0.001", "dt: 0.005")
    text = text.replace("../robots/", str(REPO / "configs" / "robots") + "/")
    text = text.replace("bound: 2.6e-5", f"bound: {bound}")
    text = text.replace(f"name: {source}", f"name: {name}")
    (folder / f"{name}.yaml").write_text(text)


def table_rows(output: str) -> list[str]:
    return [line for line in output.splitlines() if line.startswith("| pa2_stabilization")]


def cells(line: str) -> list[str]:
    """Cells of a Markdown table line, splitting on unescaped ``|``."""
    return re.split(r"(?<!\\)\|", line.strip())[1:-1]


def test_repeated_variant_runs_each_case_once(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    short_case(tmp_path, "pa2_stabilization", bound=10.0)
    code = main(["paper", "--scenarios", str(tmp_path), "--variants", ",", "--workers", "1"])
    out = capsys.readouterr().out
    assert code == 0
    assert len(table_rows(out)) == 2  # one row in each of the two tables, not two
    assert select_cases(tmp_path, ["", " ", ""]) == ["pa2_stabilization"]


def test_exit_status_1_when_a_case_misses_in_every_variant(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    short_case(tmp_path, "pa2_stabilization", bound=1e-12)
    short_case(tmp_path, "pa2_stabilization_exact", bound=1e-12)
    code = main(["paper", "--scenarios", str(tmp_path), "--workers", "2"])
    out = capsys.readouterr().out
    assert code == 1
    assert "goal missed in every variant run by the cases: pa2_stabilization " in out
    # met in one variant is enough
    short_case(tmp_path, "pa2_stabilization_exact", bound=10.0)
    assert main(["paper", "--scenarios", str(tmp_path), "--workers", "1"]) == 0
    out = capsys.readouterr().out
    assert "goal missed by the runs: pa2_stabilization\n" in out
    assert "in every variant" not in out


def test_unknown_variant_is_refused_with_the_ones_that_exist(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["paper", "--variants", "_bogus"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert "variant '_bogus' has no case file" in err[0]
    assert "'' (the paper's QP), '_exact', '_kv', '_r100'" in err[0]
    assert set(available_variants(SCENARIOS)) == {"", "_exact", "_kv", "_r100"}
    with pytest.raises(ConfigError, match="is not a folder of scenario files"):
        select_cases(SCENARIOS / "missing", [""])


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_shows_on_a_terminal_only(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    short_case(tmp_path, "pa2_stabilization", bound=10.0)
    argv = ["paper", "--scenarios", str(tmp_path), "--variants", "", "--workers", "1"]
    assert main(argv) == 0
    assert capsys.readouterr().err == ""  # not a terminal: no progress bar in logs
    terminal = Terminal()
    monkeypatch.setattr("sys.stderr", terminal)
    assert main(argv) == 0
    shown = terminal.getvalue()
    assert "paper cases" in shown and "1/1" in shown
    assert "pa2_stabilization: met" in shown
    assert main([*argv, "--no-progress"]) == 0
    assert terminal.getvalue() == shown


def result(name: str, value: float, bound: float) -> CaseResult:
    return CaseResult(
        name=name,
        metric="final_error",
        value=value,
        bound=bound,
        error_at_10s=0.0,
        start_error=1.0,
        max_abs_u=(1.0, 2.0),
        limits=(10.0, 10.0),
        max_abs_p1=0.0,
        joints_in_range=None,
    )


def test_tables_have_as_many_cells_in_every_line() -> None:
    results = [result("pa2_stabilization", 1e-6, 1e-5), result("pa2_stabilization_exact", 1, 1)]
    for table in (format_table(results), format_comparison(results)):
        lines = table.splitlines()
        widths = {len(cells(line)) for line in lines}
        assert len(widths) == 1, table
    header = format_table(results).splitlines()[0]
    assert r"max \|u\| / limit [N·m]" in header and r"max \|p1\|" in header


def test_missed_cases_needs_a_miss_in_every_variant() -> None:
    assert missed_cases([result("pa2_tracking", 2, 1), result("pa2_tracking_exact", 0, 1)]) == []
    assert missed_cases([result("pa2_tracking", 2, 1), result("pa3_tracking", 0, 1)]) == [
        "pa2_tracking"
    ]
