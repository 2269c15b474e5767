"""Real-time scheduling for the loop: obtained where permitted, reported, and undone."""

from __future__ import annotations

import gc
import os
import sys
import threading

import numpy as np
import pytest

from pa_osc.hardware.realtime import SWITCH_INTERVAL, realtime

pytestmark = pytest.mark.skipif(not hasattr(os, "sched_getscheduler"), reason="Linux only")


def test_realtime_reports_what_it_got_and_undoes_it() -> None:
    policy = os.sched_getscheduler(0)
    interval = sys.getswitchinterval()
    done = threading.Event()
    helper = threading.Thread(target=done.wait, daemon=True)
    helper.start()
    try:
        assert helper.native_id is not None
        with realtime([helper.native_id]) as status:
            inside = os.sched_getscheduler(0)
            helper_inside = os.sched_getscheduler(helper.native_id)
            assert sys.getswitchinterval() == pytest.approx(SWITCH_INTERVAL)
            assert not gc.isenabled()
        # the status says what the kernel actually did
        assert (status.policy == "SCHED_FIFO") == (inside == os.SCHED_FIFO)
        if status.policy == "SCHED_FIFO":
            assert helper_inside == os.SCHED_FIFO and status.threads == 1
            assert status.describe().startswith(f"SCHED_FIFO {status.priority}")
        else:
            assert status.notes and "SCHED_FIFO" in status.notes[0]
            assert status.describe().startswith("normal scheduling")
        assert ("memory locked" in status.describe()) == status.memory_locked
    finally:
        done.set()
        helper.join(timeout=5)
    assert os.sched_getscheduler(0) == policy
    assert sys.getswitchinterval() == pytest.approx(interval)
    assert gc.isenabled()


def test_realtime_off_changes_nothing() -> None:
    policy = os.sched_getscheduler(0)
    with realtime(enabled=False) as status:
        assert os.sched_getscheduler(0) == policy
        assert gc.isenabled()
    assert status.policy == "normal" and not status.memory_locked
    assert "not asked" in status.describe()


def test_the_timing_report_gives_the_lateness_percentiles_of_the_step_starts() -> None:
    """A clock that wakes each step late by a known amount: p50, p99 and max are those of
    the given latenesses, and the summary line prints them."""
    from pa_osc.hardware.clock import Clock
    from pa_osc.hardware.timing import RateKeeper

    late = np.r_[np.full(98, 1e-4), 5e-4, 3e-3] * 1.0  # 100 steps
    order = np.random.default_rng(0).permutation(late.size)

    class LateClock(Clock):
        def __init__(self) -> None:
            self.t, self.k = 0.0, 0

        def now(self) -> float:
            return self.t

        def wait_until(self, t: float) -> None:
            self.t = max(self.t, t + late[order[self.k]])
            self.k += 1

    keeper = RateKeeper(LateClock(), 0.01, late.size)
    keeper.start()
    for k in range(late.size):
        keeper.wait(k)
        keeper.done(k)
    report = keeper.report(late.size)
    assert report.lateness_p50 == pytest.approx(1e-4)
    assert report.lateness_p99 == pytest.approx(np.percentile(late, 99))
    assert report.jitter_max == pytest.approx(3e-3)
    assert report.overruns == 0
    assert "lateness p50 100 p99 525 max 3000 µs" in report.summary()
