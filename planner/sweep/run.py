"""The sweep loop: skip finished cases, submit the rest, store each result as it arrives."""

from __future__ import annotations

import concurrent.futures as cf
import os
import pickle
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

from planner import checks
from planner.errors import DiskFullError, SweepError
from planner.files import size_text
from planner.sweep.case import run_case
from planner.sweep.executor import check_scheduler, open_executor, sigterm_as_exit, supervise
from planner.sweep.progress import Progress, plan, summarize
from planner.sweep.spec import Case, SweepSpec
from planner.sweep.store import Store, check_out, locked

TICK = 0.5  # s between redraws of the progress bar while cases run


@dataclass
class SweepReport:
    """What a sweep left in its directory for its cases (rows in case order)."""

    directory: Path
    rows: list[dict[str, Any]]
    ran: int
    elapsed: float
    varied: list[str]
    repaired: list[str]

    @property
    def ok(self) -> bool:
        """Whether every case is solved."""
        return all(row["outcome"] == "solved" for row in self.rows)

    def summary(self) -> str:
        return summarize(self.rows, self.varied, self.ran, self.elapsed)


def run_sweep(
    spec: SweepSpec,
    out: str | os.PathLike,
    workers: int | None = None,
    scheduler: str | None = None,
    timeout: float | None = None,
    retry_failed: bool = False,
    case_fn: Callable[[str, dict, dict], dict[str, Any]] = run_case,
    progress: bool = True,
    stream: TextIO | None = None,
    repair: bool = False,
    wait: bool = False,
) -> SweepReport:
    """Run the cases of ``spec`` not yet finished in ``out`` and return the report.

    Parameters
    ----------
    workers:
        Local pool size (default: the number of CPUs, at most the number of cases to run);
        ignored with a Dask ``scheduler`` (``"local:N"`` or ``"tcp://host:port"``).
    timeout:
        Wall-time limit of one case (s), from its process's start to its result.
    retry_failed:
        Run again the cases whose stored outcome is not ``solved``.
    case_fn:
        The top-level function that runs a case (see :mod:`planner.sweep.case`).
    progress, stream:
        Whether to say the plan (:func:`planner.sweep.progress.plan`: the cases, how many run,
        an estimate of the time) and show the progress bar, and where (default: ``sys.stderr``).
        The bar is drawn at once and redrawn every :data:`TICK` seconds on a terminal (elapsed time, cases
        running), else one line per finished case.
    repair:
        Drop the bad rows of a corrupt ``results.csv`` (their cases run again) and rebuild a
        corrupt manifest, instead of raising ``SweepError``; the report lists what was done.
    wait:
        If another sweep holds ``out``, wait for it to end instead of raising ``SweepError``.

    ``out`` is checked (a writable directory, not locked by another sweep, a valid store)
    before any case runs, and locked until the end. A ``KeyboardInterrupt`` or a SIGTERM
    (``SystemExit(143)``) stops the cases and propagates; every case finished before it is
    in the store, and running the same sweep again resumes. The case processes' fork server
    imports the calling script, so a script calling this needs the ``if __name__ ==
    "__main__":`` guard.
    """
    check_scheduler(scheduler)
    if timeout is not None:
        timeout = checks.positive("--timeout", timeout, SweepError, note="seconds")
    if workers is not None:
        workers = checks.integer("--workers", workers, SweepError, 1)
    try:
        pickle.dumps(case_fn)
    except (pickle.PicklingError, AttributeError, TypeError) as exc:
        raise SweepError(f"the case function must be a top-level function: {exc}", name="case_fn") from None
    cases = spec.cases()
    executor_name = scheduler or f"local pool ({workers or 'cpu count'} workers)"
    stream = stream or sys.stderr
    directory = check_out(out)
    with locked(directory, wait, stream), sigterm_as_exit():
        store = Store.open(
            directory, spec, {"last_run": {"executor": executor_name, "timeout": timeout}}, repair=repair
        )
        for line in store.repaired:
            print(f"repaired {directory}: {line}", file=stream)
        todo = [case for case in cases if not store.finished(case.id, retry_failed)]
        if progress:
            slots = None if scheduler else min(workers or os.cpu_count() or 1, max(len(todo), 1))
            times = [row.get("wall_time") for row in store.rows.values()]
            print(f"planner sweep {spec.problem}: {plan(len(cases), len(todo), slots, times)}", file=stream,
                  flush=True)  # fmt: skip
        start = time.perf_counter()
        done = _run(store, todo, spec, workers, scheduler, timeout, case_fn, progress, stream)
    rows = [store.rows[case.id] for case in cases]
    return SweepReport(directory, rows, done, time.perf_counter() - start, spec.varied, store.repaired)


