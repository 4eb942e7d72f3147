"""Compiled block derivatives: the C code of :mod:`planner.c_source`, compiled by gcc and cached.

The cache: :func:`load` returns the compiled (gradient, Jacobian, Lagrangian Hessian) of a
block function from ``$XDG_CACHE_HOME/cwc-planner/codegen/KEY.so`` (default ``~/.cache``),
``KEY`` a hash of the function's serialized expression, the CasADi version, the compiler and
its flags, and the sources of this module and the C writer. On a miss the caller uses the
interpreted functions and
:func:`compile_later` queues the block (``KEY.casadi``) for **one** detached background process
at idle priority (:func:`idle_priority`; a lock file, ``compile.lock``, lets one run at a time)
that compiles every queued block, checks the library against the SX functions at a random point
and moves it into place with ``os.replace``; it outlives the process that started it. A gcc
that uses more than :data:`GCC_TIMEOUT_S` of CPU is killed and its block marked failed. A
failure is logged in ``compile.log`` and leaves ``KEY.failed`` stamped with the compiler's
version and this module's source: not retried until either changes (a gcc killed by another
signal, or after :data:`GCC_WALL_S` of waiting for a core, is no failure of the block: it is
queued again at its next use). A
library is loaded only when it and its directory are the user's own and writable by nobody else
(:mod:`planner.cache`: loading a library runs its constructors), its bytes match the SHA-256 its
compiler recorded (``KEY.sha256``: the dynamic loader would crash on a truncated file) and it
carries its key; else it is deleted and queued again. Nothing here raises for a cache or
compiler problem: the interpreted functions are always the fallback.
``PLANNER_COMPILE=0`` turns it all off; without gcc the derivatives stay interpreted (a note
says so once).

This module imports only casadi, the standard library and :mod:`planner.cache` (the same): the
background process loads it by file path, with this source tree on its path.
"""

from __future__ import annotations

import _ctypes
import contextlib
import ctypes
import fcntl
import functools
import hashlib
import math
import os
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator, Sequence
from pathlib import Path

import casadi as ca
import numpy as np

from planner import cache
from planner.c_source import CHUNK, c_source

#: gcc flags (with :data:`CHUNK`, the fastest compile for the full speed-up: docs/benchmarks.md,
#: "Compiled derivatives").
FLAGS = ("-Og",)
#: Queued blocks beyond which no more are queued (a sweep of structurally different cases
#: would otherwise queue minutes of compiling that no later run reuses).
MAX_QUEUED = 8
#: CPU seconds one gcc may use before it is killed and its block marked failed (the largest
#: block, the full-dynamics Hessian, compiles in about a minute of CPU).
GCC_TIMEOUT_S = 900.0
#: Wall seconds one gcc may run before it is killed and its block queued again at its next use
#: (no failure: at idle priority on a busy machine a gcc may wait long for a core).
GCC_WALL_S = 4 * 3600.0
#: Bytes the compiled libraries of the cache may take: after each compile the least recently
#: used ones (their ``KEY.sha256`` is touched at every load) are deleted until they fit.
CACHE_LIMIT_BYTES = 256 * 2**20
DERIVATIVES = ("gradient", "jacobian", "hessian")

def derivative_functions(
    fn: ca.Function, cse: bool = False, names: Sequence[str] = tuple(f"block_{d}" for d in DERIVATIVES)
) -> tuple[ca.Function, ca.Function, ca.Function]:
    """SX (gradient, Jacobian, Lagrangian Hessian) of a block function ``fn(z, p) -> (g, l)``:
    ``(z, p) -> dl/dz``, ``(z, p) -> dg/dz`` and ``(z, p, lam, sigma) -> d²(sigma l + lam·g)/dz²``
    (both triangles), named ``names``; ``cse``: common-subexpression elimination when creating them."""
    z, p = ca.SX.sym("z", fn.size1_in(0)), ca.SX.sym("p", fn.size1_in(1))
    g, objective = fn(z, p)
    lam, sigma = ca.SX.sym("lam", g.shape[0]), ca.SX.sym("sigma")
    lagrangian = sigma * objective + (ca.dot(lam, g) if g.shape[0] else 0)
    options = {"cse": cse}
    gradient, jacobian, hessian = names
    return (
        ca.Function(gradient, [z, p], [ca.gradient(objective, z)], options),
        ca.Function(jacobian, [z, p], [ca.jacobian(g, z)], options),
        ca.Function(hessian, [z, p, lam, sigma], [ca.hessian(lagrangian, z)[0]], options),
    )


def cache_dir() -> Path:
    """``$XDG_CACHE_HOME/cwc-planner/codegen`` (``~/.cache`` by default)."""
    return cache.cache_dir("codegen")


