"""ROS 2 ``trajectory_msgs/msg/JointTrajectory``, as JSON or YAML, without a ROS dependency.

The document is the message's own layout, field for field::

    header:          {stamp: {sec, nanosec}, frame_id}   # stamp 0: "start now"
    joint_names:     [the actuated joints, in the order of v[6:]]
    points:          - positions, velocities, accelerations, effort: one value per joint
                       time_from_start: {sec, nanosec}

``positions`` are the joint angles (rad, or m: an unbounded joint's angle from its cos and
sin), ``velocities`` and ``accelerations`` ``v[6:]`` and ``a[6:]``, ``effort`` the joint torques
(N m, or N) of the export. The floating base is not a joint of the message: a controller
takes it from the CoM and momentum references of the other formats. A ``.yaml``/``.yml`` file
is block YAML (what ``ros2 topic pub`` and a ``ros2 bag`` conversion read), any other JSON.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

from planner.export.format import Format
from planner.files import atomic_open

if TYPE_CHECKING:
    from planner.export.samples import Samples

YAML_SUFFIXES = (".yaml", ".yml")
POINT_FIELDS = ("positions", "velocities", "accelerations", "effort")


def duration(seconds: float) -> dict[str, int]:
    """``builtin_interfaces/Duration`` ``{sec, nanosec}`` of ``seconds`` (>= 0), to the nanosecond."""
    total = round(seconds * 1e9)
    return {"sec": total // 10**9, "nanosec": total % 10**9}


def message(samples: Samples, robot: Any) -> dict[str, Any]:
    """The JointTrajectory message of ``samples`` as nested dicts and lists."""
    from planner.export.samples import joint_positions

    positions = joint_positions(robot.model, samples["q"].values)
    rows = {
        "positions": positions,
        "velocities": samples["v"].values[:, 6:],
        "accelerations": samples["a"].values[:, 6:],
        "effort": samples["tau"].values,
    }
    start = samples.t[0]
    points = [
        {**{key: rows[key][k].tolist() for key in POINT_FIELDS}, "time_from_start": duration(t - start)}
        for k, t in enumerate(samples.t)
    ]
    return {
        "header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""},
        "joint_names": list(samples.header["joint_names"]),
        "points": points,
    }


def yaml_float(value: float) -> str:
    """A float as YAML text that YAML 1.1 readers (PyYAML) also read as a float: ``repr``, with a
    ``.0`` in an exponent form's mantissa (``1e-05`` -> ``1.0e-05``)."""
    text = repr(float(value))
    mantissa, e, exponent = text.partition("e")
    if e and "." not in mantissa:
        text = f"{mantissa}.0e{exponent}"
    return text


def floats(values: list[float]) -> str:
    """A list of floats as a YAML flow sequence."""
    return "[" + ", ".join(yaml_float(x) for x in values) + "]"


def yaml_text(msg: dict[str, Any]) -> str:
    """``msg`` as block YAML: mappings one key a line, number lists in flow style."""
    stamp = msg["header"]["stamp"]
    lines = [
        "header:",
        "  stamp:",
        f"    sec: {stamp['sec']}",
        f"    nanosec: {stamp['nanosec']}",
        f"  frame_id: {json.dumps(msg['header']['frame_id'])}",
        "joint_names: [" + ", ".join(json.dumps(name) for name in msg["joint_names"]) + "]",
        "points:",
    ]
    for point in msg["points"]:
        lines.append(f"- positions: {floats(point['positions'])}")
        lines += [f"  {key}: {floats(point[key])}" for key in POINT_FIELDS[1:]]
        lines += ["  time_from_start:", f"    sec: {point['time_from_start']['sec']}",
                  f"    nanosec: {point['time_from_start']['nanosec']}"]  # fmt: skip
    return "\n".join(lines) + "\n"


class JointTrajectoryFormat(Format):
    name = "joint_trajectory"
    suffix = ".joint_trajectory.json"
    holds = ("ROS 2 trajectory_msgs/JointTrajectory: joint names, points of positions, velocities, "
             "accelerations, effort, time_from_start (YAML for a .yaml/.yml --out)")  # fmt: skip

    def write(self, samples: Samples, robot: Any, path: Path) -> None:
        msg = message(samples, robot)
        with atomic_open(path, "w") as f:
            if path.suffix.lower() in YAML_SUFFIXES:
                f.write(yaml_text(msg))
            else:
                json.dump(msg, f, allow_nan=False)
