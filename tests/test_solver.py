"""The solver's outcome when Ipopt stops early or an HSL solver is missing."""

from __future__ import annotations

import planner
import problems
import robots


def test_failed_solve_names_the_worst_constraint() -> None:
    problem = problems.build("talos_sway", knots=4)
    solution = planner.solve(problem, verbose=False, max_iter=1)
    assert not solution.success
    assert solution.stats["status"] == "Maximum_Iterations_Exceeded"
    assert " at t = " in solution.stats["worst_violation"]
    assert solution.q.shape == (len(solution.t), robots.load("talos").nq)


def test_missing_hsl_solver_falls_back_to_mumps(capsys, monkeypatch) -> None:
    monkeypatch.setattr("planner.solver.hsl_available", lambda: False)
    problem = problems.build("talos_sway", knots=2)
    solution = planner.solve(problem, verbose=False, linear_solver="ma57", max_iter=3)
    assert "ma57 needs the HSL library" in capsys.readouterr().err
    assert solution.stats["iterations"] == 3
