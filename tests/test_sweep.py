"""Parameter sweeps: the table matches direct solves, local pool and Dask agree, failures of
every kind are recorded without stopping the sweep, reruns resume, Ctrl-C keeps the store
consistent, bad input fails before any solve, and the plots are written.

Real solves are few (talos_sway with 3 knots per phase: two for the pool, two for Dask, two
direct, one that stops at max_iter); the other cases run injected case functions
(:func:`scenario_case`, :func:`counting_case`) through the same executors.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import io
import json
import os
import re
import shutil
import signal
import statistics
import subprocess
import sys
import textwrap
import time
import tracemalloc
from pathlib import Path

import casadi
import matplotlib.image
import pytest

import planner
import problems
from planner import Solution
from planner.cli import main
from planner.errors import SweepError
from planner.sweep import make_spec, noop_case, parse_grid, read_manifest, read_results, run_case, run_sweep
from planner.sweep.executor import open_executor, supervise
from planner.sweep.plots import plot_sweep
from planner.sweep.progress import clock, plan
from planner.sweep.spec import MAX_CASES

PROBLEM = "talos_sway"
FIXED = {"knots": 3}
GRID = ["mu=0.6,0.8"]
TESTS = Path(__file__).parent


# ---------------------------------------------------------------- injected case functions
def counting_case(counter: str, problem: str, params: dict, ipopt: dict) -> dict:
    """A successful no-op that appends a line to ``counter`` (bind it with functools.partial)."""
    with open(counter, "a") as f:
        f.write(f"{params}\n")
    return noop_case(problem, params, ipopt)


def marked_case(marks: str, problem: str, params: dict, ipopt: dict) -> dict:
    """Sleep ``params["duration"]`` s after creating ``marks/<pid>`` (bind with a partial)."""
    Path(marks, str(os.getpid())).touch()
    time.sleep(params["duration"])
    return noop_case(problem, params, ipopt)


def calls(counter: Path) -> int:
    return len(counter.read_text().splitlines()) if counter.exists() else 0


def scenario_case(problem: str, params: dict, ipopt: dict) -> dict:
    """What a case does is chosen by its ``sway`` value (see SCENARIOS)."""
    kind = SCENARIOS[params["sway"]]
    if kind == "kill":
        os.kill(os.getpid(), signal.SIGKILL)
    if kind == "exit":
        os._exit(3)
    if kind == "build_error":
        return run_case(problem, {**params, "knots": 0}, ipopt)  # a real build() that raises
    if kind == "not_converged":
        return run_case(problem, params, {**ipopt, "max_iter": 2})  # a real solve that stops
    if kind == "real":
        return run_case(problem, params, ipopt)
    if kind == "sleep":
        time.sleep(params["duration"])
    return noop_case(problem, params, ipopt)


SCENARIOS = {
    0.01: "ok",
    0.02: "kill",
    0.03: "exit",
    0.04: "build_error",
    0.05: "not_converged",
    0.06: "real",
    0.07: "sleep",
}


# ---------------------------------------------------------------- sweeps shared by the tests
@pytest.fixture(scope="module")
def pool_dir(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("pool")
    run_sweep(make_spec(PROBLEM, grid=GRID, fixed=FIXED), out, workers=2, progress=False)
    return out


@pytest.fixture(scope="module")
def direct() -> dict[float, Solution]:
    """Direct solves, with CasADi's bundled OpenBLAS at one thread as in a sweep's case processes.

    Its thread count changes MUMPS's arithmetic, hence Ipopt's path (talos_sway, mu = 0.5:
    24 iterations with 2 threads, 120 with 1), and threadpoolctl does not see that library,
    so set it here as the sweep's environment variables do, and restore it afterwards.
    """
    openblas = ctypes.CDLL(os.path.join(os.path.dirname(casadi.__file__), "libcasadi-tp-openblas.so.0"))
    threads = openblas.openblas_get_num_threads()
    openblas.openblas_set_num_threads(1)
    try:
        solve = planner.solve
        return {mu: solve(problems.build(PROBLEM, mu=mu, **FIXED), verbose=False) for mu in (0.6, 0.8)}
    finally:
        openblas.openblas_set_num_threads(threads)


@pytest.fixture(scope="module")
def isolation_dir(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("isolation")
    spec = make_spec(PROBLEM, grid=["sway=0.01,0.02,0.03,0.04,0.05"], fixed=FIXED)
    run_sweep(spec, out, workers=2, timeout=300, case_fn=scenario_case, progress=False)
    return out


def by_mu(directory: Path) -> dict[float, dict]:
    return {row["mu"]: row for row in read_results(directory)}


# ---------------------------------------------------------------- results
def test_grid_sweep_gives_the_values_of_direct_solves(pool_dir: Path, direct) -> None:
    rows = by_mu(pool_dir)
    assert sorted(rows) == [0.6, 0.8]
    for mu, solution in direct.items():
        row = rows[mu]
        assert row["outcome"] == "solved" and row["success"] is True
        assert row["status"] == solution.stats["status"]
        assert row["iterations"] == solution.stats["iterations"]
        assert row["objective"] == pytest.approx(solution.stats["objective"], rel=1e-8)
        assert row["phase_durations"] == pytest.approx(solution.phase_durations)
        assert row["total_duration"] == pytest.approx(solution.duration)
        assert 0 < row["solve_time"] < row["wall_time"] and 0 < row["cpu_time"] < 1.1 * row["wall_time"]
        for contact in ("left_foot", "right_foot"):
            assert abs(row[f"margin_{contact}"]) < 1e-3  # the sway reaches the cone's boundary
        saved = Solution.load(pool_dir / row["solution"])
        assert row["solution"] == f"cases/{row['case_id']}.npz"
        assert saved.parameters["mu"] == mu and saved.stats["objective"] == row["objective"]
        assert row["build_time"] == saved.stats["build_time"] > 0  # the solver's own, not recomputed
    manifest = read_manifest(pool_dir)
    assert manifest["problem"] == PROBLEM
    assert manifest["specs"][0]["grid"] == {"mu": [0.6, 0.8]} and manifest["specs"][0]["fixed"] == FIXED
    assert {"casadi", "pin", "dask", "python"} <= set(manifest["versions"])
    assert manifest["created"]
    assert manifest["defaults"] == json.loads(json.dumps(problems.parameters(PROBLEM)))  # build()'s own


def test_dask_local_cluster_gives_the_same_table(pool_dir: Path, tmp_path: Path) -> None:
    run_sweep(make_spec(PROBLEM, grid=GRID, fixed=FIXED), tmp_path, scheduler="local:2", progress=False)
    pool, dask = read_results(pool_dir), read_results(tmp_path)
    assert len(pool) == 2 and [r["case_id"] for r in dask] == [r["case_id"] for r in pool]  # same order
    for a, b in zip(pool, dask, strict=True):
        for key in ("mu", "knots", "outcome", "status", "iterations", "phase_durations"):
            assert a[key] == b[key], key
        for key in ("objective", "margin_left_foot", "margin_right_foot"):
            assert b[key] == pytest.approx(a[key], rel=1e-8), key


# ---------------------------------------------------------------- resumption
def test_rerun_skips_finished_cases_and_runs_only_new_ones(pool_dir: Path, tmp_path: Path) -> None:
    out = shutil.copytree(pool_dir, tmp_path / "copy")
    counter = tmp_path / "calls"
    count = functools.partial(counting_case, str(counter))
    before = read_results(out)
    spec = make_spec(PROBLEM, grid=GRID, fixed=FIXED)
    report = run_sweep(spec, out, workers=2, case_fn=count, progress=False)
    assert calls(counter) == 0 and report.ran == 0 and report.ok
    assert read_results(out) == before
    bigger = make_spec(PROBLEM, grid=["mu=0.6,0.8,1.0"], fixed=FIXED)
    report = run_sweep(bigger, out, case_fn=count, progress=False)
    assert calls(counter) == 1 and report.ran == 1 and len(report.rows) == 3
    assert read_results(out)[:2] == before  # the finished rows are untouched
    assert len(read_manifest(out)["specs"]) == 2


def test_failed_cases_are_redone_only_when_asked(isolation_dir: Path, tmp_path: Path) -> None:
    out = shutil.copytree(isolation_dir, tmp_path / "copy")
    counter = tmp_path / "calls"
    count = functools.partial(counting_case, str(counter))
    spec = make_spec(PROBLEM, grid=["sway=0.01,0.02,0.03,0.04,0.05"], fixed=FIXED)
    run_sweep(spec, out, case_fn=count, progress=False)
    assert calls(counter) == 0
    report = run_sweep(spec, out, workers=2, case_fn=count, retry_failed=True, progress=False)
    assert calls(counter) == 4 and report.ran == 4 and report.ok


# ---------------------------------------------------------------- isolation
def test_crashes_errors_and_non_convergence_are_recorded_and_the_rest_succeed(isolation_dir: Path) -> None:
    rows = {SCENARIOS[row["sway"]]: row for row in read_results(isolation_dir)}
    assert rows["ok"]["outcome"] == "solved"
    assert rows["kill"]["outcome"] == "crashed" and rows["kill"]["reason"] == "crashed (signal 9)"
    assert rows["exit"]["outcome"] == "crashed" and rows["exit"]["reason"] == "crashed (exit code 3)"
    error = rows["build_error"]
    assert error["outcome"] == "error"
    assert error["reason"].startswith("ProblemError: intervals_per_phase must be a positive integer")
    stopped = rows["not_converged"]
    assert stopped["outcome"] == "not_converged" and stopped["success"] is False
    assert stopped["status"] == stopped["reason"] == "Maximum_Iterations_Exceeded"
    assert stopped["iterations"] == 2 and (isolation_dir / stopped["solution"]).is_file()
    for kind in ("kill", "exit", "build_error"):
        assert rows[kind]["solution"] is None
    report = run_sweep(
        make_spec(PROBLEM, grid=["sway=0.01,0.02,0.03,0.04,0.05"], fixed=FIXED), isolation_dir, progress=False
    )
    summary = report.summary()
    assert "5 cases (0 run now" in summary and "1 solved, 4 failed" in summary
    for kind in ("crashed (signal 9)", "crashed (exit code 3)", "error (ProblemError)", "not converged"):
        assert kind in summary


def test_a_timed_out_case_is_recorded_and_the_rest_succeed(tmp_path: Path) -> None:
    spec = make_spec(PROBLEM, grid=["sway=0.01,0.07"], fixed={"duration": 60.0})  # ok, and a 60 s sleep
    report = run_sweep(spec, tmp_path, workers=2, timeout=1.0, case_fn=scenario_case, progress=False)
    rows = {SCENARIOS[row["sway"]]: row for row in report.rows}
    assert rows["ok"]["outcome"] == "solved"
    assert rows["sleep"]["outcome"] == "timeout" and rows["sleep"]["reason"] == "timeout after 1 s"


def test_cli_sweep_with_a_timeout_prints_the_summary(tmp_path: Path, capsys) -> None:
    out = tmp_path / "sweep"
    # 260 intervals per phase: 98,406 variables, whose transcription alone takes seconds (6 s here)
    argv = ["sweep", PROBLEM, "--grid", "cwc_scale=0.8:0.9:2", "-p", "knots=260", "--ipopt", "max_iter=50",
            "--timeout", "0.5", "--workers", "2", "--out", str(out)]  # fmt: skip
    assert main(argv) == 1
    captured = capsys.readouterr()
    assert "2 cases (2 run now" in captured.out and "2 x timeout after 0.5 s" in captured.out
    assert "2/2 100%" in captured.err  # the progress bar
    rows = read_results(out)
    assert [r["cwc_scale"] for r in rows] == [0.8, 0.9] and {r["ipopt.max_iter"] for r in rows} == {50}


# ---------------------------------------------------------------- interrupts
def test_ctrl_c_keeps_finished_cases_and_the_store_consistent(tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    grid = ["sway=0.07", "duration=1.0:1.1:8"]  # 8 cases that sleep about a second each
    script = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(TESTS)!r})
        from test_sweep import scenario_case
        from planner.sweep import make_spec, run_sweep
        try:
            run_sweep(make_spec({PROBLEM!r}, grid={grid!r}), {str(out)!r}, workers=2,
                      case_fn=scenario_case, progress=False)
        except KeyboardInterrupt:
            sys.exit(130)
    """)
    process = subprocess.Popen([sys.executable, "-c", script], start_new_session=True)
    deadline = time.monotonic() + 120
    while not read_results(out) and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.1)
    os.killpg(process.pid, signal.SIGINT)  # like Ctrl-C in a terminal: the whole process group
    assert process.wait(timeout=60) == 130
    for _ in range(100):  # every worker and case process ends too
        try:
            os.killpg(process.pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.1)
    else:
        pytest.fail("processes of the interrupted sweep are still running")
    rows = read_results(out)
    assert 1 <= len(rows) < 8 and all(row["outcome"] == "solved" for row in rows)
    assert not [p for p in out.rglob("*") if p.name.endswith(".tmp")]
    counter = tmp_path / "calls"
    count = functools.partial(counting_case, str(counter))
    report = run_sweep(make_spec(PROBLEM, grid=grid), out, workers=2, case_fn=count, progress=False)
    assert calls(counter) == 8 - len(rows) and report.ok and len(read_results(out)) == 8


