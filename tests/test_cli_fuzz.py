"""Bad command lines, subcommand by subcommand: exit 2, one or two lines, cause and fix.

Every row of :data:`BAD` is a command line a user could type by mistake. It must exit
with status 2 and print one or two lines on stderr, starting ``pa-osc``, containing
``cause`` (what is wrong) and ``fix`` (what to do instead), never a traceback, and must
not create the output it names (``{out}``): a mistake is refused before any work.

To cover another subcommand, add its rows under its name in :data:`BAD`; the argv may
use the placeholders of :func:`files` (``{spec}``, ``{results}``, ``{out}``, ...).
Rows run in-process through :func:`pa_osc.cli.main` (fast); rows marked
``subprocess=True`` run ``python -m pa_osc`` for real, as a user would.
"""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

from pa_osc.cli import build_parser, main


@dataclass(frozen=True)
class Bad:
    """One bad command line and the fragments its error message must contain."""

    argv: tuple[str, ...]
    cause: str
    fix: str
    subprocess: bool = False


def bad(*argv: str, cause: str, fix: str, subprocess: bool = False) -> Bad:
    return Bad(tuple(argv), cause, fix, subprocess)


SEE_SWEEP = "see `pa-osc sweep --help`"
SEE_PAPER = "see `pa-osc paper --help`"
SEE_URDF = "see `pa-osc urdf --help`"

