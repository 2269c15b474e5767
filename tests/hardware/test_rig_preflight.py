"""Preflight on the rig's model: refusals before motion, suggestions that pass, planned moves
that the twin then makes as the model said, and the ``preflight:`` config section."""

from __future__ import annotations

import math
import re
import uuid
from pathlib import Path

import numpy as np
import pytest

from pa_osc.cli import main
from pa_osc.config.io import load_yaml_mapping
from pa_osc.config.rig import load_rig, rig_from_mapping
from pa_osc.core.tasks import MinimumJerk, SetPoint
from pa_osc.errors import ConfigError
from pa_osc.hardware.joint_paths import JointPathTask, plan_joint_paths
from pa_osc.hardware.planning import EXIT_REFUSED, plan_run
from pa_osc.hardware.preflight_model import simulate_run
from pa_osc.hardware.vesc import Command, split_id

can = pytest.importorskip("can")

ROOT = Path(__file__).resolve().parents[2]
RIG = str(ROOT / "configs" / "rigs" / "pa2_rig.yaml")
FAR = (0.30, 0.09)  # 57 % of the reach: joint 3 leaves its envelope under a step
NEAR = (0.10, -0.20)  # a plain step passes
MOVE_Q0 = (1.78, -0.723, 0.458)  # from here the step to MOVE stalls at a singularity,
MOVE = (-0.082, 0.252)  # and a minimum-jerk move passes with its torques off the box
AGREE = 2e-3  # [m] model and twin final errors agree to this


@pytest.fixture(scope="module")
def config():
    return load_rig(RIG)


@pytest.fixture(scope="module")
def q_default(config) -> np.ndarray:
    return np.array(config.emulator.q0)


@pytest.fixture(scope="module")
def refused(config, q_default):
    return plan_run(config, q_default, SetPoint(np.array(FAR)), 10.0)


def _set_currents(listener) -> int:
    count = 0
    while (message := listener.recv(timeout=0.0)) is not None:
        if split_id(message.arbitration_id)[0] == Command.SET_CURRENT:
            count += 1
    return count


def _run(args: list[str]) -> tuple[int, int]:
    channel = f"test-preflight-{uuid.uuid4().hex}"
    listener = can.Bus(interface="virtual", channel=channel, receive_own_messages=False)
    try:
        code = main(["rig", "run", RIG, *args, "--bus", "virtual", "--channel", channel])
        frames = _set_currents(listener)
    finally:
        listener.shutdown()
    return code, frames


