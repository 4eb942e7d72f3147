"""Ipopt on a transcribed NLP: options, threads, statistics and failures.

Defaults (converge on the catalogue problems): exact Hessian, MUMPS without
scaling and with AMD ordering, ``mu_strategy=adaptive``, ``tol=1e-6``. An HSL
linear solver (``ma27``, ``ma57``, ``ma77``, ``ma86``, ``ma97``) is used when
named and its library loads;
otherwise a message says so and MUMPS is used. BLAS/OpenMP thread pools are
limited to one thread during the solve (on two cores they spin and double the
time) unless ``threads`` says otherwise.

A failed solve still returns a :class:`~planner.trajectory.Solution` with
``success=False``, the Ipopt status and the worst violated constraint named.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import functools
import importlib.metadata
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np
from threadpoolctl import threadpool_limits

from planner.trajectory import Solution

if TYPE_CHECKING:
    from planner.nlp import NLP

HSL_SOLVERS = ("ma27", "ma57", "ma77", "ma86", "ma97")
DEFAULT_OPTIONS: dict[str, Any] = {
    "tol": 1e-6,
    "max_iter": 500,
    "mu_strategy": "adaptive",
    "linear_solver": "mumps",
    "hessian_approximation": "exact",
    # measured on talos_sway (N = 20): MUMPS' default scaling and ordering made each
    # factorization 3x slower here (scripts/bench_solve.py)
    "mumps_scaling": 0,
    "mumps_permuting_scaling": 0,
    "mumps_pivot_order": 0,
}


@functools.cache
def _casadi_openblas() -> ctypes.CDLL | None:
    """CasADi's bundled OpenBLAS (used by MUMPS), which threadpoolctl does not detect."""
    for path in sorted(Path(ca.__file__).parent.glob("libcasadi-tp-openblas.so*")):
        try:
            library = ctypes.CDLL(str(path))
            library.openblas_get_num_threads.restype = ctypes.c_int
            return library
        except (OSError, AttributeError):
            continue
    return None


@contextlib.contextmanager
def blas_threads(threads: int | None) -> Iterator[None]:
    """Limit BLAS/OpenMP pools (numpy's via threadpoolctl, CasADi's own OpenBLAS) to ``threads``."""
    if threads is None:
        yield
        return
    library = _casadi_openblas()
    before = library.openblas_get_num_threads() if library else None
    with threadpool_limits(threads):
        if library:
            library.openblas_set_num_threads(threads)
        try:
            yield
        finally:
            if library:
                library.openblas_set_num_threads(before)


def hsl_available() -> bool:
    """Whether an HSL library (``libhsl`` or ``libcoinhsl``) can be found."""
    return any(ctypes.util.find_library(name) for name in ("hsl", "coinhsl"))


def ipopt_options(verbose: bool, options: dict[str, Any]) -> dict[str, Any]:
    """Ipopt options from the defaults, the user's overrides and the HSL fallback."""
    ipopt = {**DEFAULT_OPTIONS, **options}
    # Ipopt's own pairing (tol 1e-8, acceptable_tol 1e-6): a tighter tol must not stop
    # early at a loose "acceptable" point
    ipopt.setdefault("acceptable_tol", 100 * ipopt["tol"])
    if ipopt["linear_solver"] in HSL_SOLVERS and not hsl_available():
        print(
            f"[planner] linear solver {ipopt['linear_solver']} needs the HSL library, which is not "
            "installed here: using MUMPS",
            file=sys.stderr,
        )
        ipopt["linear_solver"] = "mumps"
    ipopt["print_level"] = 5 if verbose else 0
    ipopt["sb"] = "yes"
    ipopt["print_timing_statistics"] = "no"
    return ipopt


def versions() -> dict[str, str]:
    out = {}
    for package in ("cwc-planner", "casadi", "pin", "numpy"):
        try:
            out[package] = importlib.metadata.version(package)
        except importlib.metadata.PackageNotFoundError:
            out[package] = "unknown"
    return out


