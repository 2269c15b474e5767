"""pa_osc.core.tasks: references against finite differences, waypoints, reachability."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from pa_osc import ConfigError, Robot, RobotConfig, Scenario, TargetError
from pa_osc.config.robot_params import LinkParams
from pa_osc.core.tasks import MinimumJerk, SetPoint, Sinusoid, Waypoints, check_reachable

ROOT = Path(__file__).resolve().parents[2]
FD_STEP = 1e-5  # [s]


def central_difference(function, t: float, h: float = FD_STEP) -> np.ndarray:
    """(f(t + h) − f(t − h)) / 2h."""
    return (np.asarray(function(t + h)) - np.asarray(function(t - h))) / (2 * h)


SINUSOIDS = [
    Sinusoid(center=[-1.0, -1.5], amplitude=[0.0, 0.2], omega=np.pi),
    Sinusoid(center=[0.3, 0.4], amplitude=[0.25, -0.1], omega=2.7, phase=0.6),
]


@pytest.mark.parametrize("task", SINUSOIDS)
def test_sinusoid_derivatives_match_central_differences(task: Sinusoid) -> None:
    for t in np.random.default_rng(1).uniform(0.0, 10.0, 20):
        ref = task.reference(t)
        dx_fd = central_difference(lambda s: task.reference(s).x, t)
        ddx_fd = central_difference(lambda s: task.reference(s).dx, t)
        np.testing.assert_allclose(ref.dx, dx_fd, atol=1e-8)
        np.testing.assert_allclose(ref.ddx, ddx_fd, atol=1e-7)


WAYPOINTS = Waypoints(
    times=[0.0, 1.0, 2.5, 4.0],
    points=[[1.0, 1.0], [1.5, 0.5], [0.2, -1.0], [-0.5, 0.0]],
)


def test_waypoint_derivatives_match_central_differences() -> None:
    times = WAYPOINTS.times
    rng = np.random.default_rng(2)
    for k in range(len(times) - 1):
        # interior points of each segment, away from the knots by more than the FD step
        for t in rng.uniform(times[k] + 1e-3, times[k + 1] - 1e-3, 8):
            ref = WAYPOINTS.reference(t)
            dx_fd = central_difference(lambda s: WAYPOINTS.reference(s).x, t)
            ddx_fd = central_difference(lambda s: WAYPOINTS.reference(s).dx, t)
            np.testing.assert_allclose(ref.dx, dx_fd, atol=1e-7)
            np.testing.assert_allclose(ref.ddx, ddx_fd, atol=1e-6)


def test_waypoints_pass_through_their_points_at_rest() -> None:
    for t, point in zip(WAYPOINTS.times, WAYPOINTS.points, strict=True):
        ref = WAYPOINTS.reference(float(t))
        np.testing.assert_allclose(ref.x, point, atol=1e-12)
        np.testing.assert_allclose(ref.dx, 0.0, atol=1e-12)
        np.testing.assert_allclose(ref.ddx, 0.0, atol=1e-12)
    # held before the first and after the last
    np.testing.assert_allclose(WAYPOINTS.reference(-1.0).x, WAYPOINTS.points[0])
    np.testing.assert_allclose(WAYPOINTS.reference(99.0).x, WAYPOINTS.points[-1])
    # the velocity is continuous across an interior knot (approached from both sides)
    knot = float(WAYPOINTS.times[1])
    np.testing.assert_allclose(WAYPOINTS.reference(knot - 1e-7).dx, 0.0, atol=1e-5)
    np.testing.assert_allclose(WAYPOINTS.reference(knot + 1e-7).dx, 0.0, atol=1e-5)


def test_setpoint_is_constant_and_read_only() -> None:
    task = SetPoint([1.7, -1.2])
    assert task.is_setpoint
    for t in (0.0, 3.0):
        ref = task.reference(t)
        np.testing.assert_array_equal(ref.x, [1.7, -1.2])
        np.testing.assert_array_equal(ref.dx, 0.0)
        np.testing.assert_array_equal(ref.ddx, 0.0)
    with pytest.raises(ValueError):
        task.target[0] = 0.0


@pytest.fixture(scope="module")
def pa2() -> Robot:
    return Robot.from_config(ROOT / "configs/robots/pa2.yaml")


def _scenario(robot: Robot, task) -> Scenario:
    return Scenario(
        name="reach",
        robot=robot,
        q0=np.zeros(robot.n),
        law="pd",
        kp=10.0,
        kd=10.0,
        task=task,
        duration=2.0,
        dt=1e-3,
    )


def test_unreachable_setpoint_is_refused_at_scenario_construction(pa2: Robot) -> None:
    inner, outer = pa2.reach()
    assert (inner, outer) == pytest.approx((0.0, 3.0))
    with pytest.raises(TargetError) as info:
        _scenario(pa2, SetPoint([3.2, 0.5]))
    message = str(info.value)
    assert "(3.2, 0.5)" in message
    assert f"{outer:.4g} m" in message and "annulus" in message
    assert "move the target inside it" in message


def test_trajectory_leaving_the_workspace_is_refused(pa2: Robot) -> None:
    # inside at t = 0, outside (radius > 3 m) once sin(πt) > 2/3
    task = Sinusoid(center=[2.5, 0.0], amplitude=[0.75, 0.0], omega=np.pi)
    with pytest.raises(TargetError) as info:
        _scenario(pa2, task)
    found = re.search(r"at t = ([0-9.]+) s", str(info.value))
    assert found is not None
    leaves = np.arcsin(2.0 / 3.0) / np.pi  # first instant outside [s]
    sample = 2.0 / 199  # check_reachable samples 200 instants over the 2 s run
    assert leaves <= float(found.group(1)) <= leaves + sample + 1e-3


def test_target_inside_the_inner_hole_is_refused() -> None:
    # a long first link leaves a hole: inner radius 2·2 − 3 = 1 m
    rod = LinkParams.uniform_rod
    config = RobotConfig(
        name="long_first",
        convention="standard",
        links=(rod(1.0, 2.0), rod(1.0, 0.5), rod(1.0, 0.5)),
        torque_limits=(10.0, 10.0),
    )
    robot = Robot.from_config(config)
    assert robot.reach() == pytest.approx((1.0, 3.0))
    with pytest.raises(TargetError, match=r"1 m ≤ \|x\| ≤ 3 m") as info:
        _scenario(robot, SetPoint([0.3, 0.0]))
    assert "(0.3, 0)" in str(info.value)
    # the edge of the annulus is accepted
    check_reachable(SetPoint([1.0, 0.0]), robot.reach(), 1.0)
    check_reachable(SetPoint([0.0, -3.0]), robot.reach(), 1.0)


def test_waypoints_copy_their_input_and_are_read_only() -> None:
    times = np.array([0.0, 1.0])
    points = np.array([[1.0, 1.0], [2.0, 0.0]])
    task = Waypoints(times, points)
    points[1] = [9.0, 9.0]  # the caller's array is not the task's
    times[1] = 5.0
    np.testing.assert_array_equal(task.reference(1.0).x, [2.0, 0.0])
    for array in (task.times, task.points):
        with pytest.raises(ValueError):
            array[0] = 0.0


@pytest.mark.parametrize(
    "make",
    [
        lambda: Waypoints([0.0, 1.0], [[1.0, 1.0], [np.nan, 0.0]]),
        lambda: Waypoints([0.0, np.inf], [[1.0, 1.0], [2.0, 0.0]]),
        lambda: Waypoints([0.0, 0.0], [[1.0, 1.0], [2.0, 0.0]]),
        lambda: Waypoints([0.0, 1.0], [[1.0, 1.0]]),
        lambda: Sinusoid([0.0, 0.0], [1.0, 0.0], omega=1.0, phase=np.nan),
        lambda: Sinusoid([0.0, 0.0], [1.0, 0.0], omega=np.inf),
        lambda: SetPoint([1.0, np.nan]),
        lambda: SetPoint([1.0, 2.0, 3.0, 4.0]),
        lambda: Sinusoid([0.0, 0.0, 0.0], [1.0, 0.0], omega=1.0),
    ],
)
def test_malformed_references_are_refused(make) -> None:
    with pytest.raises(ConfigError):
        make()


# --- MinimumJerk -------------------------------------------------------------------------

MINIMUM_JERK = MinimumJerk(start=[0.1, -0.3], goal=[-0.25, 0.2], t0=0.4, duration=1.7)


@pytest.mark.parametrize("t", [0.41, 0.7, 1.1, 1.5, 2.09])
def test_minimum_jerk_derivatives_match_finite_differences(t: float) -> None:
    task = MINIMUM_JERK
    ref = task.reference(t)
    dx = central_difference(lambda s: task.reference(s).x, t)
    ddx = central_difference(lambda s: task.reference(s).dx, t)
    np.testing.assert_allclose(ref.dx, dx, atol=1e-7)
    np.testing.assert_allclose(ref.ddx, ddx, atol=1e-5)


def test_minimum_jerk_rests_at_both_ends_and_peaks_at_the_textbook_speed() -> None:
    task = MINIMUM_JERK
    for t, where in ((0.0, task.start), (0.4, task.start), (2.1, task.goal), (9.0, task.goal)):
        ref = task.reference(t)
        np.testing.assert_allclose(ref.x, where, atol=1e-12)
        np.testing.assert_allclose(ref.dx, 0.0, atol=1e-12)
        np.testing.assert_allclose(ref.ddx, 0.0, atol=1e-9)
    middle = task.reference(0.4 + 1.7 / 2)
    distance = float(np.linalg.norm(task.goal - task.start))
    np.testing.assert_allclose(middle.x, 0.5 * (task.start + task.goal), atol=1e-12)
    assert np.linalg.norm(middle.dx) == pytest.approx(1.875 * distance / 1.7, rel=1e-12)


@pytest.mark.parametrize("duration", [0.0, -1.0, float("nan"), float("inf")])
def test_minimum_jerk_refuses_a_bad_duration(duration: float) -> None:
    with pytest.raises(ConfigError, match="duration"):
        MinimumJerk([0.0, 0.0], [0.1, 0.0], duration=duration)


def test_point_tasks_have_the_dimension_of_their_points() -> None:
    """One task family: a 3-D set-point and sinusoid for spatial robots, 2-D by default."""
    assert SetPoint([1.0, 2.0]).dim == 2 and SetPoint([1.0, 2.0, 3.0]).dim == 3
    wave = Sinusoid([0.0, 0.0, 1.0], [0.1, 0.0, 0.2], omega=2.0, phase=[0.0, 0.0, 0.5])
    ref = wave.reference(0.3)
    arg = 2.0 * 0.3 + np.array([0.0, 0.0, 0.5])
    np.testing.assert_allclose(ref.x, [0.0, 0.0, 1.0] + np.array([0.1, 0.0, 0.2]) * np.sin(arg))
    np.testing.assert_allclose(ref.dx, np.array([0.1, 0.0, 0.2]) * 2.0 * np.cos(arg))
    # a per-axis phase equal on both axes is the paper's scalar-phase sinusoid
    flat = Sinusoid([-1.0, -1.5], [0.0, 0.2], omega=np.pi, phase=0.25)
    axes = Sinusoid([-1.0, -1.5], [0.0, 0.2], omega=np.pi, phase=[0.25, 0.25])
    for t in (0.0, 0.37, 1.9):
        for a, b in zip(flat.reference(t), axes.reference(t), strict=True):
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-15)
