"""Benchmark of the sweep executors: throughput on real cases, overhead on empty ones.

Runs the same cases (talos_sway, a grid over mu) serially in this process (a loop over
``run_case``: the baseline, no isolation), then through ``run_sweep`` with 1 and 2 local
pool workers and with Dask on a 2-worker LocalCluster; prints cases per minute and the
ratio to serial, and the CPU time the cases got (a shared machine's other processes show
up as cases getting fewer cores than workers). Then the executors' own cost with
``noop_case`` (a case that does nothing): the start-up of a sweep (one case) and the
marginal cost of one more case.

All timings are wall-clock and include starting the workers; on a shared machine they move
with the load, which is printed with the results.

    .venv/bin/python scripts/bench_sweep.py [--cases 4] [--knots 3] [--noop 40]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import numpy as np

from planner.sweep import make_spec, noop_case, read_results, run_case, run_sweep
from planner.sweep.executor import limit_threads

EXECUTORS = [
    ("local pool, 1 worker", 1, None),
    ("local pool, 2 workers", 2, None),
    ("Dask local:2", 2, "local:2"),
]


def timed_sweep(spec, workers: int, scheduler: str | None, case_fn) -> tuple[float, list[dict]]:
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        run_sweep(spec, out, workers=workers, scheduler=scheduler, case_fn=case_fn, progress=False)
        return time.perf_counter() - start, read_results(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=4, help="real cases (mu from 0.6 to 1.0)")
    parser.add_argument("--knots", type=int, default=3, help="knots per phase of talos_sway")
    parser.add_argument("--noop", type=int, default=40, help="empty cases for the overhead")
    args = parser.parse_args()
    # The serial baseline gets the workers' single-thread BLAS: CasADi loads its OpenBLAS with
    # the Ipopt plugin, at the first solve, after this.
    limit_threads()
    print(f"load average at start: {os.getloadavg()[0]:.2f} ({os.cpu_count()} CPUs)")

    spec = make_spec("talos_sway", grid=[f"mu=0.6:1.0:{args.cases}"], fixed={"knots": args.knots})
    cases = spec.cases()
    start = time.perf_counter()
    serial = {c.id: run_case(spec.problem, c.params, c.ipopt) for c in cases}
    base = time.perf_counter() - start
    rows = [("serial (in-process loop)", base, list(serial.values()), 0.0)]
    for name, workers, scheduler in EXECUTORS:
        seconds, results = timed_sweep(spec, workers, scheduler, run_case)
        error = max(abs(r["objective"] / serial[r["case_id"]]["objective"] - 1) for r in results)
        rows.append((name, seconds, results, error))
    print(f"\n{len(cases)} cases of talos_sway (knots={args.knots}, mu 0.6..1.0)")
    print(
        f"{'executor':<26} {'wall s':>7} {'cases/min':>10} {'vs serial':>10} {'CPU s/case':>11}"
        f" {'cases CPU/wall':>15} {'objective vs serial':>20}"
    )
    for name, seconds, results, error in rows:
        cpu = sum(r["cpu_time"] for r in results)
        print(
            f"{name:<26} {seconds:>7.1f} {60 * len(cases) / seconds:>10.2f} {base / seconds:>9.2f}x"
            f" {cpu / len(results):>11.1f} {cpu / seconds:>15.2f} {error:>20.1e}"
        )
    print("cases CPU/wall: cores the cases actually got on average (at most the workers; less when")
    print("other processes hold the CPUs)")

    one = make_spec("talos_sway", grid=["mu=0.5"])
    many = make_spec("talos_sway", grid=[f"mu=0.1:1.0:{args.noop}"])
    print(f"\nexecutor overhead with noop_case ({args.noop} cases)")
    print(f"{'executor':<26} {'start-up s':>11} {'per case ms':>12}")
    for name, workers, scheduler in EXECUTORS:
        startup, _ = timed_sweep(one, workers, scheduler, noop_case)
        total, _ = timed_sweep(many, workers, scheduler, noop_case)
        print(f"{name:<26} {startup:>11.2f} {1e3 * (total - startup) / (args.noop - 1):>12.1f}")
    print(f"\nload average at end: {os.getloadavg()[0]:.2f}")
    np.testing.assert_array_less([e for *_, e in rows], 1e-8)  # every executor gives the same numbers


if __name__ == "__main__":
    main()