# ---------------------------------------------------------------- process lifecycle
def session_processes(session: int) -> list[int]:
    """Live (not zombie) processes of a session, from /proc: everything a sweep started in its
    own session, including processes whose parent died (their session stays)."""
    found = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path("/proc", entry, "stat").read_text()
        except OSError:
            continue
        state, _ppid, _group, sid = stat[stat.rindex(")") + 2 :].split()[:4]
        if int(sid) == session and state != "Z":
            found.append(int(entry))
    return found


def parent_of(pid: int) -> int:
    stat = Path("/proc", str(pid), "stat").read_text()
    return int(stat[stat.rindex(")") + 2 :].split()[1])


def wait_until(predicate, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            pytest.fail(f"after {timeout} s: {what}")
        time.sleep(0.05)


def start_sweep(
    out: Path, marks: Path, durations: str, workers: int = 2, scheduler: str | None = None
) -> subprocess.Popen:
    """A sweep of :func:`marked_case` cases in its own session (exit 130 on Ctrl-C)."""
    marks.mkdir(exist_ok=True)
    script = textwrap.dedent(f"""
        import functools, sys
        sys.path.insert(0, {str(TESTS)!r})
        from test_sweep import marked_case
        from planner.sweep import make_spec, run_sweep
        spec = make_spec({PROBLEM!r}, grid=["duration={durations}"])
        try:
            report = run_sweep(spec, {str(out)!r}, workers={workers}, scheduler={scheduler!r},
                               progress=False, case_fn=functools.partial(marked_case, {str(marks)!r}))
        except KeyboardInterrupt:
            sys.exit(130)
        sys.exit(0 if report.ok else 1)
    """)
    process = subprocess.Popen([sys.executable, "-c", script], start_new_session=True)
    wait_until(lambda: len(list(marks.iterdir())) >= workers or process.poll() is not None, 120,
               "the sweep's cases did not start")  # fmt: skip
    assert process.poll() is None
    return process


def assert_no_process_left(process: subprocess.Popen, timeout: float = 15) -> None:
    wait_until(lambda: not session_processes(process.pid), timeout,
               f"processes of the sweep still run: {session_processes(process.pid)}")  # fmt: skip


@pytest.mark.parametrize(
    ("how", "scheduler"),
    [("SIGTERM", None), ("SIGKILL", None), ("two Ctrl-C", None),
     ("SIGTERM", "local:2"), ("SIGKILL", "local:2")],  # fmt: skip
)
def test_no_process_outlives_a_stopped_sweep(tmp_path: Path, how: str, scheduler: str | None) -> None:
    out, marks = tmp_path / "sweep", tmp_path / "marks"
    process = start_sweep(out, marks, "60,60.1,60.2,60.3", scheduler=scheduler)  # would run two minutes
    if how == "two Ctrl-C":
        os.killpg(process.pid, signal.SIGINT)  # like Ctrl-C in a terminal: the whole group
        time.sleep(0.3)
        os.killpg(process.pid, signal.SIGINT)
    else:
        os.kill(process.pid, getattr(signal, how))
    code = process.wait(timeout=30)
    assert code == {"SIGTERM": 128 + signal.SIGTERM, "SIGKILL": -signal.SIGKILL}.get(how, code)
    assert_no_process_left(process)
    assert read_results(out) == [] and not [p for p in out.rglob("*") if p.name.endswith(".tmp")]


def test_killing_the_process_that_runs_a_case_loses_only_its_cases(tmp_path: Path) -> None:
    """SIGKILL of the process between the sweep and a case (a pool worker, or the fork server):
    its cases are recorded as crashed, and the rest of the sweep goes on."""
    out, marks = tmp_path / "sweep", tmp_path / "marks"
    process = start_sweep(out, marks, "4,4.1,4.2,4.3")
    case = int(next(marks.iterdir()).name)
    below = case
    while parent_of(below) != process.pid:
        below = parent_of(below)
    assert below != case  # a case runs in a process of its own, never in the sweep's
    os.kill(below, signal.SIGKILL)
    assert process.wait(timeout=120) == 1  # not every case solved, but the sweep ended normally
    rows = read_results(out)
    assert len(rows) == 4 and {r["outcome"] for r in rows} == {"crashed", "solved"}
    assert all(r["reason"].startswith("crashed (") for r in rows if r["outcome"] == "crashed")
    assert sum(r["outcome"] == "solved" for r in rows) >= 2  # the cases not yet started
    assert_no_process_left(process)


def test_a_second_sweep_on_the_same_out_is_refused_or_waits_and_no_row_is_lost(
    tmp_path: Path, capsys
) -> None:
    out, marks = tmp_path / "sweep", tmp_path / "marks"
    process = start_sweep(out, marks, "8,8.1")  # long enough for the refusals below, even under load
    other = make_spec(PROBLEM, grid=["duration=0.1,0.2"])
    sleeper = functools.partial(marked_case, str(marks))
    with pytest.raises(SweepError, match=f"{out} is in use by another sweep \\(PID {process.pid},"):
        run_sweep(other, out, case_fn=sleeper, progress=False)
    assert main(["sweep", PROBLEM, "--grid", "mu=0.5", "--out", str(out)]) == 2
    assert f"PID {process.pid}" in capsys.readouterr().err
    report = run_sweep(other, out, case_fn=sleeper, progress=False, wait=True)  # after the first
    assert f"waiting for the sweep of PID {process.pid} to release {out}" in capsys.readouterr().err
    assert process.wait(timeout=60) == 0 and report.ran == 2
    rows = read_results(out)
    assert sorted(r["duration"] for r in rows) == [0.1, 0.2, 8, 8.1]


# ---------------------------------------------------------------- progress
class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_the_progress_bar_is_drawn_at_once_and_redrawn_while_cases_run(tmp_path: Path) -> None:
    stream = Terminal()
    spec = make_spec(PROBLEM, grid=["duration=2.0,2.1"])
    run_sweep(spec, tmp_path / "sweep", workers=2, case_fn=functools.partial(marked_case, str(tmp_path)),
              stream=stream)  # fmt: skip
    frames = stream.getvalue().split("\r")
    waiting = [f for f in frames if " 0/2 " in f]
    assert len(waiting) >= 3 and "running 0" in waiting[0]  # drawn before the executor starts
    assert any("running 2" in f for f in waiting)
    clocks = [re.search(r"elapsed (\d+:\d\d)", f).group(1) for f in waiting]
    assert len(set(clocks)) >= 2 and clocks == sorted(clocks, key=lambda c: tuple(map(int, c.split(":"))))
    assert "2/2 100%" in frames[-1] and "solved 2/2" in frames[-1]
    log = io.StringIO()  # not a terminal: a line at once, then one per case
    run_sweep(make_spec(PROBLEM, grid=["duration=0.1"]), tmp_path / "log", stream=log,
              case_fn=functools.partial(marked_case, str(tmp_path)))  # fmt: skip
    lines = log.getvalue().splitlines()
    said = "1 case: 0 finished, 1 to run on 1 worker; the time of a case is known once one finishes"
    assert lines[0] == f"planner sweep {PROBLEM}: {said} (then the ETA)"
    assert len(lines) == 3 and " 0/1 " in lines[1] and " 1/1 100%" in lines[2]


def test_the_plan_is_said_before_the_sweep_starts_with_an_estimate_from_finished_ones(tmp_path: Path) -> None:
    """The case count and an estimate come before any case runs (10,000 cases were planned without a
    word): the estimate is the median time of the cases finished in the directory, per worker."""
    out = tmp_path / "sweep"
    first_two = make_spec(PROBLEM, grid=["duration=0.1,0.2"])
    run_sweep(first_two, out, workers=1, case_fn=noop_case, progress=False)
    times = sorted(row["wall_time"] for row in read_results(out))
    log = io.StringIO()
    run_sweep(make_spec(PROBLEM, grid=["duration=0.1,0.2,0.3,0.4,0.5,0.6"]), out, workers=2,
              case_fn=noop_case, stream=log)  # fmt: skip
    first = log.getvalue().splitlines()[0]
    each = statistics.median(times)
    assert first.startswith(f"planner sweep {PROBLEM}: 6 cases: 2 finished, 4 to run on 2 workers, about ")
    assert first.endswith(f"about {clock(2 * each)} at {clock(each)} a case (the median of 2 finished)")
    assert plan(5, 0, 2, []) == "5 cases: 5 finished, 0 to run"


# ---------------------------------------------------------------- Dask's sockets
def listeners() -> list[tuple[str, int]]:
    """(local address in hex, inode) of the listening TCP sockets (state 0A), IPv4 and IPv6."""
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            fields = line.split()
            if fields[3] == "0A":
                found.append((fields[1].split(":")[0], int(fields[9])))
    return found


def socket_inodes_of_this_process_tree() -> set[int]:
    me, parents = os.getpid(), {}
    for entry in filter(str.isdigit, os.listdir("/proc")):
        with contextlib.suppress(OSError):
            parents[int(entry)] = parent_of(int(entry))
    tree = {me}
    while True:
        more = {pid for pid, parent in parents.items() if parent in tree} - tree
        if not more:
            break
        tree |= more
    inodes = set()
    for pid in tree:
        with contextlib.suppress(OSError):
            for fd in os.listdir(f"/proc/{pid}/fd"):
                with contextlib.suppress(OSError):
                    target = os.readlink(f"/proc/{pid}/fd/{fd}")
                    if target.startswith("socket:["):
                        inodes.add(int(target[8:-1]))
    return inodes


def test_dask_local_cluster_listens_on_localhost_only() -> None:
    loopback = {"0100007F", "00000000000000000000000001000000", "0000000000000000FFFF00000100007F"}
    with open_executor(1, "local:1") as (executor, slots):
        assert executor.submit(supervise, noop_case, PROBLEM, {}, {}).result()["outcome"] == "solved"
        ours = socket_inodes_of_this_process_tree()
        addresses = [address for address, inode in listeners() if inode in ours]
    assert slots == 1 and addresses  # the scheduler, the worker and its nanny listen
    assert set(addresses) <= loopback, f"listeners beyond 127.0.0.1: {sorted(set(addresses) - loopback)}"


# ---------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--grid", "foo=1,2"], "unknown parameter(s) foo for problem 'talos_sway'"),
        (["--grid", "mu="], "empty grid 'mu='"),
        (["--grid", "mu=1:"], "malformed grid range 'mu=1:'"),
        (["--grid", "cwc_scale=a:b:c"], "start 'a' is not a number"),
        (["--grid", "mu=0.5:1.0:x"], "count 'x' is not a positive integer"),
        (["--random", "duration=3:1", "--samples", "2"], "low must be smaller than high"),
        (["--random", "duration=1:3"], "--random needs --samples"),
        (["--grid", "knots=2:5:3"], "knots is an integer parameter"),
        (["--grid", "ipopt.max_itr=1,2"], "No such IPOPT option: max_itr"),
        (["--grid", "mu=0.5", "-p", "mu=0.8"], "given more than once: mu"),
        ([], "nothing to sweep"),
        (["--grid", "mu=0.5", "--scheduler", "dask"], "--scheduler 'dask'"),
        (["--grid", "mu=0.5", "--timeout", "0"], "--timeout must be a positive"),
    ],
)
def test_bad_input_is_a_clear_error_before_any_solve(argv, message, tmp_path: Path, capsys) -> None:
    out = tmp_path / "sweep"
    assert main(["sweep", PROBLEM, *argv, "--out", str(out)]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize(
    ("arguments", "name"),
    [
        ({"random": ["duration=1:3"], "samples": 1_000_000_000}, "cases"),
        ({"grid": ["duration=0:0.1:100000000"]}, "duration"),
        ({"grid": ["mu=0.1:0.9:40", "cwc_scale=0.1:1.0:40"]}, "cases"),
        ({"grid": ["mu=" + ",".join(["0.5"] * 1001)]}, "cases"),
    ],
)
def test_a_sweep_of_too_many_cases_is_refused_before_any_is_made(arguments, name) -> None:
    """``--samples 1000000000`` and ``--grid sway=0:0.1:100000000`` built their cases up to a
    MemoryError at 1.9 GB: refused with the count and the override, in a few megabytes at most
    (the cases of the largest would take gigabytes); ``max_cases`` raises the cap."""
    tracemalloc.start()
    with pytest.raises(SweepError) as refused:
        make_spec(PROBLEM, **arguments)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert refused.value.name == name and "more than max_cases = 1,000" in str(refused.value)
    assert f"--max-cases {refused.value.value}" in str(refused.value)
    assert peak < 10e6, peak
    if refused.value.value <= 10_000:
        assert make_spec(PROBLEM, **arguments, max_cases=10_000).n_cases == refused.value.value


def test_the_cap_counts_cases_without_making_them_and_the_cli_overrides_it(tmp_path: Path, capsys) -> None:
    spec = make_spec(PROBLEM, grid=["mu=0.1:0.9:10", "knots=2,3"], random=["duration=1:3"], samples=50)
    assert spec.n_cases == len(spec.cases()) == 1000 == MAX_CASES
    out = tmp_path / "sweep"
    assert main(["sweep", PROBLEM, "--grid", "mu=0.1:0.9:1001", "--out", str(out)]) == 2
    assert "1,001 cases, more than max_cases = 1,000; give --max-cases 1001" in capsys.readouterr().err
    assert main(["sweep", PROBLEM, "--grid", "mu=0.1:0.9:3", "--max-cases", "2", "--out", str(out)]) == 2
    assert "3 cases, more than max_cases = 2" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize(
    ("argv", "name"),
    [
        (["--grid", "mu=0.5", "--seed", "-1"], "seed"),
        (["--random", "duration=1:3", "--samples", "-2"], "samples"),
        (["--grid", "sway=" + "1" * 100_000], "sway"),
        (["--grid", "sway=0:" + "1" * 100_000 + ":3"], "sway"),
        (["--grid", "mu=0.5", "-p", "sway=" + "(" * 100_000], "sway"),
        (["--grid", "mu=0.5", "--max-cases", "0"], "max_cases"),
    ],
)
def test_a_bad_seed_count_or_overlong_value_is_a_named_error(argv, name, tmp_path: Path, capsys) -> None:
    """``--seed -1`` was numpy's ValueError and a grid value of 100,000 characters a traceback."""
    out = tmp_path / "sweep"
    assert main(["sweep", PROBLEM, *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("planner sweep: error: ") and name in err and "Traceback" not in err
    assert not out.exists()


def test_a_directory_of_another_problem_is_refused(pool_dir: Path) -> None:
    with pytest.raises(ValueError, match="holds a sweep of 'talos_sway'"):
        run_sweep(make_spec("talos_step", grid=["mu=0.5"]), pool_dir, case_fn=noop_case, progress=False)


# ---------------------------------------------------------------- spec
def test_grid_and_random_axes_expand_reproducibly() -> None:
    assert parse_grid("cwc_scale=0.5:1.0:6").values == (0.5, 0.6, 0.7, 0.8, 0.9, 1.0)
    assert parse_grid("scheme=trapezoidal,hermite-simpson").values == ("trapezoidal", "hermite-simpson")
    spec = make_spec(PROBLEM, grid=["mu=0.3,0.8", "knots=3:9:4"], random=["duration=1:3"], samples=3, seed=0)
    cases = spec.cases()
    assert len(cases) == 2 * 4 * 3 and len({c.id for c in cases}) == len(cases)
    assert {c.params["knots"] for c in cases} == {3, 5, 7, 9}
    durations = [c.params["duration"] for c in cases[:3]]
    assert all(isinstance(d, float) and 1 <= d <= 3 for d in durations)
    assert [c.params["duration"] for c in cases[3:6]] == durations  # common random numbers
    again = make_spec(PROBLEM, grid=["knots=3:9:4", "mu=0.3,0.8"], random=["duration=1:3"], samples=3, seed=0)
    assert {c.id for c in again.cases()} == {c.id for c in cases}  # ids ignore the axis order
    other = make_spec(PROBLEM, grid=["mu=0.3,0.8"], random=["duration=1:3"], samples=3, seed=1)
    assert other.cases()[0].params["duration"] != durations[0]
    ipopt = make_spec(PROBLEM, grid=["ipopt.tol=1e-6,1e-8"], ipopt={"max_iter": 50}).cases()
    assert [c.ipopt for c in ipopt] == [{"max_iter": 50, "tol": 1e-6}, {"max_iter": 50, "tol": 1e-8}]
    (case,) = make_spec(PROBLEM, grid=["mu=0.5"], fixed={"ipopt.max_iter": 50}).cases()  # -p ipopt.NAME
    assert case.ipopt == {"max_iter": 50} and case.params == {"mu": 0.5}
    assert ipopt[0].columns == {"ipopt.max_iter": 50, "ipopt.tol": 1e-6}


# ---------------------------------------------------------------- plots
def test_sweep_plot_over_one_and_two_parameters(pool_dir, isolation_dir, tmp_path: Path, capsys) -> None:
    assert main(["sweep-plot", str(pool_dir), "--out", str(tmp_path / "a")]) == 0
    expected = [str(tmp_path / "a" / f"objective_vs_mu.{e}") for e in ("png", "pdf")]
    assert capsys.readouterr().out.split() == expected
    paths = plot_sweep(isolation_dir, metric="iterations", out=tmp_path / "b")  # with failures
    grid = tmp_path / "grid"
    spec = make_spec(PROBLEM, grid=["mu=0.3,0.8", "cwc_scale=0.5:1.0:3"])
    run_sweep(spec, grid, case_fn=noop_case, progress=False)
    paths += plot_sweep(grid, metric="success")
    assert [p.name for p in paths] == [
        "iterations_vs_sway.png", "iterations_vs_sway.pdf", "success_vs_mu_cwc_scale.png",
        "success_vs_mu_cwc_scale.pdf",
    ]  # fmt: skip
    for path in paths:
        assert path.stat().st_size > 1000
    assert matplotlib.image.imread(paths[2]).ndim == 3
    with pytest.raises(ValueError, match="no column 'nope'"):
        plot_sweep(grid, metric="nope")
