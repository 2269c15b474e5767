"""Closed loop on free-floating bases: ë + Kd ė + Kp e = 0 in exact mode, and zero momentum
by Pinocchio's centroidal momentum (an algorithm independent of the projection)."""

from __future__ import annotations

import itertools
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pa_osc import simulate
from pa_osc.config.scenario import Scenario
from pa_osc.core.qp import QPSettings
from pa_osc.core.tasks import SetPoint, point_circle
from pa_osc.simulation.rollout import Rollout
from tests.support.cyclic_cases import planar_space_robot, ur5_space_robot
from tests.support.erd_robots import needs_robots

ROOT = Path(__file__).resolve().parents[2]
KP, KD = 25.0, 6.0  # [1/s²], [1/s]: roots −3 ± 4i
DTS = (4e-3, 2e-3, 1e-3)
LOOSE = 1e6  # [N·m]


def linear_error(e0: float, de0: float, t: np.ndarray) -> np.ndarray:
    """Solution of ë + KD ė + KP e = 0 (as in tests/simulation/test_closed_loop.py)."""
    companion = np.array([[0.0, 1.0], [-KP, -KD]])
    roots, vectors = np.linalg.eig(companion)
    weights = np.linalg.solve(vectors, np.array([e0, de0], dtype=complex))
    return np.real(np.exp(np.outer(t, roots)) @ (vectors[0] * weights))


def case(name: str, dt: float) -> Scenario:
    if name == "planar_circle":
        robot = planar_space_robot()
        q0 = robot.neutral([0.3, 1.2, 0.9])
        task = point_circle(robot.ee_position(q0) + np.array([-0.2, -0.15]), 0.2, 2.0)
    else:
        robot = ur5_space_robot()
        q0 = robot.neutral([0.0, -1.2, 1.5, -1.0, -1.5, 0.0])
        task = SetPoint(robot.ee_position(q0) + np.array([0.1, -0.1, 0.1]))
    limit = np.full(len(robot.actuated), LOOSE)
    return Scenario(
        name,
        robot,
        q0,
        "id",
        KP,
        KD,
        task,
        2.0,
        dt,
        qp=QPSettings(mode="exact"),
        torque_limits=(-limit, limit),
    )


def deviation(name: str, dt: float) -> tuple[float, float, float]:
    """max |e_sim − e_ode| over t and axes, max |e|, max |centroidal momentum|."""
    scenario = case(name, dt)
    run = simulate(scenario)
    assert not np.any(run.saturated)
    e = run.x_des - run.x
    de0 = scenario.task.reference(0.0).dx  # ė(0) = ẋ_d(0): the robot starts at rest
    worst = max(
        float(np.max(np.abs(e[:, axis] - linear_error(e[0, axis], de0[axis], run.t))))
        for axis in range(e.shape[1])
    )
    return worst, float(np.max(np.abs(e))), float(np.abs(run.extra["centroidal_momentum"]).max())


@pytest.mark.parametrize("name", ["planar_circle", "ur5_point"])
def test_tracking_error_obeys_the_linear_ode_to_first_order_in_dt(name: str) -> None:
    results = [deviation(name, dt) for dt in DTS]
    deviations = [d for d, _, _ in results]
    size = results[-1][1]
    assert size > 0.09
    assert deviations[-1] < 5e-3 * size, deviations
    for coarse, fine in itertools.pairwise(deviations):
        assert 1.6 < coarse / fine < 2.5, deviations
    assert max(m for _, _, m in results) < 1e-8


@pytest.mark.parametrize(
    "name", ["space_planar_track", pytest.param("space_arm_point", marks=needs_robots)]
)
def test_the_shipped_scenarios_track_with_zero_momentum(name: str, tmp_path: Path) -> None:
    scenario = Scenario.from_yaml(ROOT / f"configs/scenarios/{name}.yaml")
    assert not scenario.robot.planar_chain
    run = simulate(scenario)
    robot = scenario.robot
    assert run.q.shape == (scenario.steps + 1, robot.nq)
    assert run.dq.shape == (scenario.steps + 1, robot.nv)
    assert run.x.shape[1] == robot.task_dim
    # Pinocchio's centroidal momentum, recomputed from the stored states
    momentum = np.array(
        [robot.centroidal_momentum(q, v) for q, v in zip(run.q, run.dq, strict=True)]
    )
    assert np.abs(momentum).max() < 1e-8
    np.testing.assert_allclose(run.extra["centroidal_momentum"], momentum, rtol=0, atol=1e-14)
    assert run.p1.max() < 1e-8  # ‖S M v‖
    assert run.max_error_over_last(1.0) < 1e-4
    assert np.all(run.max_abs_u() <= np.asarray(run.meta["torque_limits"][1]) + 1e-9)
    pose = run.extra["base_pose"]
    assert np.linalg.norm(pose[-1, :3] - pose[0, :3]) > 1e-3  # the base drifts
    path = run.save(tmp_path / f"{name}.npz")
    back = Rollout.load(path)
    np.testing.assert_array_equal(back.q, run.q)
    np.testing.assert_array_equal(back.extra["base_pose"], pose)
    assert back.meta["kind"] == "cyclic" and back.meta["nq"] == robot.nq
    assert back.meta["package_dirs"] and back.meta["urdf_path"]


def test_the_cli_simulates_a_space_scenario(tmp_path: Path) -> None:
    out = tmp_path / "run.npz"
    done = subprocess.run(
        [
            sys.executable,
            "-c",
            "import sys; from pa_osc.cli import main; sys.exit(main())",
            "simulate",
            "space_planar_track",
            "--duration",
            "1",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    assert "base planar (k = 3)" in done.stdout and "centroidal momentum" in done.stdout
    assert Rollout.load(out).meta["base"] == "planar"
    plotted = subprocess.run(
        [
            sys.executable,
            "-c",
            "import sys; from pa_osc.cli import main; sys.exit(main())",
            "simulate",
            "space_planar_track",
            "--duration",
            "0.5",
            "--plot",
            str(tmp_path / "f.png"),
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
        check=False,
    )
    assert plotted.returncode == 0, plotted.stderr  # the four panels, for a floating base too
    assert (tmp_path / "f.png").read_bytes()[:4] == b"\x89PNG"


def test_simulate_html_replays_the_floating_base_with_the_model_scene(tmp_path: Path) -> None:
    from pa_osc.cli import main
    from pa_osc.viz import replay_inputs

    out, html = tmp_path / "run.npz", tmp_path / "run.html"
    args = ["simulate", "space_planar_track", "--duration", "1", "--out", str(out)]
    code = main([*args, "--html", str(html)])
    assert code == 0
    rollout = Rollout.load(out)
    inputs = replay_inputs(rollout)  # the keys the mesh replay reads, from the rollout
    assert inputs.root_joint == "planar" and inputs.q.shape == (len(rollout), rollout.meta["nq"])
    page = html.read_text()
    assert "on a planar floating" in page  # the model replay, not the PA^(N-1) one
    assert 'src="http' not in page and 'href="http' not in page  # self-contained
