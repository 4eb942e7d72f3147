"""What :func:`load` accepts, and the robot a result was planned with (:func:`load_for`).

A robot is loaded from

* a catalogue name (``"talos"``, :func:`robots.available`);
* a robot file (``*.toml``, :mod:`robots.robot_file`, docs/robots.md);
* a URDF path: its feet are found by name (:func:`find_feet`), its posture is the neutral one.

Loads are cached on disk (:mod:`robots.cache`) and in the process (treat the returned robot as
read-only); a file robot is cached under the SHA-256 of its files, so an edited file is rebuilt.
"""

from __future__ import annotations

import functools
import os
import re
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

from planner.errors import RobotError
from robots import cache, catalogue
from robots.build import build
from robots.robot import Robot, RobotSource
from robots.robot_file import read_robot_file
from robots.spec import RobotSpec

#: Words of a foot link's name, the first found winning (then the deepest link in the tree).
FOOT_WORDS = ("sole", "foot", "ankle")


class RobotChangedWarning(UserWarning):
    """A result's URDF or robot file changed since the result was planned."""


def load(source: str | os.PathLike = catalogue.DEFAULT) -> Robot:
    """Load a robot: a catalogue name, a robot file (``.toml``) or a URDF path (module docstring).

    Raises
    ------
    RobotError
        Naming what to change: an unknown name or missing file, a robot file key, a link,
        package or mesh that is not found, a foot with no flat sole, a posture whose soles
        cannot be put flat.
    """
    if isinstance(source, str) and source in catalogue.SPECS:
        return _catalogued(source)
    spec, record = spec_of(source)
    key = cache.cache_key(spec)
    return _from_files(spec, key, record)


@functools.cache
def _catalogued(name: str) -> Robot:
    spec = catalogue.spec(name)
    return _cached(spec, cache.cache_key(spec), name)


_files_memo: dict[tuple[str, RobotSource], Robot] = {}


def _from_files(spec: RobotSpec, key: str, record: RobotSource) -> Robot:
    """The robot of files, memoized by its cache key (which hashes the files) and record."""
    if (key, record) not in _files_memo:
        _files_memo[key, record] = _cached(spec, key, record)
    return _files_memo[key, record]


def _cached(spec: RobotSpec, key: str, source: str | RobotSource) -> Robot:
    robot = cache.read(spec, key, source)
    if robot is None:
        robot = build(spec, source)
        cache.write(robot, spec, key)
    return robot


def clear_memo() -> None:
    """Forget the robots loaded in this process (the next :func:`load` reads the disk cache)."""
    _catalogued.cache_clear()
    _files_memo.clear()


def spec_of(source: str | os.PathLike) -> tuple[RobotSpec, RobotSource]:
    """The spec of a robot file or URDF path, and the record of its files.

    Raises
    ------
    RobotError
        If ``source`` is neither a catalogue name nor an existing file.
    """
    if not isinstance(source, str | os.PathLike) or not str(source):
        raise RobotError(
            f"robot must be a catalogue name or a path, got {source!r}", name="robot", value=source
        )
    why = "there is no such file"
    try:
        path = Path(source).expanduser()
        found = path.is_file()
    except (OSError, ValueError, RuntimeError) as exc:  # too long a name, a NUL, an unknown ~user
        found, why = False, f"no file can have that name ({getattr(exc, 'strerror', None) or exc})"
    if not found:
        shown = str(source) if len(str(source)) <= 200 else f"{str(source)[:100]}..."
        raise RobotError(
            f"unknown robot {shown!r}; available: {', '.join(catalogue.available())}, or the path of "
            f"a URDF or a robot file (docs/robots.md): {why}",
            name="robot",
            value=str(source),
        )
    path = path.resolve()
    if path.suffix == ".toml":
        return read_robot_file(path), RobotSource.of(read_robot_file(path).urdf, path)
    return urdf_spec(path), RobotSource.of(path)


def urdf_spec(urdf: Path) -> RobotSpec:
    """The spec of a bare URDF: its feet found by name (:func:`find_feet`), the neutral posture."""
    return RobotSpec(name=str(urdf), urdf=urdf, feet=find_feet(urdf), description=f"{urdf.name} (URDF)")


def _words(name: str) -> list[str]:
    return [w.lower() for w in re.findall(r"[A-Z]?[a-z0-9]+|[A-Z]+(?![a-z])", name)]


def find_feet(urdf: Path) -> tuple[str, str]:
    """``(left, right)`` foot links of a URDF, by convention: links whose name has a side
    (``left``/``l``, ``right``/``r``) and the first of :data:`FOOT_WORDS` any link has
    (``sole``, then ``foot``, then ``ankle``), the deepest in the link tree on each side.

    Raises
    ------
    RobotError
        If a side has no such link: write a robot file that names the feet.
    """
    try:
        root = ET.parse(urdf).getroot()
    except (ET.ParseError, OSError) as error:
        raise RobotError(f"cannot read the URDF {urdf}: {error}", name="urdf", value=str(urdf)) from None
    parent = {j.find("child").get("link"): j.find("parent").get("link") for j in root.iter("joint")
              if j.find("child") is not None and j.find("parent") is not None}  # fmt: skip

    def depth(link: str) -> int:
        n, seen = 0, set()
        while link in parent and link not in seen:
            seen.add(link)
            link, n = parent[link], n + 1
        return n

    links = [link.get("name", "") for link in root.iter("link")]
    for word in FOOT_WORDS:
        sides = []
        for side in (("left", "l"), ("right", "r")):
            named = [n for n in links if word in n.lower() and set(_words(n)) & set(side)]
            sides.append(max(named, key=depth, default=None))
        if all(sides):
            return sides[0], sides[1]
    raise RobotError(
        f"cannot tell the feet of {urdf.name} by their names (no left and right links named *sole*, *foot* "
        "or *ankle*): write a robot file that names them (`feet = [left, right]`, docs/robots.md)",
        name="feet",
        value=str(urdf),
    )


def load_for(robot: str, source: dict[str, Any] | None = None) -> Robot:
    """The robot a result was planned with: ``robots.load(robot)`` (``Solution.robot``), checked
    against the result's ``robot_source`` record (``Solution.robot_source``).

    Warns
    -----
    RobotChangedWarning
        If the URDF or the robot file changed since the plan (their SHA-256 differ): the result
        is then read with the robot as it is now.

    Raises
    ------
    RobotError
        If the robot's file is gone (naming it and its recorded SHA-256), or the record is malformed.
    """
    recorded = None if source is None else RobotSource.from_dict(source)
    if recorded is not None and isinstance(robot, str) and not Path(robot).expanduser().is_file():
        raise RobotError(
            f"the robot file {robot} this result was planned with is gone (its URDF {recorded.urdf} had "
            f"SHA-256 {recorded.urdf_sha256[:12]}…): put it back, or load the result with its robot",
            name="robot",
            value=robot,
        )
    loaded = load(robot)
    if recorded is not None and isinstance(loaded.source, RobotSource):
        now = loaded.source
        changed = [
            f"{kind} {path} (SHA-256 {old[:12]}… when planned, {new[:12]}… now)"
            for kind, path, old, new in (
                ("URDF", now.urdf, recorded.urdf_sha256, now.urdf_sha256),
                ("robot file", now.robot_file, recorded.robot_file_sha256, now.robot_file_sha256),
            )
            if old != new
        ]
        if changed:
            warnings.warn(
                f"robot {robot}: the {' and the '.join(changed)} changed since this result was planned; "
                "it is read with the robot as it is now",
                RobotChangedWarning,
                stacklevel=2,
            )
    return loaded
