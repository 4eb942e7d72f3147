"""Rerun recording (``.rrd``, written with ``rerun-sdk``): the robot's meshes moving, force
arrows, the CoM, and every quantity as time series, on the timeline ``time`` (s).

Entities (world z up, m):

``robot/<link>``           a ``Transform3D`` per sample: the link's world placement
``robot/<link>/<visual>``  static: the visual geometry in the link's frame (``Asset3D`` of its
                           STL/OBJ/glTF file, a ``Mesh3D`` of the triangles pinocchio loaded for
                           another file type, ``Boxes3D``, ``Cylinders3D``, ``Ellipsoids3D``)
``forces/<contact>``       an ``Arrows3D`` per sample: the contact force from its CoP (as long as
                           in the meshcat viewer; zero length where the contact carries no load)
``com``                    a ``Points3D`` per sample at the CoM
``series/<quantity>``      ``Scalars`` per sample, one series per component, named
                           ``<component> [<unit>]`` (``series/wrench_sole/left_foot``, ...); the
                           contact states as 0 and 1

The recording property ``cwc_planner`` holds the export's header (values as JSON text); the
default blueprint shows the robot beside a tab of plots per quantity, on ``time``. Rerun
stores the transforms, arrows and points in float32 (its format's precision); the series are
float64.
"""

from __future__ import annotations

import json
import uuid
from pathlib import Path
from typing import TYPE_CHECKING, Any

from planner.export.format import Format
from planner.files import atomic_path

if TYPE_CHECKING:
    from planner.export.samples import Samples
    from planner.export.scene import Visual

APPLICATION = "cwc-planner"
TIMELINE = "time"
READABLE = (".stl", ".obj", ".glb", ".gltf")
"""Mesh files Rerun's ``Asset3D`` reads (others are logged as a ``Mesh3D`` of their triangles)."""
FORCE = (227, 26, 28)
COM = (44, 160, 44)


def entity(*parts: str) -> str:
    """An entity path of ``parts``, each escaped (a link name may hold ``/`` or spaces)."""
    import rerun as rr

    return "/".join(rr.escape_entity_path_part(part) for part in parts)


def visual_archetypes(visual: Visual) -> list:
    """The static archetypes that draw ``visual`` in its own frame."""
    import rerun as rr

    from planner.export.scene import triangles

    rgba = [float(c) for c in visual.colour]
    place = rr.Transform3D(translation=visual.position, quaternion=rr.Quaternion(xyzw=visual.quaternion))
    if visual.shape == "mesh":
        scaled = rr.Transform3D(translation=visual.position, quaternion=rr.Quaternion(xyzw=visual.quaternion),
                                scale=visual.size)  # fmt: skip
        if visual.mesh.suffix.lower() in READABLE:
            return [scaled, rr.Asset3D(path=visual.mesh, albedo_factor=rgba)]
        vertices, faces = triangles(visual.geometry)  # pinocchio's triangles are scaled already
        return [place, rr.Mesh3D(vertex_positions=vertices, triangle_indices=faces, albedo_factor=rgba)]
    if visual.shape == "box":
        return [place, rr.Boxes3D(sizes=[visual.size], colors=[rgba], fill_mode="solid")]
    if visual.shape == "cylinder":
        return [place, rr.Cylinders3D(lengths=[visual.size[2]], radii=[visual.size[0] / 2], colors=[rgba],
                                      fill_mode="solid")]  # fmt: skip
    return [place, rr.Ellipsoids3D(half_sizes=[visual.size / 2], colors=[rgba], fill_mode="solid")]


def blueprint(samples: Samples) -> Any:
    """The layout the viewer opens with: the robot in 3-D beside a tab of plots per quantity, on
    the timeline ``time``."""
    import rerun.blueprint as rrb

    plots = [rrb.TimeSeriesView(origin=entity("series", *q.key), name=q.name) for q in samples.quantities]
    scene = rrb.Spatial3DView(origin="/", contents=["/robot/**", "/forces/**", "/com"], name="robot")
    return rrb.Blueprint(rrb.Horizontal(scene, rrb.Tabs(*plots), column_shares=[3, 2]),
                         rrb.TimePanel(timeline=TIMELINE))  # fmt: skip


class RerunFormat(Format):
    name = "rrd"
    suffix = ".rrd"
    holds = "Rerun recording: robot meshes, link transforms, force arrows, CoM, every quantity as time series"
    extra = "export"

    def write(self, samples: Samples, robot: Any, path: Path) -> None:
        import numpy as np
        import rerun as rr

        from planner.export.scene import link_frames, placements, visuals
        from planner.viz.geometry import force_scale

        frames = link_frames(robot)
        positions, quaternions = placements(robot.model, samples["q"].values, frames)
        times = [rr.TimeColumn(TIMELINE, duration=samples.t)]
        with atomic_path(path) as tmp:
            rec = rr.RecordingStream(APPLICATION, recording_id=uuid.uuid4())
            rec.set_log_time_enabled(False)  # one timeline, the motion's
            rec.save(tmp, default_blueprint=blueprint(samples))
            header = {key: json.dumps(value) for key, value in samples.header.items()}
            rec.send_property("cwc_planner", rr.AnyValues(**header))
            rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
            for i, name in enumerate(frames):
                rec.send_columns(entity("robot", name), indexes=times, columns=rr.Transform3D.columns(
                    translation=positions[:, i], quaternion=quaternions[:, i]))  # fmt: skip
            for visual in visuals(robot):
                rec.log(entity("robot", visual.link, visual.name), *visual_archetypes(visual), static=True)
            scale = force_scale(robot.mass)
            for contact in samples.header["contacts"]:
                sole = positions[:, frames.index(samples.header["contact_frames"][contact])]
                cop = samples[f"cop.{contact}"].values
                origins = np.where(np.isnan(cop), sole, cop)
                vectors = scale * samples[f"wrench_world.{contact}"].values[:, :3]
                rec.log(entity("forces", contact), rr.Arrows3D.from_fields(colors=[FORCE], radii=[0.008]),
                        static=True)  # fmt: skip
                rec.send_columns(entity("forces", contact), indexes=times,
                                 columns=rr.Arrows3D.columns(origins=origins, vectors=vectors))  # fmt: skip
            rec.log("com", rr.Points3D.from_fields(colors=[COM], radii=[0.03]), static=True)
            com = rr.Points3D.columns(positions=samples["com"].values)
            rec.send_columns("com", indexes=times, columns=com)
            for quantity in samples.quantities:
                series = entity("series", *quantity.key)
                names = [f"{c} [{u}]" for c, u in zip(quantity.components, quantity.units, strict=True)]
                rec.log(series, rr.SeriesLines(names=names), static=True)
                values = rr.Scalars.columns(scalars=quantity.values.astype(float))
                rec.send_columns(series, indexes=times, columns=values)
            rec.flush()
            rec.disconnect()
