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

import dataclasses
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import yaml

from pa_osc.cli import build_parser, main
from pa_osc.config.scenario import Scenario
from pa_osc.simulation.simulate import simulate


@dataclass(frozen=True)
class Bad:
    """One bad command line and the fragments its error message must contain."""

    argv: tuple[str, ...]
    cause: str
    fix: str
    subprocess: bool = False
    code: int = 2  # 1: the input was fine but the run failed (and says when and why)


def bad(*argv: str, cause: str, fix: str, subprocess: bool = False, code: int = 2) -> Bad:
    return Bad(tuple(argv), cause, fix, subprocess, code)


SEE_SWEEP = "see `pa-osc sweep --help`"
SEE_PAPER = "see `pa-osc paper --help`"
SEE_URDF = "see `pa-osc urdf --help`"
SEE_SIM = "see `pa-osc simulate --help`"
SEE_VIEW = "see `pa-osc view --help`"
SEE_BENCH = "see `pa-osc bench --help`"
SHIPPED = "give a path to a YAML file or one of:"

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
        bad("campaign", "--cases", cause="expected one argument",
            fix="see `pa-osc campaign --help`"),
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
    "simulate": [
        bad("simulate", cause="required: scenario", fix=SEE_SIM),
        bad("simulate", "nope", cause="no shipped scenario of that name", fix=SHIPPED),
        bad("simulate", "{scenario}", "--plot", "{out}.xyz",
            cause="the extension '.xyz' is not one of .png, .svg, .pdf", fix="name the file"),
        bad("simulate", "{scenario}", "--plot", "{out}.xyz", cause="'.xyz' is not one of",
            fix="name the file with one of them", subprocess=True),
        bad("simulate", "{scenario}", "--out", "{out}.csv", cause="--out rollout",
            fix="not one of .npz"),
        bad("simulate", "{scenario}", "--html", "{out}.htm", cause="--html replay",
            fix="not one of .html"),
        bad("simulate", "{scenario}", "--out", "{folder_npz}", cause="is a folder",
            fix="give a file name inside it"),
        bad("simulate", "{scenario}", "--plot", "{afile}/f.png", cause="cannot create a file in",
            fix="choose a writable folder"),
        bad("simulate", "{scenario}", "--duration", "1e9", cause="≤ 1e+06 [s], got 1000000000",
            fix="give a time > 0"),
        bad("simulate", "pa2_stabilization", "--duration", "1e6", "--out", "{out}.npz",
            cause="1e+09 steps, a 179 GiB rollout", fix="give --duration"),
        bad("simulate", "pa3_tracking", "--duration", "5e5", cause="GiB rollout",
            fix="or a larger dt", subprocess=True),
        bad("simulate", "{scenario}", "--duration", "-1", cause="must be a finite number > 0",
            fix="give a time > 0 in [s]"),
        bad("simulate", "{scenario}", "--duration", "0.105", cause="does not divide duration",
            fix="give dt = 0.0105 s (10 periods) or duration = 0.1 s"),
        bad("simulate", "{scenario}", "--duration", "soon", cause="invalid float value: 'soon'",
            fix=SEE_SIM),
        bad("simulate", "{scenario}", "--mode", "fast", cause="invalid choice: 'fast'",
            fix="choose from 'paper', 'exact'"),
        bad("simulate", "{scenario}", "--fps", "1000000", "--html", "{out}.html",
            cause="at most 240 keyframes per second", fix="give --fps 240 or less"),
        bad("simulate", "{scenario}", "--fps", "0", cause="must be > 0, got 0", fix=SEE_SIM),
        bad("simulate", "{scenario}", "--speed", "-2", cause="must be > 0, got -2", fix=SEE_SIM),
        bad("simulate", "{scenario}", "--port", "70000", cause="a port is 0..65535",
            fix=SEE_SIM),
        bad("simulate", "{dt_bad}", cause="dt = 0.3 s does not divide duration = 1.0 s",
            fix="give dt = 0.333333 s (3 periods) or duration = 0.9 s"),
        bad("simulate", "{dt_bad}", cause="does not divide", fix="give dt = 0.333333 s",
            subprocess=True),
        bad("simulate", "{broken_urdf}", cause="the URDF has no <link> elements",
            fix="describe the arm's links"),
        bad("simulate", "{robot}", cause="unknown key", fix="allowed keys are"),
        bad("simulate", "{binary}", cause="not valid YAML", fix="fix the syntax"),
        bad("simulate", "{failing}", "--no-progress", cause="the run failed at t = ",
            fix="lower the gains or the torque limits, or shorten dt", code=1),
        bad("simulate", "{scenario}", "--bogus", cause="unrecognized arguments: --bogus",
            fix=SEE_SIM),
    ],
    "view": [
        bad("view", cause="required: RUN.npz", fix=SEE_VIEW),
        bad("view", "{tmp}/nope.npz", cause="no such rollout file", fix="check the path"),
        bad("view", "{tmp}/nope.npz.partial", cause="no such journal file", fix="check the path"),
        bad("view", "{tmp}/folder.partial", cause="is a folder, not a journal file",
            fix="give the LOG.npz.partial a rig run left"),
        bad("view", "{empty}", cause="is a folder, not a rollout file",
            fix="give the .npz written by `pa-osc simulate --out`"),
        bad("view", "{random}", cause="not a pa_osc rollout", fix="check the file"),
        bad("view", "{random}", cause="not a pa_osc rollout", fix="check the file",
            subprocess=True),
        bad("view", "{truncated}", cause="cannot read the rollout", fix="save the run again"),
        bad("view", "{foreign}", cause="no 'meta' entry", fix="not a pa_osc rollout file"),
        bad("view", "{pickled}", cause="cannot read the rollout (ValueError)",
            fix="save the run again"),
        bad("view", "{nan_run}", "--html", "{out}.html", cause="no finite sample to replay",
            fix="smaller dt or lower gains"),
        bad("view", "{rollout}", "--html", "{out}.htm", cause="not one of .html",
            fix="name the file with one of them"),
        bad("view", "{rollout}", "--html", "{afile}/r.html", cause="cannot create a file in",
            fix="choose a writable folder"),
        bad("view", "{rollout}", "--fps", "1000000", cause="at most 240 keyframes per second",
            fix="give --fps 240 or less"),
        bad("view", "{rollout}", "--fps", "1e6", cause="--fps: at most 240", fix=SEE_VIEW,
            subprocess=True),
        bad("view", "{rollout}", "--speed", "0", cause="must be > 0, got 0", fix=SEE_VIEW),
        bad("view", "{rollout}", "--viz-seconds", "nan", cause="must be > 0, got nan",
            fix=SEE_VIEW),
        bad("view", "{rollout}", "--port", "-1", cause="a port is 0..65535", fix=SEE_VIEW),
        bad("view", "{rollout}", "{rollout}", cause="unrecognized arguments", fix=SEE_VIEW),
    ],
    "bench": [
        bad("bench", "--scenario", "nope", cause="no shipped scenario of that name", fix=SHIPPED),
        bad("bench", "--scenario", "nope", cause="no shipped scenario", fix="give a path",
            subprocess=True),
        bad("bench", "--scenario", "{binary}", cause="not valid YAML", fix="fix the syntax"),
        bad("bench", "--scenario", "{dt_bad}", cause="does not divide duration",
            fix="give dt = 0.333333 s"),
        bad("bench", "--sizes", "2", cause="joint counts N ≥ 3", fix="--sizes needs"),
        bad("bench", "--sizes", "a,b", cause="comma-separated integers", fix="--sizes must be"),
        bad("bench", "--iterations", "0", cause="--iterations must be ≥ 1, got 0",
            fix="--iterations must be ≥ 1"),
        bad("bench", "--iterations", "many", cause="invalid int value: 'many'", fix=SEE_BENCH),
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
    (tmp / "folder.npz").mkdir()
    (tmp / "folder.partial").mkdir()
    scenario = _scenario(
        tmp / "scenario.yaml", repo_root, "pa2_stabilization", duration=0.1, dt=0.01
    )
    _scenario(tmp / "dt_bad.yaml", repo_root, "pa2_stabilization", duration=1.0, dt=0.3)
    _scenario(  # gains far too stiff for a 10 ms period: the state diverges to NaN
        tmp / "failing.yaml",
        repo_root,
        "pa2_tracking",
        duration=1.0,
        dt=0.01,
        gains={"kp": 1e6, "kd": 1e3},
        torque_limit=1e6,
        qp={"mode": "exact"},
    )
    (tmp / "broken.urdf").write_text("<robot name='broken'/>")
    _scenario(tmp / "broken_urdf.yaml", repo_root, "pa2_stabilization", robot="broken.urdf")
    rollout = simulate(Scenario.from_yaml(scenario))
    rollout.save(tmp / "rollout.npz")
    nan = np.full_like(rollout.q, np.nan)
    dataclasses.replace(rollout, q=nan).save(tmp / "nan_run.npz")
    (tmp / "random.npz").write_bytes(bytes(range(256)) * 8)
    (tmp / "truncated.npz").write_bytes((tmp / "rollout.npz").read_bytes()[:3000])
    np.savez(tmp / "foreign.npz", a=np.arange(3))
    np.savez(tmp / "pickled.npz", meta=np.array([{"format": "pa_osc.rollout"}], dtype=object))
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
        "folder_npz": str(tmp / "folder.npz"),
        **{
            name: str(tmp / f"{name}.{suffix}")
            for name, suffix in (
                ("scenario", "yaml"),
                ("dt_bad", "yaml"),
                ("failing", "yaml"),
                ("broken_urdf", "yaml"),
                ("rollout", "npz"),
                ("nan_run", "npz"),
                ("random", "npz"),
                ("truncated", "npz"),
                ("foreign", "npz"),
                ("pickled", "npz"),
            )
        },
    }


