"""One resource estimate before any work: memory and time from the config, refused with
the estimate, the limit and the fix.

Every command that allocates in proportion to something a user typed (steps × state size,
rows × row cost, grid points, frames) computes the need first and calls
:func:`check_memory` (or :func:`check_time`), so a run that cannot fit is one line naming
both numbers instead of a process the kernel kills after minutes.

A replay's size is known the same way before it is built: one keyframe per link per
frame, so ``--fps 1000000`` on a 20 s run asks for twenty million frames (a 571 MB HTML
file after minutes of work). :data:`MAX_FPS` per second of playback, :data:`MAX_FRAMES`
in all and :data:`MAX_HTML_BYTES` of file bound it up front; :func:`fit_fps` lowers the
rate so a replay stays inside them and says so.
"""

from __future__ import annotations

import math
import os
from typing import NamedTuple

from pa_osc.errors import ConfigError, PaOscError

__all__ = [
    "BYTES_PER_LINK_FRAME",
    "HTML_BASE_BYTES",
    "MAX_FPS",
    "MAX_FRAMES",
    "MAX_HTML_BYTES",
    "MEMORY_LIMIT",
    "STEP_SECONDS",
    "TIME_LIMIT",
    "FrameBudget",
    "check_memory",
    "check_time",
    "duration_text",
    "estimate_html_bytes",
    "fit_fps",
    "memory_limit",
    "replay_frames",
    "size_text",
]

MEMORY_LIMIT = 4 * 2**30
"""The most memory [bytes] a command allocates without asking (also capped by half the
free memory)."""
TIME_LIMIT = 30 * 86400.0
"""The longest estimated CPU time [s] a command starts (30 days): longer is a typo."""
STEP_SECONDS = 20e-6
"""A lower bound of one control step's cost [s] (the PA² step is ~40 µs on a 2-vCPU
machine): estimates made with it can only be too short, so they refuse no honest run."""


def memory_limit() -> int:
    """:data:`MEMORY_LIMIT`, or half the free memory if that is less [bytes]."""
    try:
        free = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, OSError, ValueError):
        return MEMORY_LIMIT
    return min(MEMORY_LIMIT, int(free) // 2) if free > 0 else MEMORY_LIMIT


def size_text(count: float) -> str:
    """``count`` bytes as ``"179 GiB"``."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if count < 1024 or unit == "PiB":
            return f"{count:.3g} {unit}"
        count /= 1024
    return f"{count:.3g} PiB"  # pragma: no cover


def duration_text(seconds: float) -> str:
    """``seconds`` as ``"3.2 h"`` or ``"41 days"``."""
    for unit, span in (("years", 365 * 86400.0), ("days", 86400.0), ("h", 3600.0), ("min", 60.0)):
        if seconds >= span:
            return f"{seconds / span:.3g} {unit}"
    return f"{seconds:.3g} s"


def check_memory(
    need: float, *, what: str, fix: str, error: type[PaOscError] = ConfigError
) -> None:
    """Refuse ``what`` if it needs more than :func:`memory_limit` bytes.

    Args:
        need: the estimate [bytes].
        what: what needs it, e.g. ``"duration 1e+06 s at dt = 0.001 s is 1e+09 steps, a"``
            completed by the size ("… a 179 GiB rollout" reads from ``what`` + size).
        fix: what to give instead.
    """
    limit = memory_limit()
    if need > limit:
        raise error(
            f"{what} needs about {size_text(need)} of memory (over the {size_text(limit)} "
            f"this machine allows); {fix}"
        )


def check_time(
    seconds: float, *, what: str, fix: str, error: type[PaOscError] = ConfigError
) -> None:
    """Refuse ``what`` if its estimated CPU time passes :data:`TIME_LIMIT`."""
    if seconds > TIME_LIMIT:
        raise error(
            f"{what} would take at least {duration_text(seconds)} of computing (over the "
            f"{duration_text(TIME_LIMIT)} a command starts); {fix}"
        )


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
