"""The replay in a real browser: headless Chromium draws the arm, offline and live.

Needs the Debian package ``chromium`` (``make system-deps``). Skipped when it is
missing on a developer machine; under CI (``CI`` set) a missing Chromium fails.
Screenshots are kept in ``$PA_OSC_SCREENSHOT_DIR`` when that is set.
"""

from __future__ import annotations

import io
import os
import shutil
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from pa_osc.config.scenario import Scenario
from pa_osc.simulation.rollout import Rollout
from pa_osc.simulation.simulate import simulate
from pa_osc.viz import serve_replay, write_replay_html
from tests.support.browser import Browser, find_chromium

IN_CI = os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no")

if IN_CI:
    import meshcat  # noqa: F401  (under CI a missing viewer fails, it does not skip)
else:
    pytest.importorskip("meshcat")

pytestmark = pytest.mark.browser


DRAW_TIMEOUT = 30.0  # [s] software WebGL on a loaded CI machine can be slow


@pytest.fixture(scope="module")
def chromium() -> Iterator[Browser]:
    executable = find_chromium()
    if executable is None:
        if IN_CI:
            pytest.fail("CI is set but Chromium is missing: install the Debian package chromium")
        pytest.skip("Chromium is not installed (apt-get install chromium, or make system-deps)")
    with Browser(executable, width=800, height=600) as browser:
        yield browser


@pytest.fixture(scope="module")
def rollout(repo_root: Path) -> Rollout:
    """The PA² stabilization case, shortened: a real closed-loop run."""
    scenario = Scenario.from_yaml(repo_root / "configs/scenarios/pa2_stabilization.yaml")
    return simulate(scenario.with_overrides(duration=2.0))


def pixels(png: bytes) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=int)


def link_blue_mask(image: np.ndarray) -> np.ndarray:
    """Pixels of the lit link colour (URDF rgba 0.15 0.35 0.85): strongly blue, little red."""
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    return (b > 140) & (b - r > 90) & (b - g > 60)


def passive_red_mask(image: np.ndarray) -> np.ndarray:
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    return (r > 150) & (r - g > 80) & (r - b > 80)


def keep(png: bytes, name: str, tmp_path: Path) -> Path:
    path = tmp_path / name
    path.write_bytes(png)
    target = os.environ.get("PA_OSC_SCREENSHOT_DIR")
    if target:
        Path(target).mkdir(parents=True, exist_ok=True)
        shutil.copy(path, Path(target) / name)
    return path


def wait_until_drawn(browser: Browser) -> np.ndarray:
    """Screenshots until the link colour shows (bounded), then the last one's pixels."""
    shots: list[np.ndarray] = []

    def drawn() -> bool:
        shots.append(pixels(browser.screenshot()))
        return int(link_blue_mask(shots[-1]).sum()) > 300

    assert browser.poll(drawn, timeout=DRAW_TIMEOUT), (
        f"no link-blue pixels after {DRAW_TIMEOUT} s; errors: {browser.errors}"
    )
    return shots[-1]


def assert_robot_drawn(image: np.ndarray) -> None:
    assert image.shape == (600, 800, 3)
    blue = link_blue_mask(image)
    assert blue.sum() > 300, "the links are not drawn"
    assert passive_red_mask(image).sum() > 50, "the passive joint is not drawn"
    colours = np.unique(image.reshape(-1, 3), axis=0)
    assert len(colours) > 100, "the canvas is (nearly) uniform"
    assert image.std() > 5.0
    ys, xs = np.nonzero(blue)
    assert xs.max() - xs.min() > 50 or ys.max() - ys.min() > 50, "links are a dot, not bars"


def test_exported_html_draws_the_robot_offline(
    chromium: Browser, rollout: Rollout, tmp_path: Path
) -> None:
    page = write_replay_html(rollout, tmp_path / "replay.html")
    chromium.errors.clear()
    chromium.navigate(page.resolve().as_uri())
    image = wait_until_drawn(chromium)
    keep(chromium.screenshot(), "replay_html.png", tmp_path)
    assert_robot_drawn(image)
    assert chromium.evaluate("document.querySelector('#meshcat-pane canvas') !== null")
    assert chromium.evaluate("window.paOscCommands") > 10
    duration = chromium.evaluate("viewer.animator.duration")
    assert duration == pytest.approx(float(rollout.t[-1]), rel=1e-6)
    assert chromium.errors == []