def solve(
    nlp: NLP,
    verbose: bool = True,
    threads: int | None = 1,
    x0: np.ndarray | None = None,
    derivatives: str = "assembled",
    **options: Any,
) -> Solution:
    """Solve with Ipopt and return the :class:`Solution` (also when Ipopt fails).

    Parameters
    ----------
    nlp:
        The transcribed problem.
    verbose:
        Print Ipopt's iteration table (iteration, objective, infeasibilities).
    threads:
        BLAS/OpenMP threads during the solve; ``None`` leaves them alone.
    x0:
        Primal starting point (default: the NLP's initial guess).
    derivatives:
        ``"assembled"`` (per-block SX derivatives, :mod:`planner.assembly`) or ``"casadi"``
        (CasADi's own AD of the mapped expressions; slower, kept as a baseline).
    options:
        Ipopt options, e.g. ``max_iter=100``, ``linear_solver="ma57"``.
    """
    if derivatives not in ("assembled", "casadi"):
        raise ValueError(f"derivatives must be 'assembled' or 'casadi', got {derivatives!r}")
    build_start = time.perf_counter()
    solver = ca.nlpsol(
        "planner",
        "ipopt",
        {"x": nlp.x, "f": nlp.f, "g": nlp.g},
        {
            **(nlp.block_nlp.functions() if derivatives == "assembled" else {}),
            "ipopt": ipopt_options(verbose, options),
            "print_time": False,
            "error_on_fail": False,
        },
    )
    build_time = time.perf_counter() - build_start
    start = nlp.x0 if x0 is None else np.asarray(x0, float)
    solve_start = time.perf_counter()
    with blas_threads(threads):
        result = solver(x0=start, lbx=nlp.lbx, ubx=nlp.ubx, lbg=nlp.lbg, ubg=nlp.ubg)
    solve_time = time.perf_counter() - solve_start
    stats = solver.stats()
    x = np.array(result["x"]).ravel()
    g = np.array(result["g"]).ravel()
    values = nlp.unpack(x)
    violation = np.maximum(nlp.lbg - g, g - nlp.ubg)
    worst = int(np.argmax(violation)) if violation.size else 0
    iterations = stats.get("iterations", {})
    summary = {
        "status": stats.get("return_status", "unknown"),
        "success": bool(stats.get("success", False)),
        "iterations": int(stats.get("iter_count", 0)),
        "solve_time": solve_time,
        "build_time": build_time,
        "objective": float(result["f"]),
        "primal_infeasibility": float(iterations["inf_pr"][-1])
        if iterations.get("inf_pr")
        else np.nan,
        "dual_infeasibility": float(iterations["inf_du"][-1])
        if iterations.get("inf_du")
        else np.nan,
        "max_violation": float(violation[worst]) if violation.size else 0.0,
        "worst_violation": nlp.describe_row(worst, values["t"]) if violation.size else "",
        "n_variables": int(nlp.x.shape[0]),
        "n_constraints": int(nlp.g.shape[0]),
        "function_time": float(
            sum(
                stats.get(f"t_wall_{name}", 0.0)
                for name in ("nlp_f", "nlp_g", "nlp_grad_f", "nlp_jac_g", "nlp_hess_l")
            )
        ),
    }
    return to_solution(nlp, values, summary)


def to_solution(nlp: NLP, values: dict[str, Any], stats: dict[str, Any]) -> Solution:
    """Package unpacked NLP values as a :class:`Solution`."""
    problem = nlp.problem
    true_cones = {
        c: problem.robot.contacts[c].cone(1.0, None, problem.friction) for c in nlp.contacts
    }
    return Solution(
        robot=problem.robot.name,
        t=values["t"],
        q=values["q"],
        v=values["v"],
        a=values["a"],
        wrenches=values["wrenches"],
        active={c: nlp.active[i].copy() for i, c in enumerate(nlp.contacts)},
        tau=values["tau"],
        phase_durations=[float(d) for d in values["durations"]],
        phase_knots=[nlp.grid.phase_start_point(p) for p in range(nlp.grid.n_phases)],
        cones={c: _cone_dict(cone) for c, cone in nlp.cones.items()},
        true_cones={c: _cone_dict(cone) for c, cone in true_cones.items()},
        scheme=problem.scheme,
        dynamics=problem.dynamics,
        stats=stats,
        problem=problem.name,
        parameters=dict(problem.parameters),
        versions=versions(),
        keyframes=[
            {
                "t": float(values["t"][k]),
                "point": int(k),
                "q": values["q"][k].tolist(),
                "com": None
                if kf.com is None
                else [None if np.isnan(x) else float(x) for x in kf.com],
                "frames": {
                    name: [None if np.isnan(x) else float(x) for x in target.position]
                    for name, target in kf.frames.items()
                },
                "posture": kf.posture,  # as enforced (see NLP._independent_posture)
                "tolerance": kf.tolerance,
            }
            for kf, k in zip(nlp.keyframes, nlp.keyframe_points, strict=True)
        ],
        footholds={
            f"{s.contact}@{s.first}": values["footholds"][j].tolist()
            for j, s in enumerate(nlp.stances)
        },
    )


def _cone_dict(cone: Any) -> dict[str, Any]:
    return {
        "half_length": cone.half_length,
        "half_width": cone.half_width,
        "mu": cone.mu,
        "friction": cone.friction,
    }
