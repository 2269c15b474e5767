"""How big a replay gets, known before it is built: frame count, file size, the fps that fits.

A replay holds one keyframe per link per frame, so ``--fps 1000000`` on a 20 s run
asks for twenty million frames (a 571 MB HTML file after minutes of work). The
numbers here bound it up front: :data:`MAX_FPS` per second of playback,
:data:`MAX_FRAMES` in all and :data:`MAX_HTML_BYTES` of file; :func:`fit_fps` lowers
the rate so a replay stays inside them and says so.
"""

from __future__ import annotations

import math
from typing import NamedTuple

__all__ = [
    "BYTES_PER_LINK_FRAME",
    "HTML_BASE_BYTES",
    "MAX_FPS",
    "MAX_FRAMES",
    "MAX_HTML_BYTES",
    "FrameBudget",
    "estimate_html_bytes",
    "fit_fps",
    "replay_frames",
]

MAX_FPS = 240.0
"""Most keyframes per second of playback [1/s] (screens show 60; 240 is slow motion ×4)."""
MAX_FRAMES = 20_000
"""Most keyframes in one replay (11 minutes at 30 fps)."""
MAX_HTML_BYTES = 64 * 2**20
"""Largest HTML replay written [bytes]."""
HTML_BASE_BYTES = 1_000_000
"""The page without frames: the inlined Meshcat viewer and the arm's geometry [bytes]."""
BYTES_PER_LINK_FRAME = 150
"""One link's keyframe (and the trace's share) in the page [bytes], measured at N = 3."""


def replay_frames(seconds: float, fps: float, speed: float = 1.0) -> int:
    """Keyframes of a replay of ``seconds`` of run [s] at ``fps`` [1/s] and ``speed``.

    The same count :func:`pa_osc.viz.build_replay_scene` samples.
    """
    if seconds <= 0:
        return 1
    return max(2, math.ceil(seconds / speed * fps) + 1)


def estimate_html_bytes(frames: int, n: int) -> int:
    """Size of the HTML replay of ``frames`` keyframes of an N = ``n`` arm [bytes]."""
    return HTML_BASE_BYTES + int(frames) * (n + 1) * BYTES_PER_LINK_FRAME


class FrameBudget(NamedTuple):
    """The rate a replay will use and what it costs.

    Attributes:
        fps: keyframes per second of playback used [1/s] (≤ the rate asked).
        frames: keyframes in the replay.
        html_bytes: estimated size of its HTML file [bytes].
        asked_frames: keyframes the asked rate would have made.
        note: why the rate was lowered ('' when it was not).
    """

    fps: float
    frames: int
    html_bytes: int
    asked_frames: int
    note: str


def fit_fps(seconds: float, fps: float, n: int, speed: float = 1.0) -> FrameBudget:
    """The highest rate ≤ ``fps`` (and ≤ :data:`MAX_FPS`) whose replay fits the bounds.

    Args:
        seconds: run time replayed [s].
        fps: the rate asked [1/s].
        n: number of joints N.
        speed: playback speed relative to simulated time.
    """
    asked = replay_frames(seconds, fps, speed)
    most = min(MAX_FRAMES, (MAX_HTML_BYTES - HTML_BASE_BYTES) // ((n + 1) * BYTES_PER_LINK_FRAME))
    rate = min(fps, MAX_FPS)
    frames = replay_frames(seconds, rate, speed)
    if frames > most:
        rate = (most - 1) * speed / seconds
        frames = replay_frames(seconds, rate, speed)
        while frames > most:  # ceil() can add one
            rate *= 1 - 1e-9
            frames = replay_frames(seconds, rate, speed)
    note = ""
    if rate < fps:
        note = (
            f"--fps {fps:g} over {seconds / speed:g} s of playback would make {asked} frames "
            f"(about {_mb(estimate_html_bytes(asked, n))}); lowered to {rate:.3g} fps: "
            f"{frames} frames, about {_mb(estimate_html_bytes(frames, n))} (at most "
            f"{MAX_FPS:g} fps and {most} frames)"
        )
    return FrameBudget(rate, frames, estimate_html_bytes(frames, n), asked, note)


def _mb(count: int) -> str:
    return f"{count / 2**20:.3g} MB"
