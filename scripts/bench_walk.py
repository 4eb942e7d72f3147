"""Walking cost against the number of steps: solve talos_walk (straight, 0.2 m steps, the hard CWC
on every support sole) for 2, 4, 8, 16 steps and print one row per size.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/bench_walk.py --steps 2,4,8,16 --knots 4
    OMP_NUM_THREADS=1 .venv/bin/python scripts/bench_walk.py --steps 2,4,8 --dynamics full
    OMP_NUM_THREADS=1 .venv/bin/python scripts/bench_walk.py --robot talos_legs --dynamics full

Columns: NLP variables and constraints, Ipopt iterations, build time (transcription and solver
creation, s), solve time (s), solve time per step and per iteration, Ipopt's status, and the
verification (pinocchio numerics) at its default tolerance.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import statistics
import time

import planner


def run(
    problem: str, steps: int, knots: int, dynamics: str, scheme: str, repeat: int, robot: str | None = None
) -> dict[str, object]:
    """Median-of-``repeat`` solve of ``problem`` with ``steps`` footsteps (on ``robot`` when given)."""
    module = importlib.import_module(f"problems.{problem}")
    options = dataclasses.replace(module.OPTIONS, knots=knots, dynamics=dynamics, scheme=scheme)
    runs = []
    for _ in range(repeat):
        start = time.perf_counter()
        on = {} if robot is None else {"robot": robot}
        solution = planner.solve(module.build(steps=steps, **on, options=options), verbose=False)
        runs.append((time.perf_counter() - start, solution))
    wall, solution = sorted(runs, key=lambda r: r[1].stats["solve_time"])[len(runs) // 2]
    stats = solution.stats
    return {
        "steps": steps,
        "vars": stats["n_variables"],
        "cons": stats["n_constraints"],
        "iters": stats["iterations"],
        "build": stats["build_time"],
        "solve": statistics.median(r[1].stats["solve_time"] for r in runs),
        "status": stats["status"],
        "verified": planner.verify(solution).ok,
        "duration": solution.duration,
    }


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--problem", default="talos_walk")
    parser.add_argument("--steps", default="2,4,8,16")
    parser.add_argument("--knots", type=int, default=4, help="intervals per swing (half per double support)")
    parser.add_argument("--dynamics", default="centroidal", choices=("centroidal", "full"))
    parser.add_argument("--scheme", default="trapezoidal")
    parser.add_argument("--repeat", type=int, default=1)
    parser.add_argument("--robot", help="talos_walk's robot: talos (default) or talos_legs")
    args = parser.parse_args()
    robot = args.robot or "talos"
    print(
        f"{args.problem}, {robot}, {args.dynamics}, {args.scheme}, {args.knots} intervals per swing,", end=" "
    )
    print(f"median of {args.repeat}")
    header = (
        f"{'steps':>5} {'vars':>7} {'cons':>7} {'iters':>5} {'build s':>8} {'solve s':>8} {'s/step':>7}"
        f" {'ms/iter':>8} {'T s':>6}  status / verified"
    )
    print(header, flush=True)
    for steps in (int(s) for s in args.steps.split(",")):
        row = run(args.problem, steps, args.knots, args.dynamics, args.scheme, args.repeat, args.robot)
        per_iteration = 1e3 * row["solve"] / max(row["iters"], 1)
        print(
            f"{row['steps']:>5} {row['vars']:>7} {row['cons']:>7} {row['iters']:>5} {row['build']:>8.1f}"
            f" {row['solve']:>8.1f} {row['solve'] / steps:>7.2f} {per_iteration:>8.0f}"
            f" {row['duration']:>6.2f}  {row['status']} / {'ok' if row['verified'] else 'FAILED'}",
            flush=True,
        )


if __name__ == "__main__":
    main()
