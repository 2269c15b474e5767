"""Watching rollouts: a Meshcat replay in the browser, live or as one offline HTML file.

Importing this package is cheap: meshcat, Tornado and Pinocchio's kinematics load
when a function below is first called. Without meshcat installed they raise
ImportError with the install hint (``pip install 'pa_osc[viz]'``).

* :func:`write_replay_html` writes a self-contained animated replay (no server, no
  network; play / pause / scrub in the page's Meshcat controls).
* :func:`serve_replay` starts a viewer server on 127.0.0.1 and returns a
  :class:`ReplayServer` (``.url``, ``.close()``, a context manager).
* :func:`show_replay` puts the replay inline in a notebook.
* :func:`plot_rollout` draws the paper-style matplotlib figure (:mod:`pa_osc.viz.plots`).
* :func:`add_viz_arguments` / :func:`run_viz_from_args` give a CLI command the
  ``--viz``, ``--html``, ``--host``, ``--port``, ``--speed``, ``--fps``,
  ``--viz-seconds`` and ``--open`` flags and act on them.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from pa_osc.simulation.rollout import Rollout
    from pa_osc.viz.html_export import replay_html, show_replay, write_replay_html
    from pa_osc.viz.meshcat_scene import ReplayScene, build_replay_scene
    from pa_osc.viz.plots import plot_rollout
    from pa_osc.viz.server import ReplayServer, serve_replay

__all__ = [
    "ReplayScene",
    "ReplayServer",
    "add_viz_arguments",
    "build_replay_scene",
    "plot_rollout",
    "replay_html",
    "run_viz_from_args",
    "serve_replay",
    "show_replay",
    "write_replay_html",
]

_LOOPBACK = ("127.0.0.1", "::1", "localhost")

_LAZY = {
    "ReplayScene": "pa_osc.viz.meshcat_scene",
    "build_replay_scene": "pa_osc.viz.meshcat_scene",
    "replay_html": "pa_osc.viz.html_export",
    "show_replay": "pa_osc.viz.html_export",
    "write_replay_html": "pa_osc.viz.html_export",
    "ReplayServer": "pa_osc.viz.server",
    "serve_replay": "pa_osc.viz.server",
    "plot_rollout": "pa_osc.viz.plots",
}


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'pa_osc.viz' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from exc
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {value:g}")
    return value


def _port(text: str) -> int:
    try:
        value = int(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected a port number, got {text!r}") from exc
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"a port is 0..65535, got {value}")
    return value


def add_viz_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the viewer flags to ``parser`` (one group) and return the parser.

    Flags: ``--viz``, ``--html PATH``, ``--host`` (default 127.0.0.1), ``--port``
    (default: a free one), ``--speed``, ``--fps``, ``--viz-seconds S`` (stop serving
    after S seconds instead of at Ctrl-C), ``--open`` (open the default browser).
    """
    group = parser.add_argument_group("viewer (Meshcat)")
    group.add_argument(
        "--viz", action="store_true", help="serve the replay in Meshcat and print its URL"
    )
    group.add_argument(
        "--html",
        metavar="PATH",
        help="write a self-contained HTML replay (opens offline in any browser)",
    )
    group.add_argument(
        "--host",
        default="127.0.0.1",
        help="address the viewer server binds (default 127.0.0.1: this machine only)",
    )
    group.add_argument(
        "--port", type=_port, default=None, help="viewer server port (default: a free one)"
    )
    group.add_argument(
        "--speed",
        type=_positive,
        default=1.0,
        help="playback speed relative to simulated time (default 1)",
    )
    group.add_argument(
        "--fps", type=_positive, default=30.0, help="replay keyframes per second (default 30)"
    )
    group.add_argument(
        "--viz-seconds",
        type=_positive,
        default=None,
        metavar="S",
        help="with --viz: stop serving after S seconds (default: serve until Ctrl-C)",
    )
    group.add_argument(
        "--open", action="store_true", help="with --viz: open the page in the default browser"
    )
    return parser


def run_viz_from_args(rollout: Rollout, args: argparse.Namespace) -> int:
    """Act on the flags of :func:`add_viz_arguments` for ``rollout``; return an exit code.

    Writes the HTML replay when ``--html`` is given; with ``--viz`` starts the
    server, prints its URL and serves until Ctrl-C (or ``--viz-seconds``), then
    shuts it down. Does nothing when neither flag is set.
    """
    speed = float(getattr(args, "speed", 1.0) or 1.0)
    fps = float(getattr(args, "fps", 30.0) or 30.0)
    html_path = getattr(args, "html", None)
    seconds = getattr(args, "viz_seconds", None)
    want_server = bool(getattr(args, "viz", False)) or seconds is not None
    if not html_path and not want_server:
        return 0
    from pa_osc.viz.meshcat_scene import build_replay_scene

    scene = build_replay_scene(rollout, fps=fps, speed=speed)
    if html_path:
        from pa_osc.viz.html_export import write_replay_html

        written = write_replay_html(scene, html_path)
        print(f"wrote {written} (open it in any browser; works offline)")
    if want_server:
        from pa_osc.viz.server import serve_replay

        with serve_replay(
            scene,
            host=getattr(args, "host", "127.0.0.1") or "127.0.0.1",
            port=getattr(args, "port", None),
            open_browser=bool(getattr(args, "open", False)),
        ) as server:
            until = f"for {seconds:g} s" if seconds else "until Ctrl-C"
            print(f"Meshcat replay at {server.url} (serving {until})", flush=True)
            if server.host not in _LOOPBACK:
                print(
                    f"note: bound to {server.host}, so other machines can open the replay",
                    file=sys.stderr,
                )
            try:
                server.wait(seconds)
            except KeyboardInterrupt:
                print("stopped", file=sys.stderr)
    return 0
