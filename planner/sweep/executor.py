"""Where cases run: one supervised child process per case, started by a local pool or Dask.

Two layers, one code path:

1. **Executors.** :func:`open_executor` gives a ``concurrent.futures.Executor`` and its number
   of slots: by default a local pool of ``workers`` threads in the sweep's own process, each
   supervising one case process at a time, or Dask distributed through
   ``Client.get_executor()`` (``tcp://host:port`` of a running scheduler, or ``local:N`` for a
   ``LocalCluster`` of N one-thread worker processes on 127.0.0.1, without a dashboard). Both
   return ``concurrent.futures`` futures, so the sweep loop does not know which one it has.
2. **Supervision.** Each submitted task is :func:`supervise`, which starts the case in a
   child process, waits for its result, its exit or the timeout, and always *returns* a plain
   dict with an ``outcome``:

   - ``solved`` / ``not_converged``: the case function returned (Ipopt's status says which);
   - ``error``: it raised (``reason`` is ``"ValueError: ..."``);
   - ``timeout``: it ran longer than ``timeout`` seconds and was killed (SIGKILL);
   - ``crashed``: the child ended without a result (``"crashed (signal 9)"``,
     ``"crashed (exit code 3)"``: a segfault, ``os._exit``, the OOM killer, a ``kill -9``).

   A case can only kill or hang its own child; the pool goes on with the next case.

Children come from a ``forkserver`` that preloads :mod:`planner.sweep.case` and the case
function's module, so CasADi, pinocchio and the catalogue are imported once (per process
that supervises: the sweep's own, or each Dask worker) instead of once per case.

Threads: the BLAS/OpenMP thread counts are set to 1 in the environment before that fork
server starts, hence before NumPy or CasADi load in any process that solves: one Ipopt per
process, no oversubscription. The environment is what reaches CasADi's bundled OpenBLAS
(``libcasadi-tp-openblas``, which MUMPS uses and threadpoolctl does not recognise); its
thread count changes MUMPS's arithmetic and so Ipopt's path, so a case matches a direct
solve run with one thread there too (``OPENBLAS_NUM_THREADS=1 planner solve ...``). The
local pool restores the sweep process's own environment when it closes.

Ending: case processes ignore SIGINT, so Ctrl-C reaches only the sweep's loop. On leaving
:func:`open_executor` by any exception (Ctrl-C, SIGTERM turned into ``SystemExit`` by the
loop) queued cases are cancelled and running ones killed, with further Ctrl-C ignored until
that is done; on Dask, whose running tasks cannot be cancelled, every worker is told to kill
its case processes (:func:`stop_running_cases`). If the sweep's process is killed outright
(SIGKILL), its fork server sees its end (a pipe closes) and exits, and every case process
asked the kernel (``PR_SET_PDEATHSIG``, Linux) to be killed when its fork server exits.

Dask workers start as daemon processes, which ``multiprocessing`` forbids to have children:
``local:N`` starts them with ``distributed.worker.daemon = False``; the workers of an
external cluster must be started so too (``DASK_DISTRIBUTED__WORKER__DAEMON=False dask
worker ...``), which :func:`open_executor` checks before any case runs. They also need this
package installed (the same environment): tasks refer to :func:`supervise` and the case
function by name.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import ctypes
import logging
import multiprocessing
import multiprocessing.connection
import multiprocessing.forkserver
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from multiprocessing.connection import wait
from typing import Any

from planner.errors import SweepError
from planner.extras import require

THREAD_VARIABLES = (
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
    "BLIS_NUM_THREADS",
    "VECLIB_MAXIMUM_THREADS",
    "NUMEXPR_NUM_THREADS",
)
PRELOAD = ["planner.sweep.case"]
EXIT_GRACE = 10.0  # s a case process may take to exit after sending its result
START_ATTEMPTS = 5  # starts of a case process tried before its case is recorded as crashed
_PR_SET_PDEATHSIG = 1
LOCALHOST = "127.0.0.1"
_RUNNING: set[multiprocessing.process.BaseProcess] = set()  # case processes of this process
_RUNNING_LOCK = threading.Lock()  # guards _RUNNING and the starts of case processes
_STOPPING = threading.Event()  # set while the local pool stops: no new case process starts


def check_scheduler(scheduler: str | None) -> None:
    """Raise ``SweepError`` unless ``scheduler`` is None, ``local:N`` or a Dask address, and
    ``MissingExtraError`` for a scheduler without Dask installed (the extra ``sweep``)."""
    if scheduler is None:
        return
    kind, _, count = scheduler.partition(":")
    if "://" not in scheduler and (kind != "local" or not count.isdigit() or int(count) < 1):
        raise SweepError(
            f"--scheduler {scheduler!r}: expected local:N (N >= 1 workers) or a Dask scheduler "
            "address such as tcp://host:8786",
            name="scheduler", value=scheduler,
        )  # fmt: skip
    require("sweep", "planner sweep --scheduler (Dask)")


@contextlib.contextmanager
def open_executor(workers: int, scheduler: str | None = None) -> Iterator[tuple[cf.Executor, int]]:
    """A local pool of ``workers`` supervising threads, or a Dask executor for ``scheduler``.

    Yields the executor and its number of slots (cases it runs at once). On leaving by an
    exception (such as ``KeyboardInterrupt``), queued cases are cancelled and running ones
    killed before the exception goes on.
    """
    check_scheduler(scheduler)
    if scheduler is None:
        with _thread_environment():
            _STOPPING.clear()
            pool = cf.ThreadPoolExecutor(workers, thread_name_prefix="sweep-supervisor")
            try:
                yield pool, workers
            except BaseException:
                with _uninterrupted():
                    _STOPPING.set()
                    pool.shutdown(wait=False, cancel_futures=True)
                    stop_running_cases()
                raise
            finally:
                with _uninterrupted():
                    pool.shutdown(wait=True)
                    _stop_fork_server()
        return
    import dask
    from distributed import Client, LocalCluster

    with contextlib.ExitStack() as stack:
        if scheduler.startswith("local:"):
            # for the cluster's lifetime: a nanny restarting a lost worker reads it again
            stack.enter_context(dask.config.set({"distributed.worker.daemon": False}))
            address = stack.enter_context(
                LocalCluster(
                    n_workers=int(scheduler.split(":")[1]),
                    threads_per_worker=1,
                    processes=True,
                    host=LOCALHOST,
                    dashboard_address=None,
                    worker_dashboard_address=None,
                    silence_logs=logging.ERROR,
                )
            )
        else:
            address = scheduler
        try:
            client = stack.enter_context(Client(address))
        except OSError as exc:
            raise SweepError(f"cannot reach the Dask scheduler at {scheduler}: {exc}", name="scheduler",
                             value=scheduler) from None  # fmt: skip
        if scheduler.startswith("local:"):
            client.run(_ignore_interrupts)  # our cluster: Ctrl-C is the sweep loop's to handle
        daemons = [w for w, daemon in client.run(_is_daemon).items() if daemon]
        if daemons:
            raise SweepError(
                f"Dask workers {', '.join(daemons)} are daemon processes, which cannot start a "
                "process per case: start them with DASK_DISTRIBUTED__WORKER__DAEMON=False",
                name="scheduler", value=scheduler,
            )  # fmt: skip
        executor = client.get_executor(pure=False)
        try:
            yield executor, max(sum(client.nthreads().values()), 1)
        except BaseException:
            with _uninterrupted():
                executor.shutdown(wait=False)  # cancels the futures, but cannot stop a running task:
                with contextlib.suppress(Exception):
                    client.run(stop_running_cases)  # so kill its case process
            raise


def supervise(
    case_fn: Callable[[str, dict, dict], dict[str, Any]],
    problem: str,
    params: dict[str, Any],
    ipopt: dict[str, Any],
    timeout: float | None = None,
) -> dict[str, Any]:
    """Run ``case_fn(problem, params, ipopt)`` in a child process; never raises for the case.

    Returns the case function's dict plus ``outcome``, ``reason`` and ``wall_time`` (s, from
    the child's start to its result or its end).
    """
    context = _case_context(case_fn)
    receiver, sender = context.Pipe(duplex=False)
    watch, alive = context.Pipe(duplex=False)  # the child ends when ``alive`` closes (see _child_main)
    child = None
    with _RUNNING_LOCK:
        try:
            if not _STOPPING.is_set():
                child = _start(context, (sender, watch, case_fn, problem, params, ipopt))
                _RUNNING.add(child)
        finally:
            if child is None:  # not started (stopping) or could not start
                for end in (receiver, sender, watch, alive):
                    end.close()
    if child is None:
        return {"outcome": "crashed", "reason": "crashed (not started: the sweep is stopping)"}
    sender.close()
    watch.close()
    start = time.perf_counter()
    try:
        ready = wait([receiver, child.sentinel], timeout)
        wall_time = time.perf_counter() - start
        if not ready:
            return {"outcome": "timeout", "reason": f"timeout after {timeout:g} s", "wall_time": wall_time}
        try:
            result = receiver.recv() if receiver.poll() else None
        except EOFError:
            result = None
        child.join(EXIT_GRACE)  # a child that hangs on its way out is killed below
        if result is None:
            code = child.exitcode
            how = "no result" if code is None else f"signal {-code}" if code < 0 else f"exit code {code}"
            return {"outcome": "crashed", "reason": f"crashed ({how})", "wall_time": wall_time}
        result["wall_time"] = wall_time
        if "outcome" not in result:
            solved = bool(result.get("success"))
            result["outcome"] = "solved" if solved else "not_converged"
            result["reason"] = "" if solved else str(result.get("status", ""))
        return result
    finally:
        with _RUNNING_LOCK:
            _RUNNING.discard(child)
        if child.is_alive():
            child.kill()
            child.join()
        receiver.close()
        alive.close()


def _start(context: multiprocessing.context.BaseContext, args: tuple) -> multiprocessing.process.BaseProcess:
    """Start a case process; retried while a fork server that was killed is being replaced.

    (Until the dead server is reaped, ``multiprocessing`` takes it for alive and the start
    fails with ``ConnectionRefusedError`` or ``EOFError``; the next start launches a new one.)
    """
    attempt = 1
    while True:
        child = context.Process(target=_child_main, args=args)
        try:
            child.start()
            return child
        except (OSError, EOFError):
            if attempt == START_ATTEMPTS:
                raise
            time.sleep(0.2 * attempt)
            attempt += 1


def stop_running_cases() -> int:
    """Kill the case processes this worker's supervisors run; returns how many.

    What an interrupted sweep runs on every Dask worker (``client.run``), whose running
    tasks would otherwise go on to their end.
    """
    with _RUNNING_LOCK:
        running = list(_RUNNING)
        for child in running:
            with contextlib.suppress(OSError, ValueError):  # already reaped
                child.kill()
    return len(running)


def limit_threads() -> None:
    """One BLAS/OpenMP thread in this process's environment (inherited by its children)."""
    for name in THREAD_VARIABLES:
        os.environ[name] = "1"


