"""``pa-osc urdf``: in-process and through the installed console script."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from pa_osc import Robot
from pa_osc.cli import main


def cache_files(cache: Path) -> list[Path]:
    return sorted((cache / "urdf").glob("*.urdf")) if (cache / "urdf").is_dir() else []


@pytest.fixture
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A fresh, empty URDF cache for one test."""
    path = tmp_path / "cache"
    monkeypatch.setenv("PA_OSC_CACHE", str(path))
    return path


def test_config_to_file(
    repo_root: Path, tmp_path: Path, cache: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out" / "pa2.urdf"
    assert (
        main(["urdf", "--config", str(repo_root / "configs/robots/pa2.yaml"), "-o", str(out)]) == 0
    )
    robot = Robot.from_urdf(out)
    assert robot.n == 3
    assert robot.name == "pa2"
    printed = capsys.readouterr().out
    assert "robot pa2: N = 3" in printed
    assert f"wrote {out}" in printed
    # atomic write: nothing but the output next to it
    assert [p.name for p in out.parent.iterdir()] == ["pa2.urdf"]
    # the rendered text was cached by content
    assert [p.read_text() for p in cache_files(cache)] == [out.read_text()]


def test_n_to_file_loads_in_yourdfpy(tmp_path: Path, cache: Path) -> None:
    yourdfpy = pytest.importorskip("yourdfpy")  # the optional extra `urdf`
    out = tmp_path / "pa6.urdf"
    assert main(["urdf", "--n", "7", "--convention", "y_ccw", "-o", str(out), "--quiet"]) == 0
    assert Robot.from_urdf(out).n == 7
    urdf = yourdfpy.URDF.load(str(out), load_meshes=False, build_scene_graph=False)
    assert len(urdf.actuated_joint_names) == 7
    assert len(cache_files(cache)) == 1


def test_second_render_is_served_from_the_cache(tmp_path: Path, cache: Path) -> None:
    first = tmp_path / "first.urdf"
    assert main(["urdf", "--n", "4", "-o", str(first), "--quiet"]) == 0
    (entry,) = cache_files(cache)
    entry.write_text(entry.read_text().replace("</robot>", "<!-- from cache --></robot>"))
    second = tmp_path / "second.urdf"
    assert main(["urdf", "--n", "4", "-o", str(second), "--quiet"]) == 0
    assert "<!-- from cache -->" in second.read_text()
    # another parameter, another cache entry
    assert main(["urdf", "--n", "4", "--convention", "y_cw", "-o", str(first), "--quiet"]) == 0
    assert len(cache_files(cache)) == 2
    assert not [p for p in (cache / "urdf").iterdir() if p.suffix != ".urdf"]


def test_changed_config_parameter_renders_anew(
    repo_root: Path, tmp_path: Path, cache: Path
) -> None:
    data = yaml.safe_load((repo_root / "configs/robots/pa2.yaml").read_text())
    config = tmp_path / "robot.yaml"
    config.write_text(yaml.safe_dump(data))
    out = tmp_path / "a.urdf"
    assert main(["urdf", "--config", str(config), "-o", str(out), "--quiet"]) == 0
    data["links"][1]["mass"] = 2.5
    config.write_text(yaml.safe_dump(data))
    assert main(["urdf", "--config", str(config), "-o", str(out), "--quiet"]) == 0
    assert len(cache_files(cache)) == 2
    model = Robot.from_urdf(out).model
    assert model.inertias[2].mass == 2.5


def test_stdout_without_out(cache: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["urdf", "--n", "3"]) == 0
    text = capsys.readouterr().out
    assert Robot.from_urdf(text).n == 3


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["urdf", "--n", "2"], "N ≥ 3"),
        (["urdf", "--config", "/nonexistent/missing.yaml"], "missing.yaml: cannot read the file"),
    ],
)
def test_bad_input_exits_2_with_one_line(
    tmp_path: Path, argv: list[str], fragment: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main([*argv, "-o", str(tmp_path / "x.urdf")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith("pa-osc urdf: error: ")
    assert fragment in err
    assert not (tmp_path / "x.urdf").exists()


def test_bad_config_key_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    config = tmp_path / "robot.yaml"
    config.write_text("name: x\nconvention: standard\ntorque_limit: 1\nlinks: []\nmotors: 2\n")
    assert main(["urdf", "--config", str(config)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert f"{config}: unknown key 'motors'" in err


def console_script() -> Path:
    script = Path(sys.executable).parent / "pa-osc"
    if not script.is_file():
        pytest.skip("the pa-osc console script is not installed next to this interpreter")
    return script


def test_console_script(tmp_path: Path, cache: Path) -> None:
    script = console_script()
    out = tmp_path / "pa6.urdf"
    env = {**os.environ, "PA_OSC_CACHE": str(cache)}
    done = subprocess.run(
        [str(script), "urdf", "--n", "7", "-o", str(out)],
        capture_output=True,
        text=True,
        env=env,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    assert "N = 7" in done.stdout
    assert Robot.from_urdf(out).n == 7
    assert len(cache_files(cache)) == 1
    bad = subprocess.run(
        [str(script), "urdf", "--n", "1"], capture_output=True, text=True, env=env, check=False
    )
    assert bad.returncode == 2
    assert bad.stderr.count("\n") == 1
    assert "N ≥ 3" in bad.stderr


def test_unwritable_output_exits_2_with_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    target = tmp_path / "no_such_dir_file"
    target.write_text("a file, so it cannot be a directory")
    code = main(["urdf", "--n", "3", "-o", str(target / "out.urdf")])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1
    assert "a file is in the way where a folder is needed; choose another path" in err


def test_template_nests_log_n_deep_so_n_300_renders_and_loads_in_pinocchio() -> None:
    import sys

    import pinocchio as pin

    from pa_osc.config.robot_params import RobotConfig
    from pa_osc.config.urdf import MAX_JOINTS, render_urdf

    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(400)  # the old per-link recursion failed at N ≈ 250 with 1000
    try:
        text = render_urdf(RobotConfig.uniform(MAX_JOINTS), use_cache=False)
    finally:
        sys.setrecursionlimit(limit)
    model = pin.buildModelFromXML(text)  # the model only: its Data is ~1.2 GB at N = 300
    assert model.nv == MAX_JOINTS
    assert list(model.names[1:]) == [f"joint{i}" for i in range(1, MAX_JOINTS + 1)]
    assert list(model.parents[1:]) == list(range(MAX_JOINTS))  # one serial chain, in order
    assert text.count("<transmission ") == MAX_JOINTS - 1


@pytest.mark.slow
def test_n_300_through_the_cli_loads(tmp_path: Path, cache: Path) -> None:
    out = tmp_path / "pa300.urdf"
    assert main(["urdf", "--n", "300", "-o", str(out), "--quiet"]) == 0
    assert Robot.from_urdf(out).n == 300


@pytest.mark.parametrize("n", ["301", "1000000000"])
def test_n_above_the_supported_maximum_is_refused_at_once(
    n: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["urdf", "--n", n, "-o", str(tmp_path / "x.urdf")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert f"N = {n} joints is above the supported maximum N = 300" in err[0]
    assert "give --n 300 or fewer" in err[0]


def test_output_that_is_a_directory_is_refused_before_rendering(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["urdf", "--n", "3", "-o", str(tmp_path)]) == 2
    assert "is a directory; give the URDF file to write" in capsys.readouterr().err
