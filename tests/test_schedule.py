"""The schedule: the time grid, keyframe point resolution, active and loaded contacts,
stances and their footholds, against counts and times written out by hand and pinocchio."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import robots
from planner import Problem
from planner.contact import loaded_points
from planner.errors import ProblemError
from planner.schedule import TimeGrid, resolve_point, schedule
from planner.schemes import SCHEMES

ROBOT = robots.load("talos")
FEET = ["left_foot", "right_foot"]


@pytest.mark.parametrize("name", SCHEMES)
def test_time_grid_points_and_times(name: str) -> None:
    """Phases of 2 and 3 intervals, durations 1 s and 0.6 s: the knots every 0.5 s then 0.2 s,
    with the midpoints in between for Hermite-Simpson."""
    grid = TimeGrid(SCHEMES[name], (2, 3))
    s = SCHEMES[name].points_per_interval
    knots = np.array([0.0, 0.5, 1.0, 1.2, 1.4, 1.6])
    expected = knots if s == 1 else np.sort(np.concatenate([knots, (knots[:-1] + knots[1:]) / 2]))
    assert grid.n_points == 5 * s + 1 and grid.n_intervals == 5
    np.testing.assert_allclose(grid.times(np.array([1.0, 0.6])), expected, atol=1e-15)
    assert grid.phase_start_point(1) == 2 * s and grid.phase_start_point(2) == grid.n_points - 1
    assert grid.point_phases()[2 * s] == (0, 1)  # the shared boundary
    np.testing.assert_array_equal(grid.interval_phase(), [0, 0, 1, 1, 1])
    np.testing.assert_array_equal(grid.interval_points()[2], np.arange(2 * s, 3 * s + 1))


@pytest.mark.parametrize("name", SCHEMES)
def test_quadrature_matrix_integrates_over_the_horizon(name: str) -> None:
    """``(durations @ W) . L(t)`` is the integral: of 1 (the horizon) and of t (T^2 / 2)
    exactly with both rules, of t^3 with Simpson."""
    grid = TimeGrid(SCHEMES[name], (2, 3))
    durations = np.array([1.0, 0.6])
    weights = durations @ grid.quadrature_matrix()
    t = grid.times(durations)
    assert weights @ np.ones_like(t) == pytest.approx(1.6, rel=1e-14)
    assert weights @ t == pytest.approx(1.6**2 / 2, rel=1e-14)
    if name == "hermite-simpson":
        assert weights @ t**3 == pytest.approx(1.6**4 / 4, rel=1e-13)


def test_loaded_points_leave_out_where_contact_is_made_or_broken() -> None:
    active = np.array([[1, 1, 1, 1, 1], [1, 1, 0, 0, 1]], bool)
    np.testing.assert_array_equal(loaded_points(active), [[1, 1, 1, 1, 1], [1, 0, 0, 0, 0]])


def step_problem(landing: float = 0.0) -> Problem:
    """Double, single (left foot), double support, 2 intervals each; the right foot lands at
    height ``landing`` (m)."""
    p = Problem(ROBOT, intervals_per_phase=2)
    p.phase(FEET, 1.0)
    swing = p.phase(["left_foot"], 0.5)
    p.phase(FEET, 1.0)
    p.keyframe(at=swing.end, frames={"right_foot": [0.2, -0.085, landing]})
    p.keyframe(at=0.5, com=[None, 0.05, None])
    return p


def test_resolve_point_of_times_boundaries_and_ends() -> None:
    p = step_problem()
    grid = schedule(p).grid
    assert resolve_point(p, grid, "start") == 0 and resolve_point(p, grid, "end") == 6
    assert resolve_point(p, grid, p.phases[1].end) == 4 and resolve_point(p, grid, p.phases[1].start) == 2
    assert resolve_point(p, grid, 0.5) == 1 and resolve_point(p, grid, 1.25) == 3
    with pytest.raises(ProblemError, match="not on a grid point"):
        resolve_point(p, grid, 0.3)
    with pytest.raises(ProblemError, match="after the end of the horizon"):
        resolve_point(p, grid, 5.0)


def test_time_after_a_free_phase_is_refused() -> None:
    p = Problem(ROBOT, intervals_per_phase=2)
    p.phase(FEET, (0.5, 2.0))
    p.phase(FEET, 1.0)
    with pytest.raises(ProblemError, match="after a phase of free duration"):
        resolve_point(p, schedule(p).grid, 1.75)


def test_schedule_of_a_step() -> None:
    """Right foot: on the ground at points 0..2 (lift-off at 2) and 4..6 (touch-down at 4),
    loaded at 0, 1, 5, 6; stances fixed by q0 and by the landing keyframe."""
    plan = schedule(step_problem())
    right = plan.contacts.index("right_foot")
    np.testing.assert_array_equal(plan.active[right], [1, 1, 1, 0, 1, 1, 1])
    np.testing.assert_array_equal(plan.loaded[right], [1, 1, 0, 0, 0, 1, 1])
    assert plan.loaded[plan.contacts.index("left_foot")].all()
    stances = [(s.contact, s.first, s.last) for s in plan.stances]
    assert stances == [("left_foot", 0, 6), ("right_foot", 0, 2), ("right_foot", 4, 6)]
    data = ROBOT.model.createData()
    pin.framesForwardKinematics(ROBOT.model, data, ROBOT.q0)
    sole = data.oMf[ROBOT.frame_id("right_foot")]
    yaw = np.arctan2(sole.rotation[1, 0], sole.rotation[0, 0])
    np.testing.assert_allclose(plan.stances[1].placement, [*sole.translation[:2], yaw], atol=1e-12)
    np.testing.assert_allclose(plan.stances[2].placement, [0.2, -0.085, 0.0])
    assert plan.stance_at("right_foot", 3) == 1  # off the ground: its first stance
    # the start posture is added at point 0, without the joints the second sole fixes
    start = plan.keyframes[plan.keyframe_points.index(0)]
    assert "leg_left_1_joint" in start.posture and "leg_right_1_joint" not in start.posture


def test_schedule_refuses_a_landing_off_the_ground() -> None:
    with pytest.raises(ProblemError, match="lands at z = 0.100 m; the ground is z = 0"):
        schedule(step_problem(landing=0.1))
