"""Self-contained HTML replays: Meshcat's viewer bundle and the scene in one file.

The file inlines the ``main.min.js`` that ships inside the meshcat wheel and the
replay's viewer commands (msgpack, base64 in a JSON block), and runs them at load:
no server, no network, any browser, opened from disk. Meshcat's own
``Visualizer.static_html()`` needs a running server and fetches ``data:`` URLs; this
module needs neither.
"""

from __future__ import annotations

import base64
import html
import json
import os
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pa_osc.viz.meshcat_scene import ReplayScene, build_replay_scene, require_meshcat

if TYPE_CHECKING:
    from pa_osc.config.robot import Robot
    from pa_osc.simulation.rollout import Rollout

__all__ = ["page_html", "replay_html", "show_replay", "viewer_js_path", "write_replay_html"]

LEGEND = (
    "blue links, <b style='color:#e0261a'>red</b>: passive joint, grey: motors, "
    "<b style='color:#c9a000'>yellow</b>: tip, <b style='color:#1fa33a'>green</b>: target "
    "(and its path), <b style='color:#f08c1e'>orange</b>: end-effector trace, black bar: "
    "scale &middot; Open Controls &rarr; Animations: play / pause / time"
)

# The readout under the caption: the simulated time at the played frame and the frame's
# line (pa_osc.viz.scene_commands.set_readout), polled every animation frame; the same
# script runs in the offline page and the live viewer (whose scene arrives later).
READOUT_JS = """
(function () {
  var box = document.getElementById("pa-osc-readout");
  function tick() {
    var node = viewer.scene_tree.find(["meshcat", "pa_osc"]);
    var readout = node && node.object ? node.object.pa_osc_readout : undefined;
    if (readout) {
      var played = 0;  // the played time [s]: the latest of the clips (as the scrubber)
      var actions = viewer.animator ? viewer.animator.actions : [];
      for (var i = 0; i < actions.length; i++) played = Math.max(played, actions[i].time);
      var k = Math.round(played * readout.fps);
      k = Math.max(0, Math.min(readout.lines.length - 1, k));
      var t = readout.t0 + played * readout.speed;
      box.textContent = "t = " + t.toFixed(2) + " s" +
        (readout.lines.length ? " \u00b7 " + readout.lines[k] : "");
      box.style.display = "block";
    }
    window.requestAnimationFrame(tick);
  }
  tick();
})();
"""


def viewer_js_path() -> Path:
    """Path of the Meshcat viewer bundle ``main.min.js`` inside the installed meshcat."""
    meshcat = require_meshcat()
    return Path(meshcat.__file__).resolve().parent / "viewer" / "dist" / "main.min.js"


@lru_cache(maxsize=1)
def _viewer_js() -> str:
    source = viewer_js_path().read_text(encoding="utf-8")
    return source.replace("</script", "<\\/script")


