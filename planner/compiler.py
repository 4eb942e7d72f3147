"""The compiler of block derivatives: a process that compiles the blocks :mod:`planner.codegen`
queued, and lives no longer than the command that started it.

On a cache miss :func:`compile_later` queues the block (``KEY.casadi`` in the cache directory)
and starts **one** compiler (a lock file, ``compile.lock``, lets one run at a time): a child
process at idle priority (:func:`idle_priority`) in a process group of its own, so that Ctrl-C
at the terminal reaches only the command. It compiles the queue smallest first, checks each
library against the SX functions at a random point and moves it into place with
``os.replace``. It stops when its parent stops: :func:`finish` (the CLI calls it at the end
of a command, ``atexit`` otherwise) lets it finish the queue when that is short
(:data:`FINISH_S`) and else kills its process group, the rest staying queued for the next
command or for ``planner cache warm``; if the parent dies without that, the compiler sees its
watch pipe close and kills its group, gcc included (:func:`main`). Nothing of it outlives the
command.

A gcc that uses more than :data:`GCC_TIMEOUT_S` of CPU is killed and its block marked failed.
A failure is logged in ``compile.log`` and leaves ``KEY.failed`` stamped with the compiler's
version and the C writer's source: not retried until either changes (a gcc killed by another
signal, or after :data:`GCC_WALL_S` of waiting for a core, is no failure of the block: it is
queued again at its next use).
"""

from __future__ import annotations

import atexit
import contextlib
import fcntl
import functools
import math
import os
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from planner import cache, codegen
from planner.c_source import CHUNK, c_source

#: Queued blocks beyond which no more are queued (a sweep of structurally different cases
#: would otherwise queue minutes of compiling that no later run reuses).
MAX_QUEUED = 8
#: CPU seconds one gcc may use before it is killed and its block marked failed (the largest
#: block, the full-dynamics Hessian, compiles in about a minute of CPU).
GCC_TIMEOUT_S = 900.0
#: Wall seconds one gcc may run before it is killed and its block queued again at its next use
#: (no failure: at idle priority on a busy machine a gcc may wait long for a core).
GCC_WALL_S = 4 * 3600.0
#: Seconds of compiling still expected (:func:`expected_seconds`) up to which :func:`finish`
#: waits for the queue at the end of a command; ``PLANNER_COMPILE_WAIT`` overrides it.
FINISH_S = 10.0
#: Compile seconds per byte of a block's serialized function, and per block: a fit of the
#: compile times of this project's blocks (docs/benchmarks.md, "Compile times").
SECONDS_PER_BYTE = 4.5e-5
SECONDS_PER_BLOCK = 1.0


@contextlib.contextmanager
def _lock(directory: Path, patience: float = 0.0) -> Iterator[bool]:
    """``compile.lock`` held (True; the file then holds this process's id) or held by another
    process for ``patience`` seconds (False). The compiler is patient: a process probing the
    lock (:func:`compiler_running`, :func:`compile_later`) holds it for microseconds."""
    deadline = time.monotonic() + patience
    with open(directory / "compile.lock", "a+") as f:
        while True:
            try:
                fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except OSError:
                if time.monotonic() >= deadline:
                    yield False
                    return
                time.sleep(0.05)
        try:
            f.truncate(0)
            f.write(f"{os.getpid()}\n")
            f.flush()
            yield True
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def compiler_running(directory: str | os.PathLike | None = None) -> int | None:
    """Process id of the compiler of ``directory`` (default :func:`planner.codegen.cache_dir`)
    while one runs (its process group id too: ``os.killpg`` stops it with its gcc), else None."""
    path = Path(directory or codegen.cache_dir()) / "compile.lock"
    if not path.exists():
        return None
    with _lock(path.parent) as free:
        if free:
            return None
    with contextlib.suppress(ValueError, OSError, IndexError):
        return int(path.read_text().split()[0])
    return None


def expected_seconds(directory: str | os.PathLike | None = None) -> float:
    """Seconds the queued blocks of ``directory`` are expected to take to compile on one free
    core (:data:`SECONDS_PER_BYTE`, :data:`SECONDS_PER_BLOCK`)."""
    sizes = []
    for path in Path(directory or codegen.cache_dir()).glob("*.casadi"):
        with contextlib.suppress(OSError):
            sizes.append(path.stat().st_size)
    return sum(SECONDS_PER_BLOCK + SECONDS_PER_BYTE * size for size in sizes)


