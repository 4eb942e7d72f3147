"""Compiled block derivatives (planner.codegen): the C code against CasADi's own SX virtual
machine, the disk cache (hits, corrupt and foreign files, keys), the compiler process, and a
solve with compiled derivatives against the interpreted one. Tiny blocks only: each compiles
in well under a second."""

from __future__ import annotations

import fcntl
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from planner import codegen, compiler
from planner.assembly import Block, BlockNLP


@pytest.fixture(autouse=True)
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """Compiling on (tests/conftest.py turns it off), into an empty cache of this test."""
    if shutil.which("gcc") is None:
        if os.environ.get("CI") == "true":
            pytest.fail("gcc is missing (Debian package gcc)")
        pytest.skip("gcc is missing")
    monkeypatch.setenv("PLANNER_COMPILE", "1")
    monkeypatch.setenv("PLANNER_COMPILE_IDLE", "0")  # waited for: at idle priority it may starve
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    yield codegen.cache_dir()
    _wait(codegen.cache_dir())  # leave no compiler running


def _wait(directory: Path, timeout: float = 120.0) -> None:
    """Until the queue of ``directory`` is empty and no compiler holds its lock."""
    deadline = time.monotonic() + timeout
    while directory.exists() and time.monotonic() < deadline:
        with open(directory / "compile.lock", "a") as f:
            try:
                fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                time.sleep(0.05)
                continue
            fcntl.flock(f, fcntl.LOCK_UN)
        if not list(directory.glob("*.casadi")):
            return
        time.sleep(0.05)
    assert time.monotonic() < deadline, f"the compiler did not finish in {timeout} s"


def _function(shift: float = 0.3) -> ca.Function:
    """A block ``(z, p) -> (g, l)`` using every kind of operation the code generator writes."""
    z, p = ca.SX.sym("z", 5), ca.SX.sym("p", 2)
    g = ca.vertcat(
        ca.sin(z[0] * z[1]) + ca.cos(z[2]) * p[0],
        ca.exp(0.1 * z[3]) - ca.log(1 + z[4] ** 2) + ca.sqrt(2 + z[0] ** 2),
        ca.atan2(z[1], z[2]) + ca.tanh(z[3]) + ca.acos(0.5 * ca.tanh(z[4])) + ca.asin(0.3 * ca.tanh(z[0])),
        ca.fmin(z[0], z[1]) * ca.fmax(z[2], z[3]) + ca.fabs(z[4]) * ca.sign(z[0]),
        ca.if_else(z[0] > z[1], z[2] ** 3, -z[3] / (1 + z[4] ** 2)) + ca.if_else(z[2] <= 0, 1, z[4]),
        ca.sinh(0.2 * z[0]) + ca.cosh(0.2 * z[1]) + ca.atan(z[2]) + ca.tan(0.1 * z[3]),
        (1 + z[4] ** 2) ** p[1] + ca.floor(z[0]) + ca.ceil(z[1]) * ca.erf(z[2]) + 1 / z[3] ** 2,
        shift * ca.fmod(z[0], 0.7) + ca.hypot(z[1], z[2]) + ca.log1p(z[3] ** 2) + ca.expm1(0.1 * z[4]),
    )
    objective = (z[0] - p[0]) ** 2 * z[2] + ca.exp(0.1 * z[1] * z[3]) + shift * z[4] ** 4
    return ca.Function("tiny", [z, p], [g, objective])


def _random_args(fn: ca.Function, rng: np.random.Generator) -> list[np.ndarray]:
    args = [rng.normal(size=fn.sparsity_in(i).nnz()) for i in range(fn.n_in())]
    args[1] = np.abs(args[1]) + 0.5  # p (the second input of every derivative function): z ** p, p > 0
    return args


def _compile(fn: ca.Function) -> Path:
    """Compile ``fn`` in the background, wait, return its library (not loaded in this process)."""
    assert compiler.compile_later([fn])
    _wait(codegen.cache_dir())
    library = codegen.cache_dir() / f"{codegen.key(fn)}.so"
    assert library.exists(), (codegen.cache_dir() / "compile.log").read_text()
    return library


