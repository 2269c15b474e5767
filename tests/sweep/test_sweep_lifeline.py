"""Each lifeline of a pool worker on its own: the parent-death signal, and the watchdog.

A middle process starts a grandchild that arms one lifeline, waits until it is armed,
and exits; the grandchild (re-parented, nobody to read its results) must then exit too.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pa_osc.sweep.lifeline import set_parent_death_signal

TIMEOUT = 30.0  # generous bound for the grandchild to go [s]

GRANDCHILD = {
    # the kernel kills it; the main thread would otherwise sleep for ever
    "parent-death signal": (
        "import signal, sys, time\n"
        "from pa_osc.sweep.lifeline import set_parent_death_signal\n"
        "assert set_parent_death_signal(signal.SIGKILL)\n"
        "print('armed', flush=True)\n"
        "time.sleep(3600)\n"
    ),
    # no prctl: only the watchdog loop stands between it and running for ever
    "watchdog": (
        "import os\n"
        "from pa_osc.sweep.lifeline import _watch\n"
        "parent = os.getppid()\n"
        "print('armed', flush=True)\n"
        "_watch(parent, 0.05)\n"
    ),
}

MIDDLE = (
    "import subprocess, sys\n"
    "child = subprocess.Popen([sys.executable, '-c', sys.argv[1]], stdout=subprocess.PIPE)\n"
    "assert child.stdout.readline().strip() == b'armed'\n"
    "print(child.pid, flush=True)\n"
)


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state not in ("Z", "X")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="/proc and prctl are Linux")
@pytest.mark.parametrize("lifeline", list(GRANDCHILD))
def test_an_orphaned_grandchild_exits(lifeline: str, repo_root: Path) -> None:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(repo_root), *sys.path])}
    done = subprocess.run(
        [sys.executable, "-c", MIDDLE, GRANDCHILD[lifeline]],
        capture_output=True,
        text=True,
        env=env,
        timeout=TIMEOUT,
        check=True,
    )
    pid = int(done.stdout.strip())
    deadline = time.monotonic() + TIMEOUT
    try:
        while alive(pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not alive(pid), f"the {lifeline} did not stop the orphaned process {pid}"
    finally:
        if alive(pid):
            os.kill(pid, signal.SIGKILL)


def test_parent_death_signal_is_accepted_on_linux_only() -> None:
    import multiprocessing

    # in a throwaway process: arming it here would tie the test runner to its parent
    context = multiprocessing.get_context("spawn")
    with context.Pool(1) as pool:
        accepted = pool.apply(set_parent_death_signal, (signal.SIGKILL,))
    assert accepted is sys.platform.startswith("linux")
