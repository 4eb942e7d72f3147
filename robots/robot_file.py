"""A robot file: a short TOML file that describes a robot for :func:`robots.load`
(the format, with a complete example, is in docs/robots.md).

>>> spec = read_robot_file("tests/data/human.toml")  # doctest: +SKIP

Paths in it (``urdf``, ``srdf``, ``package_dirs``) are relative to the file; ``urdf`` and
``srdf`` may also be ``package://`` URIs, found like the meshes (:mod:`robots.packages`).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import tomllib

from planner.errors import RobotError
from robots.packages import resolve
from robots.spec import RobotSpec

KEYS = {
    "urdf": "the URDF (a path relative to this file, or package://...)",
    "srdf": "the SRDF, optional",
    "reference": "the SRDF's reference configuration (default half_sitting when the SRDF has one)",
    "posture": "a table {joint = angle} (rad or m) over the reference",
    "feet": "[left, right] links under which the soles are",
    "hands": "[left, right] last links of the arms, optional",
    "package_dirs": "directories holding package folders, relative to this file",
    "sole": "a table {length, width} (m), optional: the sole size instead of the measured one",
    "mu": "friction coefficient of the soles (default 0.8)",
    "hand_mu": "friction coefficient of the hands (default 0.6)",
    "kept_joints": "prefix of the joints kept (the others locked at the posture), optional",
    "description": "one line for `planner robots`",
}


def _bad(path: Path, key: str, message: str, value: Any) -> RobotError:
    return RobotError(f"robot file {path}: `{key}` {message}", name=key, value=value)


def _pair(path: Path, key: str, value: Any) -> tuple[str, str]:
    if not (isinstance(value, list) and len(value) == 2 and all(isinstance(v, str) and v for v in value)):
        raise _bad(path, key, "must be [left, right], two link names", value)
    return value[0], value[1]


def _positive(path: Path, key: str, value: Any) -> float:
    if (
        isinstance(value, bool)
        or not isinstance(value, int | float)
        or not math.isfinite(value)
        or value <= 0
    ):
        raise _bad(path, key, "must be a finite number > 0", value)
    return float(value)


def read_robot_file(path: str | Path) -> RobotSpec:
    """The :class:`RobotSpec` a robot file describes (its ``name`` is the file's resolved path).

    Raises
    ------
    RobotError
        Naming the key: a file that is not TOML, an unknown or missing key, a value of the
        wrong type, a URDF, SRDF or package directory that is not found.
    """
    path = Path(path).resolve()
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, UnicodeDecodeError) as error:
        raise RobotError(
            f"cannot read the robot file {path}: {error}", name="robot", value=str(path)
        ) from None
    except tomllib.TOMLDecodeError as error:
        raise RobotError(
            f"robot file {path} is not valid TOML: {error}", name="robot", value=str(path)
        ) from None
    unknown = sorted(set(data) - set(KEYS))
    if unknown:
        known = "; ".join(f"{k}: {v}" for k, v in KEYS.items())
        raise _bad(path, unknown[0], f"is not a robot file key (keys: {known})", unknown[0])
    for key in ("urdf", "feet"):
        if key not in data:
            raise _bad(path, key, f"is missing ({KEYS[key]})", None)
    dirs = data.get("package_dirs", [])
    if not isinstance(dirs, list) or not all(isinstance(d, str) for d in dirs):
        raise _bad(path, "package_dirs", "must be a list of directories", dirs)
    package_dirs = tuple((path.parent / d).resolve() for d in dirs)
    for directory in package_dirs:
        if not directory.is_dir():
            raise _bad(path, "package_dirs", f"names {directory}, which is not a directory", str(directory))
    files = {}
    for key in ("urdf", "srdf"):
        value = data.get(key)
        if value is not None and not (isinstance(value, str) and value):
            raise _bad(path, key, "must be a path (relative to the robot file) or a package:// URI", value)
        files[key] = None if value is None else resolve(value, path, package_dirs, key=key).resolve()
    for key in ("reference", "kept_joints", "description"):
        if key in data and not isinstance(data[key], str):
            raise _bad(path, key, "must be a string", data[key])
    posture = data.get("posture", {})
    if not isinstance(posture, dict):
        raise _bad(path, "posture", "must be a table {joint = angle}", posture)
    for joint, angle in posture.items():
        if isinstance(angle, bool) or not isinstance(angle, int | float) or not math.isfinite(angle):
            raise _bad(path, f"posture.{joint}", "must be a finite angle (rad or m)", angle)
    sole = data.get("sole")
    if sole is not None:
        if not isinstance(sole, dict) or set(sole) != {"length", "width"}:
            raise _bad(path, "sole", "must be a table {length, width} (m)", sole)
        sole = (_positive(path, "sole.length", sole["length"]), _positive(path, "sole.width", sole["width"]))
    return RobotSpec(
        name=str(path),
        urdf=files["urdf"],
        feet=_pair(path, "feet", data["feet"]),
        description=data.get("description", f"{files['urdf'].stem} (robot file {path.name})"),
        srdf=files["srdf"],
        reference=data.get("reference"),
        posture={str(j): float(a) for j, a in posture.items()},
        hands=None if "hands" not in data else _pair(path, "hands", data["hands"]),
        package_dirs=package_dirs,
        sole=sole,
        mu=_positive(path, "mu", data.get("mu", 0.8)),
        hand_mu=_positive(path, "hand_mu", data.get("hand_mu", 0.6)),
        kept_joints=data.get("kept_joints", ""),
    )