_noted: list[str] = []


def available() -> bool:
    """Whether compiled derivatives are on: ``PLANNER_COMPILE`` is not ``0`` and gcc is found
    (else a one-line note on stderr, once per process)."""
    if os.environ.get("PLANNER_COMPILE", "1") == "0":
        return False
    if shutil.which("gcc") is None:
        if not _noted:
            _noted.append("gcc")
            print("note: gcc not found: the block derivatives stay interpreted (PLANNER_COMPILE=0: no note)",
                  file=sys.stderr)
        return False
    return True


#: Hash of the sources of this module and of the C writer as imported (a compiler started before
#: an upgrade keeps its own).
_SOURCE = hashlib.sha256(
    b"".join(Path(m).read_bytes() for m in (__file__, sys.modules["planner.c_source"].__file__))
).hexdigest()


def key(fn: ca.Function) -> str:
    """Cache key of a block function: a hash of its serialized expression, the CasADi
    version, the compiler, :data:`FLAGS`, :data:`~planner.c_source.CHUNK` and the sources of this
    module and :mod:`planner.c_source`."""
    h = hashlib.sha256(fn.serialize().encode())
    h.update(f"{ca.__version__} gcc {' '.join(FLAGS)} chunk {CHUNK} {_SOURCE}".encode())
    return h.hexdigest()[:32]


def _names(k: str) -> list[str]:
    return [f"cwc_{k}_{d}" for d in DERIVATIVES]


def _log(directory: Path, message: str) -> None:
    with contextlib.suppress(OSError), open(directory / "compile.log", "a", encoding="utf-8") as f:
        f.write(f"{time.strftime('%Y-%m-%d %H:%M:%S')} [{os.getpid()}] {message}\n")


def _digest(library: Path) -> str:
    return hashlib.sha256(library.read_bytes()).hexdigest()


def _load_library(library: Path, k: str, digest: str | None = None) -> tuple[ca.Function, ...]:
    """The three externals of ``library`` after checking its bytes against ``digest`` (the
    SHA-256 its compiler recorded in ``KEY.sha256`` when None: a truncated library would crash
    the dynamic loader) and that it carries key ``k`` (OSError, RuntimeError or ValueError
    otherwise)."""
    recorded = digest or library.with_suffix(".sha256").read_text().strip()
    if _digest(library) != recorded:
        raise ValueError(f"{library.name} does not match its recorded SHA-256")
    handle = ctypes.CDLL(str(library))
    tag_fn = handle.cwc_codegen_tag
    tag_fn.restype = ctypes.c_char_p
    tag = tag_fn()
    if tag != k.encode():
        # unloaded, else the dynamic loader would hand this library out again for this path
        _ctypes.dlclose(handle._handle)
        raise ValueError(f"{library.name} carries key {tag!r}")
    return tuple(ca.external(name, str(library)) for name in _names(k))


def load(fn: ca.Function) -> tuple[ca.Function, ...] | None:
    """The compiled (gradient, Jacobian, Hessian) of ``fn`` (as :func:`derivative_functions`)
    from the cache, or ``None`` on a miss. A library that does not load, carries another key
    or does not fit ``fn``'s inputs is deleted (and logged): a miss."""
    directory, k = cache_dir(), key(fn)
    library = directory / f"{k}.so"
    if not library.exists():
        return None
    if not (cache.trusted(library) and cache.trusted(library.with_suffix(".sha256"))):
        return None  # another user's file: left alone, never loaded
    try:
        functions = _load_library(library, k)
        sizes = [f.size1_in(0) for f in functions] + [f.size1_in(1) for f in functions]
        if sizes != [fn.size1_in(0)] * 3 + [fn.size1_in(1)] * 3:
            raise ValueError(f"{library.name} has inputs of sizes {sizes}")
        with contextlib.suppress(OSError):
            os.utime(library.with_suffix(".sha256"))  # its last use (evict)
        return functions
    except (OSError, RuntimeError, ValueError, AttributeError) as error:
        _log(directory, f"{library.name} ignored and deleted: {error}")
        for path in (library, library.with_suffix(".sha256")):
            with contextlib.suppress(OSError):
                path.unlink()
        return None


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
    """Process id of the background compiler of ``directory`` (default :func:`cache_dir`)
    while one runs (its session id too: ``os.killpg`` stops it with its gcc), else None."""
    path = Path(directory or cache_dir()) / "compile.lock"
    if not path.exists():
        return None
    with _lock(path.parent) as free:
        if free:
            return None
    with contextlib.suppress(ValueError, OSError, IndexError):
        return int(path.read_text().split()[0])
    return None


