"""The robot cache: a built robot's model, reference posture and contacts, in a format that
cannot run code, under ``$XDG_CACHE_HOME/cwc-planner/robots`` (``~/.cache`` by default).

Building Talos (reading its collision meshes, measuring its soles, the IK that flattens them)
takes about a second; reading its entry, milliseconds. An entry is an ``.npz`` archive read with
``allow_pickle=False``: the model as pinocchio's own serialization (``Model.saveToString``), the
posture ``q0`` as an array, and a JSON record of what it is: the robot's name and key, its
contacts, locked joints, renamed frames and package directories.

Trust
    An entry is read only from a directory owned by the user and not writable by group or
    others (the ``robots`` directory and every one up to the cache root:
    :func:`planner.cache.distrust`), and only if it is a regular file (not a symlink) owned by
    the user and not writable by group or others, checked on the open file. A directory that
    fails this is not used at all, with one warning per process (:class:`RobotCacheWarning`);
    the robot is then built each time.
Checks
    The entry's key is the SHA-256 of what the robot is built from (:func:`cache_key`). Its
    record must name the same robot and key, and its model, posture and contacts must fit
    together; anything else (a foreign, truncated or malformed entry) is rebuilt and rewritten.
"""

from __future__ import annotations

import hashlib
import inspect
import io
import json
import os
import re
import stat
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pinocchio as pin

from planner import cache
from planner.contact import ContactSurface
from planner.errors import DiskFullError
from planner.files import atomic_write
from planner.kinematics import solve_ik
from robots.robot import Robot, RobotSource
from robots.spec import RobotSpec

FORMAT = 1
_warned: set[str] = set()


class RobotCacheWarning(UserWarning):
    """The robot cache directory cannot be trusted (owner or mode): it is not used."""


def cache_dir() -> Path:
    """Directory of the robot cache: ``$XDG_CACHE_HOME/cwc-planner/robots`` (``~/.cache`` by default)."""
    return cache.cache_dir("robots")


def cache_key(spec: RobotSpec) -> str:
    """SHA-256 (32 hex digits) of what the built robot depends on: the URDF and SRDF bytes, the
    code that builds it (this package, the IK and the contact surfaces), pinocchio's version and
    the spec (with its paths)."""
    digest = hashlib.sha256()
    code = sorted(Path(__file__).parent.glob("*.py"))
    code += [Path(inspect.getfile(solve_ik)), Path(inspect.getfile(ContactSurface))]
    for path in (spec.urdf, *(() if spec.srdf is None else (spec.srdf,)), *code):
        part = Path(path).read_bytes()
        digest.update(len(part).to_bytes(8, "little") + part)
    digest.update(f"{pin.__version__}|{spec!r}".encode())
    return digest.hexdigest()[:32]


def entry_path(spec: RobotSpec, key: str) -> Path:
    """The file of ``spec``'s entry under ``key``: ``<name>-<key>.npz`` (a path's stem for robots
    loaded from files)."""
    stem = re.sub(r"[^A-Za-z0-9_.-]", "_", Path(spec.name).stem)[:64] or "robot"
    return cache_dir() / f"{stem}-{key}.npz"


def usable_dir() -> Path | None:
    """The cache directory, created (0700) if missing, if it can be trusted; else ``None``,
    after one warning per directory and process."""
    directory = cache_dir()
    try:
        cache.make_private(directory)
        problem = cache.distrust(directory)
    except OSError as error:
        problem = f"{directory}: {error.strerror}"
    if problem is None:
        return directory
    if str(directory) not in _warned:
        _warned.add(str(directory))
        warnings.warn(
            f"robot cache not used: {problem} (fix it with `chmod go-w` or remove it; robots are built "
            "each time)",
            RobotCacheWarning,
            stacklevel=3,
        )
    return None


def read(spec: RobotSpec, key: str, source: str | RobotSource) -> Robot | None:
    """The robot of ``spec`` from its cache entry, or ``None`` (no entry, an untrusted directory
    or file, or an entry that is not this robot's: module docstring)."""
    if usable_dir() is None:
        return None
    path = entry_path(spec, key)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW)
    except OSError:  # missing, or a symlink
        return None
    with os.fdopen(fd, "rb") as f:
        st = os.fstat(f.fileno())
        if not stat.S_ISREG(st.st_mode) or cache.distrust_stat(path, st) is not None:
            return None
        data = f.read()
    try:
        return _decode(data, spec, key, source)
    except (ValueError, KeyError, TypeError, RuntimeError, OSError, EOFError, zipfile.BadZipFile):
        return None  # malformed: rebuilt by the caller


def _decode(data: bytes, spec: RobotSpec, key: str, source: str | RobotSource) -> Robot | None:
    with np.load(io.BytesIO(data), allow_pickle=False) as archive:
        record = json.loads(bytes(archive["record"]).decode())
        if not isinstance(record, dict) or (record.get("format"), record.get("name"), record.get("key")) != (
            FORMAT,
            spec.name,
            key,
        ):
            return None
        model = pin.Model()
        model.loadFromString(bytes(archive["model"]).decode())
        q0 = np.array(archive["q0"], dtype=float)
    contacts = {c["frame"]: ContactSurface(**c) for c in record["contacts"]}
    if q0.shape != (model.nq,) or not all(model.existFrame(f) for f in contacts):
        return None
    locked = {str(j): float(a) for j, a in record["locked"].items()}
    renamed = {str(a): str(b) for a, b in record["renamed"].items()}
    dirs = tuple(Path(d) for d in record["package_dirs"])
    return Robot(spec.name, model, contacts, q0, spec.urdf, dirs, locked, renamed, source)


def write(robot: Robot, spec: RobotSpec, key: str) -> None:
    """Write ``robot``'s entry (atomically, mode 0600); an unwritable or untrusted cache is not
    an error (the next load builds again)."""
    if usable_dir() is None:
        return
    record = {
        "format": FORMAT,
        "name": spec.name,
        "key": key,
        "contacts": [surface.__dict__ for surface in robot.contacts.values()],
        "locked": robot.locked,
        "renamed": robot.renamed_frames,
        "package_dirs": [str(d) for d in robot.package_dirs],
    }
    buffer = io.BytesIO()
    np.savez(
        buffer,
        record=np.frombuffer(json.dumps(record).encode(), np.uint8),
        model=np.frombuffer(robot.model.saveToString().encode(), np.uint8),
        q0=robot.q0,
    )
    path = entry_path(spec, key)
    try:
        atomic_write(path, buffer.getvalue())
        path.chmod(0o600)
    except (OSError, DiskFullError):  # a full disk too: the robot is built again next time
        pass
