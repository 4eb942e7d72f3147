"""MCAP with Foxglove's schemas (written with ``foxglove-sdk``): Foxglove shows the robot move.

Topics (log times: the sample times, ns):

``/robot``         ``foxglove.SceneUpdate``, once: one entity per link (``frame_id`` the link,
                   frame-locked) with its visual meshes embedded (STL, OBJ, COLLADA, glTF) and
                   its boxes, cylinders and spheres
``/tf``            ``foxglove.FrameTransforms``: ``world`` -> every link and contact frame
``/joint_states``  ``foxglove.JointStates``: position, velocity, acceleration, effort per joint
``/contacts``      ``foxglove.SceneUpdate``: an arrow per contact on the ground (its force, from
                   its CoP; as long as in the meshcat viewer) and a sphere at the CoM, in ``world``
``/trajectory``    JSON (schema ``cwc_planner.Trajectory``, a JSON Schema whose descriptions give
                   each component's unit): every quantity of the export, nested by key,
                   ``{"q": {"base_x": ..., "leg_left_1_joint": ...}, "wrench_sole": {"left_foot":
                   {"fx": ...}}, ...}`` (an undefined CoP is ``null``); Foxglove plots
                   ``/trajectory.com.z``

A metadata record ``cwc_planner`` holds the export's header (values as JSON text).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from planner.export.format import Format
from planner.export.json_file import nest
from planner.files import atomic_open

if TYPE_CHECKING:
    from planner.export.samples import Samples

SCHEMA = "cwc_planner.Trajectory"
WORLD = "world"
FORCE = (0.89, 0.1, 0.11, 1.0)
COM = (0.17, 0.75, 0.17, 1.0)
IDENTITY = (0.0, 0.0, 0.0, 1.0)


def nanoseconds(t: float) -> int:
    return round(t * 1e9)


def _vector(p: Sequence[float]) -> Any:
    from foxglove.messages import Vector3

    return Vector3(x=float(p[0]), y=float(p[1]), z=float(p[2]))


def _quaternion(quat: Sequence[float]) -> Any:
    from foxglove.messages import Quaternion

    x, y, z, w = (float(c) for c in quat)
    return Quaternion(x=x, y=y, z=z, w=w)


def _pose(p: Sequence[float], quat: Sequence[float]) -> Any:
    from foxglove.messages import Pose

    return Pose(position=_vector(p), orientation=_quaternion(quat))


def _colour(rgba: Any) -> Any:
    from foxglove.messages import Color

    r, g, b, a = (float(c) for c in rgba)
    return Color(r=r, g=g, b=b, a=a)


def _stamp(t: float) -> Any:
    from foxglove.messages import Timestamp

    ns = nanoseconds(t)
    return Timestamp(sec=ns // 10**9, nsec=ns % 10**9)


def trajectory_schema(samples: Samples) -> dict[str, Any]:
    """The JSON Schema of the ``/trajectory`` messages (a component's description: its unit)."""
    properties: dict[str, Any] = {"time": {"type": "number", "description": "s"}}
    for quantity in samples.quantities:
        kind = "boolean" if quantity.values.dtype == bool else ["number", "null"]
        leaf = {
            "type": "object",
            "description": quantity.description,
            "properties": {c: {"type": kind, "description": u}
                           for c, u in zip(quantity.components, quantity.units, strict=True)},
        }  # fmt: skip
        level = properties
        for part in quantity.key[:-1]:
            level = level.setdefault(part, {"type": "object", "properties": {}})["properties"]
        level[quantity.key[-1]] = leaf
    return {"title": SCHEMA, "type": "object", "properties": properties}


def trajectory_row(samples: Samples, k: int) -> dict[str, Any]:
    """Sample ``k`` as the nested JSON of ``/trajectory``."""
    row: dict[str, Any] = {"time": float(samples.t[k])}
    for quantity in samples.quantities:
        values = quantity.values[k].tolist()
        nest(row, quantity.key, {c: None if isinstance(x, float) and math.isnan(x) else x
                                 for c, x in zip(quantity.components, values, strict=True)})  # fmt: skip
    return row


class McapFormat(Format):
    name = "mcap"
    suffix = ".mcap"
    holds = ("Foxglove log: robot meshes, link transforms, joint states, force arrows, CoM, and every "
             "quantity as JSON for plots")  # fmt: skip
    extra = "export"

    def write(self, samples: Samples, robot: Any, path: Path) -> None:
        import foxglove
        from foxglove import messages as m
        from foxglove.channels import FrameTransformsChannel, JointStatesChannel, SceneUpdateChannel

        from planner.export.samples import joint_positions
        from planner.export.scene import link_frames, placements
        from planner.viz.geometry import force_scale

        frames = link_frames(robot)
        positions, quaternions = placements(robot.model, samples["q"].values, frames)
        joints = samples.header["joint_names"]
        angles = joint_positions(robot.model, samples["q"].values)
        v, a, tau = samples["v"].values[:, 6:], samples["a"].values[:, 6:], samples["tau"].values
        scale = force_scale(robot.mass)
        context = foxglove.Context()
        schema = foxglove.Schema(name=SCHEMA, encoding="jsonschema",
                                 data=json.dumps(trajectory_schema(samples)).encode())  # fmt: skip
        header = {key: json.dumps(value) for key, value in samples.header.items()}
        with atomic_open(path, "wb") as f, foxglove.open_mcap(f, context=context) as writer:
            scene = SceneUpdateChannel("/robot", context=context)
            tf = FrameTransformsChannel("/tf", context=context)
            states = JointStatesChannel("/joint_states", context=context)
            markers = SceneUpdateChannel("/contacts", context=context)
            table = foxglove.Channel("/trajectory", schema=schema, message_encoding="json", context=context)
            writer.write_metadata("cwc_planner", header)
            t0 = float(samples.t[0])
            scene.log(m.SceneUpdate(entities=robot_entities(robot, _stamp(t0))), log_time=nanoseconds(t0))
            for k, t in enumerate(samples.t):
                when, ns = _stamp(t), nanoseconds(t)
                tf.log(m.FrameTransforms(transforms=[
                    m.FrameTransform(timestamp=when, parent_frame_id=WORLD, child_frame_id=name,
                                     translation=_vector(positions[k, i]),
                                     rotation=_quaternion(quaternions[k, i]))
                    for i, name in enumerate(frames)]), log_time=ns)  # fmt: skip
                states.log(m.JointStates(timestamp=when, joints=[
                    m.JointState(name=name, position=float(angles[k, j]), velocity=float(v[k, j]),
                                 acceleration=float(a[k, j]), effort=float(tau[k, j]))
                    for j, name in enumerate(joints)]), log_time=ns)  # fmt: skip
                entities = [force_entity(samples, c, k, scale) for c in samples.header["contacts"]]
                entities.append(m.SceneEntity(timestamp=when, frame_id=WORLD, id="com", spheres=[
                    m.SpherePrimitive(pose=_pose(samples["com"].values[k], IDENTITY),
                                      size=_vector((0.06,) * 3), color=_colour(COM))]))  # fmt: skip
                markers.log(m.SceneUpdate(entities=entities), log_time=ns)
                table.log(trajectory_row(samples, k), log_time=ns)


def robot_entities(robot: Any, when: Any) -> list:
    """One frame-locked ``SceneEntity`` per link holding its visual geometries (meshes embedded)."""
    from foxglove import messages as m

    from planner.export.scene import visuals

    parts: dict[str, dict[str, list]] = {}
    data: dict[Path, bytes] = {}
    shapes = {"box": ("cubes", m.CubePrimitive), "cylinder": ("cylinders", m.CylinderPrimitive),
              "sphere": ("spheres", m.SpherePrimitive)}  # fmt: skip
    for visual in visuals(robot):
        prims = parts.setdefault(visual.link, {"models": [], "cubes": [], "cylinders": [], "spheres": []})
        where, size = _pose(visual.position, visual.quaternion), _vector(visual.size)
        if visual.shape == "mesh" and visual.media_type is not None:
            if visual.mesh not in data:
                data[visual.mesh] = visual.mesh.read_bytes()
            prims["models"].append(m.ModelPrimitive(
                pose=where, scale=size, color=_colour(visual.colour), override_color=True,
                media_type=visual.media_type, data=data[visual.mesh]))  # fmt: skip
        elif visual.shape in shapes:
            field, primitive = shapes[visual.shape]
            ends = {"bottom_scale": 1.0, "top_scale": 1.0} if visual.shape == "cylinder" else {}
            prims[field].append(primitive(pose=where, size=size, color=_colour(visual.colour), **ends))
    return [m.SceneEntity(timestamp=when, frame_id=link, id=f"robot/{link}", frame_locked=True, **prims)
            for link, prims in parts.items()]  # fmt: skip


def force_entity(samples: Samples, contact: str, k: int, scale: float) -> Any:
    """The ``SceneEntity`` of ``contact``'s force at sample ``k``: an arrow from its CoP, ``scale``
    m/N long (none where the contact carries no load)."""
    import numpy as np
    import pinocchio as pin
    from foxglove import messages as m

    force = samples[f"wrench_world.{contact}"].values[k, :3]
    cop = samples[f"cop.{contact}"].values[k]
    length = float(np.linalg.norm(force)) * scale
    arrows = []
    if length > 0.0 and not np.isnan(cop).any():
        turn = pin.Quaternion.FromTwoVectors(np.array([1.0, 0.0, 0.0]), force / np.linalg.norm(force))
        head = min(0.05, 0.5 * length)
        arrows.append(m.ArrowPrimitive(pose=_pose(cop, turn.coeffs()), shaft_length=length - head,
                                       shaft_diameter=0.015, head_length=head, head_diameter=0.04,
                                       color=_colour(FORCE)))  # fmt: skip
    return m.SceneEntity(timestamp=_stamp(samples.t[k]), frame_id=WORLD, id=f"force/{contact}", arrows=arrows)
