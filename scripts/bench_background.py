"""Benchmark of the compiler's priority: what a CPU-bound job loses to a process beside it.

Times a CPU-bound foreground job (``--workers`` processes each running a fixed busy loop, as a
sweep's workers would; default: one per CPU) alone, then beside a busy competitor (a stand-in
for the compiler's gcc: a busy loop) started under each scheduling setup:

* ``setsid + nice 19``: a session of its own (what a detached process gets), nice 19;
* ``setsid + autogroup nice 19``: the same, and 19 written to ``/proc/self/autogroup``;
* ``setsid + SCHED_IDLE``: a session of its own, scheduling policy ``SCHED_IDLE``;
* ``same session + nice 19``: no new session (the caller's autogroup), nice 19;
* ``same session + SCHED_IDLE``.

With the kernel's autogroup scheduling (``/proc/sys/kernel/sched_autogroup_enabled``) every
session is a group of equal weight whatever its processes' nice values. Prints the median wall
time of ``--repeat`` runs per setup, its ratio to the job alone, and the cores the competitor
got meanwhile (its CPU time over the wall time: near 0 when its low priority holds). Timings
move with the machine's other load (printed); the competitor's cores much less.

    .venv/bin/python scripts/bench_background.py [--workers 2] [--work 3e7] [--repeat 3]
"""

from __future__ import annotations

import argparse
import contextlib
import os
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

BUSY = "import sys\nn = int(float(sys.argv[1]))\nwhile n: n -= 1\n"
FOREVER = "while True: pass\n"


def _autogroup_nice() -> None:
    with contextlib.suppress(OSError):
        Path("/proc/self/autogroup").write_text("19")


def _idle() -> None:
    os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))


SETUPS: dict[str, Callable[[], None]] = {
    "setsid + nice 19": lambda: (os.setsid(), os.nice(19)),
    "setsid + autogroup nice 19": lambda: (os.setsid(), os.nice(19), _autogroup_nice()),
    "setsid + SCHED_IDLE": lambda: (os.setsid(), _idle()),
    "setsid + autogroup 19 + SCHED_IDLE": lambda: (os.setsid(), os.nice(19), _autogroup_nice(), _idle()),
    "same session + nice 19": lambda: os.nice(19),
    "same session + SCHED_IDLE": _idle,
}


def foreground(workers: int, work: float) -> float:
    """Wall time (s) of ``workers`` processes each counting down from ``work``."""
    start = time.perf_counter()
    jobs = [subprocess.Popen([sys.executable, "-c", BUSY, str(work)]) for _ in range(workers)]
    for job in jobs:
        job.wait()
    return time.perf_counter() - start


def _cpu(pid: int) -> float:
    """CPU time (s) of process ``pid`` so far (user + system, from ``/proc/PID/stat``)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def with_competitor(setup: Callable[[], None] | None, workers: int, work: float) -> tuple[float, float]:
    """Wall time (s) of the foreground job and the CPU time (s) the competitor got meanwhile."""
    if setup is None:
        return foreground(workers, work), 0.0
    competitor = subprocess.Popen([sys.executable, "-c", FOREVER], preexec_fn=setup)  # noqa: PLW1509
    try:
        time.sleep(0.2)
        before = _cpu(competitor.pid)
        wall = foreground(workers, work)
        return wall, _cpu(competitor.pid) - before
    finally:
        competitor.kill()
        competitor.wait()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--work", type=float, default=3e7, help="busy-loop count per worker")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    autogroup = Path("/proc/sys/kernel/sched_autogroup_enabled")
    enabled = autogroup.read_text().strip() if autogroup.exists() else "absent"
    print(f"sched_autogroup_enabled: {enabled}; {os.cpu_count()} CPUs; {args.workers} foreground workers; "
          f"load average at start: {os.getloadavg()[0]:.2f}")  # fmt: skip
    rows = [("alone", None), *SETUPS.items()]
    times: dict[str, list[float]] = {name: [] for name, _ in rows}
    shares: dict[str, list[float]] = {name: [] for name, _ in rows}
    for _ in range(args.repeat):  # interleaved, so that a change of the machine's load hits every setup
        for name, setup in rows:
            wall, cpu = with_competitor(setup, args.workers, args.work)
            times[name].append(wall)
            shares[name].append(cpu / wall)
    alone = statistics.median(times["alone"])
    print(f"{'competitor':36s} {'median s':>9s} {'x alone':>8s} {'its cores':>9s}  runs (s)")
    for name, _ in rows:
        median = statistics.median(times[name])
        runs = " ".join(f"{t:.2f}" for t in times[name])
        share = statistics.median(shares[name])
        print(f"{name:36s} {median:9.2f} {median / alone:8.2f} {share:9.2f}  {runs}")
    print(f"load average at end: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
