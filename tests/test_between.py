"""Limits between the points (planner.between): the Bernstein coefficients of the interpolants, and
a plan whose joint limits hold on a dense sampling of its interpolant only with the rows."""

from __future__ import annotations

import dataclasses
from math import comb

import numpy as np
import pinocchio as pin
import pytest

import problems
from planner.between import bernstein_matrix
from planner.nlp import NLP
from planner.schemes import SCHEMES
from planner.solver import solve_nlp


@pytest.mark.parametrize("degree", [1, 2, 3, 4])
def test_bernstein_coefficients_rebuild_the_polynomial(degree: int) -> None:
    rng = np.random.default_rng(degree)
    coefficients = rng.normal(size=degree + 1)  # a polynomial, power basis
    nodes = np.arange(degree + 1) / degree
    b = bernstein_matrix(degree) @ np.polyval(coefficients, nodes)
    s = np.linspace(0, 1, 17)
    bernstein = sum(b[j] * comb(degree, j) * s**j * (1 - s) ** (degree - j) for j in range(degree + 1))
    assert np.allclose(bernstein, np.polyval(coefficients, s))
    assert b[0] == pytest.approx(np.polyval(coefficients, 0))
    assert b[-1] == pytest.approx(np.polyval(coefficients, 1))


def test_quadratic_coefficient_closed_form() -> None:
    """The middle coefficient of the quadratic through x0, xm, x1 is 2 xm - (x0 + x1) / 2."""
    assert np.allclose(bernstein_matrix(2), [[1, 0, 0], [-0.5, 2, -0.5], [0, 0, 1]])


@pytest.mark.parametrize("scheme", sorted(SCHEMES))
def test_coefficients_bound_the_scheme_interpolant(scheme: str) -> None:
    """The convex hull of the Bernstein coefficients holds the interpolant's velocity and
    displacement at every fraction (sampled), for random accelerations."""
    rule = SCHEMES[scheme]
    p = rule.points_per_interval
    rng = np.random.default_rng(3)
    v, a, h = rng.normal(size=(p + 1, 1)), rng.normal(size=(p + 1, 1)), 0.3
    for channel, degree in (("v", p + 1), ("dq", p + 2)):
        values = [getattr(rule.interpolate(v, a, 0, h, j / degree), channel)[0] for j in range(degree + 1)]
        b = bernstein_matrix(degree) @ values
        curve = [getattr(rule.interpolate(v, a, 0, h, s), channel)[0] for s in np.linspace(0, 1, 101)]
        assert b.min() - 1e-12 <= min(curve) and max(curve) <= b.max() + 1e-12


@pytest.fixture(scope="module")
def slow_legs():
    """talos_sway at 3 intervals a phase with the leg joints' velocity limits at 0.1 rad/s, which
    the sway reaches: solved without and with the rows between the points."""
    problem = problems.build("talos_sway", knots=3)
    model = pin.Model(problem.robot.model)
    for j in range(2, model.njoints):
        if "leg" in model.names[j]:
            model.velocityLimit[model.idx_vs[j]] = 0.1
    problem.robot = dataclasses.replace(problem.robot, model=model)
    solutions = {flag: solve_nlp(NLP(problem, between=flag), verbose=False) for flag in (False, True)}
    return problem.robot, solutions


def _excess(robot, solution) -> tuple[float, float]:
    """Largest excess (rad/s, rad) of the joint velocities and positions over their limits on 50
    samples per interval of the interpolant, with numpy alone."""
    ends = zip(solution.t[:-1], solution.t[1:], strict=True)
    times = np.unique(np.concatenate([np.linspace(t0, t1, 51) for t0, t1 in ends]))
    sampled = solution.sample(times, robot.model)
    speed = np.abs(sampled["v"][:, 6:]) - robot.model.velocityLimit[6:]
    position = np.maximum(sampled["q"][:, 7:] - robot.q_max, robot.q_min - sampled["q"][:, 7:])
    return float(speed.max()), float(position.max())


def test_joint_limits_hold_between_the_points_with_the_rows_only(slow_legs) -> None:
    robot, solutions = slow_legs
    assert solutions[False].success and solutions[True].success
    speed, _ = _excess(robot, solutions[False])
    assert speed > 1e-3  # the limits hold at the points only
    speed, position = _excess(robot, solutions[True])
    assert speed <= 1e-6 and position <= 1e-6


def test_lift_off_and_touch_down_intervals_clear_the_surfaces_they_can() -> None:
    """talos_stairs at 3 intervals a phase: every interval a foot is off its surfaces in, lift-off
    and touch-down ones included, has clearance rows above the surface of the stance at its end
    and not above one whose true solid body (planner.environment.solid) is within the smooth
    block's overhang of the standing sole, measured with numpy."""
    from planner.clearance import clearance_margin
    from planner.environment import solid

    nlp = NLP(problems.build("talos_stairs", knots=3), build=False)
    swing, schedule = nlp.swing, nlp.schedule
    model, data = nlp.model, nlp.model.createData()
    transitions = 0
    for i, c in enumerate(schedule.contacts):
        for points in nlp.grid.interval_points():
            active = schedule.active[i, points]
            if active.all():
                continue
            kept = swing.kept_surfaces(c, points, nlp.sym, nlp.guess.q)
            if not active.any():
                assert kept == swing.surfaces(c)
                continue
            transitions += 1
            k = points[0] if active[0] else points[-1]
            stance = schedule.stances[schedule.stance_at(c, k)]
            assert stance.surface in kept
            pin.framesForwardKinematics(model, data, nlp.guess.q[k])
            sole = data.oMf[model.getFrameId(nlp.problem.robot.contacts[c].frame)]
            for name in set(swing.surfaces(c)) - set(kept) - {"ground"}:
                surface = nlp.problem.environment.surface(name)
                box = solid(surface)
                corners = np.array([[x, y, 0.0] for x, y in nlp.problem.robot.contacts[c].swing_points()])
                local = (corners @ sole.rotation.T + sole.translation - box.centre) @ box.rotation
                outside = np.abs(local[:, :2]) - box.half_sizes[:2]
                assert outside.max(axis=1).min() < clearance_margin(surface)
    assert transitions == 6  # two swings of the right foot and one of the left, at both ends
