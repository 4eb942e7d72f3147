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

from planner.sweep.case import run_case
from planner.sweep.executor import check_scheduler, open_executor, supervise
from planner.sweep.progress import Progress, summarize
from planner.sweep.spec import SweepSpec
from planner.sweep.store import Store


@dataclass
class SweepReport:
    """What a sweep left in its directory for its cases (rows in case order)."""

    directory: Path
    rows: list[dict[str, Any]]
    ran: int
    elapsed: float
    varied: list[str]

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
        Whether to show the progress bar, and where (default: ``sys.stderr``).

    A ``KeyboardInterrupt`` stops the workers and propagates; every case finished before it
    is in the store, and running the same sweep again resumes. The local pool spawns its
    workers, so a script calling this needs the ``if __name__ == "__main__":`` guard.
    """
    check_scheduler(scheduler)
    if timeout is not None and not timeout > 0:
        raise ValueError(f"--timeout must be a positive number of seconds, got {timeout!r}")
    if workers is not None and workers < 1:
        raise ValueError(f"--workers must be >= 1, got {workers}")
    try:
        pickle.dumps(case_fn)
    except (pickle.PicklingError, AttributeError, TypeError) as exc:
        raise ValueError(f"the case function must be a top-level function: {exc}") from None
    cases = spec.cases()
    executor_name = scheduler or f"local pool ({workers or 'cpu count'} workers)"
    store = Store.open(out, spec, {"last_run": {"executor": executor_name, "timeout": timeout}})
    todo = [case for case in cases if not store.finished(case.id, retry_failed)]
    start = time.perf_counter()
    stream = stream or sys.stderr
    bar = Progress(len(todo), stream) if progress else None
    done = 0
    if todo:
        size = min(workers or os.cpu_count() or 1, len(todo))
        try:
            with open_executor(size, scheduler) as executor:
                futures = {
                    executor.submit(supervise, case_fn, spec.problem, case.params, case.ipopt, timeout): case
                    for case in todo
                }
                for future in cf.as_completed(futures):
                    row = store.record(futures[future], _result(future))
                    done += 1
                    if bar:
                        bar.update(row)
        except KeyboardInterrupt:
            if bar:
                bar.close()
                print(
                    f"interrupted: {done} of {len(todo)} cases finished and stored in {out}; "
                    "run the same command again to resume",
                    file=stream,
                )
            raise
    if bar:
        bar.close()
    rows = [store.rows[case.id] for case in cases]
    return SweepReport(Path(out), rows, done, time.perf_counter() - start, spec.varied)


def _result(future: cf.Future) -> dict[str, Any]:
    """The supervisor's dict, or a crash record if the worker running the case was lost.

    A broken local pool (its processes could not start or were killed from outside) is no
    case's fault: it stops the sweep rather than marking every remaining case as crashed.
    """
    try:
        return future.result()
    except cf.BrokenExecutor as exc:
        raise RuntimeError(
            f"the worker pool broke ({exc}); finished cases are stored, rerun to resume"
        ) from exc
    except Exception as exc:
        return {"outcome": "crashed", "reason": f"crashed (worker lost: {type(exc).__name__}: {exc})"}
