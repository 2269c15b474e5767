"""Bad ``pa-osc rig`` arguments: exit 2, one or two lines on stderr naming the cause, never a
traceback — and nothing on the bus."""

from __future__ import annotations

import os
import subprocess
import sys
import uuid
from pathlib import Path

import pytest

from pa_osc.cli import main

can = pytest.importorskip("can")

ROOT = Path(__file__).resolve().parents[2]
RIG = str(ROOT / "configs" / "rigs" / "pa2_rig.yaml")
TARGET = "--target=-0.2548,-0.188"
EMU = ["--emulate", "--stepped"]

BAD = [
    # (arguments after `pa-osc rig`, a phrase stderr must hold)
    (["run", RIG], "give either --target X,Y or --task FILE.yaml"),
    (["run", RIG, TARGET, "--task", RIG, *EMU], "give either --target X,Y or --task"),
    (["run", RIG, "--task", str(ROOT / "nope.yaml"), *EMU], "cannot read the file"),
    (["run", RIG, "--task", RIG, *EMU], "a task file needs a task: section"),
    (["run", RIG, TARGET, "--law", "pid", *EMU], "invalid choice: 'pid'"),
    (["run", RIG, TARGET, "--no-preflight", "--duration", "0", *EMU], "positive number of seconds"),
    (["plan", RIG], "give either --target X,Y or --task FILE.yaml"),
    (["plan", RIG, "--target", "1"], "expected two numbers X,Y"),
    (["plan", RIG, "--target", "5,5"], "outside the reachable annulus"),
    (["plan", RIG, TARGET, "--q0", "1,2"], "--q0 needs 3 joint angles, got 2"),
    (["plan", RIG, TARGET, "--duration", "-1"], "must be a positive number of seconds"),
    (["plan", RIG, TARGET, "--law", "pid"], "invalid choice: 'pid'"),
    (["plan", RIG, TARGET, "--figure", str(ROOT / "plan.txt")], "--figure"),
    (["plan", RIG, TARGET, "--html", str(ROOT)], "--html"),
    (["plan", RIG, "--task", RIG], "a task file needs a task: section"),
    (["plan", str(ROOT / "nope.yaml"), TARGET], "cannot read the file"),
    (["run", RIG, "--target", "1"], "expected two numbers X,Y"),
    (["run", RIG, "--target", "a,b"], "expected X,Y in metres"),
    (["run", RIG, "--target", "5,5", *EMU], "outside the reachable annulus"),
    (["run", RIG, TARGET, "--duration", "0", *EMU], "must be a positive number of seconds"),
    (["run", RIG, TARGET, "--duration", "-1", *EMU], "must be a positive number of seconds"),
    (["run", RIG, TARGET, "--duration", "inf", *EMU], "must be a positive number of seconds"),
    (["run", RIG, TARGET, "--duration", "nan", *EMU], "must be a positive number of seconds"),
    (["run", RIG, TARGET, "--duration", "soon", *EMU], "expected a duration in seconds"),
    (["run", RIG, TARGET, "--duration", "1e9", *EMU], "GiB of log in memory; run at most"),
    (["run", RIG, TARGET, *EMU, "--emulate-silence", "99@0.1"], "has VESC CAN ids 23, 24"),
    (["run", RIG, TARGET, *EMU, "--emulate-silence", "banana@0.1"], "expected TARGET@T"),
    (["run", RIG, TARGET, *EMU, "--emulate-silence", "24"], "expected TARGET@T"),
    (["run", RIG, TARGET, *EMU, "--emulate-silence", "24@soon"], "T a time in seconds"),
    (["run", RIG, TARGET, *EMU, "--emulate-silence", "24@-1"], "must be ≥ 0 s"),
    (["run", RIG, TARGET, "--emulate-silence", "24@0.1"], "--emulate-silence needs --emulate"),
    (["run", RIG, TARGET, "--stepped"], "--stepped needs --emulate"),
    (["run", RIG, TARGET, *EMU, "--q0", "1,2"], "--q0 needs 3 joint angles, got 2"),
    (["run", RIG, TARGET, *EMU, "--q0", "a,b,c"], "expected comma-separated numbers"),
    (["run", RIG, TARGET, "--emulate", "--remote-emulator"], "drop --remote-emulator"),
    (["run", RIG, TARGET, *EMU, "--bus", "banana"], "invalid choice: 'banana'"),
    (["run", RIG, TARGET, *EMU, "--log", str(ROOT)], "is a directory; give a file name"),
    (["run", RIG, TARGET, *EMU, "--log", f"{RIG}/x.npz"], "is a file, not a folder"),
    (["run", str(ROOT / "nope.yaml"), TARGET, *EMU], "cannot read the file"),
    (["run", str(ROOT / "configs"), TARGET, *EMU], "is a directory; give a rig YAML"),
    (["check", RIG, "--stepped"], "--stepped needs --emulate"),
    (["check", RIG, *EMU, "--q0", "0,0"], "--q0 needs 3 joint angles"),
    (["emulate", RIG, "--duration", "-1"], "must be a positive number of seconds"),
    (["emulate", RIG, "--q0", "1"], "--q0 needs 3 joint angles"),
    (["recover", str(ROOT / "nope.npz.partial")], "(no such journal)"),
    (["recover", RIG], "does not end in .partial; say where to write"),
    (["recover", RIG, "--out", str(ROOT / "x.npz")], "not a pa_osc rig-log journal"),
]


@pytest.mark.parametrize(("args", "phrase"), BAD, ids=[" ".join(a[2:] or a) for a, _ in BAD])
def test_a_bad_rig_argument_exits_2_with_a_line_naming_it(
    args: list[str], phrase: str, capsys: pytest.CaptureFixture[str]
) -> None:
    channel = f"test-bad-{uuid.uuid4().hex}"
    listener = can.Bus(interface="virtual", channel=channel)
    bus = ["--bus", "virtual", "--channel", channel] if args[0] in ("run", "check") else []
    try:
        try:
            code = main(["rig", *args, *(bus if "--bus" not in args else [])])
        except SystemExit as exit_:  # argparse refuses before any handler runs
            code = exit_.code
        heard = listener.recv(timeout=0.0)
    finally:
        listener.shutdown()
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert code == 2, captured
    assert 1 <= len(lines) <= 2, lines
    assert phrase in captured.err
    assert "Traceback" not in captured.err
    assert heard is None  # nothing was commanded, nothing even pinged


def test_the_bad_silence_of_the_report_is_one_line_in_a_real_process() -> None:
    # the case that printed a traceback: a CAN id the rig does not have
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    done = subprocess.run(
        [sys.executable, "-m", "pa_osc", "rig", "run", RIG, TARGET, *EMU,
         "--emulate-silence", "99@0.1", "--duration", "0.2"],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )  # fmt: skip
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr
    assert "give one of them, 'encoders' or 'all'" in done.stderr