def _run(
    store: Store, todo: list, spec: SweepSpec, workers: int | None, scheduler: str | None,
    timeout: float | None, case_fn: Callable, progress: bool, stream: TextIO,
) -> int:  # fmt: skip
    """Run the cases ``todo``, storing each result as it arrives; returns how many finished."""
    bar = Progress(len(todo), stream) if progress else None
    done = 0
    try:
        if todo:
            size = min(workers or os.cpu_count() or 1, len(todo))
            with open_executor(size, scheduler) as (executor, slots):
                pending = {
                    executor.submit(supervise, case_fn, spec.problem, case.params, case.ipopt, timeout): case
                    for case in todo
                }
                cases = dict(pending)
                if bar:
                    bar.tick(min(len(pending), slots))
                while pending:
                    finished, pending = cf.wait(pending, timeout=TICK, return_when=cf.FIRST_COMPLETED)
                    unsaved = []
                    for future in finished:
                        result = _result(future)
                        try:
                            row = store.record(cases[future], result)
                        except DiskFullError as exc:
                            unsaved.append((cases[future], result, exc))
                            continue
                        done += 1
                        if bar:
                            bar.update(row, min(len(pending), slots))
                    if unsaved:  # leaving the executor stops the other cases
                        raise _disk_full(store, spec, unsaved)
                    if bar and not finished:
                        bar.tick(min(len(pending), slots))
    except DiskFullError:
        if bar:
            bar.close()
        raise
    except (KeyboardInterrupt, SystemExit):
        if bar:
            bar.close()
            print(
                f"interrupted: {done} of {len(todo)} cases finished and stored in {store.directory}; "
                "run the same command again to resume",
                file=stream,
            )
        raise
    if bar:
        bar.close()
    return done


def _disk_full(
    store: Store, spec: SweepSpec, unsaved: list[tuple[Case, dict, DiskFullError]]
) -> DiskFullError:
    """The error that stops a sweep whose store is full: what was not saved, what is, what to free."""
    lost = "; ".join(
        f"case {case.id} ({', '.join(f'{k}={case.columns.get(k)}' for k in spec.varied)}): "
        f"{result.get('outcome')}" + (f", objective {result['objective']:.6g}"
                                      if isinstance(result.get("objective"), float) else "")
        for case, result, _ in unsaved
    )  # fmt: skip
    need = max(len(result.get("solution") or b"") for _, result, _ in unsaved)
    size = f"a case's solution takes about {size_text(need)}; " if need else ""
    first = unsaved[0][2]
    return DiskFullError(
        f"the disk of {store.directory} is full, so the sweep stopped: {first}. Not saved (they run "
        f"again on the next run): {lost}. The {len(store.rows)} cases in the store are intact. Free "
        f"space on that file system ({size}sweeps and results you no longer need; `du -sh "
        f"{store.directory / 'cases'}` is what this sweep holds), then run the same command again "
        "to resume.",
        name=first.name, value=first.value,
    )  # fmt: skip


def _result(future: cf.Future) -> dict[str, Any]:
    """The supervisor's dict, or a crash record if the worker running the case was lost (Dask)."""
    try:
        return future.result()
    except Exception as exc:
        return {"outcome": "crashed", "reason": f"crashed (worker lost: {type(exc).__name__}: {exc})"}