def page_html(
    *,
    title: str,
    messages: list[bytes] | None = None,
    connect: bool = False,
    inline_js: bool,
    legend: str = "",
) -> str:
    """An HTML page hosting the Meshcat viewer.

    Args:
        title: page title and caption.
        messages: msgpack viewer commands to run at load (embedded in the page).
        connect: also connect to the Meshcat websocket of the page's own host.
        inline_js: inline the viewer bundle (True) or load ``main.min.js`` next to
            the page (False, for the live server).
        legend: the caption's second line, HTML ('' for the PA^(N-1) legend).
    """
    payload = json.dumps([base64.b64encode(m).decode("ascii") for m in messages or []])
    script = (
        f"<script>{_viewer_js()}</script>" if inline_js else '<script src="main.min.js"></script>'
    )
    connect_js = (
        'try { viewer.connect(); } catch (e) { console.info("no Meshcat websocket:", e); }'
        if connect
        else ""
    )
    return f"""<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{html.escape(title)}</title>
<link rel="icon" href="data:,">
<style>
  body {{ margin: 0; }}
  #meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden;
    background: linear-gradient(#fbfbfb, #cfd4dc); }}
  #pa-osc-caption {{ position: absolute; left: 8px; top: 8px; max-width: 60vw;
    font: 12px sans-serif; color: #222; background: rgba(255, 255, 255, 0.8);
    padding: 4px 8px; border-radius: 4px; }}
  #pa-osc-readout {{ position: absolute; left: 8px; bottom: 8px; display: none;
    font: 13px monospace; color: #111; background: rgba(255, 255, 255, 0.85);
    padding: 4px 8px; border-radius: 4px; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<div id="pa-osc-caption"><b>{html.escape(title)}</b><br>{legend or LEGEND}</div>
<div id="pa-osc-readout"></div>
{script}
<script id="pa-osc-commands" type="application/json">{payload}</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
(function () {{
  var commands = JSON.parse(document.getElementById("pa-osc-commands").textContent);
  for (var i = 0; i < commands.length; i++) {{
    var text = atob(commands[i]);
    var bytes = new Uint8Array(text.length);
    for (var j = 0; j < text.length; j++) bytes[j] = text.charCodeAt(j);
    viewer.handle_command_bytearray(bytes);
  }}
  window.paOscCommands = commands.length;
}})();
{connect_js}
{READOUT_JS}
</script>
</body>
</html>
"""


def replay_html(
    rollout: Rollout | ReplayScene,
    *,
    fps: float = 30.0,
    speed: float = 1.0,
    robot: Robot | None = None,
) -> str:
    """The self-contained HTML text of the animated replay of ``rollout``.

    Args:
        rollout: the run (or an already built :class:`ReplayScene`).
        fps: keyframes per second of playback, in [1/s].
        speed: playback speed relative to simulated time.
        robot: the arm to draw, instead of the one in the rollout's meta.
    """
    scene = (
        rollout
        if isinstance(rollout, ReplayScene)
        else build_replay_scene(rollout, fps=fps, speed=speed, robot=robot)
    )
    return page_html(
        title=scene.title, messages=scene.messages(), inline_js=True, legend=scene.legend
    )


def write_replay_html(
    rollout: Rollout | ReplayScene,
    path: str | os.PathLike[str],
    *,
    fps: float = 30.0,
    speed: float = 1.0,
    robot: Robot | None = None,
) -> Path:
    """Write the self-contained HTML replay of ``rollout`` to ``path`` atomically.

    The file opens offline in any browser (about 1 MB: the viewer is inlined).

    Args:
        rollout: the run to replay (its meta names the arm: ``robot_urdf``), or an
            already built :class:`ReplayScene`.
        path: where to write, usually ``*.html``.
        fps: keyframes per second of playback, in [1/s].
        speed: playback speed relative to simulated time.
        robot: the arm to draw, instead of the one in the rollout's meta.

    Returns:
        The path written.
    """
    from pa_osc.config.io import atomic_write_text

    return atomic_write_text(path, replay_html(rollout, fps=fps, speed=speed, robot=robot))


def show_replay(
    rollout: Rollout,
    *,
    height: int = 420,
    fps: float = 30.0,
    speed: float = 1.0,
    robot: Robot | None = None,
) -> Any:
    """The replay as an inline notebook output (an ``iframe`` holding the HTML page).

    Works with no server and survives saving the notebook, like Meshcat's
    ``render_static``.

    Args:
        rollout: the run to replay.
        height: height of the frame in [px].
        fps: keyframes per second of playback, in [1/s].
        speed: playback speed relative to simulated time.
        robot: the arm to draw, instead of the one in the rollout's meta.

    Returns:
        An ``IPython.display.HTML`` object.
    """
    from IPython.display import HTML

    page = replay_html(rollout, fps=fps, speed=speed, robot=robot)
    srcdoc = html.escape(page, quote=True)
    return HTML(
        f'<div style="height: {int(height)}px; width: 100%; resize: both; overflow: hidden">'
        f'<iframe srcdoc="{srcdoc}" style="width: 100%; height: 100%; border: none"></iframe>'
        "</div>"
    )
