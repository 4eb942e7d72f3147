"""The planner's on-disk caches: where they live and whether an entry can be trusted.

Caches live under ``$XDG_CACHE_HOME/cwc-planner`` (``~/.cache`` by default), one directory each
(``codegen``, ``robots``), created readable and writable by the user only (0700). An entry is
**trusted** only when it, its directory and every directory up to the cache root belong to this
user and none of them is writable by the group or others: what another user could have written
is never loaded (a compiled library runs its constructors when loaded; a pickle runs code when
read). An untrusted entry is ignored, and said so once per process on stderr.

This module imports only the standard library (the compiler process loads it too).
"""

from __future__ import annotations

import os
import stat
import sys
from pathlib import Path

ROOT_NAME = "cwc-planner"
_told: set[str] = set()


def cache_root() -> Path:
    """``$XDG_CACHE_HOME/cwc-planner`` (``~/.cache/cwc-planner`` when the variable is unset)."""
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / ROOT_NAME


def cache_dir(name: str) -> Path:
    """The cache directory ``name`` under :func:`cache_root` (not created)."""
    return cache_root() / name


def make_private(directory: Path) -> None:
    """Create ``directory`` (and the cache root above it) with mode 0700 where missing."""
    root = cache_root()
    for path in [*reversed(directory.relative_to(root).parents), directory.relative_to(root)]:
        target = root / path
        if not target.exists():
            target.mkdir(mode=0o700, parents=True, exist_ok=True)


def distrust(path: Path) -> str | None:
    """Why ``path`` (a cache entry or directory) is not to be trusted, or ``None``: it and every
    directory from it up to :func:`cache_root` must be this user's and not group/other-writable
    (``lstat``: a symbolic link is judged itself, and is refused)."""
    root = cache_root()
    try:
        chain = [path, *[p for p in path.parents if p == root or root in p.parents]]
    except ValueError:
        chain = [path]
    for item in chain:
        try:
            info = os.lstat(item)
        except FileNotFoundError:
            continue
        why = distrust_stat(item, info)
        if why is not None:
            return why
    return None


def distrust_stat(path: Path, info: os.stat_result) -> str | None:
    """Why the file or directory ``path`` whose status is ``info`` (an ``lstat``, or the
    ``fstat`` of the open file) is not to be trusted, or ``None``: a symbolic link, another
    user's, or writable by the group or others."""
    uid = os.geteuid()
    if stat.S_ISLNK(info.st_mode):
        return f"{path} is a symbolic link"
    if info.st_uid != uid:
        return f"{path} belongs to user id {info.st_uid}, not to this user ({uid})"
    if info.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        return f"{path} is writable by others (mode {stat.S_IMODE(info.st_mode):o})"
    return None


def trusted(path: Path) -> bool:
    """Whether ``path`` can be trusted (:func:`distrust`); an untrusted one is reported once per
    process on stderr, with what to do."""
    why = distrust(path)
    if why is None:
        return True
    if why not in _told:
        _told.add(why)
        print(f"note: cache entry ignored: {why} (remove it, or `chmod go-w` what is yours)",
              file=sys.stderr)
    return False