def queue(
    functions: Sequence[ca.Function], directory: Path | None = None, limit: int | None = MAX_QUEUED
) -> int:
    """Queue the derivatives of block ``functions`` in ``directory`` (default the cache) unless
    compiled, queued or failed before (at most ``limit`` waiting; ``None``: no limit); returns
    how many blocks wait. Raises OSError for a cache that cannot be written."""
    directory = directory or codegen.cache_dir()
    cache.make_private(directory)
    if not cache.trusted(directory):
        return 0
    waiting = len(list(directory.glob("*.casadi")))
    for fn in functions:
        k = codegen.key(fn)
        if limit is not None and waiting >= limit:
            break
        if any((directory / f"{k}{suffix}").exists() for suffix in (".so", ".casadi")) or _failed(
            directory / f"{k}.failed"
        ):
            continue
        fd, tmp = tempfile.mkstemp(dir=directory, prefix=f".{k}.", suffix=".tmp")
        with os.fdopen(fd, "w") as f:
            f.write(codegen.queued_text(fn))
        os.replace(tmp, directory / f"{k}.casadi")
        waiting += 1
    return waiting


@dataclass
class _Child:
    """The compiler this process started: its process and the write end of its watch pipe."""

    process: subprocess.Popen
    watch: int
    directory: Path


#: The compilers this process started, by cache directory (one, unless the cache moved).
_children: dict[Path, _Child] = {}


def compile_later(functions: Sequence[ca.Function]) -> bool:
    """Queue the derivatives of block ``functions`` (:func:`queue`) and start the compiler as
    a child of this process unless one runs; returns whether it was started. Nothing raises
    (a cache problem is logged)."""
    directory = codegen.cache_dir()
    try:
        if not queue(functions, directory):
            return False
        with _lock(directory) as free:
            if not free:
                return False  # a compiler (ours or another process's) takes the queue
        mine = _children.pop(directory, None)
        if mine is not None:  # done with its queue, exiting
            with contextlib.suppress(subprocess.TimeoutExpired):
                mine.process.wait(timeout=5)
            _end(mine, 0.0)
        read, write = os.pipe()  # both ends close-on-exec: only the child's stdin keeps one
        root = str(Path(__file__).resolve().parents[1])
        code = ("import sys; sys.path.insert(0, sys.argv[2]); "
                "from planner import compiler; compiler.main(sys.argv[1])")  # fmt: skip
        process = subprocess.Popen(
            [sys.executable, "-c", code, str(directory), root],
            stdin=read, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, process_group=0,
        )  # fmt: skip
        os.close(read)
        if not _children:
            atexit.register(finish, 0.0)
        _children[directory] = _Child(process, write, directory)
        return True
    except (OSError, subprocess.SubprocessError) as error:
        codegen.write_log(directory, f"not queued: {error}")
        return False


def _forget_children() -> None:
    """In a forked child: the compilers are the parent's, not this process's (nor their watch
    pipes, which would keep them alive)."""
    for child in _children.values():
        with contextlib.suppress(OSError):
            os.close(child.watch)
    _children.clear()


os.register_at_fork(after_in_child=_forget_children)


@dataclass(frozen=True)
class Finished:
    """What :func:`finish` found: whether this process had started a compiler, and the blocks
    left queued with their expected seconds."""

    started: bool
    left: int
    left_seconds: float


def finish(wait: float | None = None, on_wait: Callable[[int, float], None] | None = None) -> Finished:
    """End the compilers this process started: wait while the queue is expected to take at
    most ``wait`` seconds (default ``PLANNER_COMPILE_WAIT`` or :data:`FINISH_S`; ``on_wait(left,
    seconds)`` is called once before waiting, to announce it), then stop them with their gcc
    (the block being compiled stays queued). Returns what it found and did (for the last
    cache directory)."""
    if wait is None:
        try:
            wait = float(os.environ.get("PLANNER_COMPILE_WAIT", FINISH_S))
        except ValueError:
            wait = FINISH_S
    finished = Finished(False, 0, 0.0)
    while _children:
        _, child = _children.popitem()
        finished = _end(child, wait, on_wait)
    return finished


def _end(child: _Child, wait: float, on_wait: Callable[[int, float], None] | None = None) -> Finished:
    left = expected_seconds(child.directory)
    if child.process.poll() is None and 0 < left <= wait:
        if on_wait is not None:
            on_wait(len(list(child.directory.glob("*.casadi"))), left)
        with contextlib.suppress(subprocess.TimeoutExpired, KeyboardInterrupt):
            child.process.wait(timeout=max(2 * wait, wait + 5))
    if child.process.poll() is None:  # SIGKILL: nothing asked of a process that may wait for a core
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(child.process.pid, signal.SIGKILL)
        child.process.wait()
    with contextlib.suppress(OSError):
        os.close(child.watch)
    queued = list(child.directory.glob("*.casadi"))
    return Finished(True, len(queued), expected_seconds(child.directory))


