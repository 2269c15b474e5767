"""The rig runner: a fixed-rate control loop on the real (or emulated) rig, with safety.

This module gathers the runner's public names; each lives in the module that does its
one job:

* :mod:`pa_osc.hardware.session` — :func:`open_session`, :class:`RigSession`,
  :func:`default_channel`: the bus, encoders, clock and twin, opened and closed together;
* :mod:`pa_osc.hardware.preflight` — :func:`check_target`, :class:`CheckReport`: what is
  refused before anything is commanded;
* :mod:`pa_osc.hardware.safety` — :class:`SafetyMonitor` and :func:`classify`: the
  per-period checks and the named fault kinds (stale sensor, envelope, QP, exception,
  signal) with their device and evidence;
* :mod:`pa_osc.hardware.timing` — :class:`RateKeeper`, :class:`TimingReport`: deadlines,
  jitter, overruns and which deadline was missed;
* :mod:`pa_osc.hardware.loop` — :class:`RigRunner`, :class:`RunResult`: the loop itself;
* :mod:`pa_osc.hardware.rig_log` — the log's extra channels and metadata.
"""

from __future__ import annotations

from pa_osc.hardware.errors import FaultKind, RigFault
from pa_osc.hardware.loop import RigRunner, RunResult
from pa_osc.hardware.preflight import CheckReport, check_duration, check_target, run_check
from pa_osc.hardware.safety import (
    EXIT_FAULT,
    EXIT_INTERRUPT,
    EXIT_OK,
    SafetyMonitor,
    classify,
)
from pa_osc.hardware.session import RigSession, default_channel, open_session
from pa_osc.hardware.timing import MissedDeadline, RateKeeper, TimingReport

__all__ = [
    "EXIT_FAULT",
    "EXIT_INTERRUPT",
    "EXIT_OK",
    "CheckReport",
    "FaultKind",
    "MissedDeadline",
    "RateKeeper",
    "RigFault",
    "RigRunner",
    "RigSession",
    "RunResult",
    "SafetyMonitor",
    "TimingReport",
    "check_duration",
    "check_target",
    "classify",
    "default_channel",
    "open_session",
    "run_check",
]
