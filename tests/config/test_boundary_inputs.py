"""The one door every input passes: regular files, a size cap, UTF-8, bounded YAML."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from pa_osc.cli import main
from pa_osc.config import io as config_io
from pa_osc.config.io import MAX_DEPTH, load_yaml_mapping, parse_yaml, read_text
from pa_osc.errors import ConfigError, ModelError, RolloutError, preview


def _alias_bomb(levels: int = 9, width: int = 9) -> str:
    """The nested-alias document ("billion laughs"): width**levels values from ~1 KB."""
    lines = ["name: bomb", f"l0: &l0 [{', '.join(['lol'] * width)}]"]
    for level in range(1, levels):
        lines.append(f"l{level}: &l{level} [{', '.join([f'*l{level - 1}'] * width)}]")
    lines.append(f"gains: {{kp: *l{levels - 1}}}")
    return "\n".join(lines) + "\n"


def test_the_alias_bomb_is_refused_before_it_expands(tmp_path: Path) -> None:
    text = _alias_bomb()
    assert len(text.encode()) < 1200  # the 1.1 KB document of the report
    path = tmp_path / "bomb.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=r"aliases .* expand to more than") as caught:
        load_yaml_mapping(path)
    assert len(str(caught.value)) < 300


def test_the_alias_bomb_through_the_cli_is_one_short_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "bomb.yaml"
    path.write_text(_alias_bomb())
    assert main(["simulate", str(path)]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and len(err) < 300, err


def test_a_few_aliases_and_merge_keys_still_load() -> None:
    data = parse_yaml("base: &b {kp: 1, kd: 2}\nother:\n  <<: *b\n  kd: 3\nsame: *b\n", "t")
    assert data["other"] == {"kp": 1, "kd": 3} and data["same"] == {"kp": 1, "kd": 2}


def test_a_recursive_alias_is_refused() -> None:
    with pytest.raises(ConfigError, match="refers to a value that contains it"):
        parse_yaml("a: &a [1, *a]\n", "t")


def test_a_duplicate_key_is_refused_with_its_line() -> None:
    with pytest.raises(ConfigError, match=r"the key 'kp' is given twice \(line 3\)"):
        parse_yaml("gains:\n  kp: 1\n  kp: 2\n", "t")


def test_nesting_is_bounded() -> None:
    ok = "a: " + "[" * (MAX_DEPTH - 2) + "]" * (MAX_DEPTH - 2) + "\n"
    assert parse_yaml(ok, "t")["a"] is not None
    deep = "a: " + "[" * 5000 + "]" * 5000 + "\n"
    with pytest.raises(ConfigError, match=f"nested deeper than {MAX_DEPTH} levels"):
        parse_yaml(deep, "t")


@pytest.mark.parametrize(
    ("payload", "phrase"),
    [
        ("robot: pa2\n".encode("utf-16"), "is UTF-16LE text; save it as UTF-8"),
        ("robot: pa2\n".encode("utf-16-be"), "is UTF-16BE text"),  # no byte-order mark
        ("name: caf\u00e9\n".encode("latin-1"), r"not UTF-8 text \(byte 9: b'\\xe9'"),
        (b"\x7fELF\x02\x01\x01\x00\x00\x00\xff\xfe", "a binary file"),
        (b"a: 1\x00\n", "a binary file"),
    ],
)
def test_text_that_is_not_utf8_is_named(tmp_path: Path, payload: bytes, phrase: str) -> None:
    path = tmp_path / "config.yaml"
    path.write_bytes(payload)
    with pytest.raises(ConfigError, match=phrase):
        load_yaml_mapping(path)


def test_a_utf8_byte_order_mark_is_accepted(tmp_path: Path) -> None:
    path = tmp_path / "bom.yaml"
    path.write_bytes("\ufeffkey: 1\n".encode())
    assert load_yaml_mapping(path) == {"key": 1}


def test_special_files_are_refused_before_they_are_opened(tmp_path: Path) -> None:
    fifo = tmp_path / "pipe.yaml"
    os.mkfifo(fifo)  # opening it for reading would block until a writer comes
    with pytest.raises(ConfigError, match=r"is a FIFO \(named pipe\), not a YAML config"):
        load_yaml_mapping(fifo)
    with pytest.raises(ConfigError, match="is a character device"):
        load_yaml_mapping("/dev/null")
    with pytest.raises(ConfigError, match="is a folder"):
        load_yaml_mapping(tmp_path)
    with pytest.raises(RolloutError, match="is a FIFO"):
        from pa_osc.simulation.rollout import Rollout

        Rollout.load(fifo)
    with pytest.raises(ModelError, match="is a FIFO"):
        from pa_osc.config.robot import Robot

        Robot.from_urdf(fifo)


def test_special_files_through_the_cli_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    fifo = tmp_path / "pipe.yaml"
    os.mkfifo(fifo)
    for argv in (["simulate", str(fifo)], ["view", str(fifo)], ["urdf", "--config", "/dev/zero"]):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert "not a" in err and len(err.splitlines()) == 1, err


def test_the_size_cap(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "big.yaml"
    path.write_text("a: " + "x" * 5000 + "\n")
    monkeypatch.setattr(config_io, "YAML_LIMIT", 4096)
    with pytest.raises(ConfigError, match="MiB a YAML config may have"):
        load_yaml_mapping(path)
    with pytest.raises(ConfigError, match="over the"):
        read_text(path, limit=100)


def test_a_bad_value_is_quoted_as_a_short_preview(tmp_path: Path, configs_dir: Path) -> None:
    from pa_osc.config.scenario import Scenario

    text = (configs_dir / "scenarios" / "pa2_stabilization.yaml").read_text()
    text = text.replace("../robots/", f"{configs_dir / 'robots'}/")
    path = tmp_path / "long.yaml"
    long = "[" + ", ".join(["1.0"] * 20000) + "]"
    path.write_text(text.replace("gains: {kp: 50, kd: 50}", f"gains: {{kp: {long}, kd: 50}}"))
    with pytest.raises(ConfigError) as caught:
        Scenario.from_yaml(path)
    assert "…" in str(caught.value) and len(str(caught.value)) < 400


def test_preview_cuts_any_value() -> None:
    assert preview("x" * 10_000).endswith("…") and len(preview("x" * 10_000)) == 60
    assert preview({"kp": [1.5] * 10**6}).startswith("{'kp': [1.5, 1.5")
    assert preview((1, 2)) == "(1, 2)" and preview([]) == "[]"


def test_shipped_names_load_from_another_directory(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import pa_osc
    from pa_osc.config.rig import load_rig
    from pa_osc.config.robot_params import RobotConfig
    from pa_osc.config.sweep import SweepSpec

    monkeypatch.chdir(tmp_path)  # no configs/ here: the names come from the package
    assert pa_osc.Scenario.from_yaml("pa2_stabilization").name == "pa2_stabilization"
    assert pa_osc.Scenario.from_yaml("pa2_tracking").name == "pa2_tracking"
    assert SweepSpec.from_yaml("pa2_workspace").rows > 0
    assert load_rig("pa2_rig").n == 3
    assert RobotConfig.from_yaml("pa3").n == 4  # PA^3: four joints


def test_public_functions_name_a_wrong_argument() -> None:
    import numpy as np

    import pa_osc

    robot = pa_osc.Scenario.from_yaml("pa2_stabilization").robot
    for bad, phrase in [
        ([0, 0], r"q must be 3 real numbers \[rad\] \(shape \(3,\)\), got shape \(2,\)"),
        ([1j, 0, 0], "q must be 3 real numbers"),  # complex: never drop the imaginary part
        ("abc", "q must be 3 real numbers"),
        ([np.nan, 0, 0], "q must be finite"),
    ]:
        with pytest.raises(ModelError, match=phrase):
            robot.ee_position(bad)
        with pytest.raises(ModelError, match=phrase):
            robot.joint_positions(bad)
    with pytest.raises(ModelError, match="q and dq must be real"):
        robot.terms(np.array([1 + 1j, 0, 0]), np.zeros(3))
    with pytest.raises(ConfigError, match="scenario must be a Scenario"):
        pa_osc.simulate(42)  # type: ignore[arg-type]


def test_simulate_takes_a_file_and_a_rollout_prints_short(
    tmp_path: Path, configs_dir: Path
) -> None:
    import pa_osc

    text = (configs_dir / "scenarios" / "pa2_stabilization.yaml").read_text()
    text = text.replace("../robots/", f"{configs_dir / 'robots'}/")
    (tmp_path / "short.yaml").write_text(text.replace("duration: 20.0", "duration: 0.01"))
    assert len(pa_osc.simulate(tmp_path / "short.yaml")) == 11  # a path, not a Scenario
    rollout = pa_osc.simulate(
        pa_osc.Scenario.from_yaml("pa2_stabilization").with_overrides(duration=0.01)
    )
    assert repr(rollout) == "Rollout(pa2_stabilization, N = 3, 11 rows, t 0…0.01 s)"
    assert len(str(rollout)) < 100


def test_shipped_names_on_the_command_line_from_another_directory(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["sweep", "pa2_workspace", "--out", "results", "--limit", "0"]) == 0
    assert "0/1168" in capsys.readouterr().out
    assert main(["urdf", "--config", "pa3", "-o", "pa3.urdf", "--quiet"]) == 0
    assert (tmp_path / "pa3.urdf").read_text().startswith("<?xml")
