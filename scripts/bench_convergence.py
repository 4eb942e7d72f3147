"""Convergence benchmark at tol 1e-6: the catalogue and a mu x cwc_scale sweep, the planner's
collocation defects against plain ones, in one run.

The planner's schemes integrate the piecewise-polynomial acceleration exactly, twice
(:mod:`planner.schemes`: the ``exact`` path). The baseline (``plain``) is the velocity-trapezoid
q-defect ``difference(q_k, q_k+1) = h/2 (v_k + v_k+1)`` and Hermite–Simpson's Hermite cubic of
``q`` from ``v`` at the ends; it is defined here only, as scheme subclasses put on the problem
before transcription (same names, so a result's interpolant is the planner's; ``planner.verify``
decides on the knots, which do not use it), and without the sole velocity rows the planner's NLP
has where a stance begins and ends (``PlainNLP``: with the plain defects those rows are linearly
dependent on the pose rows).

Tables (wall s, one solve each, in this process, Ipopt's defaults: tol 1e-6):

* per catalogue problem and scheme, both paths: Ipopt's status, iterations, solve time,
  objective, duration (s: the time-optimal problems' T*), verification (decided at the
  knots), and the largest drift of a sole between knots (m or rad, on the interpolant);
* the sweep: talos_sway and talos_step (trapezoidal, their default knots) over
  mu in {0.3, 0.5, 0.8} x cwc_scale in {0.5, 0.7, 0.9, 1.0}: how many of the 24 cases converge
  (``Solve_Succeeded``), per path.

    python scripts/bench_convergence.py [--problems talos_sway,talos_step] [--schemes ...]
        [--knots 4] [--time-limit 300] [--no-catalogue] [--no-sweep] [--no-baseline]
"""

from __future__ import annotations

import argparse
import itertools
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import casadi as ca  # noqa: E402

import planner  # noqa: E402
import problems  # noqa: E402
from planner.nlp import NLP  # noqa: E402
from planner.schemes import HermiteSimpson, Scheme, Trapezoidal  # noqa: E402
from planner.solver import solve_nlp  # noqa: E402

SWEEP_PROBLEMS = ("talos_sway", "talos_step")
SWEEP_MU = (0.3, 0.5, 0.8)
SWEEP_CWC_SCALE = (0.5, 0.7, 0.9, 1.0)
CONVERGED = "Solve_Succeeded"


class PlainTrapezoidal(Trapezoidal):
    """The velocity-trapezoid q-defect ``h/2 (v_k + v_k+1)`` and the trapezoid of a."""

    def defects(self, difference, q, v, a, h):  # noqa: D102
        (q0, q1), (v0, v1), (a0, a1) = q, v, a
        return ca.vertcat(difference(q0, q1) - h / 2 * (v0 + v1), v1 - v0 - h / 2 * (a0 + a1))


class PlainHermiteSimpson(HermiteSimpson):
    """Hermite–Simpson with plain q-defects: the Hermite cubic of q from v at the ends and
    Simpson's rule of v."""

    def defects(self, difference, q, v, a, h):  # noqa: D102
        (q0, qm, q1), (v0, vm, v1), (a0, am, a1) = q, v, a
        d01 = difference(q0, q1)
        return ca.vertcat(
            difference(q0, qm) - d01 / 2 - h / 8 * (v0 - v1),
            d01 - h / 6 * (v0 + 4 * vm + v1),
            vm - (v0 + v1) / 2 - h / 8 * (a0 - a1),
            v1 - v0 - h / 6 * (a0 + 4 * am + a1),
        )


PLAIN: dict[str, Scheme] = {s.name: s for s in (PlainTrapezoidal(), PlainHermiteSimpson())}


class PlainNLP(NLP):
    """The NLP without sole velocity rows where a stance begins and ends (with the plain
    defects they are linearly dependent on the pose rows)."""

    def _touchdown_liftoff_points(self) -> list[tuple[int, str, int]]:
        return []


