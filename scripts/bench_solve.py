"""Solve-time benchmark of catalogue problems: the planner's solve path against a baseline without
its caches and compiled derivatives, in one run.

Every run is a fresh Python process that imports the planner, loads the robot, builds the
problem, transcribes it, creates Ipopt, solves, verifies and saves the result (what ``planner
solve`` does), then times the stance report apart (``planner solve --stance`` only; not in the
total); the parent measures its wall time, the child each stage. Per problem and scheme:

* ``base``: the baseline: the robot built from its files with its visual and collision
  meshes (no cache), scipy imported (Bernoulli numbers, sparse patterns), the block derivative
  functions created with CSE (``NLP(problem, cse=True)``);
* ``cold``: the planner's path with an empty cache directory (``XDG_CACHE_HOME`` a new temporary
  directory): the robot is built and cached, the block derivatives are interpreted and queued
  for the compiler (:mod:`planner.compiler`), which runs meanwhile and ends with the run, as on
  a user's first run;
* ``cached``: the robot cache of a previous run, derivatives interpreted (``PLANNER_COMPILE=0``);
* ``compiled``: the robot cache and the compiled derivatives of the first cold run's problem,
  compiled by ``planner cache warm`` (how long that took is printed, with ``compile.log``).

Times are wall clock (s), medians of ``--repeat`` runs, and the child process's CPU time (s);
the ratios are base / mode. Per mode
also the solve's CPU cost per iteration: the Lagrangian Hessian, the constraint Jacobian, the
other functions (CasADi's ``t_proc_*``) and the rest (Ipopt itself, almost all MUMPS: the
solve's process CPU time less the functions'). For talos_step (trapezoidal) the solve-time
targets are checked: ``compiled`` wall ≤ 1.5 s (second run), ``cold`` wall ≤ 4 s (first run), solve ≤
0.5 s. ``--cli`` also times ``planner solve PROBLEM`` itself, twice, with the compiled cache.
The last table is a warm start: talos_step solved, its last CoM keyframe moved 1 cm along its
first free axis, then solved cold and warm-started from the first solution.

``--goals`` prints instead the solve-time goals of the planner, each measured with
``planner solve`` in fresh processes (median of ``--repeat``), for this tree and, with
``--baseline-tree DIR`` (a checkout of an earlier commit), for that tree in the same run:
the step's first run (empty caches, the tree's bytecode caches deleted) and what it leaves
running, its second run (compiled
blocks: ``planner cache warm`` here, the baseline's own compiler waited for), the paper's
problem and the 8-step walk on talos_legs (centroidal and full dynamics), with the verdict
against each target. Those runs get this process's environment without
``PYTHONDONTWRITEBYTECODE``, as a user's shell: a second run imports compiled modules.

``--solvers ipopt,ipopt-stage,fatrop`` compares instead solvers at equal accuracy (``tol`` 1e-8)
on the catalogue's problems, each run a fresh process (``PLANNER_COMPILE=0``) bounded by
``--timeout`` s: ``ipopt`` on the NLP with the interpreted block derivatives
(:mod:`planner.assembly`), ``ipopt-stage`` and ``fatrop`` on its stage form
(:class:`planner.stages.StageNLP`) with CasADi's derivatives of the expanded (SX) expressions;
it prints the status, iterations, the transcription, creation and solve times (and the solve's time
in the functions and derivatives), the objective and
its relative difference to ``ipopt``'s (medians of ``--repeat``; a run that times out is not
repeated).

    python scripts/bench_solve.py [--repeat 3] [--problems talos_step,...] [--schemes ...]
        [-p knots=3] [--no-baseline] [--no-warm] [--cli]
    python scripts/bench_solve.py --goals [--baseline-tree /path/to/old/checkout] [--repeat 3]
    python scripts/bench_solve.py --solvers ipopt,ipopt-stage,fatrop [--timeout 120] [--repeat 3]
        [--problems ...] [--schemes ...] [-p knots=3]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
STAGES = ("imports", "robot", "transcription", "creation", "solve", "verify", "save", "total", "stance")
MODES = ("base", "cold", "cached", "compiled")
PER_ITERATION = ("hessian", "jacobian", "functions", "ipopt")
GOALS = {  # solve-time targets of talos_step: (mode, column, seconds)
    "second run (compiled) wall": ("compiled", "wall", 1.5),
    "first run (cold) wall": ("cold", "wall", 4.0),
    "solver (compiled solve)": ("compiled", "solve", 0.5),
}


def run_once(name: str, scheme: str, mode: str, out: Path, params: dict) -> dict:
    """One solve in this process, timed stage by stage (``mode``: one of :data:`MODES`; the
    caller points ``XDG_CACHE_HOME`` at the mode's cache and sets ``PLANNER_COMPILE``)."""
    start = time.perf_counter()
    if mode == "base":
        import scipy.sparse  # noqa: F401 - the baseline imports both
        import scipy.special  # noqa: F401
    import planner
    import problems
    import robots
    from planner.nlp import NLP
    from planner.solver import IpoptSolver
    from planner.stance_report import stance_stability

    times = {"imports": time.perf_counter() - start}
    tick = time.perf_counter()
    robot = robots.load(problems.get(name).ROBOT)
    if mode == "base":  # the baseline reads every mesh
        robot.visual_model, robot.collision_model  # noqa: B018
    times["robot"] = time.perf_counter() - tick
    nlp = NLP(problems.build(name, scheme=scheme, **params), cse=mode == "base")
    times["transcription"] = nlp.transcription_time
    solver = IpoptSolver(nlp, verbose=False, derivatives="assembled" if mode == "base" else "compiled")
    times["creation"] = solver.creation_time
    cpu_start = time.process_time()
    solution = solver.solve()
    solve_cpu = time.process_time() - cpu_start
    times["solve"] = solution.stats["solve_time"]
    stats, iterations = solver._solver.stats(), max(solution.stats["iterations"], 1)
    cpu = {name: stats.get(f"t_proc_nlp_{name}", 0.0) for name in ("hess_l", "jac_g", "grad_f", "f", "g")}
    per_iteration = {
        "hessian": cpu["hess_l"],
        "jacobian": cpu["jac_g"],
        "functions": cpu["grad_f"] + cpu["f"] + cpu["g"],
        "ipopt": solve_cpu - sum(cpu.values()),
    }
    tick = time.perf_counter()
    planner.verify(solution, robot)
    times["verify"] = time.perf_counter() - tick
    tick = time.perf_counter()
    solution.save(out)
    times["save"] = time.perf_counter() - tick
    times["total"] = time.perf_counter() - start
    tick = time.perf_counter()  # not in `planner solve`'s path unless --stance: apart from the total
    stance_stability(solution, robot)
    times["stance"] = time.perf_counter() - tick
    return {
        **times,
        "status": solution.stats["status"],
        "iterations": solution.stats["iterations"],
        "objective": solution.stats["objective"],
        "compiled_blocks": f"{nlp.block_nlp.compiled_blocks}/{len(nlp.block_nlp.blocks)}",
        **{k: 1000 * v / iterations for k, v in per_iteration.items()},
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


def child(args: list[str], cache: Path, compile_: bool = True) -> dict:
    """Run this script with ``args`` in a fresh process with ``XDG_CACHE_HOME=cache``."""
    env = {**os.environ, "XDG_CACHE_HOME": str(cache), "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
           "PLANNER_COMPILE": "1" if compile_ else "0"}  # fmt: skip
    tick, before = time.perf_counter(), os.times()
    out = subprocess.run(
        [sys.executable, __file__, "--child", *args], env=env, capture_output=True, text=True, check=True
    )
    after = os.times()
    result = json.loads(out.stdout.strip().splitlines()[-1])
    result["wall"] = time.perf_counter() - tick
    # CPU of the child and its compiler (children's user + system): what a loaded machine inflates least
    result["cpu"] = sum(after[i] - before[i] for i in (2, 3))  # children's user + system
    return result


def median(runs: list[dict]) -> dict:
    first = runs[0]
    return {
        **{k: statistics.median(r[k] for r in runs) for k in (*STAGES, "wall", "cpu", *PER_ITERATION)},
        **{k: first[k] for k in ("status", "iterations", "objective", "compiled_blocks")},
        "same": all(r["iterations"] == first["iterations"] for r in runs),
    }


SOLVERS = ("ipopt", "ipopt-stage", "fatrop")
TOLERANCE = 1e-8


def solver_once(name: str, scheme: str, solver: str, params: dict) -> dict:
    """One solve of ``solver`` (one of :data:`SOLVERS`) at ``tol`` :data:`TOLERANCE`, timed."""
    import casadi as ca

    import problems
    from planner.nlp import NLP
    from planner.solver import IpoptSolver, ipopt_options
    from planner.stages import StageNLP

    nlp = NLP(problems.build(name, scheme=scheme, **params))
    start = time.perf_counter()
    if solver == "ipopt":
        ipopt = IpoptSolver(nlp, verbose=False, derivatives="assembled", tol=TOLERANCE)
        creation = time.perf_counter() - start
        solution = ipopt.solve()
        return {"status": solution.stats["status"], "iterations": solution.stats["iterations"],
                "objective": solution.stats["objective"], "transcription": nlp.transcription_time,
                "creation": creation, "solve": solution.stats["solve_time"],
                "functions": solution.stats["function_time"]}  # fmt: skip
    stage = StageNLP(nlp)
    options = {"expand": True, "print_time": False, "error_on_fail": False}
    if solver == "fatrop":
        fatrop = {"tol": TOLERANCE, "print_level": 0, "max_iter": 500}
        options |= {"structure_detection": "manual", "N": stage.N, "nx": stage.nx, "nu": stage.nu,
                    "ng": stage.ng, "fatrop": fatrop}  # fmt: skip
    else:
        options["ipopt"] = ipopt_options(False, {"tol": TOLERANCE})
    created = ca.nlpsol("stage", "fatrop" if solver == "fatrop" else "ipopt",
                        {"x": stage.w, "f": stage.f, "g": stage.g}, options)  # fmt: skip
    creation = time.perf_counter() - start
    tick = time.perf_counter()
    result = created(x0=stage.to_stage(nlp.x0), lbx=stage.lbw, ubx=stage.ubw, lbg=stage.lbg, ubg=stage.ubg)
    solve = time.perf_counter() - tick
    stats = created.stats()
    if solver == "fatrop":
        functions = sum(stats["fatrop"][f"eval_{k}_time"] for k in ("hess", "jac", "cv", "grad", "obj"))
    else:
        functions = sum(stats.get(f"t_wall_nlp_{k}", 0.0) for k in ("f", "g", "grad_f", "jac_g", "hess_l"))
    return {"status": str(stats.get("return_status")), "iterations": int(stats.get("iter_count", 0)),
            "objective": float(result["f"]), "transcription": nlp.transcription_time,
            "creation": creation, "solve": solve, "functions": functions}  # fmt: skip


def compare_solvers(solvers: list[str], names: list[str], schemes: list[str], params: str, repeat: int,
                    timeout: float) -> None:
    """The ``--solvers`` table (see the module docstring)."""
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "PLANNER_COMPILE": "0"}
    times = ("transcription", "creation", "solve", "functions", "wall")
    header = (f"{'problem':<12} {'scheme':<15} {'solver':<12} {'status':<26} {'iters':>5} "
              + " ".join(f"{k[:7]:>8}" for k in times) + f" {'objective':>16} {'rel. diff':>9}")
    print(header)
    print("-" * len(header))
    for name in names:
        for scheme in schemes:
            reference = None
            for solver in solvers:
                runs = []
                for _ in range(repeat):
                    tick = time.perf_counter()
                    try:
                        out = subprocess.run(
                            [sys.executable, __file__, "--child", "solver", name, scheme, solver, params],
                            env=env, capture_output=True, text=True, check=True, timeout=timeout,
                        )
                    except subprocess.TimeoutExpired:
                        runs = []
                        break
                    run = json.loads(out.stdout.strip().splitlines()[-1])
                    runs.append({**run, "wall": time.perf_counter() - tick})
                if not runs:
                    print(f"{name:<12} {scheme:<15} {solver:<12} {f'no result in {timeout:.0f} s':<26}",
                          flush=True)  # fmt: skip
                    continue
                r = {**runs[0], **{k: statistics.median(x[k] for x in runs) for k in times}}
                if solver == "ipopt":
                    reference = r["objective"]
                diff = abs(r["objective"] - reference) / abs(reference) if reference else float("nan")
                values = "".join(f" {r[k]:>8.2f}" for k in times)
                print(f"{name:<12} {scheme:<15} {solver:<12} {r['status']:<26} {r['iterations']:>5}{values} "
                      f"{r['objective']:>16.10f} {diff:9.1e}", flush=True)  # fmt: skip
    print(f"tol {TOLERANCE:g}; times in s (wall clock, medians of {repeat} fresh processes); ipopt: the NLP "
          "with interpreted block derivatives; ipopt-stage, fatrop: the stage form with CasADi's derivatives "
          "of its expanded expressions; funcs: the solve's time in the NLP's functions and derivatives; "
          "rel. diff: |objective - ipopt's| / |ipopt's|")


def codegen_dir(cache: Path) -> Path:
    return cache / "cwc-planner" / "codegen"


def compiler_busy(cache: Path) -> bool:
    """Whether a compiler holds ``cache``'s lock or blocks wait in its queue (read from the
    files, so that it works for a baseline tree's compiler too)."""
    import fcntl

    directory = codegen_dir(cache)
    if list(directory.glob("*.casadi")):
        return True
    lock = directory / "compile.lock"
    if not lock.exists():
        return False
    with open(lock, "a") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            return True
        fcntl.flock(f, fcntl.LOCK_UN)
    return False


def warm(tree: Path, cache: Path, name: str, params: list[str]) -> float:
    """Wall seconds of ``planner cache warm NAME`` of ``tree`` into ``cache``; for a tree
    without that command (a baseline), a solve whose detached compiler is then waited for."""
    env = {**user_environment(), "XDG_CACHE_HOME": str(cache), "OMP_NUM_THREADS": "1", "PLANNER_COMPILE": "1"}
    tick = time.perf_counter()
    args = [a for p in params for a in ("-p", p)]
    done = subprocess.run([sys.executable, "-m", "planner.cli", "cache", "warm", name, *args], cwd=tree,
                          env=env, capture_output=True, text=True, check=False)  # fmt: skip
    if done.returncode == 2 and "invalid choice: 'cache'" in done.stderr:
        out = str(cache / "w.npz")
        command = [sys.executable, "-m", "planner.cli", "solve", name, *args, "-q", "--out", out]
        subprocess.run(command, cwd=tree, env=env, capture_output=True, check=False)
        while compiler_busy(cache):
            time.sleep(1.0)
    return time.perf_counter() - tick


def measure(name: str, scheme: str, params: str, repeat: int, baseline: bool, work: Path) -> dict[str, dict]:
    """Median runs of each mode; ``cached`` and ``compiled`` reuse the cache the first ``cold``
    run filled, ``compiled`` once ``planner cache warm`` has compiled its blocks."""
    out = str(work / "result.npz")
    modes = ("base", "cold") if baseline else ("cold",)
    runs: dict[str, list[dict]] = {m: [] for m in (*modes, "cached", "compiled")}
    shared = Path(tempfile.mkdtemp(dir=work))
    info: dict = {"cache": shared}
    pairs = [f"{k}={json.dumps(v)}" for k, v in json.loads(params).items()] + [f"scheme={json.dumps(scheme)}"]
    for round_ in range(repeat):  # interleaved, so that a change of load hits every mode alike
        for mode in modes:
            cache = shared if mode == "cold" and round_ == 0 else Path(tempfile.mkdtemp(dir=work))
            runs[mode].append(child([name, scheme, mode, out, params], cache, compile_=mode == "cold"))
            if mode == "cold" and round_ == 0:
                info["compile_wall"] = warm(ROOT, shared, name, pairs)
                log = codegen_dir(shared) / "compile.log"
                info["compile_log"] = log.read_text() if log.exists() else ""
        runs["cached"].append(child([name, scheme, "cached", out, params], shared, compile_=False))
        runs["compiled"].append(child([name, scheme, "compiled", out, params], shared))
    return {mode: median(r) for mode, r in runs.items()}, info


def cli_runs(name: str, work: Path, filled: Path) -> list[float]:
    """Wall seconds of ``planner solve NAME`` run twice: with an empty cache, then with the
    cache ``filled`` by :func:`measure` copied in (robot and compiled derivatives)."""
    cache = Path(tempfile.mkdtemp(dir=work))
    env = {**os.environ, "XDG_CACHE_HOME": str(cache), "PLANNER_COMPILE": "1"}
    out = str(work / "cli.npz")
    command = [str(Path(sys.executable).with_name("planner")), "solve", name, "--out", out, "-q"]
    walls = []
    for run in range(2):
        tick = time.perf_counter()
        subprocess.run(command, env=env, capture_output=True, check=False)
        walls.append(time.perf_counter() - tick)
        if run == 0:
            shutil.copytree(filled / "cwc-planner", cache / "cwc-planner", dirs_exist_ok=True)
    return walls


#: The goals: (row, problem, its -p parameters, other `planner solve` flags, target seconds,
#: what the target bounds).
WALK = ["robot=talos_legs", "steps=8", "step_length=0.3"]
GOAL_ROWS = (
    ("step, first run (nothing cached)", "step", [], [], 3.0, "wall"),
    ("step, second run (compiled)", "step", [], [], 1.0, "wall"),
    ("step, second run: the solver", "step", [], [], 0.4, "solve"),
    ("paper_single_support (compiled)", "paper_single_support", [], [], 6.0, "solve"),
    ("walk 8 x 0.3 m on talos_legs, centroidal", "walk", WALK, [], 1.0, "solve"),
    ("walk 8 x 0.3 m on talos_legs, full dynamics", "walk", WALK, ["--dynamics", "full"], 2.70, "solve"),
)
#: Catalogue names of a baseline tree from before the robot-neutral names.
OLD_NAMES = {"step": "talos_step", "walk": "talos_walk"}


def _solve_run(tree: Path, cache: Path, name: str, params: list[str], flags: list[str], marker: str) -> dict:
    """One ``planner solve`` of ``tree`` in a fresh process: wall, Ipopt's solve time, the
    motion's duration, the status, and the processes left running with ``marker`` in their
    environment 1 s after it returned."""
    env = {**user_environment(), "XDG_CACHE_HOME": str(cache), "OMP_NUM_THREADS": "1", "PLANNER_COMPILE": "1",
           "BENCH_SOLVE_MARKER": marker}  # fmt: skip
    args = [a for p in params for a in ("-p", p)] + flags
    tick = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "planner.cli", "solve", name, *args, "-q", "--out",
                           str(cache / "out.npz")], cwd=tree, env=env, capture_output=True, text=True,
                          check=False)  # fmt: skip
    wall = time.perf_counter() - tick
    time.sleep(1.0)
    left = 0
    for environ in Path("/proc").glob("[0-9]*/environ"):
        with contextlib.suppress(OSError):
            left += f"BENCH_SOLVE_MARKER={marker}".encode() in environ.read_bytes()
    found = {key: re.search(pattern, done.stdout) for key, pattern in
             (("solve", r"solve time: ([0-9.]+) s"), ("duration", r"duration: ([0-9.]+) s"),
              ("status", r"status: (\S+)"), ("iterations", r"iterations: (\d+)"))}  # fmt: skip
    return {"wall": wall, "left": left, **{k: (m.group(1) if m else "?") for k, m in found.items()}}