@contextlib.contextmanager
def sigterm_as_exit() -> Iterator[None]:
    """In the main thread, turn SIGTERM into ``SystemExit(143)`` for the block, so a
    terminated sweep stops its cases on the way out as on Ctrl-C."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _exit_on_signal)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _exit_on_signal(signum: int, frame: Any) -> None:
    raise SystemExit(128 + signum)


@contextlib.contextmanager
def _thread_environment() -> Iterator[None]:
    """:func:`limit_threads` for the block, then this process's own variables again (and its
    ``PYTHONPATH``, which :func:`_case_context` sets)."""
    saved = {name: os.environ.get(name) for name in (*THREAD_VARIABLES, "PYTHONPATH")}
    limit_threads()
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def _stop_fork_server() -> None:
    """End this process's fork server (once its case processes are gone), so none outlives
    the sweep and the next sweep's server preloads that sweep's case function."""
    server = getattr(multiprocessing.forkserver, "_forkserver", None)
    stop = getattr(server, "_stop", None)  # CPython's own (3.8+), for its tests; absent: keep it
    if stop is not None:
        stop()


@contextlib.contextmanager
def _uninterrupted() -> Iterator[None]:
    """Ignore SIGINT during the block (stopping a sweep) when in the main thread."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _case_context(case_fn: Callable) -> multiprocessing.context.BaseContext:
    """The fork server context, preloading the planner and the case function's module."""
    context = multiprocessing.get_context("forkserver")
    limit_threads()
    module = getattr(getattr(case_fn, "func", case_fn), "__module__", "")  # func: a partial's
    preload = PRELOAD + ([module] if module not in PRELOAD and not module.startswith("__") else [])
    # The fork server preloads by name but ignores the sys.path it is given (CPython 3.11):
    # hand this process's path over in the environment, so a case function's module is found.
    os.environ["PYTHONPATH"] = os.pathsep.join(path for path in sys.path if path)
    context.set_forkserver_preload(preload)  # has effect until the fork server starts
    return context