# fmt: off
BAD: dict[str, list[Bad]] = {
    "pa-osc": [
        bad(cause="the following arguments are required: COMMAND", fix="see `pa-osc --help`"),
        bad("bogus", cause="invalid choice: 'bogus'", fix="see `pa-osc --help`"),
        bad("Sweep", cause="invalid choice: 'Sweep'", fix="choose from", subprocess=True),
        bad("--bogus", cause="unknown option '--bogus' before the COMMAND", fix="go after it"),
        bad("--out", "x", "sweep", cause="unknown option '--out'", fix="pa-osc COMMAND --option"),
        bad("--version=2", cause="ignored explicit argument '2'", fix="see `pa-osc --help`"),
    ],
    "sweep": [
        bad("sweep", cause="required: SPEC.yaml|report, -o/--out", fix=SEE_SWEEP),
        bad("sweep", "{spec}", cause="required: -o/--out", fix=SEE_SWEEP),
        bad("sweep", "{spec}", "--out", cause="expected one argument", fix=SEE_SWEEP),
        bad("sweep", "{spec}", "--out", "{out}", "--limit", "-1", cause="must be ≥ 0, got -1",
            fix="how many of the missing rows to compute"),
        bad("sweep", "{spec}", "--out", "{out}", "--limit", "-1", cause="--limit: must be ≥ 0",
            fix=SEE_SWEEP, subprocess=True),
        bad("sweep", "{spec}", "--out", "{out}", "--limit", "all", cause="not a whole number",
            fix="an integer ≥ 0"),
        bad("sweep", "{spec}", "--out", "{out}", "--workers", "0", cause="must be ≥ 1, got 0",
            fix="the number of local worker processes"),
        bad("sweep", "{spec}", "--out", "{out}", "--workers", "-3", cause="must be ≥ 1, got -3",
            fix=SEE_SWEEP),
        bad("sweep", "{spec}", "--out", "{out}", "--workers", "1e3", cause="not a whole number",
            fix="an integer ≥ 1"),
        bad("sweep", "{spec}", "--out", "{out}", "--scheduler", "banana",
            cause="'banana' is not a Dask scheduler address", fix="tcp://127.0.0.1:8786"),
        bad("sweep", "{spec}", "--out", "{out}", "--scheduler", "banana",
            cause="not a Dask scheduler address", fix="[PROTOCOL://]HOST:PORT", subprocess=True),
        bad("sweep", "{spec}", "--out", "{out}", "--scheduler", "http:/x:1",
            cause="not a Dask scheduler address", fix="dask scheduler"),
        bad("sweep", "{spec}", "--out", "{out}", "--scheduler", "tcp://127.0.0.1:8786",
            "--workers", "2", cause="not both", fix="give --workers (local pool) or --scheduler"),
        bad("sweep", "{missing}", "--out", "{out}", cause="cannot read the file",
            fix="check the path"),
        bad("sweep", "{results}", "--out", "{out}", cause="is a directory",
            fix="pa-osc sweep report"),
        bad("sweep", "{robot}", "--out", "{out}", cause="unknown key", fix="allowed keys are"),
        bad("sweep", "{binary}", "--out", "{out}", cause="not valid YAML", fix="fix the syntax"),
        bad("sweep", "{spec}", "--out", "{afile}", cause="is a file",
            fix="choose another --out"),
        bad("sweep", "{spec}", "--out", "{results}", "--limit", "0",
            cause="holds results of another spec", fix="--fresh"),
        bad("sweep", "{spec}", "--out", "{out}", "--html", "{tmp}/r.html",
            cause="--html and --tolerance are for", fix="pa-osc sweep report RESULTS"),
        bad("sweep", "{spec}", "--out", "{out}", "--tolerance", "0.1",
            cause="--html and --tolerance are for", fix="pa-osc sweep report RESULTS"),
        bad("sweep", "{spec}", "{spec}", "--out", "{out}", cause="unexpected argument",
            fix="pa-osc sweep SPEC.yaml --out"),
        bad("sweep", "{spec}", "--out", "{out}", "--bogus",
            cause="unrecognized arguments: --bogus", fix=SEE_SWEEP),
        bad("sweep", "{spec}", "--out", "{out}", "--fresh=yes", cause="ignored explicit argument",
            fix=SEE_SWEEP),
    ],
    "sweep report": [
        bad("sweep", "report", "--out", "{out}.png", cause="usage: pa-osc sweep report RESULTS",
            fix="the --out directory of a sweep run"),
        bad("sweep", "report", "{results}", cause="required: -o/--out", fix=SEE_SWEEP),
        bad("sweep", "report", "{spec}", "--out", "{out}.png",
            cause="is a YAML file, not sweep results", fix="wants the results directory"),
        bad("sweep", "report", "{spec}", "--out", "{out}.png", cause="not sweep results",
            fix="pa-osc sweep SPEC.yaml --out", subprocess=True),
        bad("sweep", "report", "{junk}", "--out", "{out}.png",
            cause="not a readable Parquet file", fix="wants the results directory"),
        bad("sweep", "report", "{tmp}/none", "--out", "{out}.png",
            cause="not a sweep result (no _sweep.json)", fix="pa-osc sweep SPEC.yaml --out"),
        bad("sweep", "report", "{empty}", "--out", "{out}.png", cause="not a sweep result",
            fix="run `pa-osc sweep"),
        bad("sweep", "report", "{results}", "--out", "{out}.png", "--tolerance", "-1",
            cause="must be finite and > 0, got -1", fix="counted as converged"),
        bad("sweep", "report", "{results}", "--out", "{out}.png", "--tolerance", "0",
            cause="> 0, got 0", fix=SEE_SWEEP),
        bad("sweep", "report", "{results}", "--out", "{out}.png", "--tolerance", "nan",
            cause="must be finite", fix="e.g. 0.001"),
        bad("sweep", "report", "{results}", "--out", "{out}.png", "--tolerance", "tight",
            cause="'tight' is not a number", fix="counted as converged"),
        bad("sweep", "report", "{results}", "--out", "{out}.xyz", cause="the report is a PNG",
            fix="ending in .png"),
        bad("sweep", "report", "{results}", "--out", "{out}.png", "--html", "{out}.txt",
            cause="--html", fix="ending in .html"),
        bad("sweep", "report", "{results}", "--out", "{afile}/r.png", cause="is a file, not a "
            "folder", fix="choose another path"),
        bad("sweep", "report", "{results}", "--out", "{folder_png}", cause="is a directory",
            fix="give the file to write"),
        bad("sweep", "report", "{results}", "--out", "{out}.png", "--workers", "2",
            cause="are for running a spec", fix="drop them"),
        bad("sweep", "report", "{results}", "--out", "{out}.png", "--limit", "3",
            cause="are for running a spec", fix="drop them"),
    ],
    "campaign": [
        bad("campaign", "--cases", "0", cause="must be ≥ 1, got 0", fix="the number of cases"),
        bad("campaign", "--workers", "two", cause="'two' is not a whole number",
            fix="the number of processes"),
        bad("campaign", "--seed", "-1", cause="must be ≥ 0, got -1", fix="the first case's seed"),
        bad("campaign", "--json", "{tmp}/campaign.txt", cause="'.txt' is not one of .json",
            fix="name the file with one of them"),
        bad("campaign", "--cases", cause="expected one argument", fix="see `pa-osc campaign --help`"),
    ],
    "paper": [
        bad("paper", "--variants", "_bogus", cause="variant '_bogus' has no case file",
            fix="the variants that exist there: '' (the paper's QP), '_exact'"),
        bad("paper", "--variants", "_bogus,_exact", cause="'_bogus' has no case file",
            fix="--variants ,_exact", subprocess=True),
        bad("paper", "--variants", "exact", cause="variant 'exact' has no case file",
            fix="'_exact'"),
        bad("paper", "--scenarios", "{tmp}/none", cause="is not a folder of scenario files",
            fix="leave it out for the shipped ones"),
        bad("paper", "--scenarios", "{empty}", cause="holds none of the paper's case files",
            fix="give --scenarios a folder that does"),
        bad("paper", "--scenarios", "{afile}", cause="is not a folder", fix="give --scenarios"),
        bad("paper", "--workers", "0", cause="must be ≥ 1, got 0", fix=SEE_PAPER),
        bad("paper", "--workers", "two", cause="'two' is not a whole number",
            fix="the number of processes"),
        bad("paper", "--out", "{afile}", cause="is a file", fix="give a folder name"),
        bad("paper", "--bogus", cause="unrecognized arguments: --bogus", fix=SEE_PAPER),
        bad("paper", "pa2", cause="unrecognized arguments: pa2", fix=SEE_PAPER),
    ],
    "urdf": [
        bad("urdf", cause="one of the arguments --config --n is required", fix=SEE_URDF),
        bad("urdf", "--n", "2", cause="N ≥ 3", fix="pass n ≥ 3"),
        bad("urdf", "--n", "2", cause="N ≥ 3", fix="pass n ≥ 3", subprocess=True),
        bad("urdf", "--n", "-5", cause="N ≥ 3", fix="pass n ≥ 3"),
        bad("urdf", "--n", "301", "-o", "{out}", cause="above the supported maximum N = 300",
            fix="give --n 300 or fewer"),
        bad("urdf", "--n", "1000000000", cause="above the supported maximum",
            fix="give --n 300 or fewer", subprocess=True),
        bad("urdf", "--n", "3e2", cause="invalid int value: '3e2'", fix=SEE_URDF),
        bad("urdf", "--n", "3", "--config", "{robot}", cause="not allowed with argument --n",
            fix=SEE_URDF),
        bad("urdf", "--n", "3", "--convention", "sideways", cause="invalid choice: 'sideways'",
            fix="choose from 'standard', 'y_cw', 'y_ccw'"),
        bad("urdf", "--config", "{missing}", cause="cannot read the file", fix="check the path"),
        bad("urdf", "--config", "{spec}", "-o", "{out}", cause="unknown key 'base'",
            fix="allowed keys are"),
        bad("urdf", "--config", "{binary}", cause="not valid YAML", fix="fix the syntax"),
        bad("urdf", "--config", "{empty}", cause="Is a directory", fix="check the path"),
        bad("urdf", "--n", "3", "-o", "{empty}", cause="is a directory",
            fix="give the URDF file to write"),
        bad("urdf", "--n", "3", "-o", "{afile}/x.urdf", cause="a file is in the way",
            fix="choose another path"),
        bad("urdf", "--n", "3", "--quiet=1", cause="ignored explicit argument", fix=SEE_URDF),
    ],
}
# fmt: on


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory, repo_root: Path) -> dict[str, str]:
    """The paths the placeholders stand for (``{out}`` is made fresh per row)."""
    from pa_osc.sweep import run_sweep

    tmp = tmp_path_factory.mktemp("fuzz")
    base = repo_root / "configs" / "scenarios" / "pa2_stabilization.yaml"
    spec = tmp / "spec.yaml"
    spec.write_text(
        f"base: {base}\nname: fuzz\noverrides: {{duration: 0.1, dt: 0.01, substeps: 1}}\n"
    )
    other = tmp / "other.yaml"
    other.write_text(spec.read_text().replace("name: fuzz", "name: other"))
    results = tmp / "results.parquet"
    run_sweep(other, results, workers=1, progress=False)
    (tmp / "binary.yaml").write_bytes(b"\x00\x01\x02binary")
    (tmp / "junk.parquet").write_text("not parquet")
    (tmp / "afile").write_text("a file")
    (tmp / "empty").mkdir()
    (tmp / "folder.png").mkdir()
    return {
        "tmp": str(tmp),
        "spec": str(spec),
        "results": str(results),
        "robot": str(repo_root / "configs" / "robots" / "pa2.yaml"),
        "missing": str(tmp / "missing.yaml"),
        "binary": str(tmp / "binary.yaml"),
        "junk": str(tmp / "junk.parquet"),
        "afile": str(tmp / "afile"),
        "empty": str(tmp / "empty"),
        "folder_png": str(tmp / "folder.png"),
    }