def user_environment() -> dict[str, str]:
    """This process's environment as a user's shell has it: Python writes and reads its bytecode
    caches (``PYTHONDONTWRITEBYTECODE`` unset), so that a second run imports compiled modules."""
    return {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def clear_bytecode(tree: Path) -> None:
    """Delete the bytecode caches of ``tree``'s packages: a first run compiles its modules."""
    for package in ("planner", "problems", "robots"):
        for directory in (tree / package).rglob("__pycache__"):
            shutil.rmtree(directory, ignore_errors=True)


def goals(trees: dict[str, Path], repeat: int, work: Path) -> None:
    """The goal table: each row for each tree, medians of ``repeat`` fresh processes."""
    import uuid

    print(f"{'goal':<46} {'tree':<9} {'wall s':>7} {'solve s':>8} {'iters':>6} {'T s':>7} {'left':>5} "
          f"{'status':<24} verdict")  # fmt: skip
    warmed: dict[tuple, Path] = {}  # one compiled cache per tree and problem, shared by its rows
    for label, name, params, flags, target, column in GOAL_ROWS:
        for tree_name, tree in trees.items():
            problem = name if (tree / "problems" / f"{name}.py").exists() else OLD_NAMES.get(name, name)
            runs = []
            for _ in range(repeat):
                if "first" in label:
                    cache = Path(tempfile.mkdtemp(dir=work))
                    clear_bytecode(tree)
                else:
                    key = (tree_name, problem, *params, *flags)
                    if key not in warmed:
                        warmed[key] = Path(tempfile.mkdtemp(dir=work))
                        dynamics = [f"dynamics={flags[1]}"] if flags else []
                        warm(tree, warmed[key], problem, params + dynamics)
                    cache = warmed[key]
                runs.append(_solve_run(tree, cache, problem, params, flags, uuid.uuid4().hex))
            wall = statistics.median(r["wall"] for r in runs)
            solve = statistics.median(float(r["solve"]) if r["solve"] != "?" else float("nan") for r in runs)
            value = wall if column == "wall" else solve
            verdict = "met" if value <= target else f"missed by {value - target:.2f} s"
            first = runs[0]
            print(f"{label:<46} {tree_name:<9} {wall:>7.2f} {solve:>8.2f} {first['iterations']:>6} "
                  f"{first['duration']:>7} {max(r['left'] for r in runs):>5} {first['status']:<24} "
                  f"{verdict} (<= {target:g} s {column})", flush=True)  # fmt: skip
    print("wall: the process from start to exit; solve: Ipopt's; T: the motion's duration; left: processes "
          "of the run still alive 1 s after it returned; the full-dynamics walk's target is Crocoddyl's "
          "Talos-legs walking example (8 steps, BoxFDDP) at 2.70 s measured on this machine")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--problems", default="talos_step,talos_sway,talos_single_support_twist")
    parser.add_argument("--schemes", default="trapezoidal,hermite-simpson")
    parser.add_argument("-p", "--param", action="append", default=[], help="problem parameter key=value")
    parser.add_argument("--no-baseline", action="store_true")
    parser.add_argument("--no-warm", action="store_true")
    parser.add_argument("--cli", action="store_true",
                        help="also time `planner solve` of the first problem (default scheme: list it first)")
    parser.add_argument("--goals", action="store_true", help="the goal table (see above)")
    parser.add_argument("--baseline-tree", type=Path, help="with --goals: a checkout to compare")
    parser.add_argument("--solvers", help="the solver comparison (see above), e.g. ipopt,ipopt-stage,fatrop")
    parser.add_argument("--timeout", type=float, default=120.0, help="with --solvers: seconds a run may take")
    parser.add_argument("--child", nargs="+", help=argparse.SUPPRESS)
    args = parser.parse_args()
    params = json.dumps({k: json.loads(v) for k, v in (item.split("=", 1) for item in args.param)})
    if args.solvers:
        for solver in args.solvers.split(","):
            if solver not in SOLVERS:
                parser.error(f"--solvers: {solver!r} is none of {', '.join(SOLVERS)}")
        compare_solvers(args.solvers.split(","), args.problems.split(","), args.schemes.split(","), params,
                        args.repeat, args.timeout)  # fmt: skip
        return
    if args.goals:
        trees = {"this": ROOT, **({"baseline": args.baseline_tree.resolve()} if args.baseline_tree else {})}
        with tempfile.TemporaryDirectory() as tmp:
            goals(trees, args.repeat, Path(tmp))
        return
    if args.child:
        if args.child[0] == "warm":
            print(json.dumps(warm_once(*args.child[1:3])))
        elif args.child[0] == "solver":
            print(json.dumps(solver_once(*args.child[1:4], json.loads(args.child[4]))))
        else:
            name, scheme, mode, out, params = args.child
            print(json.dumps(run_once(name, scheme, mode, Path(out), json.loads(params))))
        return

    labels = {"transcription": "transcr", "creation": "create"}
    columns = "".join(f"{labels.get(s, s):>9}" for s in (*STAGES, "wall", "cpu"))
    per_iteration = "".join(f"{k:>10}" for k in PER_ITERATION)
    header = (f"{'problem':<27} {'scheme':<15} {'mode':<8} {'status':<26} {'iters':>5}{columns}"
              f"  blocks  {per_iteration} (ms/iteration)")  # fmt: skip
    print(header)
    print("-" * len(header))
    caches = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.problems.split(","):
            for scheme in args.schemes.split(","):
                result, info = measure(name, scheme, params, args.repeat, not args.no_baseline, Path(tmp))
                caches[name] = caches.get(name, info["cache"])
                for mode, r in result.items():
                    iters = f"{r['iterations']}{'' if r['same'] else '*'}"
                    times = "".join(f"{r[s]:>9.2f}" for s in (*STAGES, "wall", "cpu"))
                    costs = "".join(f"{r[k]:>10.1f}" for k in PER_ITERATION)
                    print(f"{name:<27} {scheme:<15} {mode:<8} {r['status']:<26} {iters:>5}{times}"
                          f"  {r['compiled_blocks']:>6}  {costs}")  # fmt: skip
                if "base" in result:
                    for mode in ("cold", "cached", "compiled"):
                        base, ours = result["base"], result[mode]
                        ratios = "".join(
                            f"{base[s] / max(ours[s], 1e-9):>8.1f}x" for s in (*STAGES, "wall", "cpu")
                        )
                        label = f"base/{mode}"
                        print(f"{'':<27} {'':<15} {label:<8} {'':<26} {'':>5}{ratios}")
                print(f"planner cache warm after the first cold run: {info['compile_wall']:.0f} s wall, log:")
                print("".join(f"  {line}" for line in info["compile_log"].splitlines(keepends=True)), end="")
                if name == "talos_step" and scheme == "trapezoidal":
                    for goal, (mode, column, limit) in GOALS.items():
                        value = result[mode][column]
                        verdict = "met" if value <= limit else f"missed by {value - limit:.2f} s"
                        cpu = f" (process CPU {result[mode]['cpu']:.2f} s)" if column == "wall" else ""
                        print(f"goal {goal}: {value:.2f} s (<= {limit} s): {verdict}{cpu}")
                print(flush=True)
        if args.cli:
            name = args.problems.split(",")[0]
            first, second = cli_runs(name, Path(tmp), caches[name])
            print(f"planner solve {name}: {first:.2f} s wall the first time (nothing cached), "
                  f"{second:.2f} s the second (robot and compiled derivatives cached)\n")  # fmt: skip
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
        "between runs; base: baseline (meshes, scipy, CSE'd derivatives), cold: empty caches, "
        "cached: robot cached, derivatives interpreted, compiled: robot and compiled derivatives cached; "
        "blocks: blocks with compiled derivatives"
    )


if __name__ == "__main__":
    main()