def _child_main(sender, watch, case_fn, problem: str, params: dict, ipopt: dict) -> None:
    """Body of a case process: run the case, send its result or its error, exit.

    It dies with whoever started it: a thread waits on ``watch``, a pipe whose other end only
    the supervisor holds, and kills this process when it reads EOF (the supervisor closed it
    or died, even by SIGKILL); and the kernel kills it if its fork server dies
    (``PR_SET_PDEATHSIG``, Linux).
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    die_with_parent(watch)
    try:
        result = case_fn(problem, params, ipopt)
    except Exception as exc:
        result = {"outcome": "error", "reason": f"{type(exc).__name__}: {exc}"}
    with contextlib.suppress(BrokenPipeError):  # the supervisor is gone: nobody to tell
        sender.send(result)
    sender.close()


def die_with_parent(watch: multiprocessing.connection.Connection) -> None:
    """Kill this process (SIGKILL) when ``watch`` reaches end of file: a thread waits on it, the
    read end of a pipe whose write end only the parent holds, so EOF comes when the parent
    closes it or dies, however it dies (even by SIGKILL, with no exit handler run)."""

    def wait() -> None:
        with contextlib.suppress(EOFError, OSError):
            watch.recv_bytes()  # nothing is ever sent: returns at EOF
        os.kill(os.getpid(), signal.SIGKILL)

    threading.Thread(target=wait, name="die-with-parent", daemon=True).start()


def _ignore_interrupts() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _is_daemon() -> bool:
    return multiprocessing.current_process().daemon