def idle_priority() -> None:
    """Run this process, and the processes it starts, only on CPU time nothing else wants:
    nice 19 and scheduling policy ``SCHED_IDLE``. The compiler stays in its parent's session,
    hence in its autogroup (``/proc/self/autogroup``), where ``SCHED_IDLE`` holds against the
    command's own work; a session of its own would be a group of equal weight whatever its nice
    value (measured: ``scripts/bench_background.py``, docs/benchmarks.md). Each step that the
    system refuses is skipped. ``PLANNER_COMPILE_IDLE=0`` keeps nice 19 alone (for tests that
    wait for the compiler on a busy machine, where an idle-priority one may wait minutes)."""
    with contextlib.suppress(OSError):
        os.nice(19)
    if os.environ.get("PLANNER_COMPILE_IDLE", "1") == "0":
        return
    with contextlib.suppress(OSError, AttributeError):
        os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))


def main(directory: str) -> None:
    """The compiler's process (:func:`compile_later` starts it): a thread that kills the whole
    process group (this process, its gcc and gcc's own children) when the watch pipe (stdin)
    closes, started first so that it keeps the normal priority (nice and the scheduling policy
    are per thread on Linux: it sleeps in ``read`` and runs at once when the command is gone);
    then :func:`idle_priority` and :func:`compile_queue`. SIGTERM kills the group too (the
    block being compiled stays queued; the next compiler removes its temporary directory)."""

    def watch() -> None:
        with contextlib.suppress(OSError):
            while os.read(0, 1):
                pass
        os.killpg(0, signal.SIGKILL)

    threading.Thread(target=watch, daemon=True).start()
    signal.signal(signal.SIGTERM, lambda *_: os.killpg(0, signal.SIGKILL))
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the command's Ctrl-C: the command stops us
    idle_priority()
    compile_queue(directory)


def compile_queue(
    directory: str | os.PathLike, on_block: Callable[[int, int, str, float], None] | None = None
) -> tuple[int, float]:
    """Holding ``compile.lock`` (else return at once), compile the queued blocks of
    ``directory``, smallest first, until none is left; ``on_block(done, total, name, seconds)``
    after each. Returns (blocks compiled, seconds)."""
    directory = Path(directory)
    start, done = time.perf_counter(), 0
    with _lock(directory, patience=2.0) as mine:
        if not mine:
            return 0, 0.0
        for stale in directory.glob(".*.*"):  # left by a compiler that was killed
            if stale.is_dir():
                shutil.rmtree(stale, ignore_errors=True)
        total = len(list(directory.glob("*.casadi")))
        while True:
            waiting = sorted(directory.glob("*.casadi"), key=lambda path: path.stat().st_size)
            if not waiting:
                return done, time.perf_counter() - start
            source = waiting[0]
            if cache.distrust(source) is None:
                tick = time.perf_counter()
                name = _compile_one(source)
                codegen.evict(directory, keep=source.stem)
                done += (directory / f"{source.stem}.so").exists()
                if on_block is not None:
                    on_block(done, max(total, done), name, time.perf_counter() - tick)
            else:  # not the user's own: not read, not compiled
                codegen.write_log(directory, f"{source.name} dropped: {cache.distrust(source)}")
                source.unlink(missing_ok=True)


