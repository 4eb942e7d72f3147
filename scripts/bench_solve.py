"""Solve-time benchmark of the catalogue problems.

For each problem and scheme: NLP size, iterations, NLP build time (transcription
+ solver creation), solve time (median of ``--repeat`` runs) and the share of the
solve spent in function and derivative evaluations (the rest is Ipopt, mostly
its linear solves). The baseline, measured in the same run, is CasADi's own AD
through the mapped blocks with MUMPS' default scaling and ordering.

    python scripts/bench_solve.py [--repeat 3] [--problems talos_step,...] [--no-baseline]
"""

from __future__ import annotations

import argparse
import os
import statistics

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import problems  # noqa: E402
from planner.nlp import NLP  # noqa: E402
from planner.solver import solve  # noqa: E402

BASELINE = {
    "derivatives": "casadi",
    "mumps_scaling": 77,
    "mumps_permuting_scaling": 7,
    "mumps_pivot_order": 7,
}


def measure(name: str, scheme: str, repeat: int, **options) -> dict:
    nlp = NLP(problems.build(name, scheme=scheme))
    runs = [solve(nlp, verbose=False, **options) for _ in range(repeat)]
    stats = [r.stats for r in runs]
    return {
        "vars": stats[0]["n_variables"],
        "cons": stats[0]["n_constraints"],
        "iters": stats[0]["iterations"],
        "status": stats[0]["status"],
        "build": stats[0]["build_time"],  # transcription + solver creation
        "solve": statistics.median(s["solve_time"] for s in stats),
        "fun": statistics.median(s["function_time"] / s["solve_time"] for s in stats),
        "objective": stats[0]["objective"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--problems", default="talos_step,talos_sway,talos_single_support_twist")
    parser.add_argument("--schemes", default="trapezoidal,hermite-simpson")
    parser.add_argument("--no-baseline", action="store_true")
    args = parser.parse_args()
    header = (
        f"{'problem':<28} {'scheme':<16} {'vars':>6} {'cons':>6} {'iters':>5} {'build s':>8} "
        f"{'solve s':>8} {'f+deriv':>8} {'base s':>8} {'speed-up':>8}"
    )
    print(header)
    print("-" * len(header))
    for name in args.problems.split(","):
        for scheme in args.schemes.split(","):
            ours = measure(name, scheme, args.repeat)
            line = (
                f"{name:<28} {scheme:<16} {ours['vars']:>6} {ours['cons']:>6} {ours['iters']:>5} "
                f"{ours['build']:>8.2f} {ours['solve']:>8.2f} {ours['fun']:>7.0%} "
            )
            if args.no_baseline:
                print(line + f"{'-':>8} {'-':>8}", flush=True)
                continue
            base = measure(name, scheme, 1, **BASELINE)
            print(line + f"{base['solve']:>8.2f} {base['solve'] / ours['solve']:>7.1f}x", flush=True)
    print("f+deriv: share of the solve in function/derivative evaluations; base: CasADi AD + MUMPS defaults")


if __name__ == "__main__":
    main()