ROWS = [(group, row) for group, rows in BAD.items() for row in rows]


def _row_id(item: tuple[str, Bad]) -> str:
    group, row = item
    return f"{group}: {' '.join(row.argv) or '(nothing)'}" + (" [subprocess]" * row.subprocess)


def check(code: int, err: str, row: Bad) -> None:
    lines = err.strip().splitlines()
    assert code == 2, err
    assert "Traceback" not in err
    assert 1 <= len(lines) <= 2, err
    assert lines[0].startswith("pa-osc") and ": error: " in lines[0], err
    assert row.cause in err, err
    assert row.fix in err, err


@pytest.mark.parametrize("item", ROWS, ids=[_row_id(item) for item in ROWS])
def test_bad_command_line_exits_2_with_cause_and_fix(
    item: tuple[str, Bad],
    files: dict[str, str],
    tmp_path: Path,
    repo_root: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    _, row = item
    out = tmp_path / "out"
    argv = [arg.format(**files, out=out) for arg in row.argv]
    if row.subprocess:
        env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(repo_root), *sys.path])}
        done = subprocess.run(
            [sys.executable, "-m", "pa_osc", *argv],
            capture_output=True,
            text=True,
            env=env,
            check=False,
            cwd=tmp_path,
        )
        check(done.returncode, done.stderr, row)
        assert done.stdout == ""
    else:
        code = main(argv)
        captured = capsys.readouterr()
        check(code, captured.err, row)
        assert captured.out == ""
    # refused before any work: the output it names was not created
    assert not [p for p in tmp_path.iterdir() if p.name.startswith("out")]


def test_the_table_covers_every_group_with_enough_rows() -> None:
    assert {"pa-osc", "sweep", "sweep report", "paper", "urdf"} <= set(BAD)
    assert all(len(rows) >= 5 for rows in BAD.values())
    assert sum(row.subprocess for _, row in ROWS) >= 5
    keys = [(row.argv, row.subprocess) for _, row in ROWS]
    assert len(set(keys)) == len(keys)  # no row is there twice


@pytest.mark.parametrize("command", [[], *([name] for name in ("sweep", "paper", "urdf"))])
def test_help_is_not_an_error(command: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    assert main([*command, "--help"]) == 0
    captured = capsys.readouterr()
    assert captured.out.startswith("usage: pa-osc") and captured.err == ""


def test_every_registered_subcommand_has_help() -> None:
    parser = build_parser()
    (commands,) = [a for a in parser._actions if a.dest == "command"]
    assert {"sweep", "paper", "urdf"} <= set(commands.choices)  # type: ignore[arg-type]
