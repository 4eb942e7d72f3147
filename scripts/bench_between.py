"""Limits between the points: what the rows of :mod:`planner.between` cost, and what they buy.

Each case is solved with and without the rows keeping the joint position, velocity and torque
limits and the CWC between the points and the swing clearance in the intervals a contact lifts
off or touches down in (``NLP(problem, between=False)``; the swing clearance rows of the intervals
a contact is off its surfaces throughout are in both). Columns: the rows added, Ipopt's iterations and solve
time (median of ``--repeat``), the motion's duration (s; free durations make it an outcome) and
the verdict of :func:`planner.verify`'s checks between the knots (dense grid, 10 samples per
interval) with the worst of them beyond its tolerance.

    python scripts/bench_between.py [--cases talos_step,talos_stairs:knots=3,paper_single_support]
                                    [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import problems  # noqa: E402
from planner.nlp import NLP  # noqa: E402
from planner.solver import solve_nlp  # noqa: E402
from planner.verification import check_solution  # noqa: E402

CASES = "talos_step,talos_stairs:knots=3,paper_single_support"


def parse_case(case: str) -> tuple[str, dict]:
    """``name:key=value:...`` -> (name, build parameters), values as ints or floats where they read so."""
    name, *pairs = case.split(":")
    params = {}
    for pair in pairs:
        key, value = pair.split("=", 1)
        for kind in (int, float):
            try:
                value = kind(value)
                break
            except ValueError:
                pass
        params[key] = value
    return name, params


def measure(case: str, between: bool, repeat: int) -> dict:
    """Solve ``case`` ``repeat`` times with or without the rows between the points."""
    name, params = parse_case(case)
    problem = problems.build(name, **params)
    nlp = NLP(problem, between=between)
    runs = []
    for _ in range(repeat):
        start = time.perf_counter()
        solution = solve_nlp(nlp, verbose=False)
        runs.append((solution, time.perf_counter() - start))
    solution = runs[-1][0]
    report = check_solution(solution, problem.robot)
    between_checks = [c for c in report.checks if "between knots" in c.name and c.decides]
    failing = [c for c in between_checks if not c.ok]
    worst = max(failing, key=lambda c: c.worst - c.tolerance, default=None)
    return {
        "rows": len(nlp.lbg),
        "success": all(run.success for run, _ in runs),
        "iterations": statistics.median(run.stats["iterations"] for run, _ in runs),
        "solve": statistics.median(run.stats["solve_time"] for run, _ in runs),
        "duration": solution.duration,
        "verdict": "ok" if not failing else f"FAIL {worst.name} {worst.worst:.3g}",
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", default=CASES)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    print("| case | between rows | constraints | solved | iterations | solve (s) | duration (s) "
          "| between-knot checks |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|")
    for case in args.cases.split(","):
        for between in (False, True):
            r = measure(case, between, args.repeat)
            print(
                f"| {case} | {'yes' if between else 'no'} | {r['rows']} | {r['success']} "
                f"| {r['iterations']:g} | {r['solve']:.1f} | {r['duration']:.3f} | {r['verdict']} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
