"""Where a URDF's ``package://`` files are: the directories pinocchio is given to read meshes.

A ``package://NAME/rest`` path is looked for as ``DIR/NAME/rest`` in, in order: the package
directories given (a robot file's ``package_dirs``), the parents of the URDF's own ancestors
named ``NAME`` (a URDF inside its package folder), example-robot-data's ``share`` directory,
and the entries of ``ROS_PACKAGE_PATH`` (an entry may be a package itself). Every mesh of the
URDF is checked before pinocchio reads it, so a missing one is a :class:`RobotError` that
names the package and the robot file key that fixes it, not pinocchio's "could not be found".
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from collections.abc import Iterable
from pathlib import Path

from planner.errors import RobotError

PREFIX = "package://"


def example_robot_data_share() -> Path | None:
    """The ``share`` directory holding ``example-robot-data/robots``, if it is installed."""
    import sys

    for prefix in (Path(p) for p in sys.path if p):
        candidate = prefix / "cmeel.prefix" / "share"
        if (candidate / "example-robot-data" / "robots").is_dir():
            return candidate
    return None


def search_dirs(package: str, near: Path, given: Iterable[Path] = ()) -> list[Path]:
    """Directories that may hold the folder of ``package``, in the order they are tried
    (module docstring); ``near`` is the file whose ancestors are tried (the URDF)."""
    dirs = [Path(d) for d in given]
    dirs += [a.parent for a in Path(near).resolve().parents if a.name == package]
    share = example_robot_data_share()
    dirs += [] if share is None else [share]
    for entry in filter(None, os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep)):
        dirs += [Path(entry).parent] if Path(entry).name == package else [Path(entry)]
    return list(dict.fromkeys(dirs))


def resolve(uri: str, near: Path, given: Iterable[Path] = (), key: str = "package_dirs") -> Path:
    """The file a ``package://`` URI (or a path relative to ``near``'s folder) names.

    Raises
    ------
    RobotError
        Naming the package, where it was looked for and the robot file ``key`` that fixes it.
    """
    if not uri.startswith(PREFIX):
        path = Path(uri.removeprefix("file://"))
        path = path if path.is_absolute() else Path(near).parent / path
        if not path.is_file():
            raise RobotError(f"{near}: file {uri!r} not found (at {path})", name=key, value=uri)
        return path
    package, _, rest = uri[len(PREFIX) :].partition("/")
    dirs = search_dirs(package, near, given)
    for d in dirs:
        if (d / package / rest).is_file():
            return d / package / rest
    holding = [str(d / package) for d in dirs if (d / package).is_dir()]
    if holding:
        raise RobotError(
            f"{near}: {uri!r} not found: the folder of package {package!r} ({', '.join(holding)}) has no "
            f"{rest}; correct the path in the URDF, or add the directory that holds a folder {package!r} "
            f"with that file to `{key}` in the robot file (docs/robots.md)",
            name=key,
            value=uri,
        )
    tried = ", ".join(str(d) for d in dirs) or "nowhere"
    raise RobotError(
        f"{near}: {uri!r} not found: package {package!r} is in none of the package directories "
        f"({tried}); add the directory that holds the folder {package!r} to `{key}` in the robot file "
        f"(docs/robots.md), or to ROS_PACKAGE_PATH",
        name=key,
        value=package,
    )


def mesh_dirs(urdf: Path, given: Iterable[Path] = ()) -> tuple[Path, ...]:
    """The package directories ``urdf``'s meshes are in (for pinocchio's ``package_dirs``),
    after checking that every mesh file exists (:func:`resolve` raises naming the first that
    does not)."""
    try:
        root = ET.parse(urdf).getroot()
    except (ET.ParseError, OSError) as error:
        raise RobotError(f"cannot read the URDF {urdf}: {error}", name="urdf", value=str(urdf)) from None
    given = [Path(d) for d in given]
    found: list[Path] = []
    for mesh in root.iter("mesh"):
        filename = mesh.get("filename") or ""
        path = resolve(filename, urdf, given)
        if filename.startswith(PREFIX):
            depth = len(Path(filename[len(PREFIX) :]).parts)
            found.append(path.parents[depth - 1])
    return tuple(dict.fromkeys(found or given))
