"""Cost terms: a user term and the jerk weight change the motion as they should; the jerk
cost of a linear acceleration is its closed form."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import planner
import problems
import robots
from planner.nlp import NLP


def test_user_cost_term_changes_the_motion() -> None:
    def com_height(knot):
        return knot.model.com(knot.q)[2]

    def lowest_com(extra_weight: float) -> float:
        problem = problems.build("talos_sway", knots=3)
        if extra_weight:
            problem.cost(com_height, weight=extra_weight, name="low CoM")
        solution = planner.solve(problem, verbose=False)
        assert solution.success
        model = robots.load("talos").model
        data = model.createData()
        return min(pin.centerOfMass(model, data, q)[2] for q in solution.q)

    assert lowest_com(50.0) < lowest_com(0.0) - 0.01


def test_jerk_weight_smooths_the_accelerations() -> None:
    """The jerk cost, recomputed here from the solution's accelerations by finite differences
    (``sum |a_k+1 - a_k|^2 / h``, trapezoidal), drops when its weight is raised."""

    def jerk_integral(weight: float) -> float:
        problem = problems.build("talos_step", knots=4)
        problem.set_weight("jerk", weight)
        solution = planner.solve(problem, verbose=False)
        assert solution.success, solution.stats
        h = np.diff(solution.t)
        steps = h > 0
        return float(np.sum(np.sum(np.diff(solution.a, axis=0) ** 2, axis=1)[steps] / h[steps]))

    free, smooth = jerk_integral(0.0), jerk_integral(1e-3)
    assert smooth < 0.5 * free, (free, smooth)


@pytest.mark.parametrize("scheme", ["trapezoidal", "hermite-simpson"])
def test_jerk_cost_of_a_linear_acceleration_is_its_slope_squared(scheme: str) -> None:
    """The interval cost with only the jerk weight, on a(t) = a0 + c t over an interval of
    length h (at 2 or 3 points): exactly |c|^2 h, whatever the scheme."""
    problem = problems.build("talos_sway", knots=2, scheme=scheme)
    problem.set_weight("jerk", 1.0)
    problem.set_weight("wrench_rate", 0.0)
    nlp = NLP(problem, build=False)
    s, h = nlp.grid.points_per_interval, 0.3
    rng = np.random.default_rng(0)
    a0, c = rng.normal(size=nlp.nv), rng.normal(size=nlp.nv)
    xs = []
    for j in range(s + 1):
        x = rng.normal(size=nlp.n_x)  # everything else is irrelevant to the jerk
        x[nlp.slices["a"]] = a0 + c * h * j / s
        xs.append(x)
    interval, constants = nlp.residuals.interval_function()
    _, cost = interval(*xs, *[problem.q0] * (s + 1), h, constants)
    assert float(cost) == pytest.approx(float(c @ c) * h, rel=1e-12)
