"""The live page's solves in a long-lived child process, which the page's server kills to cancel one.

The process solves the requests that come on its pipe one after another and keeps the last
:class:`~planner.solver.IpoptSolver`: a request whose NLP has the same structure
(:func:`planner.solver.structure`: the same variables, rows and block functions; moved targets,
μ, ``cwc_scale``, weights change only the NLP's parameters and bounds) is solved by that solver
(:meth:`~planner.solver.IpoptSolver.rebind`), so the derivative functions are not built again
(``nlpsol`` alone, in milliseconds, when the Ipopt options differ: a cold solve, then a warm one);
only the transcription is (about 0.1 s on ``talos_step`` in a process that has transcribed it
once). Another structure (knots, phases, free axes, keyframe kinds) gets a new
solver, and so does a request after the compiler has finished the blocks the kept solver interprets
(:meth:`~planner.solver.IpoptSolver.compiled_since`: the new one loads them compiled). Cancelling
a solve kills the process; the next request starts a new one, whose first
solve creates its solver again (warm in its start point all the same: the server sends the last
successful solution with every request).

Why a process and not a CasADi ``iteration_callback`` that returns nonzero (Ipopt's
``User_Requested_Stop``): a callback is asked only between Ipopt iterations, so it cannot stop
the transcription (before Ipopt starts) nor a long factorization; CasADi sends Ipopt's output to
the process-wide ``sys.stdout``, which the server's own threads share; and a killed process
leaves nothing half-done behind (``scripts/bench_live.py`` measures what the process costs).

Processes come from a ``forkserver`` that preloads this module and the session's (CasADi,
pinocchio, the catalogue, the viewer: about 2 s of imports done once, not once per process); one
BLAS thread each (:func:`planner.sweep.executor.limit_threads`). The process ignores SIGINT
(Ctrl-C reaches only the server, which ends it) and dies with the server, however the server ends
(even SIGKILL or SIGHUP): it waits on a pipe whose write end only the server holds
(:func:`planner.sweep.executor.die_with_parent`), and asks the kernel to kill it when its fork
server exits (``PR_SET_PDEATHSIG``). With no child left holding its pipes, the fork server sees
the server gone and exits too.

A request on the pipe is ``(name, Request, previous Solution or None)``. Messages back, per
request, in order: ``("stage", text)``, ``("iteration", Iteration)`` per Ipopt iteration, then
one of ``("done", Solution, start, solver)`` (``start``: ``"warm"`` or why it is ``"cold: ..."``;
``solver``: ``"kept"`` or ``"created"``), ``("error", kind, message, name)`` for a
:class:`~planner.errors.PlannerError`, ``("crash", text)`` for anything else (a bug: the server
prints it, the page gets one line).
"""

from __future__ import annotations

import contextlib
import ctypes
import multiprocessing
import multiprocessing.connection
import signal
import traceback
from typing import Any

from planner.api import transcribe
from planner.errors import PlannerError
from planner.live.controls import Request, build
from planner.solution import Solution
from planner.solver import IpoptSolver, Iteration, layout, warm_start_arguments
from planner.sweep.executor import die_with_parent, limit_threads

_PR_SET_PDEATHSIG = 1


def context() -> multiprocessing.context.BaseContext:
    """The fork server context whose children run :func:`serve`."""
    limit_threads()
    ctx = multiprocessing.get_context("forkserver")
    # each child runs the main module again (multiprocessing's preparation of a child, CPython
    # 3.11); what a main module importing the session imports is then loaded already (1.3 s per
    # solve otherwise, here)
    ctx.set_forkserver_preload([__name__, "planner.live.session"])  # until the fork server starts
    return ctx


def start_kind(previous: Solution | None, nlp_layout: str) -> str:
    """``"warm"`` when ``previous`` can start this NLP (same layout), else ``"cold: <why>"``."""
    if previous is None:
        return "cold: first solve"
    if not previous.solver_state:
        return "cold: no solver state"
    if previous.solver_state["layout"] != nlp_layout:
        return "cold: the NLP changed (knots, phases, free axes or keyframe kinds)"
    return "warm"


def serve(conn: multiprocessing.connection.Connection, watch: multiprocessing.connection.Connection) -> None:
    """Body of the solve process: solve each request that comes on ``conn`` (:func:`solve`), send
    its progress and outcome back on it; return when the server closes ``conn``, die when
    ``watch`` (the read end of a pipe only the server writes) reaches end of file."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    die_with_parent(watch)
    kept: IpoptSolver | None = None
    while True:
        try:
            name, request, previous = conn.recv()
        except (EOFError, OSError):
            return
        message, kept = solve(conn, name, request, previous, kept)
        try:
            conn.send(message)
        except OSError:  # the server is gone
            return


def solve(
    conn: multiprocessing.connection.Connection,
    name: str,
    request: Request,
    previous: Solution | None,
    kept: IpoptSolver | None,
) -> tuple[tuple[Any, ...], IpoptSolver | None]:
    """Build ``request`` of problem ``name``, transcribe, solve warm from ``previous`` when the
    layout allows, with ``kept`` when it takes the NLP (else a new solver); send the stages and
    iterations on ``conn``. Returns the outcome message and the solver to keep."""

    def progress(iteration: Iteration) -> None:
        conn.send(("iteration", iteration))

    message: tuple[Any, ...]
    try:
        problem = build(name, request)
        conn.send(("stage", "transcribing"))
        nlp = transcribe(problem)
        start = start_kind(previous, layout(nlp))
        warm = previous if start == "warm" else None
        x0, multipliers, options = warm_start_arguments(nlp, warm, None, request.ipopt)
        if kept is not None and not kept.compiled_since() and kept.takes(nlp):
            solver, made = kept.rebind(nlp, **options), "kept"
        else:
            conn.send(("stage", "creating the solver"))
            solver, made = IpoptSolver(nlp, verbose=False, on_iteration=progress, **options), "created"
        kept = solver
        conn.send(("stage", f"solving ({start})"))
        message = ("done", solver.solve(x0=x0, multipliers=multipliers), start, made)
    except PlannerError as exc:
        message = ("error", type(exc).__name__, str(exc), exc.name)
    except Exception:  # noqa: BLE001 - a bug: reported whole to the server, one line to the page
        message, kept = ("crash", traceback.format_exc()), None
    return message, kept
