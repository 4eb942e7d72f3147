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


def test_mumps_ordering_follows_the_torque_rows_between_the_points() -> None:
    """METIS where the torques are bounded between the points (full dynamics, Hermite–Simpson, the
    rows between the points), AMD for every other NLP; a user's ``mumps_pivot_order`` wins."""
    from planner.nlp import NLP
    from planner.solver import AMD, METIS, ipopt_options, mumps_ordering

    def ordering(between: bool = True, **params: object) -> int:
        return mumps_ordering(NLP(problems.build("step", knots=2, **params), build=False, between=between))

    assert ordering(scheme="hermite-simpson", dynamics="full") == METIS
    assert ordering(scheme="hermite-simpson", dynamics="full", between=False) == AMD
    assert ordering(scheme="hermite-simpson") == AMD
    assert ordering(dynamics="full") == AMD
    assert ipopt_options(False, {}, METIS)["mumps_pivot_order"] == METIS
    assert ipopt_options(False, {"mumps_pivot_order": AMD}, METIS)["mumps_pivot_order"] == AMD


def test_both_orderings_reach_the_same_optimum() -> None:
    """The ordering changes how MUMPS factorizes, not the NLP: AMD and METIS reach the same
    objective (at a tight tolerance) on the same Hermite–Simpson full-dynamics NLP."""
    from planner.solver import AMD, METIS, solve_nlp

    problem = problems.build("step", knots=2, scheme="hermite-simpson", dynamics="full")
    nlp = planner.transcribe(problem)
    objectives = []
    for order in (AMD, METIS):
        solution = solve_nlp(nlp, verbose=False, derivatives="assembled", tol=1e-9,
                                     mumps_pivot_order=order)
        assert solution.stats["success"], solution.stats["status"]
        objectives.append(solution.stats["objective"])
    assert abs(objectives[0] - objectives[1]) <= 1e-6 * abs(objectives[0])