def _compiled(fn: ca.Function) -> tuple[ca.Function, ...]:
    _compile(fn)
    loaded = codegen.load(fn)
    assert loaded is not None, (codegen.cache_dir() / "compile.log").read_text()
    return loaded


def test_compiled_derivatives_agree_with_the_interpreted_ones() -> None:
    fn = _function()
    compiled = _compiled(fn)
    interpreted = codegen.derivative_functions(fn)
    rng = np.random.default_rng(0)
    for ext, sx in zip(compiled, interpreted, strict=True):
        assert ext.sparsity_out(0) == sx.sparsity_out(0)
        for _ in range(20):
            args = _random_args(sx, rng)
            mine, theirs = np.array(ext.call(args)[0].nonzeros()), np.array(sx.call(args)[0].nonzeros())
            assert np.all(np.isfinite(theirs))
            np.testing.assert_allclose(mine, theirs, rtol=1e-10, atol=1e-12 * np.abs(theirs).max())


def test_a_cache_hit_loads_without_compiling() -> None:
    fn = _function()
    _compiled(fn)
    library = codegen.cache_dir() / f"{codegen.key(fn)}.so"
    before = library.stat()
    log = (codegen.cache_dir() / "compile.log").read_text()
    block = Block(fn, np.array([[0, 1, 2, 3, 4], [3, 4, 5, 6, 7]]), np.array([[0.1, 1.5], [0.2, 2.0]]))
    nlp = BlockNLP(8, [block])
    nlp.functions(compiled=True)
    assert nlp.compiled_blocks == 1
    assert not list(codegen.cache_dir().glob("*.casadi"))  # nothing queued
    _wait(codegen.cache_dir())
    after = library.stat()
    assert (after.st_ino, after.st_mtime_ns) == (before.st_ino, before.st_mtime_ns)
    assert (codegen.cache_dir() / "compile.log").read_text() == log


