"""Model replays in a real browser: headless Chromium renders UR5 and Panda meshes offline.

Skipped without Chromium on a developer machine; under CI (``CI`` set) a missing one
fails. Screenshots are kept in ``$PA_OSC_SCREENSHOT_DIR`` when that is set.
"""

from __future__ import annotations

import io
import os
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("meshcat")
pytest.importorskip("trimesh")

import pinocchio as pin

from pa_osc.viz import build_model_replay_scene, replay_html
from tests.support.browser import Browser, find_chromium
from tests.support.erd_robots import ROBOTS, drifting_q, erd_urdf

COUNT_MESHES = """(function () {
  var n = 0, vertices = 0;
  viewer.scene_tree.find(['meshcat', 'pa_osc', 'visuals']).object.traverse(function (o) {
    if (o.isMesh && o.visible) { n++; vertices += o.geometry.attributes.position.count; }
  });
  return [n, vertices];
})()"""


@pytest.mark.browser
@pytest.mark.slow
@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_chromium_renders_the_meshes_offline(name: str, tmp_path: Path) -> None:
    from PIL import Image

    executable = find_chromium()
    if executable is None:
        if os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no"):
            pytest.fail("CI is set but Chromium is missing: install the Debian package chromium")
        pytest.skip("Chromium is not installed (apt-get install chromium)")
    urdf = erd_urdf(name)
    model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    t = np.linspace(0.0, 2.0, 61)
    scene = build_model_replay_scene(
        urdf, None, t, drifting_q(model, t, "free"), root_joint="free", ee_frame=ROBOTS[name][1]
    )
    page = tmp_path / f"{name}.html"
    page.write_text(replay_html(scene), encoding="utf-8")
    with Browser(executable, width=800, height=600) as browser:
        browser.navigate(page.resolve().as_uri())
        assert browser.poll(lambda: browser.evaluate("viewer.animator.actions.length") > 0)
        browser.evaluate("viewer.animator.pause(); viewer.animator.seek(1.0); 0")
        meshes, vertices = browser.evaluate(COUNT_MESHES)
        parts = sum(1 for p in scene.paths() if "/visuals/" in p)
        assert meshes == parts and vertices > 10_000

        def shot() -> np.ndarray:
            png = browser.screenshot()
            if os.environ.get("PA_OSC_SCREENSHOT_DIR"):
                target = Path(os.environ["PA_OSC_SCREENSHOT_DIR"])
                target.mkdir(parents=True, exist_ok=True)
                (target / f"replay_{name}_meshes.png").write_bytes(png)
            return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=int)

        def show(visible: bool) -> None:
            browser.evaluate(
                "viewer.scene_tree.find(['meshcat', 'pa_osc', 'visuals']).object.visible = "
                f"{str(visible).lower()}; viewer.set_dirty(); 0"
            )

        show(False)
        shots = [shot()]

        def settled() -> bool:  # two screenshots alike: the page without the robot is drawn
            shots.append(shot())
            return bool(np.array_equal(shots[-1], shots[-2]))

        assert browser.poll(settled, timeout=30.0)
        without = shots[-1]
        show(True)
        robot = np.zeros(without.shape[:2], dtype=bool)

        def drawn() -> bool:
            nonlocal robot
            robot = np.abs(shot() - without).sum(axis=2) > 40
            return int(robot.sum()) > 2000

        assert browser.poll(drawn, timeout=30.0), f"{robot.sum()} pixels; {browser.errors}"
        ys, xs = np.nonzero(robot)
        assert xs.max() - xs.min() > 40 and ys.max() - ys.min() > 80  # an arm, not a dot
        assert browser.errors == []


@pytest.mark.browser
@pytest.mark.slow
def test_a_floating_base_replay_frames_the_robot_over_a_grid_with_its_target(
    tmp_path: Path,
) -> None:
    from PIL import Image

    from pa_osc.config.scenario import Scenario
    from pa_osc.simulation.simulate import simulate
    from pa_osc.viz import replay_html as rollout_html

    executable = find_chromium()
    if executable is None:
        if os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no"):
            pytest.fail("CI is set but Chromium is missing: install the Debian package chromium")
        pytest.skip("Chromium is not installed (apt-get install chromium)")
    root = Path(__file__).resolve().parents[2]
    scenario = Scenario.from_yaml(root / "configs/scenarios/space_planar_track.yaml")
    run = simulate(scenario.with_overrides(duration=1.0))
    page = tmp_path / "space.html"
    page.write_text(rollout_html(run), encoding="utf-8")
    with Browser(executable, width=800, height=600) as browser:
        browser.navigate(page.resolve().as_uri())
        assert browser.poll(lambda: browser.evaluate("viewer.animator.actions.length") > 0)
        browser.evaluate("viewer.animator.pause(); viewer.animator.seek(0.5); 0")
        text = "document.getElementById('pa-osc-readout').textContent"
        assert browser.poll(lambda: browser.evaluate(text).startswith("t = 0.50 s"))
        assert "base at (" in browser.evaluate(text)
        assert browser.evaluate("viewer.scene_tree.find(['Grid']).object.visible") is True
        png = browser.screenshot()
        if os.environ.get("PA_OSC_SCREENSHOT_DIR"):
            Path(os.environ["PA_OSC_SCREENSHOT_DIR"]).mkdir(parents=True, exist_ok=True)
            (Path(os.environ["PA_OSC_SCREENSHOT_DIR"]) / "replay_space_planar.png").write_bytes(png)
        image = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=int)
        r, g, b = image[..., 0], image[..., 1], image[..., 2]
        green = (g > 120) & (g - r > 70) & (g - b > 50)
        assert green.sum() > 30, "the target is not drawn"
        robot = (b > 140) & (b - r > 90)  # the blue links
        _, xs = np.nonzero(robot)
        assert xs.max() - xs.min() > 0.2 * image.shape[1], "the robot is drawn small"
        assert browser.errors == []
