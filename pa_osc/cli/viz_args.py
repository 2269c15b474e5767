"""The viewer flags of a CLI command: ``--viz``, ``--html``, ``--host``, ``--port``, …

:func:`add_viz_arguments` adds them to a parser; :func:`run_viz_from_args` acts on them
for a rollout with the library functions of :mod:`pa_osc.viz` (which load meshcat only
when called). ``pa-osc simulate`` and ``pa-osc view`` use both.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

__all__ = ["add_viz_arguments", "check_frames", "run_viz_from_args"]

_LOOPBACK = ("127.0.0.1", "::1", "localhost")


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from exc
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {value:g}")
    return value


def _fps(text: str) -> float:
    from pa_osc.config.budget import MAX_FPS

    value = _positive(text)
    if value > MAX_FPS:
        raise argparse.ArgumentTypeError(
            f"at most {MAX_FPS:g} keyframes per second, got {value:g}; give --fps {MAX_FPS:g} "
            "or less (30 is smooth)"
        )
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
        "--fps",
        type=_fps,
        default=30.0,
        help="replay keyframes per second (default 30, at most 240; lowered, with a note, "
        "so a replay has at most 20000 frames and 64 MB)",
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


def check_frames(seconds: float, n: int, args: argparse.Namespace) -> float:
    """The replay rate for ``seconds`` of run [s] of an N = ``n`` arm, known up front.

    ``--fps`` lowered so the replay stays within :data:`pa_osc.config.budget.MAX_FRAMES`
    frames and :data:`pa_osc.config.budget.MAX_HTML_BYTES`, with a note on stderr saying
    so (once: the lowered rate is stored back in ``args.fps``). Returns the rate [1/s].
    """
    from pa_osc.config.budget import fit_fps

    fps = float(getattr(args, "fps", 30.0) or 30.0)
    speed = float(getattr(args, "speed", 1.0) or 1.0)
    budget = fit_fps(seconds, fps, n, speed)
    if budget.note:
        print(f"note: {budget.note}", file=sys.stderr)
        args.fps = budget.fps
    return budget.fps


def run_viz_from_args(rollout: Any, args: argparse.Namespace) -> int:
    """Act on the flags of :func:`add_viz_arguments` for ``rollout``; return an exit code.

    Writes the HTML replay when ``--html`` is given; with ``--viz`` starts the
    server, prints its URL and serves until Ctrl-C (or ``--viz-seconds``), then
    shuts it down. Does nothing when neither flag is set.

    Args:
        rollout: the :class:`pa_osc.simulation.Rollout` to replay.
        args: the parsed flags.
    """
    html_path = getattr(args, "html", None)
    seconds = getattr(args, "viz_seconds", None)
    want_server = bool(getattr(args, "viz", False)) or seconds is not None
    if not html_path and not want_server:
        return 0
    from pa_osc.viz import build_replay_scene

    speed = float(getattr(args, "speed", 1.0) or 1.0)
    span = float(rollout.t[-1] - rollout.t[0]) if len(rollout) else 0.0
    fps = check_frames(span, rollout.n, args)
    scene = build_replay_scene(rollout, fps=fps, speed=speed)
    if html_path:
        from pa_osc.config.outputs import write_with_fallback
        from pa_osc.viz.html_export import replay_html

        written = write_with_fallback(html_path, replay_html(scene).encode("utf-8"))
        if not written.fell_back:  # a fallback is reported by pa_osc.cli.main
            print(f"wrote {written.path} (open it in any browser; works offline)")
    if want_server:
        from pa_osc.viz import serve_replay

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
