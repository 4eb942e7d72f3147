"""What ``planner cache`` shows, prepares and clears: the compiled block derivatives
(:mod:`planner.codegen`, :mod:`planner.compiler`) and the built robots (:mod:`robots.cache`).

``planner cache`` lists every entry with its size and last use, what is queued (with the
compile time expected) and what is compiling; ``planner cache warm [PROBLEM ...]`` transcribes
the problems named (catalogue names or scripts; none: just the queue) and compiles their
blocks in the foreground, block by block; ``planner cache clear`` deletes the user's own
entries (``--robots`` or ``--blocks`` alone).
"""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from planner import codegen, compiler


def _megabytes(size: int) -> str:
    return f"{size / 2**20:.1f} MB"


def _ago(stamp: float) -> str:
    seconds = max(time.time() - stamp, 0.0)
    for unit, length in (("d", 86400), ("h", 3600), ("min", 60)):
        if seconds >= length:
            return f"{seconds / length:.0f} {unit} ago"
    return f"{seconds:.0f} s ago"


def robot_entries() -> list[tuple[str, int, float]]:
    """The robot cache's entries: (file name, bytes, modification time), newest first."""
    from robots import cache as robot_cache

    directory = robot_cache.cache_dir()
    found = []
    for path in directory.glob("*.npz"):
        with contextlib.suppress(OSError):
            found.append((path.name, path.stat().st_size, path.stat().st_mtime))
    return sorted(found, key=lambda entry: -entry[2])


def report() -> str:
    """The text of ``planner cache``: both caches, entry by entry."""
    from robots import cache as robot_cache

    directory = codegen.cache_dir()
    blocks = codegen.entries(directory)
    compiled = [e for e in blocks if e.state == "compiled"]
    size = sum(e.size for e in compiled)
    state = "off (PLANNER_COMPILE=0)" if os.environ.get("PLANNER_COMPILE", "1") == "0" else "on"
    lines = [f"compiled derivatives: {directory} (compiling {state})",
             f"  {len(compiled)} compiled block(s), {_megabytes(size)} of "
             f"{_megabytes(codegen.CACHE_LIMIT_BYTES)} (least recently used evicted beyond)"]  # fmt: skip
    for entry in blocks:
        lines.append(f"  {entry.key}  {entry.state:<8} {_megabytes(entry.size):>9}  {_ago(entry.used):<12} "
                     f"{entry.name}")  # fmt: skip
    queued = [e for e in blocks if e.state == "queued"]
    if queued:
        expected = compiler.expected_seconds(directory)
        lines.append(f"  queued: {len(queued)} block(s), about {expected:.0f} s of compiling: "
                     "`planner cache warm` compiles them now")  # fmt: skip
    running = compiler.compiler_running(directory) if directory.exists() else None
    lines.append(f"  compiling now: process {running}" if running else "  compiling now: nothing")
    log = codegen.log_path()
    if log.exists():
        lines.append(f"  log: {log}")
    robots = robot_entries()
    lines.append(f"robots: {robot_cache.cache_dir()}: {len(robots)} built robot(s), "
                 f"{_megabytes(sum(size for _, size, _ in robots))}")  # fmt: skip
    for name, size, used in robots:
        lines.append(f"  {name:<52} {_megabytes(size):>9}  {_ago(used)}")
    return "\n".join(lines)


def clear(blocks: bool = True, robots: bool = True) -> tuple[int, int]:
    """Delete the user's own entries of the block cache (``blocks``: libraries, queue, failure
    marks, log) and of the robot cache (``robots``); returns (files deleted, bytes freed).
    Nothing is deleted while a compiler runs on the block cache (``CacheBusyError``)."""
    from planner.cache import distrust
    from planner.errors import CacheBusyError
    from robots import cache as robot_cache

    paths: list[Path] = []
    directory = codegen.cache_dir()
    if blocks and directory.exists():
        running = compiler.compiler_running(directory)
        if running is not None:
            raise CacheBusyError(f"a compiler (process {running}) is working on {directory}: "
                                 "let its command finish, or stop it, then clear")  # fmt: skip
        paths += [p for p in directory.iterdir() if p.is_file() and p.name != "compile.lock"]
    if robots and robot_cache.cache_dir().exists():
        paths += [p for p in robot_cache.cache_dir().iterdir() if p.is_file()]
    files = freed = 0
    for path in paths:
        with contextlib.suppress(OSError):
            if distrust(path) is None:
                size = path.stat().st_size
                path.unlink()
                files, freed = files + 1, freed + size
    return files, freed


def warm(
    problems: Sequence[str],
    params: dict[str, Any],
    on_block: Callable[[int, int, str, float], None] | None = None,
) -> tuple[int, float]:
    """Transcribe each of ``problems`` with ``params``, queue its blocks that are not compiled,
    then compile the whole queue in this process (``on_block(done, total, name, seconds)``
    after each block); returns (blocks compiled, seconds). A problem that does not build
    raises its ``ProblemError`` before any compiling."""
    import problems as catalogue
    from planner.nlp import NLP

    directory = codegen.cache_dir()
    functions = []
    for name in problems:
        nlp = NLP(catalogue.build(name, **params))
        functions += [block.function for block in nlp.block_nlp.blocks]
    unique = {codegen.key(fn): fn for fn in functions}
    waiting = [fn for k, fn in unique.items() if not (directory / f"{k}.so").exists()]
    compiler.queue(waiting, directory, limit=None)
    return compiler.compile_queue(directory, on_block=on_block)
