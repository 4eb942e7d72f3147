"""Atomic file output: write to a temporary file beside the target, then rename.

Every file the planner writes (solutions, plots, HTML views, sweep tables, exports) goes
through :func:`atomic_open` (or :func:`atomic_path`, for a library that writes a file by name),
so an interrupted write leaves the previous file or none, and a full disk or quota is a
:class:`~planner.errors.DiskFullError` naming the file and the space left. Commands call
:func:`check_writable` on their output paths before any work, so a mistyped path fails at once
instead of after a long solve.
"""

from __future__ import annotations

import contextlib
import errno
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO

from planner.errors import DiskFullError, OutputError

NAME_MAX = 255
"""Bytes of one file name (every Linux file system's limit)."""
PATH_MAX = 4096
"""Bytes of a whole path (Linux's limit)."""
FULL = frozenset({errno.ENOSPC, errno.EDQUOT})
"""The errors of a write the disk cannot take: a full file system, a used-up quota."""


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike, mode: str = "wb") -> Iterator[IO]:
    """Open a temporary file for writing that replaces ``path`` when the block succeeds.

    A failed block leaves ``path`` untouched and removes the temporary file. The file
    gets the usual permissions (``0o666`` minus the umask), not ``mkstemp``'s 0600.
    """
    path = Path(path)
    with _disk_full_named(path):
        path.parent.mkdir(parents=True, exist_ok=True)
        # the name's first 50 characters: the temporary name fits NAME_MAX whenever the name does
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name[:50]}.", suffix=".tmp")
        try:
            umask = os.umask(0)
            os.umask(umask)
            os.fchmod(fd, 0o666 & ~umask)
            with os.fdopen(fd, mode, **({} if "b" in mode else {"encoding": "utf-8"})) as f:
                yield f
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """A temporary path beside ``path`` (with its suffix, for a library that picks the file type
    from it) for a library that writes files by name; it replaces ``path`` when the block
    succeeds (a failed block leaves ``path`` untouched and removes it). The file gets the usual
    permissions, as with :func:`atomic_open`."""
    path = Path(path)
    with _disk_full_named(path):
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=f".tmp{path.suffix}")
        os.close(fd)
        tmp = Path(name)
        try:
            yield tmp
            umask = os.umask(0)
            os.umask(umask)
            tmp.chmod(0o666 & ~umask)
            os.replace(tmp, path)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise


def atomic_write(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (see :func:`atomic_open`); a full disk's
    :class:`~planner.errors.DiskFullError` gives the size too (``value``: bytes)."""
    try:
        with atomic_open(path, "wb") as f:
            f.write(data)
    except DiskFullError as exc:
        raise DiskFullError(
            f"{exc} ({size_text(len(data))} to write)", name=exc.name, value=len(data)
        ) from None


def size_text(size: float) -> str:
    """A number of bytes as text: ``"512 B"``, ``"3.4 kB"``, ``"1.2 GB"``."""
    for unit in ("B", "kB", "MB"):
        if size < 1000:
            return f"{size:.0f} {unit}" if unit == "B" else f"{size:.1f} {unit}"
        size /= 1000
    return f"{size:.1f} GB"


@contextlib.contextmanager
def _disk_full_named(path: Path) -> Iterator[None]:
    """A write of ``path`` the disk cannot take (:data:`FULL`) as a :class:`DiskFullError`."""
    try:
        yield
    except OSError as exc:
        if exc.errno not in FULL:
            raise
        try:
            left = f"{size_text(shutil.disk_usage(path.parent).free)} free"
        except OSError:
            left = "the space left unknown"
        raise DiskFullError(
            f"cannot write {path}: {exc.strerror or 'the disk is full'} ({left} on its file system)",
            name=str(path),
        ) from None


def check_writable(path: str | os.PathLike, kind: str = "file", option: str | None = None) -> Path:
    """Check, before any work is done, that ``path`` can be written as a ``kind`` (``"file"``/``"dir"``).

    The path must be one the OS can take: no NUL character, text the file system encodes (no
    lone surrogate), each name at most :data:`NAME_MAX` bytes and the whole at most
    :data:`PATH_MAX`. A file must not be an existing directory; a directory must not be an
    existing file. Missing parents are fine (they are created when writing), but the nearest existing
    ancestor must be a directory (not a file: "under a file") in which a file can be
    created. That last point is asked of the OS itself, by creating and removing a
    temporary file there: permission bits alone say nothing for root, read-only mounts
    or pseudo file systems such as ``/proc``.

    Parameters
    ----------
    path
        The file or directory to be written.
    kind
        ``"file"`` or ``"dir"``.
    option
        The command-line option or parameter that gave ``path`` (named in the error).

    Returns
    -------
    Path
        ``path`` as a :class:`~pathlib.Path`.

    Raises
    ------
    OutputError
        Naming ``option`` (or the path) and saying what is wrong.
    """
    if kind not in ("file", "dir"):
        raise ValueError(f"kind must be 'file' or 'dir', got {kind!r}")
    path = Path(path)
    text = str(path).encode("utf-8", "backslashreplace").decode()  # printable, whatever it holds
    shown = text if len(text) <= 200 else f"{text[:100]}... ({len(text)} characters)"
    label = f"{option} {shown}" if option else shown
    name = option or shown

    def fail(reason: str) -> OutputError:
        return OutputError(f"cannot write {label}: {reason}", name=name, value=str(path))

    why = _unusable(path)
    if why is not None:
        raise fail(why)
    try:
        if kind == "file" and path.is_dir():
            raise fail("it is an existing directory (give a file name)")
        if kind == "dir" and path.exists() and not path.is_dir():
            raise fail("it is an existing file, not a directory")
        here = path if kind == "dir" and path.is_dir() else path.parent
        while not here.exists() and here != here.parent:
            here = here.parent
    except OSError as exc:
        raise fail(exc.strerror or str(exc)) from None
    if not here.is_dir():
        raise fail(f"{here} is a file, not a directory")
    try:
        fd, probe = tempfile.mkstemp(dir=here, prefix=".planner-probe-")
    except OSError as exc:
        raise fail(f"no file can be created in {here} ({exc.strerror})") from None
    os.close(fd)
    os.unlink(probe)
    return path


def _unusable(path: Path) -> str | None:
    """Why the OS cannot take ``path`` as a file name at all, or ``None``."""
    text = str(path)
    if "\0" in text:
        return "it contains a NUL character"
    try:
        encoded = os.fsencode(text)
    except UnicodeEncodeError:
        return "it is not text a file name can hold (a lone surrogate)"
    if len(encoded) > PATH_MAX:
        return f"it is {len(encoded)} bytes long, more than the {PATH_MAX} a path may have"
    longest = max((os.fsencode(part) for part in path.parts), key=len, default=b"")
    if len(longest) > NAME_MAX:
        return f"a name in it is {len(longest)} bytes long, more than the {NAME_MAX} a file name may have"
    return None