def test_scrubbing_puts_the_tip_where_the_rollout_was(
    chromium: Browser, rollout: Rollout, tmp_path: Path
) -> None:
    page = write_replay_html(rollout, tmp_path / "replay.html", fps=60.0)
    chromium.errors.clear()
    chromium.navigate(page.resolve().as_uri())
    assert chromium.poll(lambda: chromium.evaluate("viewer.animator.actions.length") > 0)
    tip = "viewer.scene_tree.find(['meshcat', 'pa_osc', 'robot', 'ee']).object.position"
    for fraction in (0.0, 0.5, 1.0):
        time = fraction * float(rollout.t[-1])
        chromium.evaluate(f"viewer.animator.pause(); viewer.animator.seek({time}); 0")
        position = chromium.evaluate(f"[{tip}.x, {tip}.y]")
        index = int(np.searchsorted(rollout.t, time - 1e-12))
        assert position == pytest.approx(rollout.x[min(index, len(rollout) - 1)], abs=2e-3)
    assert chromium.errors == []


def test_live_viewer_from_loopback_draws_the_robot(
    chromium: Browser, rollout: Rollout, tmp_path: Path
) -> None:
    with serve_replay(rollout, speed=2.0) as server:
        assert server.url.startswith("http://127.0.0.1:")
        chromium.errors.clear()
        chromium.navigate(server.url)
        assert chromium.poll(lambda: server.served_clients >= 1, timeout=DRAW_TIMEOUT)
        image = wait_until_drawn(chromium)
        keep(chromium.screenshot(), "replay_live.png", tmp_path)
        assert_robot_drawn(image)
        assert chromium.evaluate("viewer.connection.readyState") == 1  # websocket open
        assert chromium.evaluate("viewer.animator.duration") == pytest.approx(
            float(rollout.t[-1]) / 2.0, rel=1e-6
        )
        assert chromium.errors == []
        chromium.navigate("about:blank")  # drop the websocket before the server stops
    assert not server.running


def target_green_mask(image: np.ndarray) -> np.ndarray:
    """Pixels of the target colour (0x1FA33A, unlit): strongly green, little red or blue."""
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    return (g > 120) & (g - r > 70) & (g - b > 50)


PROJECT_TARGET = """(function () {
  var object = viewer.scene_tree.find(['meshcat', 'pa_osc', 'target']).object;
  object.updateMatrixWorld(true);
  var v = object.position.clone().setFromMatrixPosition(object.matrixWorld);
  v.project(viewer.camera);
  var canvas = viewer.renderer.domElement;
  return [(v.x + 1) / 2 * canvas.clientWidth, (1 - v.y) / 2 * canvas.clientHeight];
})()"""


def test_the_target_is_drawn_on_top_of_the_trace_and_the_arm(
    chromium: Browser, repo_root: Path, tmp_path: Path
) -> None:
    """At the end of a run that converged the tip, the trace and the target coincide:
    the green target must still show, around its projected position."""
    scenario = Scenario.from_yaml(repo_root / "configs/scenarios/pa2_stabilization.yaml")
    converged = simulate(scenario.with_overrides(duration=8.0))
    assert converged.final_error() < 0.01  # the tip sits on the target
    page = write_replay_html(converged, tmp_path / "replay.html")
    chromium.errors.clear()
    chromium.navigate(page.resolve().as_uri())
    assert chromium.poll(lambda: chromium.evaluate("viewer.animator.actions.length") > 0)
    end = float(converged.t[-1])
    chromium.evaluate(f"viewer.animator.pause(); viewer.animator.seek({end}); 0")
    wait_until_drawn(chromium)
    image = pixels(chromium.screenshot())
    keep(chromium.screenshot(), "replay_target.png", tmp_path)
    x, y = chromium.evaluate(PROJECT_TARGET)
    assert 0 <= x < image.shape[1] and 0 <= y < image.shape[0], (x, y)
    rows, cols = np.ogrid[: image.shape[0], : image.shape[1]]
    near = (rows - y) ** 2 + (cols - x) ** 2 <= 15**2
    green = target_green_mask(image)
    assert int((green & near).sum()) > 60, "the target is hidden around its position"
    assert int((green & ~near).sum()) < int((green & near).sum()), "green is elsewhere"
    assert chromium.errors == []


