"""One-line entry points, on top of every stage (nothing below imports this module).

>>> import planner, robots
>>> p = planner.Problem(robots.load("talos"), intervals_per_phase=4)
>>> p.phase(contacts=["left_foot", "right_foot"], duration=1.0)  # doctest: +SKIP
>>> solution = planner.solve(p)  # doctest: +SKIP
>>> print(planner.verify(solution))  # doctest: +SKIP
"""

from __future__ import annotations

import sys
from typing import Any

import numpy as np

import robots
from planner.nlp import NLP
from planner.problem import Problem
from planner.solution import Solution
from planner.solver import solve_nlp
from planner.terminal import Progress
from planner.verification import Report, check_solution


def transcribe(problem: Problem, between: bool = True) -> NLP:
    """The CasADi NLP of ``problem`` (schedule, initial guess, blocks; :class:`planner.nlp.NLP`);
    ``between=False`` leaves out the limits and cones between the points
    (:class:`planner.between.BetweenPoints`) and the swing clearance of lift-off and touch-down
    intervals.

    Raises :class:`planner.errors.ProblemError` on an ill-posed problem."""
    return NLP(problem, between=between)


def solve(
    problem: Problem,
    verbose: bool = True,
    warm_start: Solution | None = None,
    progress: bool = False,
    between: bool = True,
    **options: Any,
) -> Solution:
    """Transcribe ``problem`` and solve it with Ipopt; returns the :class:`Solution`, also when
    Ipopt fails (``solution.success``, ``solution.stats``).

    ``verbose``: print Ipopt's output to ``sys.stdout`` (its banner, one line per iteration
    and its final statistics); ``verbose=False`` prints nothing. ``progress=True`` prints one
    progress line instead (iteration, objective, primal and dual infeasibility, elapsed time;
    redrawn in place on a terminal, at most one line a second elsewhere), as
    ``planner solve -q`` does. ``warm_start``: the :class:`Solution` of a neighbouring problem
    (same phases, knots and keyframe kinds; moved targets, other weights or friction) solved
    in this process: Ipopt starts from its primal and multipliers
    (:func:`planner.solver.warm_start_point`). ``between=False``: without the rows keeping the
    limits and cones between the points (:class:`planner.between.BetweenPoints`) and the swing
    clearance of lift-off and touch-down intervals (faster, they then hold at the points only:
    docs/benchmarks.md, "Limits between the points").
    ``options`` as :func:`planner.solver.solve_nlp`:
    Ipopt options such as ``max_iter=100`` or ``max_wall_time=60.0`` (s), ``threads``,
    ``derivatives``."""
    line = Progress(sys.stdout) if progress else None
    nlp = transcribe(problem, between)
    solution = solve_nlp(nlp, verbose=verbose, warm_start=warm_start, on_iteration=line, **options)
    if line is not None:
        line.close()
    return solution


def initial_guess(problem: Problem) -> tuple[np.ndarray, np.ndarray, list[tuple[float, np.ndarray]]]:
    """Point times (s), guessed configurations (K, nq), and keyframe postures ``(t, q)`` of
    ``problem``, before any NLP is built (what ``planner preview`` shows)."""
    nlp = NLP(problem, build=False)
    t = nlp.grid.times(nlp.guess.durations)
    keyframes = [(float(t[k]), nlp.guess.q[k]) for k in sorted(set(nlp.keyframe_points))]
    return t, nlp.guess.q, keyframes


def verify(solution: Solution, robot: robots.Robot | None = None, tolerance: float = 1e-6) -> Report:
    """Check ``solution`` with pinocchio numerics (:func:`planner.verification.check_solution`); ``robot``
    defaults to ``robots.load_for(solution.robot, solution.robot_source)``."""
    robot = robot or robots.load_for(solution.robot, solution.robot_source)
    return check_solution(solution, robot, tolerance)