def test_a_refused_run_exits_3_and_sends_no_current_frame(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    code, frames = _run(
        [f"--target={FAR[0]},{FAR[1]}", "--emulate", "--stepped", "--log", str(tmp_path / "a.npz")]
    )
    err = capsys.readouterr().err
    assert code == EXIT_REFUSED == 3
    assert frames == 0
    first = err.strip().splitlines()[0]
    assert first.startswith("preflight: refused a step to (+0.3000, +0.0900) m")
    assert "joint3" in first and "outside the envelope" in first and "t = 0." in first
    assert "would pass:" in err
    assert not (tmp_path / "a.npz").exists()


def test_no_preflight_warns_and_runs_so_the_listener_hears_currents(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    code, frames = _run(
        [f"--target={FAR[0]},{FAR[1]}", "--emulate", "--stepped", "--no-preflight",
         "--duration", "1", "--log", str(tmp_path / "b.npz")]
    )  # fmt: skip
    err = capsys.readouterr().err
    assert "WARNING: --no-preflight" in err
    assert frames > 0  # the listener does hear a run that is not refused
    assert code == 1 and "envelope violation: joint3" in err  # what preflight foresaw


def test_the_refusal_names_the_joint_the_time_and_the_envelope(refused, config) -> None:
    assert not refused.ok
    v = refused.requested
    assert v.kind == "position"
    assert v.t < 1.0
    assert re.search(r"joint3 would reach -2\.9\d\d rad at t = 0\.\d+ s", v.reason)
    assert refused.refusal().startswith("preflight: refused")
    assert "minimum-jerk moves" in refused.refusal()


def test_every_suggestion_passes_preflight_when_checked_again(refused, config, q_default) -> None:
    assert refused.suggestions
    for suggestion in refused.suggestions:
        v = suggestion.verdict
        again = simulate_run(config, q_default, v.task, 10.0, law=v.law)
        assert again.ok, (suggestion.text, again.reason)
        assert again.final_error <= config.preflight.tolerance


def test_the_suggested_nearest_target_passes_as_a_command_line_target(
    refused, config, q_default
) -> None:
    texts = [s.text for s in refused.suggestions if "--target=" in s.text]
    assert texts
    x, y = (float(v) for v in re.search(r"--target=([-\d.]+),([-\d.]+)", texts[0]).groups())
    start = config.robot.ee_position(q_default)
    goal = np.array(FAR)
    # on the segment from the start towards the requested target
    along = np.dot(np.array([x, y]) - start, goal - start) / np.dot(goal - start, goal - start)
    assert 0 < along < 1
    assert np.linalg.norm(start + along * (goal - start) - [x, y]) < 1e-3
    assert plan_run(config, q_default, SetPoint(np.array([x, y])), 10.0, suggest=False).ok


def test_a_far_step_becomes_a_minimum_jerk_move_tracked_by_the_id_law(config) -> None:
    plan = plan_run(config, MOVE_Q0, SetPoint(np.array(MOVE)), 10.0)
    assert not plan.requested.ok
    assert plan.ok
    assert isinstance(plan.accepted.task, MinimumJerk) and plan.accepted.law == "id"
    assert "minimum-jerk move" in plan.note
    assert plan.accepted.final_error <= config.preflight.tolerance
    assert plan.accepted.peak_torque <= 0.95


@pytest.mark.parametrize(("start", "target"), [(None, NEAR), (MOVE_Q0, MOVE)])
def test_an_accepted_run_ends_on_the_twin_where_the_model_said(
    config, q_default, start, target
) -> None:
    from benchmarks.rig_campaign import run_case

    q0 = q_default if start is None else np.array(start)
    case = run_case(config, q0, np.array(target), 10.0)
    assert case.accepted and not case.fault
    assert case.twin_error <= config.preflight.tolerance
    assert abs(case.model_error - case.twin_error) <= AGREE


def test_a_joint_path_task_starts_at_the_arm_and_ends_at_the_target(config) -> None:
    q0 = np.array([0.4, 1.2, -1.5])
    target = np.array([-0.3, 0.2])
    paths = plan_joint_paths(config, q0, target, residual_max=math.inf)
    assert paths
    assert plan_joint_paths(config, q0, target, residual_max=abs(paths[0].residual) / 2) == []
    task = JointPathTask(config, q0, paths[0], target, 3.0, config.period)
    np.testing.assert_allclose(task.reference(0.0).x, config.robot.ee_position(q0), atol=1e-12)
    np.testing.assert_allclose(task.reference(3.5).x, target, atol=1e-12)
    for t in (0.8, 1.7, 2.4):  # tabulated derivatives agree with the positions
        h = config.period
        fd = (task.reference(t + h).x - task.reference(t - h).x) / (2 * h)
        np.testing.assert_allclose(task.reference(t).dx, fd, atol=1e-3)


def test_the_rig_config_reads_its_preflight_section(tmp_path: Path) -> None:
    data = load_yaml_mapping(Path(RIG))
    base = Path(RIG).parent
    default = rig_from_mapping(data, source="rig.yaml", base=base)
    assert default.preflight.tolerance == pytest.approx(0.018)
    custom = rig_from_mapping(
        {**data, "preflight": {"tolerance": 0.01, "id_kp": 64, "id_kd": [16, 16]}},
        source="rig.yaml",
        base=base,
    )
    assert custom.preflight.tolerance == 0.01
    assert custom.preflight.id_kp == (64.0, 64.0)
    with pytest.raises(ConfigError, match=r"preflight.*tolerance"):
        rig_from_mapping({**data, "preflight": {"tolerance": 0}}, source="rig.yaml", base=base)
    with pytest.raises(ConfigError, match="tolerance, id_kp, id_kd, settle, safety_factor"):
        rig_from_mapping({**data, "preflight": {"tolerence": 0.01}}, source="rig.yaml", base=base)


def test_rig_plan_draws_the_planned_run(tmp_path: Path, capsys) -> None:
    figure, html = tmp_path / "plan.png", tmp_path / "plan.html"
    code = main(
        ["rig", "plan", RIG, f"--target={NEAR[0]},{NEAR[1]}", "--duration", "3",
         "--figure", str(figure), "--html", str(html)]
    )  # fmt: skip
    out = capsys.readouterr().out
    assert code == 0
    assert out.startswith("preflight: OK")
    assert figure.stat().st_size > 0 and html.stat().st_size > 0


def test_rig_plan_refuses_with_exit_3(capsys) -> None:
    code = main(["rig", "plan", RIG, "--target=-0.28,0.338", "--duration", "4", "--law", "id"])
    err = capsys.readouterr().err
    assert code == 3
    assert err.startswith("preflight: refused a step to (-0.2800, +0.3380) m with the ID law")


def test_the_shipped_sinusoid_passes_preflight_from_the_default_pose(config, q_default) -> None:
    from pa_osc.cli.rig_preflight import load_task_file

    task, law, duration = load_task_file(ROOT / "configs" / "tasks" / "pa2_rig_sinusoid.yaml")
    verdict = simulate_run(config, q_default, task, duration, law=law)
    assert verdict.ok, verdict.reason
    assert verdict.max_error_last_half < 0.025


@pytest.mark.parametrize(
    ("text", "phrase"),
    [
        (
            "task: {type: setpoint, target: [0.1, -0.2]}\nlaw: fast\n",
            "law 'fast' is not one of pd, id",
        ),
        ("task: {type: setpoint, target: [0.1, -0.2]}\nspeed: 2\n", "unknown key(s) speed"),
        ("task: {type: setpoint, target: [0.1, -0.2]}\nduration: -1\n", "positive number"),
        ("task: {type: spiral}\n", "task type 'spiral' is not one of"),
    ],
)
def test_a_bad_task_file_is_refused_naming_the_key(tmp_path: Path, text: str, phrase: str) -> None:
    from pa_osc.cli.rig_preflight import load_task_file

    path = tmp_path / "task.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError) as info:
        load_task_file(path)
    assert phrase in str(info.value)
    assert str(path) in str(info.value)


@pytest.mark.slow
def test_a_small_campaign_either_refuses_or_ends_within_the_tolerance(config, q_default) -> None:
    from benchmarks.rig_campaign import draw_pair, draw_target, run_case

    rng = np.random.default_rng(3)
    cases = [run_case(config, q_default, draw_target(config, rng), 8.0) for _ in range(4)]
    cases += [run_case(config, *draw_pair(config, rng), 8.0) for _ in range(4)]
    tol = config.preflight.tolerance
    assert any(c.accepted for c in cases)
    for case in cases:
        assert not case.accepted or (not case.fault and case.twin_error <= tol), case
        assert case.accepted or case.reason
