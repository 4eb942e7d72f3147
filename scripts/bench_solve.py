"""Solve-time benchmark of catalogue problems: today's path against the previous one, in one run.

Every run is a fresh Python process that imports the planner, loads the robot, builds the
problem, transcribes it, creates Ipopt, solves and saves the result (what ``planner solve``
does); the parent measures its wall time, the child each stage. Per problem and scheme:

* ``base``: the previous path: the robot built from its files with its visual and collision
  meshes (no cache), scipy imported (Bernoulli numbers, sparse patterns), the block derivative
  functions created with CSE (``NLP(problem, cse=True)``);
* ``cold``: today's path with an empty cache directory (``XDG_CACHE_HOME`` a new temporary
  directory: the robot is built and cached);
* ``cached``: today's path with the cache of a previous run.

Times are wall clock (s), medians of ``--repeat`` runs; the ratios are base / cold and
base / cached. The last table is a warm start: talos_step solved, its last CoM keyframe moved
1 cm along its first free axis, then solved cold and warm-started from the first solution.

    python scripts/bench_solve.py [--repeat 3] [--problems talos_step,...] [--schemes ...]
        [-p knots=3] [--no-baseline] [--no-warm]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

STAGES = ("imports", "robot", "transcription", "creation", "solve", "save", "total")


def run_once(name: str, scheme: str, mode: str, out: Path, params: dict) -> dict:
    """One solve in this process, timed stage by stage (``mode``: base, cold or cached; the
    caller points ``XDG_CACHE_HOME`` at an empty directory for base and cold)."""
    start = time.perf_counter()
    if mode == "base":
        import scipy.sparse  # noqa: F401 - the previous solve path imported both
        import scipy.special  # noqa: F401
    import problems
    import robots
    from planner.nlp import NLP
    from planner.solver import IpoptSolver

    times = {"imports": time.perf_counter() - start}
    tick = time.perf_counter()
    robot = robots.load(problems.get(name).ROBOT)
    if mode == "base":  # the previous load read every mesh
        robot.visual_model, robot.collision_model  # noqa: B018
    times["robot"] = time.perf_counter() - tick
    nlp = NLP(problems.build(name, scheme=scheme, **params), cse=mode == "base")
    times["transcription"] = nlp.transcription_time
    solver = IpoptSolver(nlp, verbose=False)
    times["creation"] = solver.creation_time
    solution = solver.solve()
    times["solve"] = solution.stats["solve_time"]
    tick = time.perf_counter()
    solution.save(out)
    times["save"] = time.perf_counter() - tick
    times["total"] = time.perf_counter() - start
    return {
        **times,
        "status": solution.stats["status"],
        "iterations": solution.stats["iterations"],
        "objective": solution.stats["objective"],
    }


def warm_once(name: str, scheme: str) -> dict:
    """Solve ``name``, move its last CoM keyframe 1 cm, solve that cold and warm-started."""
    import dataclasses

    import numpy as np

    import planner
    import problems

    def moved(shift: float) -> planner.Problem:
        problem = problems.build(name, scheme=scheme)
        i = max(j for j, kf in enumerate(problem.keyframes) if kf.com is not None)
        com = np.array(problem.keyframes[i].com, float)
        com[np.flatnonzero(np.isfinite(com))[0]] += shift
        problem.keyframes[i] = dataclasses.replace(problem.keyframes[i], com=com)
        return problem

    first = planner.solve(moved(0.0), verbose=False)
    runs = {
        "first": first,
        "cold": planner.solve(moved(0.01), verbose=False),
        "warm": planner.solve(moved(0.01), verbose=False, warm_start=first),
    }
    return {
        key: {k: s.stats[k] for k in ("status", "iterations", "objective", "solve_time")}
        for key, s in runs.items()
    }


def child(args: list[str], cache: Path) -> dict:
    """Run this script with ``args`` in a fresh process with ``XDG_CACHE_HOME=cache``."""
    env = {**os.environ, "XDG_CACHE_HOME": str(cache), "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    tick = time.perf_counter()
    out = subprocess.run(
        [sys.executable, __file__, "--child", *args], env=env, capture_output=True, text=True, check=True
    )
    result = json.loads(out.stdout.strip().splitlines()[-1])
    result["wall"] = time.perf_counter() - tick
    return result


def median(runs: list[dict]) -> dict:
    first = runs[0]
    return {
        **{k: statistics.median(r[k] for r in runs) for k in (*STAGES, "wall")},
        **{k: first[k] for k in ("status", "iterations", "objective")},
        "same": all(r["iterations"] == first["iterations"] for r in runs),
    }


def measure(name: str, scheme: str, params: str, repeat: int, baseline: bool, work: Path) -> dict[str, dict]:
    """Median runs of each mode; ``cached`` reuses the cache the ``cold`` runs filled."""
    out = str(work / "result.npz")
    modes = ("base", "cold") if baseline else ("cold",)
    runs: dict[str, list[dict]] = {m: [] for m in (*modes, "cached")}
    cached = Path(tempfile.mkdtemp(dir=work))
    for _ in range(repeat):  # interleaved, so that a change of load hits every mode alike
        for mode in modes:
            cache = cached if mode == "cold" and not runs["cold"] else Path(tempfile.mkdtemp(dir=work))
            runs[mode].append(child([name, scheme, mode, out, params], cache))
        runs["cached"].append(child([name, scheme, "cached", out, params], cached))
    return {mode: median(r) for mode, r in runs.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--problems", default="talos_step,talos_sway,talos_single_support_twist")
    parser.add_argument("--schemes", default="trapezoidal,hermite-simpson")
    parser.add_argument("-p", "--param", action="append", default=[], help="problem parameter key=value")
    parser.add_argument("--no-baseline", action="store_true")
    parser.add_argument("--no-warm", action="store_true")
    parser.add_argument("--child", nargs="+", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        if args.child[0] == "warm":
            print(json.dumps(warm_once(*args.child[1:3])))
        else:
            name, scheme, mode, out, params = args.child
            print(json.dumps(run_once(name, scheme, mode, Path(out), json.loads(params))))
        return

    labels = {"transcription": "transcr", "creation": "create"}
    columns = "".join(f"{labels.get(s, s):>9}" for s in (*STAGES, "wall"))
    header = f"{'problem':<27} {'scheme':<15} {'mode':<7} {'status':<26} {'iters':>5}{columns}"
    print(header)
    print("-" * len(header))
    params = json.dumps({k: json.loads(v) for k, v in (item.split("=", 1) for item in args.param)})
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.problems.split(","):
            for scheme in args.schemes.split(","):
                result = measure(name, scheme, params, args.repeat, not args.no_baseline, Path(tmp))
                for mode, r in result.items():
                    iters = f"{r['iterations']}{'' if r['same'] else '*'}"
                    times = "".join(f"{r[s]:>9.2f}" for s in (*STAGES, "wall"))
                    print(f"{name:<27} {scheme:<15} {mode:<7} {r['status']:<26} {iters:>5}{times}")
                if "base" in result:
                    for mode in ("cold", "cached"):
                        base, ours = result["base"], result[mode]
                        ratios = "".join(f"{base[s] / max(ours[s], 1e-9):>8.1f}x" for s in (*STAGES, "wall"))
                        label = f"base/{mode}"
                        print(f"{'':<27} {'':<15} {label:<7} {'':<26} {'':>5}{ratios}")
                print(flush=True)
        if not args.no_warm:
            warm = child(["warm", "talos_step", "trapezoidal"], Path(tmp) / "cache")
            print("warm start, talos_step trapezoidal, last CoM keyframe moved 1 cm:")
            for key in ("first", "cold", "warm"):
                w = warm[key]
                print(
                    f"  {key:<6} {w['status']:<26} {w['iterations']:>4} iterations  "
                    f"solve {w['solve_time']:6.2f} s  objective {w['objective']:.9f}"
                )
            print(
                f"  warm/cold: {warm['warm']['iterations'] / warm['cold']['iterations']:.2f} iterations, "
                f"{warm['warm']['solve_time'] / warm['cold']['solve_time']:.2f} solve time"
            )
    print(
        "wall: the process from start to saved result, seen by the parent; * iterations differ "
        "between runs; base: previous path (meshes, scipy, CSE'd derivatives), cold: empty caches"
    )


if __name__ == "__main__":
    main()