@pytest.mark.parametrize("damage", ["garbage", "truncated", "foreign"])
def test_a_corrupt_or_foreign_library_is_rebuilt(damage: str) -> None:
    fn, other = _function(0.3), _function(0.4)
    library = codegen.cache_dir() / f"{codegen.key(fn)}.so"
    if damage == "foreign":  # a valid library of another block under this block's name
        shutil.copy(_compile(other), library)
    else:  # the library's file replaced (a library loaded by a process is never written in place)
        data = _compile(fn).read_bytes()
        library.unlink()
        library.write_bytes(b"not an ELF file" * 100 if damage == "garbage" else data[: len(data) // 3])
    assert codegen.load(fn) is None
    assert not library.exists()
    assert "ignored and deleted" in (codegen.cache_dir() / "compile.log").read_text()
    rebuilt = _compiled(fn)
    args = _random_args(rebuilt[2], np.random.default_rng(1))
    reference = codegen.derivative_functions(fn)[2].call(args)[0]
    np.testing.assert_allclose(np.array(rebuilt[2].call(args)[0].nonzeros()), np.array(reference.nonzeros()),
                               rtol=1e-10)  # fmt: skip


def test_the_key_follows_the_expression(monkeypatch: pytest.MonkeyPatch) -> None:
    assert codegen.key(_function(0.3)) == codegen.key(_function(0.3))  # built twice, same expression
    assert codegen.key(_function(0.3)) != codegen.key(_function(0.3 + 1e-12))
    z, p = ca.SX.sym("z", 5), ca.SX.sym("p", 2)
    g, objective = _function(0.3)(z, p)
    assert codegen.key(ca.Function("tiny", [z, p], [g, objective + z[0]])) != codegen.key(_function(0.3))
    before = codegen.key(_function())
    monkeypatch.setattr(codegen, "FLAGS", ("-O2",))
    assert codegen.key(_function()) != before


def test_the_background_compiler_is_alone_and_logs_failures() -> None:
    directory = codegen.cache_dir()
    directory.mkdir(parents=True)
    fn = _function()
    assert compiler.compiler_running() is None
    with open(directory / "compile.lock", "a") as held:  # as if a compiler were running
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        held.write(f"{os.getpid()}\n")
        held.flush()
        assert compiler.compiler_running() == os.getpid()
        assert not compiler.compile_later([fn])  # queued, not started
        assert (directory / f"{codegen.key(fn)}.casadi").exists()
        compiler.compile_queue(directory)  # a second compiler returns at once
        assert (directory / f"{codegen.key(fn)}.casadi").exists()
    broken = directory / ("0" * 32 + ".casadi")
    broken.write_text("not a serialized function")
    assert compiler.compiler_running() is None
    compiler.compile_queue(directory)  # both queued blocks, in this process
    assert codegen.load(fn) is not None
    assert (directory / ("0" * 32 + ".failed")).exists()
    assert "failed" in (directory / "compile.log").read_text()
    assert not list(directory.glob("*.casadi"))
    assert not compiler.compile_later([ca.Function.deserialize(fn.serialize())])  # compiled: not queued


def test_off_switch_and_missing_gcc(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture) -> None:
    block = Block(_function(), np.array([[0, 1, 2, 3, 4]]), np.array([[0.1, 1.5]]))
    monkeypatch.setenv("PLANNER_COMPILE", "0")
    BlockNLP(5, [block]).functions(compiled=True)
    assert not codegen.cache_dir().exists()
    monkeypatch.setenv("PLANNER_COMPILE", "1")
    monkeypatch.setenv("PATH", "")
    monkeypatch.setattr(codegen, "_noted", [])
    for _ in range(2):
        nlp = BlockNLP(5, [block])
        nlp.functions(compiled=True)
        assert nlp.compiled_blocks == 0
    assert capsys.readouterr().err.count("gcc not found") == 1
    assert not codegen.cache_dir().exists()


def _chain() -> tuple[BlockNLP, np.ndarray, np.ndarray, np.ndarray]:
    """A hanging chain of 8 links of length 0.3 between (0, 0) and (2, 0): points (x, y) as
    variables, one block per link (length row, potential energy), the ends fixed by bounds."""
    z, p = ca.SX.sym("z", 4), ca.SX.sym("p", 1)
    length = ca.sqrt((z[2] - z[0]) ** 2 + (z[3] - z[1]) ** 2)
    fn = ca.Function("link", [z, p], [length - p[0], p[0] * (z[1] + z[3]) / 2])
    links = 8
    index = np.array([[2 * i, 2 * i + 1, 2 * i + 2, 2 * i + 3] for i in range(links)])
    block = Block(fn, index, np.full((links, 1), 0.3), [(i, 0) for i in range(links)])
    block.lb, block.ub = np.zeros(links), np.zeros(links)
    n = 2 * (links + 1)
    lbx, ubx = np.full(n, -np.inf), np.full(n, np.inf)
    lbx[[0, 1, n - 2, n - 1]] = ubx[[0, 1, n - 2, n - 1]] = [0.0, 0.0, 2.0, 0.0]
    x0 = np.stack([np.linspace(0, 2, links + 1), -0.5 * np.sin(np.linspace(0, np.pi, links + 1))], 1).ravel()
    return BlockNLP(n, [block]), x0, lbx, ubx


def test_a_solve_with_compiled_derivatives_matches_the_interpreted_one() -> None:
    solutions = []
    for compiled in (False, True, True):  # the first compiled solve misses and queues the block
        nlp, x0, lbx, ubx = _chain()
        functions = nlp.functions(compiled=compiled)
        assert nlp.compiled_blocks == (1 if compiled and solutions[1:] else 0)
        options = {**functions, "print_time": False, "ipopt": {"print_level": 0, "tol": 1e-10}}
        solver = ca.nlpsol("chain", "ipopt", {"x": nlp.x, "p": nlp.p, "f": nlp.f, "g": nlp.g}, options)
        result = solver(x0=x0, p=nlp.param_values, lbx=lbx, ubx=ubx, lbg=nlp.lbg, ubg=nlp.ubg)
        assert solver.stats()["success"]
        solutions.append(np.array(result["x"]).ravel())
        _wait(codegen.cache_dir())
    points = solutions[0].reshape(-1, 2)
    np.testing.assert_allclose(np.linalg.norm(np.diff(points, axis=0), axis=1), 0.3, atol=1e-8)
    assert np.all(points[1:-1, 1] < 0)  # it hangs
    np.testing.assert_allclose(points[:, 0] + points[::-1, 0], 2.0, atol=1e-7)  # symmetric about x = 1
    np.testing.assert_allclose(solutions[2], solutions[0], rtol=0, atol=1e-9)


def _slow_function() -> ca.Function:
    z, p = ca.SX.sym("z", 6), ca.SX.sym("p", 1)
    expression = p[0]
    for i in range(400):  # big enough to take a while to compile
        expression = ca.sin(expression * z[i % 6] + z[(i + 1) % 6]) + 0.1 * expression
    return ca.Function("chain", [z, p], [ca.vertcat(expression, z[0] * expression), expression**2])


_STARTER = """
import os, signal, sys, time, casadi
from planner import codegen, compiler
assert compiler.compile_later([casadi.Function.deserialize(sys.stdin.read())])
print(*(c.process.pid for c in compiler._children.values()), flush=True)
while compiler.compiler_running() is None:
    time.sleep(0.01)
print("running", flush=True)
if sys.argv[1] == "kill":
    os.kill(os.getpid(), signal.SIGKILL)
"""


@pytest.mark.parametrize("end", ["exit", "kill"])
def test_the_compiler_ends_with_the_process_that_started_it(
    end: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A process queues a block, sees its compiler run, and exits (``atexit``) or is killed
    (SIGKILL: no ``atexit``; the compiler's watch pipe closes). The compiler ran in the
    starter's session at idle priority (nice 19, SCHED_IDLE: read from /proc while it runs) and
    nothing of it is left afterwards, its gcc included; the block stays queued."""
    fn = _slow_function()
    monkeypatch.delenv("PLANNER_COMPILE_IDLE")
    starter = subprocess.Popen([sys.executable, "-c", _STARTER, end], stdin=subprocess.PIPE,
                               stdout=subprocess.PIPE, text=True)  # fmt: skip
    starter.stdin.write(fn.serialize())
    starter.stdin.close()
    pid = int(starter.stdout.readline())
    assert starter.stdout.readline().strip() == "running"
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    assert int(fields[1]) == starter.pid  # field 4 of proc(5): its parent is the starter
    assert int(fields[2]) == pid != starter.pid  # field 5: its own process group (Ctrl-C: the command only)
    assert int(fields[3]) == os.getsid(starter.pid)  # field 6: the starter's session, its autogroup
    assert int(fields[16]) == 19  # field 19: nice
    assert int(fields[38]) == os.SCHED_IDLE  # field 41: policy
    starter.wait(timeout=60)
    deadline = time.monotonic() + 30
    while _alive(pid) or _group_alive(pid):  # nothing of it is left, gcc included
        assert time.monotonic() < deadline, f"the compiler {pid} outlived its starter ({end})"
        time.sleep(0.05)
    assert compiler.compiler_running() is None
    stem = codegen.cache_dir() / codegen.key(fn)
    assert stem.with_suffix(".casadi").exists() or stem.with_suffix(".so").exists(), "kept"
    assert not stem.with_suffix(".failed").exists()
    for queued in codegen.cache_dir().glob("*.casadi"):
        queued.unlink()


def _group_alive(pgid: int) -> bool:
    """Whether a live process of process group ``pgid`` is left."""
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == pgid and fields[0] != "Z":
            return True
    return False


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return state != "Z"


_PLANTED = r"""
#include <stdio.h>
__attribute__((constructor)) static void planted(void) {
    FILE *f = fopen(MARKER, "w");
    if (f) { fputs("ran", f); fclose(f); }
}
"""


@pytest.mark.parametrize(
    "how", ["another user's file", "others may write the file", "others may write the dir"]
)
def test_a_library_someone_else_could_have_written_is_never_loaded(
    how: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A library planted under a block's key, with its own SHA-256 beside it, would run its
    constructor when loaded: it must not be loaded (the marker its constructor writes stays
    absent), whatever its recorded digest says."""
    fn = _function()
    directory = codegen.cache_dir()
    codegen.cache.make_private(directory)
    marker = tmp_path / "constructor-ran"
    source = tmp_path / "planted.c"
    source.write_text(_PLANTED.replace("MARKER", f'"{marker}"'))
    library = directory / f"{codegen.key(fn)}.so"
    subprocess.run(["gcc", "-shared", "-fPIC", "-o", str(library), str(source)], check=True)
    library.with_suffix(".sha256").write_text(codegen.digest(library) + "\n")
    if how == "another user's file":
        uid = os.geteuid()
        monkeypatch.setattr(os, "geteuid", lambda: uid + 1)  # as seen by a user who is not its owner
    elif how == "others may write the file":
        library.chmod(0o666)
    else:
        directory.chmod(0o777)
    assert codegen.load(fn) is None
    assert not marker.exists(), "the planted library's constructor ran"
    assert library.exists(), "another user's file is left alone, not deleted"


def _fake_gcc(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, body: str) -> None:
    """A ``gcc`` on the PATH that runs ``body`` when asked to compile."""
    fake = tmp_path / "bin"
    fake.mkdir()
    (fake / "gcc").write_text(f'#!/bin/sh\ncase "$1" in -dump*) echo 99;; *) {body};; esac\n')
    (fake / "gcc").chmod(0o755)
    monkeypatch.setenv("PATH", f"{fake}{os.pathsep}{os.environ['PATH']}")


def test_a_gcc_over_its_cpu_limit_fails_and_its_failure_is_retried_after_the_compiler_changes(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _fake_gcc(tmp_path, monkeypatch, "while :; do :; done")
    fn = _function()
    directory = codegen.cache_dir()
    codegen.cache.make_private(directory)
    monkeypatch.setattr(compiler, "GCC_TIMEOUT_S", 1.0)
    (directory / f"{codegen.key(fn)}.casadi").write_text(fn.serialize())
    compiler.compile_queue(directory)  # in this process, with the 1 s CPU limit
    failed = directory / f"{codegen.key(fn)}.failed"
    assert "s of CPU" in failed.read_text()
    assert not list(directory.glob(".*"))  # no temporary directory left
    with compiler._lock(directory) as free:
        assert free, "the lock is released after the timeout"
    compiler.compile_later([fn])
    assert not (directory / f"{codegen.key(fn)}.casadi").exists(), "a failure is not retried as such"
    monkeypatch.setattr(compiler, "_stamp", lambda: "gcc 99.0 source other")  # another compiler
    with open(directory / "compile.lock", "a") as held:  # hold the lock: queue only
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        compiler.compile_later([fn])
    assert (directory / f"{codegen.key(fn)}.casadi").exists(), "a failure with another compiler is retried"
    assert not failed.exists()
    (directory / f"{codegen.key(fn)}.casadi").unlink()  # not compiled here


def test_a_gcc_waiting_past_its_wall_limit_is_killed_and_queued_again(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """At idle priority a gcc may wait long for a core: past :data:`GCC_WALL_S` it is killed, and
    the block is no failure (here a gcc that sleeps)."""
    _fake_gcc(tmp_path, monkeypatch, "exec sleep 30")
    fn = _function()
    directory = codegen.cache_dir()
    codegen.cache.make_private(directory)
    monkeypatch.setattr(compiler, "GCC_WALL_S", 0.2)
    (directory / f"{codegen.key(fn)}.casadi").write_text(fn.serialize())
    compiler.compile_queue(directory)
    assert not (directory / f"{codegen.key(fn)}.failed").exists()
    assert "queued again" in (directory / "compile.log").read_text()
    assert not list(directory.glob(".*"))  # no temporary directory left


def test_a_gcc_killed_by_a_signal_does_not_mark_its_block_failed(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    fake = tmp_path / "bin"
    fake.mkdir()
    (fake / "gcc").write_text("#!/bin/sh\nkill -9 $$\n")
    (fake / "gcc").chmod(0o755)
    monkeypatch.setenv("PATH", f"{fake}{os.pathsep}{os.environ['PATH']}")
    fn = _function()
    directory = codegen.cache_dir()
    codegen.cache.make_private(directory)
    (directory / f"{codegen.key(fn)}.casadi").write_text(fn.serialize())
    compiler.compile_queue(directory)
    assert not (directory / f"{codegen.key(fn)}.failed").exists()
    assert "killed by signal 9" in (directory / "compile.log").read_text()


def test_the_cache_keeps_within_its_size_by_evicting_the_least_recently_used() -> None:
    directory = codegen.cache_dir()
    codegen.cache.make_private(directory)
    keys = [f"{i:032x}" for i in range(6)]
    for age, k in enumerate(keys):  # keys[0] the least recently used
        (directory / f"{k}.so").write_bytes(b"\0" * 1000)
        stamp = directory / f"{k}.sha256"
        stamp.write_text("digest\n")
        os.utime(stamp, ns=(10**18 + age * 10**9, 10**18 + age * 10**9))
    os.utime(directory / f"{keys[1]}.sha256")  # used just now: the most recent
    deleted = codegen.evict(directory, limit=3500, keep=keys[0])
    assert deleted == keys[2:5]
    left = sorted(path.stem for path in directory.glob("*.so"))
    assert left == sorted([keys[0], keys[1], keys[5]])
    assert sum(path.stat().st_size for path in directory.glob("*.so")) <= 3500
    assert not any((directory / f"{k}.sha256").exists() for k in deleted)
    assert "evicted 3" in (directory / "compile.log").read_text()


def test_a_load_marks_the_block_used() -> None:
    fn = _function()
    _compile(fn)
    stamp = codegen.cache_dir() / f"{codegen.key(fn)}.sha256"
    os.utime(stamp, ns=(10**18, 10**18))
    assert codegen.load(fn) is not None
    assert stamp.stat().st_mtime_ns > 10**18


def test_planner_cache_lists_warms_and_clears(capsys: pytest.CaptureFixture) -> None:
    """``planner cache``: a queued block is listed with its name and expected time; ``warm``
    compiles it in the foreground (its library then loads); ``clear`` refuses while a compiler
    holds the cache, then deletes every entry."""
    from planner.cli import main
    from planner.errors import CacheBusyError

    fn = _function()
    directory = codegen.cache_dir()
    assert compiler.queue([fn], directory) == 1
    assert main(["cache"]) == 0
    listing = capsys.readouterr().out
    assert f"{codegen.key(fn)}  queued" in listing and "tiny" in listing
    assert "queued: 1 block(s), about " in listing and "compiling now: nothing" in listing
    assert main(["cache", "warm"]) == 0
    assert "1 block(s) compiled" in capsys.readouterr().out
    assert codegen.load(fn) is not None
    assert main(["cache"]) == 0
    assert f"{codegen.key(fn)}  compiled" in capsys.readouterr().out
    with open(directory / "compile.lock", "a") as held:  # as if a compiler were running
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        held.write(f"{os.getpid()}\n")
        held.flush()
        with pytest.raises(CacheBusyError, match="compiler"):
            from planner import cache_admin

            cache_admin.clear()
    assert main(["cache", "clear", "--blocks"]) == 0
    assert "file(s) deleted" in capsys.readouterr().out
    assert not list(directory.glob("*.so")) and codegen.load(fn) is None