def queued(directory: str | os.PathLike | None = None) -> set[str]:
    """Keys of the blocks waiting for the compiler in ``directory`` (default :func:`cache_dir`)."""
    return {path.stem for path in Path(directory or cache_dir()).glob("*.casadi")}


def log_path() -> Path:
    """The compiler's log, ``compile.log`` in :func:`cache_dir`."""
    return cache_dir() / "compile.log"


def compile_later(functions: Sequence[ca.Function]) -> bool:
    """Queue the derivatives of block ``functions`` for compiling and start the background
    compiler unless one runs; returns whether it was started. A block already compiled,
    queued or failed before is not queued again; nothing raises (a cache problem is logged)."""
    directory = cache_dir()
    try:
        cache.make_private(directory)
        if not cache.trusted(directory):
            return False
        queued = len(list(directory.glob("*.casadi")))
        for fn in functions:
            k = key(fn)
            if queued >= MAX_QUEUED:
                break
            if any((directory / f"{k}{suffix}").exists() for suffix in (".so", ".casadi")) or _failed(
                directory / f"{k}.failed"
            ):
                continue
            fd, tmp = tempfile.mkstemp(dir=directory, prefix=f".{k}.", suffix=".tmp")
            with os.fdopen(fd, "w") as f:
                f.write(fn.serialize())
            os.replace(tmp, directory / f"{k}.casadi")
            queued += 1
        if not queued:
            return False
        with _lock(directory) as free:
            if not free:
                return False  # the running compiler takes the queue too
        # sh runs the compiler in the background and exits at once (reaped here); the
        # compiler starts its own session, so neither Ctrl-C nor the end of this process stops it
        loader = (
            "import importlib.util as u, sys; sys.path.insert(0, sys.argv[3]); "
            "s = u.spec_from_file_location('cwc_codegen', sys.argv[1]); "
            "m = u.module_from_spec(s); s.loader.exec_module(m); m.background_compiler(sys.argv[2])"
        )
        subprocess.run(
            ["sh", "-c", '"$@" </dev/null >/dev/null 2>&1 &', "sh", sys.executable, "-c", loader,
             __file__, str(directory), str(Path(__file__).resolve().parents[1])],
            check=True, timeout=30,
        )  # fmt: skip
        return True
    except (OSError, subprocess.SubprocessError) as error:
        _log(directory, f"not queued: {error}")
        return False


def idle_priority() -> None:
    """Run this process, and the processes it starts, only on CPU time nothing else wants:
    nice 19, scheduling policy ``SCHED_IDLE`` and nice 19 for its session's autogroup
    (``/proc/self/autogroup``). With the kernel's autogroup scheduling each session is a group
    of equal weight whatever its processes' nice values or policies, so a process in a session
    of its own takes a whole core's share from a busy caller unless its autogroup is niced
    (measured: ``scripts/bench_background.py``, docs/benchmarks.md); ``SCHED_IDLE`` holds where
    no autogroup applies (a process in a cgroup of its own user's). Each step that the system
    refuses is skipped. ``PLANNER_COMPILE_IDLE=0`` keeps nice 19 alone (for tests that wait
    for the compiler on a busy machine, where an idle-priority one may wait minutes for a core)."""
    with contextlib.suppress(OSError):
        os.nice(19)
    if os.environ.get("PLANNER_COMPILE_IDLE", "1") == "0":
        return
    with contextlib.suppress(OSError, AttributeError):
        os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
    with contextlib.suppress(OSError):
        Path("/proc/self/autogroup").write_text("19")


def background_compiler(directory: str) -> None:
    """The detached process :func:`compile_later` starts: its own session at
    :func:`idle_priority`, SIGTERM unwinding (temporary files removed; the next run queues the
    block again), then :func:`compile_queue`."""
    with contextlib.suppress(OSError):
        os.setsid()
    idle_priority()
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(1))
    compile_queue(directory)


def compile_queue(directory: str | os.PathLike) -> None:
    """Holding ``compile.lock`` (else return at once), compile the queued blocks of
    ``directory``, smallest first, until none is left."""
    directory = Path(directory)
    with _lock(directory, patience=2.0) as mine:
        if not mine:
            return
        for stale in directory.glob(".*.*"):  # left by a compiler that was killed
            if stale.is_dir():
                shutil.rmtree(stale, ignore_errors=True)
        while True:
            queue = sorted(directory.glob("*.casadi"), key=lambda path: path.stat().st_size)
            if not queue:
                return
            if cache.distrust(queue[0]) is None:
                _compile_one(queue[0])
                evict(directory, keep=queue[0].stem)
            else:  # not the user's own: not read, not compiled
                _log(directory, f"{queue[0].name} dropped: {cache.distrust(queue[0])}")
                queue[0].unlink(missing_ok=True)


