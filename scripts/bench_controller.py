"""Benchmark of the MuJoCo replay controllers and of QP solvers on the controller's QPs.

    .venv/bin/python scripts/bench_controller.py [RESULT.npz ...] [--repeat 3]

Without a result, a standing Talos (2 s, both soles, the q0 posture) is replayed. For each
motion and controller (``qp``, ``pd``): wall and CPU time of the replay over the simulated
time (real time: at most 1.0), the controller's time per call and, for the QP, the ProxQP
solve per call; medians over ``--repeat`` runs. Then every QP of one run is solved again,
cold, by each solver available (ProxQP dense, warm-started from the previous step as in
the controller and cold; DAQP when installed, ``pip install daqp==0.11.0``; OSQP and
qpOASES through CasADi's conic interface), with the worst difference from the
controller's solution.
"""

from __future__ import annotations

import argparse
import importlib.util
import time
from collections.abc import Callable

import casadi as ca
import numpy as np

import robots
from planner.sim.mjcf import build_model
from planner.sim.qp_controller import proxqp
from planner.sim.reference import Reference, from_solution, static_reference
from planner.sim.simulate import CONTROLLERS, scene
from planner.sim.tracking import track
from planner.solution import Solution

INF = 1e20


class _Timed:
    """Wraps a controller: wall time of each ``control`` call that computed torques (the QP
    controller holds its torques between solves)."""

    def __init__(self, controller) -> None:
        self.inner, self.name, self.damping = controller, controller.name, controller.damping
        self.times: list[float] = []

    def control(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        solves = len(getattr(self.inner, "solve_times", ()))
        start = time.perf_counter()
        command = self.inner.control(t, q, v)
        elapsed = time.perf_counter() - start
        if not hasattr(self.inner, "solve_times") or len(self.inner.solve_times) > solves:
            self.times.append(elapsed)
        return command


def replay(sim, reference: Reference, name: str, keep_problems: bool = False) -> dict[str, float]:
    """One replay (0.5 s settle, 0.5 s hold): times in s, per call in µs."""
    controller = CONTROLLERS[name](sim, reference)
    if keep_problems:
        controller.problems = []
    timed = _Timed(controller)
    wall, cpu = time.perf_counter(), time.process_time()
    recording = track(sim, reference, timed, settle=0.5, hold=0.5)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    simulated = float(recording.t[-1] - recording.t[0])
    solves = getattr(controller, "solve_times", [])
    return {
        "wall/sim": wall / simulated,
        "cpu/sim": cpu / simulated,
        "control us": 1e6 * float(np.median(timed.times)),
        "qp us": 1e6 * float(np.median(solves)) if solves else float("nan"),
        "problems": getattr(controller, "problems", None),
    }


def _proxqp(warm: bool) -> Callable:
    cache: dict = {}

    def solve(problem) -> np.ndarray:
        active, H, g, A, b, C, lower, upper, _ = problem
        qp = cache.get(active) if warm else None
        if qp is None:
            qp = proxqp(len(g), len(b), len(lower), warm)
            qp.init(H, g, A, b, C, lower, upper)
            cache[active] = qp
        else:
            qp.update(H, g, A, b, C, lower, upper)
        qp.solve()
        return qp.results.x

    return solve


def _daqp(problem) -> np.ndarray:
    import daqp  # not a project dependency: pip install daqp==0.11.0 to compare

    _, H, g, A, b, C, lower, upper, _ = problem
    rows = np.vstack([A, C])
    up, lo = np.concatenate([b, np.minimum(upper, INF)]), np.concatenate([b, np.maximum(lower, -INF)])
    sense = np.concatenate([np.full(len(b), 5), np.zeros(len(lower))]).astype(np.int32)
    x, _, flag, _ = daqp.solve(H, g, rows, up, lo, sense)
    return x if flag == 1 else np.full(len(g), np.nan)


def _casadi(plugin: str) -> Callable:
    cache: dict = {}

    def solve(problem) -> np.ndarray:
        active, H, g, A, b, C, lower, upper, _ = problem
        rows = np.vstack([A, C])
        if active not in cache:
            pattern = {"h": ca.DM(np.ones_like(H)).sparsity(), "a": ca.DM(np.ones_like(rows)).sparsity()}
            quiet = {"osqp": {"osqp": {"verbose": False}}, "qpoases": {"printLevel": "none"}}[plugin]
            cache[active] = ca.conic("bench", plugin, pattern, {"print_problem": False, **quiet})
        result = cache[active](
            h=H, g=g, a=rows, lba=np.concatenate([b, lower]), uba=np.concatenate([b, upper])
        )
        return np.asarray(result["x"]).ravel()

    return solve


def solver_table(problems: list) -> list[str]:
    solvers = {"proxqp warm": _proxqp(True), "proxqp cold": _proxqp(False)}
    if importlib.util.find_spec("daqp") is not None:
        solvers["daqp"] = _daqp
    for plugin in ("osqp", "qpoases"):
        if ca.has_conic(plugin):
            solvers[f"casadi {plugin}"] = _casadi(plugin)
    lines = [f"{'solver':<16} {'median us':>10} {'p90 us':>8} {'worst |x - x_qp|':>17}", "-" * 54]
    for name, solve in solvers.items():
        times, errors = [], []
        for problem in problems:
            start = time.perf_counter()
            x = solve(problem)
            times.append(time.perf_counter() - start)
            errors.append(float(np.max(np.abs(x - problem[-1]))))
        lines.append(
            f"{name:<16} {1e6 * np.median(times):>10.0f} {1e6 * np.percentile(times, 90):>8.0f}"
            f" {max(errors):>17.2e}"
        )
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("results", nargs="*", help="solution files (default: a standing Talos)")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    motions: list[tuple[str, object, Reference]] = []
    if not args.results:
        robot = robots.load("talos")
        motions.append(
            ("standing", build_model(robot), static_reference(robot, robot.q0, list(robot.contacts), 2.0))
        )
    for path in args.results:
        solution = Solution.load(path)
        robot = robots.load(solution.robot)
        sim = scene(solution, robot)
        motions.append((path, sim, from_solution(solution, robot)))
    header = f"{'motion':<28} {'ctrl':<4} {'wall/sim':>8} {'cpu/sim':>8} {'control us':>10} {'qp us':>7}"
    print(header + "\n" + "-" * len(header))
    problems = None
    for label, sim, reference in motions:
        for name in ("qp", "pd"):
            runs = [replay(sim, reference, name, keep_problems=problems is None and name == "qp")
                    for _ in range(args.repeat)]  # fmt: skip
            problems = problems or runs[0]["problems"]
            median = {
                key: float(np.median([run[key] for run in runs])) for key in runs[0] if key != "problems"
            }
            print(
                f"{label[-28:]:<28} {name:<4} {median['wall/sim']:>8.2f} {median['cpu/sim']:>8.2f}"
                f" {median['control us']:>10.0f} {median['qp us']:>7.0f}"
            )
    print(f"\n{len(problems)} QPs of the first QP replay, solved again by each solver:")
    print("\n".join(solver_table(problems)))


if __name__ == "__main__":
    main()
