"""MUMPS fill-reducing orderings on catalogue problems: Ipopt's linear-algebra cost per iteration.

Every run is a fresh Python process that builds the problem, transcribes it and solves it with
Ipopt + MUMPS at the planner's defaults except ``mumps_pivot_order`` (MUMPS' ICNTL(7): 0 AMD,
2 AMF, 3 SCOTCH, 5 METIS, 6 QAMD, 7 MUMPS' own choice). The derivatives are pinned to the
interpreted block functions (``PLANNER_COMPILE=0``) in every row, so the rows differ in the
ordering only. Printed per problem and ordering (medians of ``--repeat`` runs): iterations, the
objective, the solve's wall time, its process CPU time, the CPU time of the derivative and
function evaluations (CasADi's ``t_proc_nlp_*``) and the rest per iteration (Ipopt itself,
almost all MUMPS' factorization and solves), and the ratio of that rest to the first ordering's.
CPU times are the figures to compare on a loaded machine; wall times are printed beside them.

    python scripts/bench_ordering.py [--problems step,sway,paper_single_support,walk_legs]
        [--orders 0,5] [--repeat 3] [--max-iter N]

``walk_legs`` is ``walk`` on talos_legs with 8 steps of 0.3 m; ``NAME@key=value@...`` sets problem
parameters (``step@dynamics=full@scheme=hermite-simpson``), ``@between=False`` leaves out the rows
between the points.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from datetime import date

PROBLEMS = {
    "walk_legs": ("walk", {"robot": "talos_legs", "steps": 8, "step_length": 0.3}),
}
ORDER_NAMES = {0: "AMD", 2: "AMF", 3: "SCOTCH", 5: "METIS", 6: "QAMD", 7: "auto"}


def run_once(name: str, order: int, max_iter: int) -> dict:
    """One solve in this process."""
    import problems
    from planner.arguments import parse_params
    from planner.nlp import NLP
    from planner.solver import IpoptSolver

    base, *settings = name.split("@")
    base, params = PROBLEMS.get(base, (base, {}))
    params = {**params, **parse_params(settings)}
    between = params.pop("between", True)
    nlp = NLP(problems.build(base, **params), between=between)
    solver = IpoptSolver(nlp, verbose=False, derivatives="assembled", mumps_pivot_order=order,
                         max_iter=max_iter)
    cpu_start = time.process_time()
    solution = solver.solve()
    cpu = time.process_time() - cpu_start
    stats = solver._solver.stats()
    functions = sum(stats.get(f"t_proc_nlp_{f}", 0.0) for f in ("hess_l", "jac_g", "grad_f", "f", "g"))
    iterations = max(solution.stats["iterations"], 1)
    return {
        "status": solution.stats["status"],
        "iterations": solution.stats["iterations"],
        "objective": solution.stats["objective"],
        "wall": solution.stats["solve_time"],
        "cpu": cpu,
        "functions_ms": 1000 * functions / iterations,
        "ipopt_ms": 1000 * (cpu - functions) / iterations,
        "rows": solution.stats["n_constraints"],
    }


def child(name: str, order: int, max_iter: int) -> dict:
    env = {**os.environ, "PLANNER_COMPILE": "0", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    out = subprocess.run(
        [sys.executable, __file__, "--child", name, str(order), str(max_iter)],
        env=env, capture_output=True, text=True, check=True,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problems", default="step,sway,paper_single_support,walk_legs")
    parser.add_argument("--orders", default="0,5")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--max-iter", type=int, default=500)
    parser.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        name, order, max_iter = args.child
        print(json.dumps(run_once(name, int(order), int(max_iter))))
        return
    orders = [int(o) for o in args.orders.split(",")]
    print(f"# MUMPS orderings, {date.today()}, interpreted block derivatives (PLANNER_COMPILE=0), "
          f"medians of {args.repeat} fresh processes, os.getloadavg() at the start "
          f"{os.getloadavg()[0]:.1f}")
    print("| problem | rows | ordering | status | iterations | objective | solve wall s | solve CPU s "
          "| functions ms/it | Ipopt+MUMPS ms/it | ratio |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for name in args.problems.split(","):
        first = None
        for order in orders:
            runs = [child(name, order, args.max_iter) for _ in range(args.repeat)]
            keys = ("wall", "cpu", "functions_ms", "ipopt_ms")
            med = {k: statistics.median(r[k] for r in runs) for k in keys}
            first = med["ipopt_ms"] if first is None else first
            r = runs[0]
            print(f"| {name} | {r['rows']} | {ORDER_NAMES.get(order, order)} | {r['status']} "
                  f"| {'/'.join(str(x['iterations']) for x in runs)} | {r['objective']:.8g} "
                  f"| {med['wall']:.2f} | {med['cpu']:.2f} | {med['functions_ms']:.1f} "
                  f"| {med['ipopt_ms']:.1f} | {med['ipopt_ms'] / first:.2f} |", flush=True)


if __name__ == "__main__":
    main()