def evict(directory: str | os.PathLike, limit: int | None = None, keep: str | None = None) -> list[str]:
    """Delete the least recently used compiled blocks of ``directory`` (their last use: the
    modification time of ``KEY.sha256``, touched by :func:`load`) until their libraries take at
    most ``limit`` bytes (default :data:`CACHE_LIMIT_BYTES`), never block ``keep``; returns the
    keys deleted (logged). Files that are not the user's own are neither counted nor deleted."""
    directory = Path(directory)
    limit = CACHE_LIMIT_BYTES if limit is None else limit
    entries = []
    for library in directory.glob("*.so"):
        stamp = library.with_suffix(".sha256")
        with contextlib.suppress(OSError):
            if cache.trusted(library):
                used = stamp.stat().st_mtime_ns if stamp.exists() else 0
                entries.append((used, library.stat().st_size, library))
    total = sum(size for _, size, _ in entries)
    deleted = []
    for _, size, library in sorted(entries, key=lambda entry: entry[0]):
        if total <= limit:
            break
        if library.stem == keep:
            continue
        for path in (library, library.with_suffix(".sha256")):
            with contextlib.suppress(OSError):
                path.unlink()
        total -= size
        deleted.append(library.stem)
    if deleted:
        over = f"cache over {limit / 2**20:g} MB"
        _log(directory, f"evicted {len(deleted)} least recently used block(s) ({over}): {', '.join(deleted)}")
    return deleted


def _compile_one(source: Path) -> None:
    """Compile the block serialized in ``source`` (``KEY.casadi``) to ``KEY.so``, checked at a
    random point against its SX derivatives; a failure leaves ``KEY.failed`` with the reason."""
    directory, k = source.parent, source.stem
    start = time.perf_counter()
    try:
        fn = ca.Function.deserialize(source.read_text())
        if key(fn) != k:  # queued by another version of this module: the next run queues it again
            _log(directory, f"{source.name} dropped: queued by another version of planner/codegen.py")
            return
        functions = derivative_functions(fn, names=_names(k))
        with tempfile.TemporaryDirectory(dir=directory, prefix=f".{k}.") as tmp:
            c_file, library = Path(tmp) / f"{k}.c", Path(tmp) / f"{k}.so"
            c_file.write_text(c_source(functions, CHUNK, tag=k))
            before = os.times()
            _gcc(["gcc", "-shared", "-fPIC", *FLAGS, "-o", str(library), str(c_file)], Path(tmp) / "gcc.out")
            after = os.times()
            digest = _digest(library)
            _check(functions, _load_library(library, k, digest))
            (Path(tmp) / f"{k}.sha256").write_text(digest + "\n")
            os.replace(Path(tmp) / f"{k}.sha256", directory / f"{k}.sha256")
            os.replace(library, directory / f"{k}.so")
            gcc = after.children_user - before.children_user + after.children_system - before.children_system
            size = c_file.stat().st_size / 1e6
            _log(directory, f"{k}.so compiled: {size:.1f} MB of C, gcc {gcc:.1f} s CPU, "
                 f"{time.perf_counter() - start:.1f} s in all")
    except subprocess.CalledProcessError as error:
        if error.returncode == -signal.SIGXCPU:  # its CPU limit (_cpu_limit)
            _mark_failed(directory, k, f"gcc used more than {GCC_TIMEOUT_S:g} s of CPU and was killed")
        elif error.returncode < 0:  # gcc killed by a signal (an OOM kill, a user): the block is fine
            _log(directory, f"{k}: gcc killed by signal {-error.returncode}; queued again at its next use")
        else:
            _mark_failed(directory, k, f"gcc exited with {error.returncode}: {error.stderr or ''}")
    except subprocess.TimeoutExpired:
        _log(directory, f"{k}: gcc ran more than {GCC_WALL_S:g} s and was killed; queued again at next use")
    except Exception as error:  # noqa: BLE001 - a background failure is logged, never raised
        _mark_failed(directory, k, f"{type(error).__name__}: {error}")
    finally:
        source.unlink(missing_ok=True)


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
    return f"gcc {version} source {_SOURCE}"


def _mark_failed(directory: Path, k: str, message: str) -> None:
    """Log a failed compile of block ``k`` and leave ``KEY.failed``: its first line the
    :func:`_stamp`, then the reason."""
    message = message.strip()[-2000:]
    _log(directory, f"{k} failed: {message}")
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
