"""One solve of the live page in a child process, which the page's server kills to cancel it.

Why a child process and not a CasADi ``iteration_callback`` that returns nonzero (Ipopt's
``User_Requested_Stop``): a callback is asked only between Ipopt iterations, so it cannot stop
the transcription (about 1 s on ``talos_step``, before Ipopt starts) nor a long factorization;
CasADi sends Ipopt's output to the process-wide ``sys.stdout``, which the server's own threads
share; and a killed process leaves nothing half-done behind. The cost: the problem is rebuilt and
transcribed in the child (as a callback solve would have to do for a changed target anyway), the
warm-start state is pickled to it, and the result back (``scripts/bench_live.py`` measures it).

Children come from a ``forkserver`` that preloads this module and the session's (CasADi,
pinocchio, the catalogue, the viewer: about 2 s of imports done once, not once per solve); one
BLAS thread each (:func:`planner.sweep.executor.limit_threads`). A child ignores SIGINT (Ctrl-C
reaches only the server, which ends it) and dies with the server, however the server ends (even
SIGKILL or SIGHUP): it waits on a pipe whose write end only the server holds
(:func:`planner.sweep.executor.die_with_parent`), and asks the kernel to kill it when its fork
server exits (``PR_SET_PDEATHSIG``). With no child left holding its pipes, the fork server sees
the server gone and exits too.

Messages on the pipe, in order: ``("stage", text)``, ``("iteration", Iteration)`` per Ipopt
iteration, then one of ``("done", Solution, start)`` (``start``: ``"warm"`` or why it is
``"cold: ..."``), ``("error", kind, message, name)`` for a :class:`~planner.errors.PlannerError`,
``("crash", text)`` for anything else (a bug: the server prints it, the page gets one line).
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
from planner.solver import Iteration, layout, solve_nlp
from planner.sweep.executor import die_with_parent, limit_threads

_PR_SET_PDEATHSIG = 1


def context() -> multiprocessing.context.BaseContext:
    """The fork server context whose children run :func:`run`."""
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


def run(
    conn: multiprocessing.connection.Connection,
    watch: multiprocessing.connection.Connection,
    name: str,
    request: Request,
    previous: Solution | None,
) -> None:
    """Body of a solve process: build ``request`` of problem ``name``, transcribe, solve warm from
    ``previous`` when the layout allows, send progress and the outcome on ``conn``; die when
    ``watch`` (the read end of a pipe only the server writes) reaches end of file."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    die_with_parent(watch)
    message: tuple[Any, ...]
    try:
        problem = build(name, request)
        conn.send(("stage", "transcribing"))
        nlp = transcribe(problem)
        start = start_kind(previous, layout(nlp))
        conn.send(("stage", f"solving ({start})"))

        def progress(iteration: Iteration) -> None:
            conn.send(("iteration", iteration))

        warm = previous if start == "warm" else None
        solution = solve_nlp(nlp, verbose=False, warm_start=warm, on_iteration=progress, **request.ipopt)
        message = ("done", solution, start)
    except PlannerError as exc:
        message = ("error", type(exc).__name__, str(exc), exc.name)
    except Exception:  # noqa: BLE001 - a bug: reported whole to the server, one line to the page
        message = ("crash", traceback.format_exc())
    with contextlib.suppress(BrokenPipeError):  # cancelled meanwhile: nobody listens
        conn.send(message)
    conn.close()
