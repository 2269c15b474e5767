"""Bad command lines, subcommand by subcommand: exit 2, one or two lines, cause and fix.

Every row of :data:`BAD` is a command line a user could type by mistake. It must exit
with status 2 and print one or two lines on stderr, starting ``pa-osc``, containing
``cause`` (what is wrong) and ``fix`` (what to do instead), never a traceback, and must
not create the output it names (``{out}``): a mistake is refused before any work.

To cover another subcommand, add its rows under its name in :data:`BAD` (in
tests/support/cli_fuzz_table.py); the argv may
use the placeholders of :func:`files` (``{spec}``, ``{results}``, ``{out}``, ...).
Rows run in-process through :func:`pa_osc.cli.main` (fast); rows marked
``subprocess=True`` run ``python -m pa_osc`` for real, as a user would.
"""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from pa_osc.cli import build_parser, main
from pa_osc.config.scenario import Scenario
from pa_osc.simulation.simulate import simulate
from tests.support.cli_fuzz_table import BAD, Bad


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
    try:  # a results table needs the sweep extra; the rows that read one skip without it
        import pyarrow  # noqa: F401
    except ImportError:
        pass
    else:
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
    _cyclic(tmp, repo_root, "cyc_com", robot={"base_body": {"mass": 10.0, "com": [0.1, 0.2]}})
    _cyclic(tmp, repo_root, "cyc_inertia", robot={"base_body": {"mass": 10.0, "inertia": "heavy"}})
    _cyclic(tmp, repo_root, "cyc_axes", task={**_CIRCLE, "axes": "xy"})
    _cyclic(tmp, repo_root, "cyc_q0", q0=[0.3, 1.2])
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
                ("cyc_com", "yaml"),
                ("cyc_inertia", "yaml"),
                ("cyc_axes", "yaml"),
                ("cyc_q0", "yaml"),
                ("rollout", "npz"),
                ("nan_run", "npz"),
                ("random", "npz"),
                ("truncated", "npz"),
                ("foreign", "npz"),
                ("pickled", "npz"),
            )
        },
    }


_CIRCLE = {"type": "circle", "center": [0.67, 1.35], "radius": 0.2, "omega": 1.0}


def _cyclic(
    tmp: Path, repo_root: Path, name: str, robot: dict | None = None, **changes: object
) -> None:
    """The shipped space_planar_track as ``{name}.yaml``, its robot changed by ``robot``."""
    robots = repo_root / "configs" / "robots"
    data = yaml.safe_load((robots / "space_planar3.yaml").read_text())
    data.update(urdf=str(robots / "space_planar3.urdf"), **(robot or {}))
    (tmp / f"{name}_robot.yaml").write_text(yaml.safe_dump(data))
    _scenario(tmp / f"{name}.yaml", repo_root, "space_planar_track", duration=0.01, **changes)
    scenario = yaml.safe_load((tmp / f"{name}.yaml").read_text())
    scenario["robot"] = str(tmp / f"{name}_robot.yaml")
    (tmp / f"{name}.yaml").write_text(yaml.safe_dump(scenario))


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


def _param(item: tuple[str, Bad]) -> Any:
    """A row; those of `pa-osc sweep` need its extra (without it the command says so)."""
    group, row = item
    sweep = group.startswith("sweep") or any("{results}" in arg for arg in row.argv)
    marks = [pytest.mark.needs("pandas", "pyarrow")] if sweep else []
    return pytest.param(item, marks=marks, id=_row_id(item))


@pytest.mark.parametrize("item", [_param(item) for item in ROWS])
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