def _scenario(path: Path, repo_root: Path, base: str, **changes: object) -> Path:
    """A copy of the shipped scenario ``base`` with ``changes``, its robot path absolute."""
    data = yaml.safe_load((repo_root / "configs" / "scenarios" / f"{base}.yaml").read_text())
    data["robot"] = str((repo_root / "configs" / "scenarios" / data["robot"]).resolve())
    data.update(changes)
    path.write_text(yaml.safe_dump(data))
    return path


ROWS = [(group, row) for group, rows in BAD.items() for row in rows]


def _row_id(item: tuple[str, Bad]) -> str:
    group, row = item
    return f"{group}: {' '.join(row.argv) or '(nothing)'}" + (" [subprocess]" * row.subprocess)


def check(code: int, err: str, row: Bad) -> None:
    lines = err.strip().splitlines()
    assert code == row.code, err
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
        assert done.stdout == "" or row.code != 2
    else:
        code = main(argv)
        captured = capsys.readouterr()
        check(code, captured.err, row)
        assert captured.out == "" or row.code != 2  # a failed run may print its summary
    # refused before any work: the output it names was not created
    assert not [p for p in tmp_path.iterdir() if p.name.startswith("out")]


def test_the_table_covers_every_group_with_enough_rows() -> None:
    assert {"pa-osc", "sweep", "sweep report", "paper", "urdf", "simulate", "view", "bench"} <= set(
        BAD
    )
    assert all(len(rows) >= 5 for rows in BAD.values())
    assert sum(row.subprocess for _, row in ROWS) >= 5
    keys = [(row.argv, row.subprocess) for _, row in ROWS]
    assert len(set(keys)) == len(keys)  # no row is there twice


@pytest.mark.parametrize(
    "command", [[], *([name] for name in ("sweep", "paper", "urdf", "simulate", "view", "bench"))]
)
def test_help_is_not_an_error(command: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    assert main([*command, "--help"]) == 0
    captured = capsys.readouterr()
    assert captured.out.startswith("usage: pa-osc") and captured.err == ""


def test_every_registered_subcommand_has_help() -> None:
    parser = build_parser()
    (commands,) = [a for a in parser._actions if a.dest == "command"]
    assert {"sweep", "paper", "urdf", "simulate", "view", "bench"} <= set(commands.choices)  # type: ignore[arg-type]
