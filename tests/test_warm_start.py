"""Warm starts: a re-solve after a 1 cm keyframe change, started from the previous primal and
multipliers mapped onto the new NLP, reaches the cold solve's optimum; what cannot be
warm-started is refused by name. (How many iterations it saves is a measurement of the solve's
path, for the benchmarks, not a test.)"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import planner
import problems
from planner.errors import ProblemError
from planner.nlp import NLP
from planner.solution import Solution
from planner.solver import IpoptSolver, warm_start_arguments, warm_start_point


def sway(shift: float = 0.0, knots: int = 3) -> planner.Problem:
    """talos_sway with the CoM target of its last keyframe moved by ``shift`` (m) along y."""
    problem = problems.build("talos_sway", knots=knots)
    i = max(j for j, kf in enumerate(problem.keyframes) if kf.com is not None)
    com = np.array(problem.keyframes[i].com, float)
    com[1] += shift
    problem.keyframes[i] = dataclasses.replace(problem.keyframes[i], com=com)
    return problem


@pytest.fixture(scope="module")
def previous() -> Solution:
    solution = planner.solve(sway(), verbose=False)
    assert solution.success, solution.stats["status"]
    return solution


def test_warm_resolve_reaches_the_cold_optimum(previous: Solution) -> None:
    # At Ipopt's default tol (1e-6) the objective reached depends on the start by ~3e-5 relative
    # (the optimum is flat); compared at tol 1e-9 cold and warm agree to 1e-7.
    cold = planner.solve(sway(0.01), verbose=False, tol=1e-9)
    warm = planner.solve(sway(0.01), verbose=False, warm_start=previous, tol=1e-9)
    assert cold.success and warm.success, (cold.stats["status"], warm.stats["status"])
    # the change moves the optimum (else a warm start is trivially at it)
    assert abs(cold.stats["objective"] - previous.stats["objective"]) > 1e-3 * previous.stats["objective"]
    assert warm.stats["objective"] == pytest.approx(cold.stats["objective"], rel=1e-6)
    assert warm.stats["max_violation"] <= 1e-6
    report = planner.verify(warm)
    assert report.ok, str(report)


def test_start_point_is_the_previous_motion(previous: Solution) -> None:
    """Mapped onto the new NLP's reference configurations, the start reproduces the previous
    configurations (pinocchio's integrate of the new guess) and keeps the other variables."""
    nlp = NLP(sway(0.01))
    x0, lam_x, lam_g = warm_start_point(nlp, previous)
    start = nlp.unpack(x0)
    for k in range(nlp.n_points):
        np.testing.assert_allclose(
            pin.difference(nlp.model, previous.q[k], start["q"][k]), 0.0, atol=1e-12
        )
    np.testing.assert_array_equal(start["v"], previous.v)
    np.testing.assert_array_equal(start["durations"], previous.phase_durations)
    assert lam_x.shape == (nlp.n_variables,) and lam_g.shape == (len(nlp.lbg),)
    np.testing.assert_array_equal(lam_g, previous.solver_state["lam_g"])


def test_loaded_result_cannot_warm_start(previous: Solution, tmp_path: Path) -> None:
    loaded = Solution.load(previous.save(tmp_path / "sway.npz"))
    assert loaded.solver_state == {}
    with pytest.raises(ProblemError) as error:
        warm_start_point(NLP(sway(0.01)), loaded)
    assert error.value.name == "warm_start"


def test_other_layout_cannot_warm_start(previous: Solution) -> None:
    with pytest.raises(ProblemError) as error:
        warm_start_point(NLP(sway(knots=4)), previous)
    assert error.value.name == "warm_start"


def test_a_kept_solver_fed_the_moved_problem_reaches_the_fresh_transcriptions_optimum() -> None:
    """The Ipopt instance of the first problem, given the moved problem's parameters, bounds and
    warm start (:meth:`IpoptSolver.rebind`), reaches the optimum of the moved problem transcribed
    and solved afresh, and its moved CoM target holds (pinocchio)."""
    solver = IpoptSolver(NLP(sway()), verbose=False, tol=1e-9)
    first = solver.solve()
    moved = NLP(sway(0.01))
    assert solver.takes(moved)
    x0, multipliers, options = warm_start_arguments(moved, first, None, {"tol": 1e-9})
    kept = solver.rebind(moved, **options).solve(x0=x0, multipliers=multipliers)
    fresh = planner.solve(sway(0.01), verbose=False, tol=1e-9)
    assert first.success and kept.success and fresh.success
    assert abs(fresh.stats["objective"] - first.stats["objective"]) > 1e-3 * first.stats["objective"]
    assert kept.stats["objective"] == pytest.approx(fresh.stats["objective"], rel=1e-6)
    target = sway(0.01)
    i = max(j for j, kf in enumerate(target.keyframes) if kf.com is not None)
    keyframe = kept.keyframes[i]
    com = pin.centerOfMass(moved.model, moved.model.createData(), np.asarray(keyframe["q"], float))
    assert abs(com[1] - target.keyframes[i].com[1]) <= keyframe["tolerance"] + 1e-6
    assert planner.verify(kept).ok


def test_a_solver_does_not_take_an_nlp_of_another_structure() -> None:
    solver = IpoptSolver(NLP(sway()), verbose=False)
    other = NLP(sway(knots=4))
    assert not solver.takes(other)
    with pytest.raises(ProblemError) as error:
        solver.rebind(other)
    assert error.value.name == "nlp"