READOUT = "document.getElementById('pa-osc-readout').textContent"


def tip_yellow_mask(image: np.ndarray) -> np.ndarray:
    """Pixels of the tip marker (0xF2C40F, unlit): red and green high, blue low."""
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    return (r > 200) & (g > 160) & (b < 90)


def projected(browser: Browser, name: str) -> tuple[float, float]:
    x, y = browser.evaluate(PROJECT_TARGET.replace("'target'", f"'{name}'"))
    return float(x), float(y)


def test_the_readout_names_the_played_time_and_the_passive_joint(
    chromium: Browser, rollout: Rollout, tmp_path: Path
) -> None:
    page = write_replay_html(rollout, tmp_path / "replay.html", speed=2.0)
    chromium.errors.clear()
    chromium.navigate(page.resolve().as_uri())
    assert chromium.poll(lambda: chromium.evaluate("viewer.animator.actions.length") > 0)
    chromium.evaluate("viewer.animator.pause(); viewer.animator.seek(0.5); 0")  # playback s
    assert chromium.poll(lambda: chromium.evaluate(READOUT).startswith("t = 1.00 s"))
    text = chromium.evaluate(READOUT)  # at speed 2, 0.5 s of playback is 1 s simulated
    q1 = float(np.interp(1.0, rollout.t, rollout.q[:, 0]))
    assert f"passive q1 = {q1:+.3f} rad" in text and "p1 = " in text and "scale bar" in text
    assert chromium.errors == []


def test_the_tip_shows_above_the_target_it_converged_onto(
    chromium: Browser, repo_root: Path, tmp_path: Path
) -> None:
    scenario = Scenario.from_yaml(repo_root / "configs/scenarios/pa2_stabilization.yaml")
    converged = simulate(scenario.with_overrides(duration=8.0))
    page = write_replay_html(converged, tmp_path / "replay.html")
    chromium.navigate(page.resolve().as_uri())
    assert chromium.poll(lambda: chromium.evaluate("viewer.animator.actions.length") > 0)
    chromium.evaluate(f"viewer.animator.pause(); viewer.animator.seek({converged.t[-1]}); 0")
    wait_until_drawn(chromium)
    image = pixels(chromium.screenshot())
    keep(chromium.screenshot(), "replay_tip_on_target.png", tmp_path)
    x, y = projected(chromium, "target")
    rows, cols = np.ogrid[: image.shape[0], : image.shape[1]]
    inner = (rows - y) ** 2 + (cols - x) ** 2 <= 6**2
    ring = ((rows - y) ** 2 + (cols - x) ** 2 <= 15**2) & ~inner
    assert int((tip_yellow_mask(image) & inner).sum()) > 20, "the tip is hidden by the target"
    assert int((target_green_mask(image) & ring).sum()) > 40, "the target does not ring the tip"


def test_a_tracking_replay_draws_the_target_path_solid(
    chromium: Browser, repo_root: Path, tmp_path: Path
) -> None:
    scenario = Scenario.from_yaml(repo_root / "configs/scenarios/pa3_tracking.yaml")
    run = simulate(scenario.with_overrides(duration=2.0))
    page = write_replay_html(run, tmp_path / "tracking.html")
    chromium.navigate(page.resolve().as_uri())
    assert chromium.poll(lambda: chromium.evaluate("viewer.animator.actions.length") > 0)
    chromium.evaluate("viewer.animator.pause(); viewer.animator.seek(0); 0")
    wait_until_drawn(chromium)
    image = pixels(chromium.screenshot())
    keep(chromium.screenshot(), "replay_tracking_path.png", tmp_path)
    green = target_green_mask(image)
    # the desired path: a vertical segment 0.4 m long, a band some pixels wide
    ys, xs = np.nonzero(green)
    assert green.sum() > 250, "the desired path is faint"
    assert ys.max() - ys.min() > 40 and xs.max() - xs.min() < ys.max() - ys.min()
    columns = np.count_nonzero(green, axis=1)
    assert np.median(columns[columns > 0]) >= 3  # solid, not one-pixel dashes