def _compile_one(source: Path) -> str:
    """Compile the block serialized in ``source`` (``KEY.casadi``) to ``KEY.so``, checked at a
    random point against its SX derivatives; a failure leaves ``KEY.failed`` with the reason.
    Returns the block function's name (the key when it could not be read)."""
    directory, k = source.parent, source.stem
    name, stopped = k, False
    start = time.perf_counter()
    try:
        fn = codegen.read_queued(source)
        name = fn.name()
        if codegen.key(fn) != k:  # queued by another version of the planner: the next run queues it again
            codegen.write_log(directory, f"{source.name} dropped: queued by another version of the planner")
            return name
        functions = codegen.derivative_functions(fn, names=codegen.library_names(k))
        with tempfile.TemporaryDirectory(dir=directory, prefix=f".{k}.") as tmp:
            c_file, library = Path(tmp) / f"{k}.c", Path(tmp) / f"{k}.so"
            c_file.write_text(c_source(functions, CHUNK, tag=k))
            before = os.times()
            command = ["gcc", "-shared", "-fPIC", *codegen.FLAGS, "-o", str(library), str(c_file)]
            _gcc(command, Path(tmp) / "gcc.out")
            after = os.times()
            digest = codegen.digest(library)
            _check(functions, codegen.load_library(library, k, digest))
            (Path(tmp) / f"{k}.sha256").write_text(f"{digest}\n{fn.name()}\n")
            os.replace(Path(tmp) / f"{k}.sha256", directory / f"{k}.sha256")
            os.replace(library, directory / f"{k}.so")
            gcc = after.children_user - before.children_user + after.children_system - before.children_system
            size = c_file.stat().st_size / 1e6
            codegen.write_log(directory, f"{k}.so compiled: {size:.1f} MB of C, gcc {gcc:.1f} s CPU, "
                 f"{time.perf_counter() - start:.1f} s in all")
    except subprocess.CalledProcessError as error:
        if error.returncode == -signal.SIGXCPU:  # its CPU limit (_cpu_limit)
            _mark_failed(directory, k, f"gcc used more than {GCC_TIMEOUT_S:g} s of CPU and was killed")
        elif error.returncode < 0:  # gcc killed by a signal (an OOM kill, a user): the block is fine
            why = f"gcc killed by signal {-error.returncode}"
            codegen.write_log(directory, f"{k}: {why}; queued again at next use")
        else:
            _mark_failed(directory, k, f"gcc exited with {error.returncode}: {error.stderr or ''}")
    except subprocess.TimeoutExpired:
        why = f"gcc ran over {GCC_WALL_S:g} s and was killed"
        codegen.write_log(directory, f"{k}: {why}; queued again at next use")
    except Exception as error:  # noqa: BLE001 - a background failure is logged, never raised
        _mark_failed(directory, k, f"{type(error).__name__}: {error}")
    except BaseException:  # stopped (SIGTERM: SystemExit) with its command: the block stays queued
        stopped = True
        raise
    finally:
        if not stopped:
            source.unlink(missing_ok=True)
    return name


def _cpu_limit() -> None:
    """In gcc's process before it runs: SIGXCPU after :data:`GCC_TIMEOUT_S` of CPU (its cc1 and
    as inherit the limit)."""
    seconds = math.ceil(GCC_TIMEOUT_S)
    resource.setrlimit(resource.RLIMIT_CPU, (seconds, seconds + 1))


def _gcc(command: list[str], output: Path) -> None:
    """Run gcc under :func:`_cpu_limit`, its output into the file ``output`` (no pipe for a cc1
    left behind to hold open); killed after :data:`GCC_WALL_S` (``subprocess.TimeoutExpired``).
    A non-zero exit raises ``subprocess.CalledProcessError`` with gcc's output."""
    with open(output, "w+") as f:
        done = subprocess.run(command, stdout=f, stderr=subprocess.STDOUT, timeout=GCC_WALL_S,
                              preexec_fn=_cpu_limit, check=False)  # fmt: skip
        if done.returncode:
            f.seek(0)
            text = f.read()
            raise subprocess.CalledProcessError(done.returncode, command, text, text)


@functools.cache
def _stamp() -> str:
    """What a failure depends on besides the block: gcc's version and this module's source."""
    try:
        version = subprocess.run(["gcc", "-dumpfullversion"], capture_output=True, text=True,
                                 timeout=30).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        version = "unknown"
    return f"gcc {version} source {codegen.SOURCE}"


def _mark_failed(directory: Path, k: str, message: str) -> None:
    """Log a failed compile of block ``k`` and leave ``KEY.failed``: its first line the
    :func:`_stamp`, then the reason."""
    message = message.strip()[-2000:]
    codegen.write_log(directory, f"{k} failed: {message}")
    with contextlib.suppress(OSError):
        (directory / f"{k}.failed").write_text(f"{_stamp()}\n{message}\n")


def _failed(marker: Path) -> bool:
    """Whether ``marker`` (``KEY.failed``) records a failure with this compiler and this source;
    a stale one (another gcc, another version of this module) is removed: the block is retried."""
    try:
        stamp = marker.read_text().split("\n", 1)[0]
    except OSError:
        return False
    if stamp == _stamp():
        return True
    marker.unlink(missing_ok=True)
    return False


def _check(functions: Sequence[ca.Function], compiled: Sequence[ca.Function]) -> None:
    """Compiled and SX functions agree at a random point (ValueError otherwise)."""
    rng = np.random.default_rng(0)
    for fn, ext in zip(functions, compiled, strict=True):
        args = [rng.normal(size=fn.sparsity_in(i).nnz()) for i in range(fn.n_in())]
        for mine, theirs in zip(ext.call(args), fn.call(args), strict=True):
            a, b = np.array(mine.nonzeros()), np.array(theirs.nonzeros())
            if a.shape != b.shape or not np.allclose(a, b, rtol=1e-9, atol=1e-12, equal_nan=True):
                raise ValueError(f"{ext.name()} differs from the SX function at a random point")
