"""The replay's size known up front (fps cap, frame count, file size), the target drawn on
top, and `pa-osc view` of a rollout whose states turn NaN."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("meshcat")

from pa_osc.cli import main
from pa_osc.cli.viz_args import add_viz_arguments, check_frames
from pa_osc.config.budget import (
    MAX_FPS,
    MAX_FRAMES,
    MAX_HTML_BYTES,
    estimate_html_bytes,
    fit_fps,
    replay_frames,
)
from pa_osc.config.scenario import Scenario
from pa_osc.errors import ConfigError
from pa_osc.simulation.rollout import Rollout
from pa_osc.simulation.simulate import simulate
from pa_osc.viz import build_replay_scene, replay_html
from pa_osc.viz.scene_commands import ON_TOP_ORDER, ROOT


@pytest.fixture(scope="module")
def rollout(repo_root: Path) -> Rollout:
    scenario = Scenario.from_yaml(repo_root / "configs/scenarios/pa2_tracking.yaml")
    return simulate(scenario.with_overrides(duration=1.0))


@pytest.mark.parametrize(("fps", "speed"), [(30.0, 1.0), (7.0, 0.5), (200.0, 3.0)])
def test_the_frame_count_is_known_before_the_scene_is_built(
    rollout: Rollout, fps: float, speed: float
) -> None:
    scene = build_replay_scene(rollout, fps=fps, speed=speed)
    assert scene.frames == replay_frames(float(rollout.t[-1]), fps, speed)


@pytest.mark.parametrize("fps", [30.0, 240.0])
def test_the_html_size_estimate_is_within_a_quarter_of_the_file(
    rollout: Rollout, fps: float
) -> None:
    frames = replay_frames(float(rollout.t[-1]), fps)
    size = len(replay_html(rollout, fps=fps).encode("utf-8"))
    assert abs(estimate_html_bytes(frames, rollout.n) - size) < 0.25 * size


def test_fit_fps_keeps_a_rate_that_fits_and_lowers_one_that_does_not() -> None:
    kept = fit_fps(20.0, 30.0, 3)
    assert kept.fps == 30.0 and kept.frames == 601 and kept.note == ""
    lowered = fit_fps(20.0, 1e6, 3)
    assert lowered.asked_frames == 20_000_001
    assert lowered.fps <= MAX_FPS and lowered.frames == replay_frames(20.0, lowered.fps)
    assert "lowered to 240 fps: 4801 frames" in lowered.note
    long = fit_fps(3600.0, 30.0, 3)
    assert long.frames <= MAX_FRAMES and long.fps < 30.0
    assert f"{MAX_FRAMES} frames" in long.note
    wide = fit_fps(600.0, 30.0, 300)  # many links: the file size binds first
    assert wide.html_bytes <= MAX_HTML_BYTES < estimate_html_bytes(wide.asked_frames, 300)


def test_check_frames_lowers_args_fps_and_says_so(capsys: pytest.CaptureFixture[str]) -> None:
    args = add_viz_arguments(argparse.ArgumentParser()).parse_args(["--fps", "240"])
    fps = check_frames(3600.0, 3, args)
    assert fps == args.fps < 240.0
    err = capsys.readouterr().err
    assert err.startswith("note: --fps 240 over 3600 s of playback would make 864001 frames")
    assert check_frames(3600.0, 3, args) == fps  # the lowered rate fits: no second note
    assert capsys.readouterr().err == ""


def test_the_library_refuses_a_replay_of_too_many_frames(rollout: Rollout) -> None:
    with pytest.raises(ConfigError, match=r"more than 20000; give fps = [0-9.]+ or less"):
        build_replay_scene(rollout, fps=1e6)


def test_the_target_and_its_path_are_drawn_on_top_after_the_trace(rollout: Rollout) -> None:
    commands = [c for c in build_replay_scene(rollout).commands if c["type"] == "set_object"]
    paths = [c["path"] for c in commands]
    for name in ("target", "target_path", "target_path_dots"):
        command = commands[paths.index(f"{ROOT}/{name}")]
        assert command["object"]["object"]["renderOrder"] == ON_TOP_ORDER
        for material in command["object"]["materials"]:
            assert material["depthTest"] is False and material["depthWrite"] is False
        assert paths.index(f"{ROOT}/{name}") > paths.index(f"{ROOT}/trace/chunk_00")
    trace = commands[paths.index(f"{ROOT}/trace/chunk_00")]
    assert "renderOrder" not in trace["object"]["object"]  # the trace stays underneath


def test_view_of_a_rollout_that_turns_nan_replays_up_to_the_first_bad_time(
    rollout: Rollout, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    q = np.array(rollout.q)
    q[600:] = np.nan
    run = dataclasses.replace(rollout, q=q).save(tmp_path / "nan.npz")
    html = tmp_path / "nan.html"
    assert main(["view", str(run), "--html", str(html)]) == 0
    captured = capsys.readouterr()
    assert captured.err.strip() == (
        "pa-osc view: warning: the state is NaN or infinite from t = 0.6 s (row 600 of 1001); "
        "replaying up to t = 0.599 s"
    )
    assert "600 samples, 0.599 s" in captured.out
    assert "0.599 s simulated" in html.read_text()  # the replay stops before the NaN rows


def test_view_of_a_rollout_with_no_finite_row_is_refused(
    rollout: Rollout, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    q = np.full_like(np.array(rollout.q), np.nan)
    run = dataclasses.replace(rollout, q=q).save(tmp_path / "nan.npz")
    assert main(["view", str(run), "--html", str(tmp_path / "x.html")]) == 2
    err = capsys.readouterr().err.strip()
    assert "no finite sample to replay" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "x.html").exists()


def test_the_desired_path_is_marked_by_dots_that_keep_their_size(rollout: Rollout) -> None:
    commands = [c for c in build_replay_scene(rollout).commands if c["type"] == "set_object"]
    (dots,) = [c for c in commands if c["path"] == f"{ROOT}/target_path_dots"]
    assert dots["object"]["object"]["type"] == "Points"
    (material,) = dots["object"]["materials"]
    assert material["type"] == "PointsMaterial" and material["size"] > 0.01  # [m]
