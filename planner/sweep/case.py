"""Case functions: what runs in a case's own process.

A case function is a top-level (picklable) function ``fn(problem, params, ipopt) -> dict``
that builds and solves one case and returns its results as plain data: ``success`` and
``status`` (required), optionally ``iterations``, ``objective``, ``solve_time``,
``build_time`` (the solution's ``stats["build_time"]``, s), ``cpu_time`` (CPU seconds of
build + solve: less than their wall time when the case waited for a core),
``max_violation``, ``total_duration``, ``phase_durations``,
``margin_<contact>`` (:meth:`~planner.solution.Solution.cwc_margins`), and ``solution``
(the bytes of the saved :class:`~planner.solution.Solution` file, which the sweep writes to
its store, so workers need no shared file system). Exceptions it raises are recorded as the case's error.

:func:`run_case` is the real one; :func:`noop_case` solves nothing and serves to measure
what the executors cost per case. Tests and benchmarks pass their own.

This module is preloaded by the case processes' fork server, so its imports (CasADi,
pinocchio, the problem catalogue) are paid once per worker, not once per case.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path
from typing import Any

import problems
from planner import solver
from planner.nlp import NLP


def run_case(problem: str, params: dict[str, Any], ipopt: dict[str, Any]) -> dict[str, Any]:
    """Build ``problem`` with ``params``, solve it with the Ipopt options ``ipopt``, summarize."""
    cpu = time.process_time()
    solution = solver.solve_nlp(NLP(problems.build(problem, **params)), verbose=False, **ipopt)
    cpu = time.process_time() - cpu
    stats = solution.stats
    margins = {f"margin_{contact}": margin for contact, margin in solution.cwc_margins().items()}
    with tempfile.TemporaryDirectory() as tmp:
        data = solution.save(Path(tmp) / "case.npz").read_bytes()
    return {
        "success": solution.success,
        "status": stats["status"],
        "iterations": stats["iterations"],
        "objective": stats["objective"],
        "solve_time": stats["solve_time"],
        "build_time": stats["build_time"],
        "cpu_time": cpu,
        "max_violation": stats["max_violation"],
        "total_duration": solution.duration,
        "phase_durations": list(solution.phase_durations),
        **margins,
        "solution": data,
    }


def noop_case(problem: str, params: dict[str, Any], ipopt: dict[str, Any]) -> dict[str, Any]:
    """A case that builds and solves nothing and succeeds: the executors' overhead alone."""
    return {"success": True, "status": "noop", "iterations": 0, "objective": 0.0}
