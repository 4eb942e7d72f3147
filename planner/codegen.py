"""Compiled block derivatives: the C code of :mod:`planner.c_source`, compiled by gcc and cached.

The cache: :func:`load` returns the compiled (gradient, Jacobian, Lagrangian Hessian) of a
block function from ``$XDG_CACHE_HOME/cwc-planner/codegen/KEY.so`` (default ``~/.cache``),
``KEY`` a hash of the function's serialized expression, the CasADi version, the compiler and
its flags, and the sources of this module and the C writer. On a miss the caller uses the
interpreted functions and queues the block for :mod:`planner.compiler` (``KEY.casadi``), which
compiles it in a process that lives no longer than the command that started it.
A library is loaded only when it and its directory are the user's own and writable by nobody
else (:mod:`planner.cache`: loading a library runs its constructors), its bytes match the
SHA-256 its compiler recorded (``KEY.sha256``: the dynamic loader would crash on a truncated
file) and it carries its key; else it is deleted and queued again. The libraries take at most
:data:`CACHE_LIMIT_BYTES`, the least recently used evicted first (:func:`evict`); :func:`entries`
lists the cache (``planner cache``). Nothing here raises for a cache or compiler problem: the
interpreted functions are always the fallback. ``PLANNER_COMPILE=0`` turns it all off; without
gcc the derivatives stay interpreted (a note says so once).

This module imports only casadi, numpy, the standard library and :mod:`planner.cache`.
"""


from __future__ import annotations

import _ctypes
import contextlib
import ctypes
import hashlib
import os
import shutil
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import casadi as ca

from planner import cache
from planner.c_source import CHUNK

#: gcc flags (with :data:`CHUNK`, the fastest compile for the full speed-up: docs/benchmarks.md,
#: "Compiled derivatives").
FLAGS = ("-Og",)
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
SOURCE = hashlib.sha256(
    b"".join(Path(m).read_bytes() for m in (__file__, sys.modules["planner.c_source"].__file__))
).hexdigest()


def key(fn: ca.Function) -> str:
    """Cache key of a block function: a hash of its serialized expression, the CasADi
    version, the compiler, :data:`FLAGS`, :data:`~planner.c_source.CHUNK` and the sources of this
    module and :mod:`planner.c_source`."""
    h = hashlib.sha256(fn.serialize().encode())
    h.update(f"{ca.__version__} gcc {' '.join(FLAGS)} chunk {CHUNK} {SOURCE}".encode())
    return h.hexdigest()[:32]


def library_names(k: str) -> list[str]:
    return [f"cwc_{k}_{d}" for d in DERIVATIVES]


def write_log(directory: Path, message: str) -> None:
    with contextlib.suppress(OSError), open(directory / "compile.log", "a", encoding="utf-8") as f:
        f.write(f"{time.strftime('%Y-%m-%d %H:%M:%S')} [{os.getpid()}] {message}\n")


def digest(library: Path) -> str:
    return hashlib.sha256(library.read_bytes()).hexdigest()


def load_library(library: Path, k: str, expected: str | None = None) -> tuple[ca.Function, ...]:
    """The three externals of ``library`` after checking its bytes against ``expected`` (the
    SHA-256 its compiler recorded in ``KEY.sha256`` when None: a truncated library would crash
    the dynamic loader) and that it carries key ``k`` (OSError, RuntimeError or ValueError
    otherwise)."""
    recorded = expected or library.with_suffix(".sha256").read_text().split("\n", 1)[0].strip()
    if digest(library) != recorded:
        raise ValueError(f"{library.name} does not match its recorded SHA-256")
    handle = ctypes.CDLL(str(library))
    tag_fn = handle.cwc_codegen_tag
    tag_fn.restype = ctypes.c_char_p
    tag = tag_fn()
    if tag != k.encode():
        # unloaded, else the dynamic loader would hand this library out again for this path
        _ctypes.dlclose(handle._handle)
        raise ValueError(f"{library.name} carries key {tag!r}")
    return tuple(ca.external(name, str(library)) for name in library_names(k))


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
        functions = load_library(library, k)
        sizes = [f.size1_in(0) for f in functions] + [f.size1_in(1) for f in functions]
        if sizes != [fn.size1_in(0)] * 3 + [fn.size1_in(1)] * 3:
            raise ValueError(f"{library.name} has inputs of sizes {sizes}")
        with contextlib.suppress(OSError):
            os.utime(library.with_suffix(".sha256"))  # its last use (evict)
        return functions
    except (OSError, RuntimeError, ValueError, AttributeError) as error:
        write_log(directory, f"{library.name} ignored and deleted: {error}")
        for path in (library, library.with_suffix(".sha256")):
            with contextlib.suppress(OSError):
                path.unlink()
        return None


def queued(directory: str | os.PathLike | None = None) -> set[str]:
    """Keys of the blocks waiting for the compiler in ``directory`` (default :func:`cache_dir`)."""
    return {path.stem for path in Path(directory or cache_dir()).glob("*.casadi")}


@dataclass(frozen=True)
class Entry:
    """A block of the cache: its key, the block function's name (empty when not recorded), its
    state (``compiled``, ``queued`` or ``failed``), bytes on disk and last use (s since the
    epoch: the last load of a compiled block, else when it was written)."""

    key: str
    name: str
    state: str
    size: int
    used: float


def entries(directory: str | os.PathLike | None = None) -> list[Entry]:
    """The blocks of ``directory`` (default :func:`cache_dir`), most recently used first; files
    that are not the user's own are left out."""
    directory = Path(directory or cache_dir())
    found = []
    for suffix, state in ((".so", "compiled"), (".casadi", "queued"), (".failed", "failed")):
        for path in directory.glob(f"*{suffix}"):
            with contextlib.suppress(OSError, IndexError):
                if cache.distrust(path) is not None:
                    continue
                stamp = path.with_suffix(".sha256") if state == "compiled" else path
                name = ""
                if state == "compiled" and stamp.exists():
                    name = (stamp.read_text().split("\n") + [""])[1].strip()
                elif state == "queued":
                    with open(path) as f:
                        head = f.read(200)
                    name = head.split("\n", 1)[0] if "\n" in head else ""
                found.append(Entry(path.stem, name, state, path.stat().st_size, stamp.stat().st_mtime))
    return sorted(found, key=lambda entry: -entry.used)


def queued_text(fn: ca.Function) -> str:
    """What ``KEY.casadi`` holds for block ``fn``: its name on a line, then the serialized function."""
    return f"{fn.name()}\n{fn.serialize()}"


def read_queued(path: Path) -> ca.Function:
    """The block function of the queued file ``path`` (:func:`queued_text`, or the bare
    serialized function)."""
    text = path.read_text()
    return ca.Function.deserialize(text.split("\n", 1)[-1])


def log_path() -> Path:
    """The compiler's log, ``compile.log`` in :func:`cache_dir`."""
    return cache_dir() / "compile.log"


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
        over = f"{len(deleted)} least recently used block(s) (cache over {limit / 2**20:g} MB)"
        write_log(directory, f"evicted {over}: {', '.join(deleted)}")
    return deleted