def solve_case(name: str, path: str, time_limit: float, **params) -> dict:
    """Build ``name`` with ``params``; for ``path == "plain"`` put the plain scheme on it and
    transcribe it without the touch-down and lift-off velocity rows; solve (Ipopt's
    ``max_wall_time`` = ``time_limit`` s) and verify."""
    problem = problems.build(name, **params)
    if path == "plain":
        problem.scheme = PLAIN[problem.scheme.name]
        nlp = PlainNLP(problem)
    else:
        nlp = NLP(problem)
    solution = solve_nlp(nlp, verbose=False, max_wall_time=time_limit)
    stats = solution.stats
    report = planner.verify(solution)
    return {
        "status": stats["status"],
        "iterations": stats["iterations"],
        "solve": stats["solve_time"],
        "objective": stats["objective"],
        "duration": solution.duration,
        "verified": report.ok,
        "drift": max(
            check.worst for check in report.checks if check.name.startswith("contact drift between knots")
        ),
    }


def catalogue(
    names: list[str], schemes: list[str], paths: list[str], knots: int | None, limit: float
) -> None:
    print(f"{'problem':28s} {'scheme':16s} {'defects':8s} {'status':30s} {'iters':>5s} {'solve s':>8s} "
          f"{'objective':>12s} {'T s':>7s} verified {'drift':>7s}", flush=True)  # fmt: skip
    for name, scheme in itertools.product(names, schemes):
        params = {"scheme": scheme} if knots is None else {"scheme": scheme, "knots": knots}
        for path in paths:
            r = solve_case(name, path, limit, **params)
            print(f"{name:28s} {scheme:16s} {path:8s} {r['status']:30s} {r['iterations']:5d} "
                  f"{r['solve']:8.1f} {r['objective']:12.8f} {r['duration']:7.4f} {r['verified']!s:8s} "
                  f"{r['drift']:.1e}",
                  flush=True)  # fmt: skip


def sweep(paths: list[str], limit: float) -> None:
    cases = list(itertools.product(SWEEP_PROBLEMS, SWEEP_MU, SWEEP_CWC_SCALE))
    converged = {path: 0 for path in paths}
    failures: dict[str, list[str]] = {path: [] for path in paths}
    print(f"\nsweep: {', '.join(SWEEP_PROBLEMS)} x mu {SWEEP_MU} x cwc_scale {SWEEP_CWC_SCALE}", flush=True)
    for (name, mu, scale), path in itertools.product(cases, paths):
        r = solve_case(name, path, limit, mu=mu, cwc_scale=scale)
        ok = r["status"] == CONVERGED
        converged[path] += ok
        if not ok:
            failures[path].append(f"{name} mu={mu} cwc_scale={scale}: {r['status']}")
        print(f"  {name:11s} mu {mu:.1f} cwc_scale {scale:.1f} {path:8s} {r['status']:30s} "
              f"{r['iterations']:4d} it {r['solve']:7.1f} s  objective {r['objective']:.8f}",
              flush=True)  # fmt: skip
    for path in paths:
        print(f"sweep, {path} defects: {converged[path]} of {len(cases)} converged", flush=True)
        for failure in failures[path]:
            print(f"    {failure}")


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--problems", default=",".join(problems.NAMES), help="comma-separated catalogue names"
    )
    parser.add_argument("--schemes", default="trapezoidal,hermite-simpson")
    parser.add_argument("--knots", type=int, default=None, help="knots per phase (problems that take it)")
    parser.add_argument("--time-limit", type=float, default=300.0, help="Ipopt max_wall_time per solve (s)")
    parser.add_argument("--no-catalogue", action="store_true")
    parser.add_argument("--no-sweep", action="store_true")
    parser.add_argument("--no-baseline", action="store_true", help="the planner's defects only")
    args = parser.parse_args()
    paths = ["exact"] if args.no_baseline else ["exact", "plain"]
    start = time.perf_counter()
    if not args.no_catalogue:
        catalogue(args.problems.split(","), args.schemes.split(","), paths, args.knots, args.time_limit)
    if not args.no_sweep:
        sweep(paths, args.time_limit)
    print(f"\ntotal {time.perf_counter() - start:.0f} s wall", flush=True)


if __name__ == "__main__":
    main()
