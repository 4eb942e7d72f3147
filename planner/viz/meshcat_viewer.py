"""Meshcat views of planned motions: the robot, its contact wrenches, keyframe ghosts.

The robot is drawn by pinocchio's ``MeshcatVisualizer`` and played as a meshcat
``Animation`` in real time (the browser's "Animations" panel plays, pauses and
scrubs it); every visual geometry of a moving link gets one clip of position and
quaternion tracks. Scene nodes, under meshcat's root ``/meshcat``:

``robot``
    the robot's visual meshes.
``keyframes/<i>``
    keyframe postures as translucent ghosts (drawn with the collision meshes,
    which are a fraction of the size of the visual ones).
``overlays/<contact>/sole``
    the sole rectangle (white) and the planning rectangle (the planning cone's half
    sizes, cyan), placed at the sole frame and shown while the contact is active.
``overlays/<contact>/cop``
    the CoP (black dot) and the planning cone's friction pyramid on it.
``overlays/<contact>/force``
    the contact force as an arrow from the CoP, ``ARROW_LENGTH_PER_WEIGHT`` m long for
    the robot's weight, coloured by the smallest normalized CWC margin of the planning
    cone (:func:`planner.viz.wrench_metrics.smallest_margin`): see :data:`MARGIN_COLOURS`.
``overlays/com``, ``overlays/com_ground``
    the centre of mass (red ball) and its projection on the ground (red disk).
``stability/margin``
    the GIWC margin of the planned gravito-inertial wrench
    (:func:`planner.stance_report.stance_stability`): a translucent shell around the CoM
    coloured by the margin in units of m g (:data:`GIWC_MARGIN_COLOURS`), and a vertical bar
    above it ``GIWC_BAR_LENGTH`` m long per m g of margin; hidden where no contact is loaded.
``stability/region/<i>``
    the static-equilibrium CoM region of stance i (a polygon, world x, y), drawn on the
    plane of the stance's highest contact (under the CoM) while the stance lasts.
``footsteps/<contact>@<point>``, ``footsteps/swing/<contact>/<j>``
    for a walk (a sole lands again), the footstep plan: every foothold's sole rectangle and
    step number (seven-segment digits on the ground), and the swing paths of the sole centres;
    a walk has no keyframe ghosts (a few per step would hide the plan).

A :class:`Scene` draws one motion after another into the same viewer (the live page): the meshes
of ``robot`` and ``keyframes`` go once, a redraw moves them and draws the light nodes anew.

The animation starts at once and loops (:data:`REPETITIONS`); every page says where
its controls are. World frame z up, metres, seconds. A live view runs meshcat's
bridge on 127.0.0.1 only (:mod:`planner.viz.server`: the first free ports from 7000
for HTTP and 6000 for ZeroMQ); a static view is one HTML file with the viewer bundled
(see :mod:`planner.viz.static_html`).
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import webbrowser
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import meshcat
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray
from pinocchio.visualize import MeshcatVisualizer

from planner.environment import solid
from planner.files import atomic_open
from planner.stance_report import stance_stability
from planner.viz import geometry, server, wire
from planner.viz.static_html import recording_visualizer
from planner.viz.wrench_metrics import smallest_margin, solution_cone

ROBOT_NODE = "robot"
GHOSTS_NODE = "keyframes"
OVERLAYS_NODE = "overlays"
FOOTSTEPS_NODE = "footsteps"
SURFACES_NODE = "surfaces"
STABILITY_NODE = "stability"

FPS = 30
"""Rate (Hz) at which the robot's motion is sampled between knots for the animation."""

REPETITIONS = math.inf
"""How many times the animation plays (three.js ``LoopRepeat``): it loops until paused."""

GHOST_RGBA = (0.35, 0.55, 0.95, 0.25)

MARGIN_COLOURS: tuple[tuple[float, int], ...] = (
    (-1e-3, 0xD62728),  # outside the planning cone by more than 0.1%: red
    (0.1, 0xFF7F0E),  # on a face (saturated) or within 10% of one: orange
    (0.3, 0xF2C80F),  # within 30%: yellow
    (np.inf, 0x2CA02C),  # comfortably inside: green
)
"""``(upper bound of the smallest normalized margin, colour)`` of the force arrow, in order.

The red bound leaves room for the solver's tolerance: a saturated row is orange."""

GIWC_MARGIN_COLOURS: tuple[tuple[float, int], ...] = (
    (-1e-3, 0xD62728),  # outside the GIWC: red
    (0.05, 0xFF7F0E),  # within 5% of m g of a face: orange
    (0.15, 0xF2C80F),  # within 15%: yellow
    (np.inf, 0x2CA02C),  # comfortably inside: green
)
"""``(upper bound of the GIWC margin in m g, colour)`` of the shell around the CoM, in order."""

GIWC_BAR_LENGTH = 1.0
"""Length (m) of the margin bar above the CoM per m g of GIWC margin."""

REGION_COLOUR = 0xFFD700
"""Colour of the static CoM region's outline (gold)."""

_ROT_Y_TO_Z = np.array([[1.0, 0, 0, 0], [0, 0, -1.0, 0], [0, 1.0, 0, 0], [0, 0, 0, 1.0]])
"""Rotation about x by +90 degrees: takes three.js's cylinder axis (y) onto z."""


def margin_level(
    margin: ArrayLike, colours: tuple[tuple[float, int], ...] = MARGIN_COLOURS
) -> NDArray[np.int_]:
    """Index in ``colours`` (default :data:`MARGIN_COLOURS`) of each margin (NaN: 0, red)."""
    m = np.nan_to_num(np.asarray(margin, dtype=float), nan=-np.inf)
    bounds = [bound for bound, _ in colours]
    return np.searchsorted(bounds, m, side="right").clip(0, len(bounds) - 1)


class _Tracks:
    """Keyframe tracks of one meshcat animation; times in seconds from the start. :meth:`lower` is
    what meshcat's ``Animation.lower`` gives for the same tracks, its keys :class:`~planner.viz.wire.Keys`
    (packed at once by :func:`planner.viz.wire.packb`)."""

    def __init__(self, vis: meshcat.Visualizer) -> None:
        self.vis = vis
        self.clips: dict[str, dict[str, tuple[str, np.ndarray, np.ndarray]]] = {}

    def add(self, node: str, times: ArrayLike, prop: str, jstype: str, values: Sequence) -> None:
        frames = np.asarray(times, dtype=float) * FPS
        values = np.asarray(values, dtype=bool if jstype == "boolean" else float).reshape(len(frames), -1)
        tracks = self.clips.setdefault(self.vis[node].path.lower(), {})
        if prop in tracks:  # later keys after earlier ones at the same frame (meshcat's order)
            _, old_frames, old_values = tracks[prop]
            frames, values = np.r_[old_frames, frames], np.r_[old_values, values]
            order = np.argsort(frames, kind="stable")
            frames, values = frames[order], values[order]
        tracks[prop] = (jstype, frames, values)

    def pose(self, node: str, times: ArrayLike, positions: ArrayLike, quaternions: ArrayLike) -> None:
        """Position (m) and quaternion ``(x, y, z, w)`` tracks of a node."""
        self.add(node, times, "position", "vector3", positions)
        self.add(node, times, "quaternion", "quaternion", quaternions)

    def visible(self, node: str, times: ArrayLike, shown: ArrayLike) -> None:
        self.add(node, times, "visible", "boolean", shown)

    def lower(self) -> list[dict[str, Any]]:
        return [
            {
                "path": path,
                "clip": {
                    "fps": FPS,
                    "name": "default",
                    "tracks": [
                        {"name": "." + prop, "type": jstype,
                         "keys": wire.Keys(frames, values[:, 0] if jstype == "boolean" else values)}
                        for prop, (jstype, frames, values) in tracks.items()
                    ],
                },
            }
            for path, tracks in self.clips.items()
        ]


# --------------------------------------------------------------------- scene parts
def _pose_arrays(placements: NDArray[np.float64]) -> tuple[NDArray, NDArray]:
    """Positions (K, 3) and quaternions (K, 4) ``(x, y, z, w)`` of placements (K, 4, 4)."""
    quats = [pin.Quaternion(M[:3, :3]).coeffs() for M in placements]
    return placements[:, :3, 3], np.array(quats)


def _add_robot(viz: MeshcatVisualizer, robot: Any, t: ArrayLike, q: ArrayLike, tracks: _Tracks) -> None:
    """The robot's visual meshes (loaded in ``viz``) placed at ``q[0]`` and animated along (t, q)
    sampled at :data:`FPS` (a track for each geometry that moves)."""
    t = np.asarray(t, dtype=float)
    q = np.atleast_2d(q)
    viz.display(q[0])
    if len(t) < 2:
        return
    times = np.union1d(t, np.arange(t[0], t[-1], 1.0 / FPS))
    samples = geometry.sample_configurations(robot.model, t, q, times)
    placements = {g.name: [] for g in robot.visual_model.geometryObjects}
    for qk in samples:
        pin.forwardKinematics(viz.model, viz.data, qk)
        pin.updateGeometryPlacements(viz.model, viz.data, viz.visual_model, viz.visual_data)
        for g, oMg in zip(robot.visual_model.geometryObjects, viz.visual_data.oMg, strict=True):
            placements[g.name].append(oMg.homogeneous)
    for g in robot.visual_model.geometryObjects:
        M = np.array(placements[g.name])
        if np.ptp(M, axis=0).max() > 1e-9:
            positions, quats = _pose_arrays(M)
            node = viz.getViewerNodeName(g, pin.GeometryType.VISUAL)
            tracks.pose(node, times - t[0], positions, quats)


def _xray(material: type[mg.GenericMaterial], colour: int) -> mg.GenericMaterial:
    """A material drawn over the robot (no depth test, in the transparent pass), so that
    overlays inside the body (CoM) or under a foot (sole, CoP) stay visible."""
    return material(color=colour, transparent=True, opacity=0.95, depthTest=False)


def _unit_arrow(vis: meshcat.Visualizer, colour: int) -> None:
    """An arrow from the node's origin to (0, 0, 1): shaft 0.8, head 0.2 long."""
    material = _xray(mg.MeshLambertMaterial, colour)
    vis["shaft"].set_object(mg.Cylinder(0.8, 0.012), material)
    vis["shaft"].set_transform(_translation(0.0, 0.0, 0.4) @ _ROT_Y_TO_Z)
    vis["head"].set_object(mg.Cylinder(0.2, radiusTop=0.0, radiusBottom=0.035), material)
    vis["head"].set_transform(_translation(0.0, 0.0, 0.9) @ _ROT_Y_TO_Z)


def _translation(x: float, y: float, z: float) -> NDArray[np.float64]:
    T = np.eye(4)
    T[:3, 3] = x, y, z
    return T


def _line_loop(points: NDArray[np.float64], colour: int) -> mg.LineLoop:
    return mg.LineLoop(mg.PointsGeometry(points.T), _xray(mg.LineBasicMaterial, colour))


def _add_contact(
    vis: meshcat.Visualizer, tracks: _Tracks, robot: Any, solution: Any, contact: str, scale: float
) -> None:
    """Sole and planning rectangles, CoP, friction pyramid and force arrow of one contact."""
    base = f"{OVERLAYS_NODE}/{contact}"
    surface = robot.contacts[contact]
    cone = solution_cone(solution, contact)
    times = solution.t - solution.t[0]
    wrenches = np.asarray(solution.wrenches[contact], dtype=float)
    active = np.asarray(solution.active[contact], dtype=bool)
    M = geometry.frame_placements(robot.model, solution.q, surface.frame)
    positions, quats = _pose_arrays(M)
    lift = np.array([0.0, 0.0, 1e-3])  # above the ground grid

    sole = vis[f"{base}/sole"]
    sole["outline"].set_object(
        _line_loop(geometry.rectangle(surface.half_length, surface.half_width) + lift, 0xFFFFFF)
    )
    sole["planning"].set_object(
        _line_loop(geometry.rectangle(cone.half_length, cone.half_width) + lift, 0x17BECF)
    )
    tracks.pose(f"{base}/sole", times, positions, quats)
    tracks.visible(f"{base}/sole", times, active)

    has_force = active & (wrenches[:, 2] > 0.0)
    cops = geometry.cops_world(M, wrenches)
    cops = np.where(has_force[:, None], cops, positions)  # an undefined CoP hides at the centre
    cop = vis[f"{base}/cop"]
    cop["point"].set_object(mg.Sphere(0.012), _xray(mg.MeshLambertMaterial, 0x111111))
    cop["pyramid"].set_object(
        mg.LineSegments(
            mg.PointsGeometry(geometry.friction_pyramid(cone.friction_slope, 0.2).T),
            _xray(mg.LineBasicMaterial, 0xFF00FF),
        )
    )
    tracks.pose(f"{base}/cop", times, cops, quats)
    tracks.visible(f"{base}/cop", times, has_force)

    forces = geometry.forces_world(M, wrenches)
    arrows = [geometry.arrow_pose(c, scale * f) for c, f in zip(cops, forces, strict=True)]
    tracks.pose(f"{base}/force", times, [a[0] for a in arrows], [a[1] for a in arrows])
    tracks.add(f"{base}/force", times, "scale", "vector3", [(1, 1, max(a[2], 1e-4)) for a in arrows])
    tracks.visible(f"{base}/force", times, has_force)
    levels = margin_level(smallest_margin(cone, wrenches))
    for i, (_, colour) in enumerate(MARGIN_COLOURS):
        _unit_arrow(vis[f"{base}/force/level{i}"], colour)
        tracks.visible(f"{base}/force/level{i}", times, levels == i)


def _add_com(vis: meshcat.Visualizer, tracks: _Tracks, robot: Any, t: ArrayLike, q: ArrayLike) -> None:
    """The CoM and its ground projection, animated at the knots."""
    t = np.asarray(t, dtype=float)
    com = geometry.com_positions(robot.model, q)
    ground = com * [1.0, 1.0, 0.0] + [0.0, 0.0, 2e-3]
    red = _xray(mg.MeshLambertMaterial, 0xE41A1C)
    vis[f"{OVERLAYS_NODE}/com"].set_object(mg.Sphere(0.025), red)
    vis[f"{OVERLAYS_NODE}/com_ground/disk"].set_object(mg.Cylinder(0.002, 0.03), red)
    vis[f"{OVERLAYS_NODE}/com_ground/disk"].set_transform(_ROT_Y_TO_Z)
    identity = np.tile([0.0, 0.0, 0.0, 1.0], (len(t), 1))
    tracks.pose(f"{OVERLAYS_NODE}/com", t - t[0], com, identity)
    tracks.pose(f"{OVERLAYS_NODE}/com_ground", t - t[0], ground, identity)


def _add_stability(vis: meshcat.Visualizer, tracks: _Tracks, robot: Any, solution: Any) -> None:
    """The GIWC margin at the CoM (coloured shell and bar) and each stance's static CoM region."""
    report = stance_stability(solution, robot)
    times = solution.t - solution.t[0]
    com = geometry.com_positions(robot.model, solution.q)
    margin = np.full(len(times), np.nan)
    for stance in report.stances:
        margin[stance.points] = stance.margin / stance.weight
    shown = ~np.isnan(margin)
    base = f"{STABILITY_NODE}/margin"
    identity = np.tile([0.0, 0.0, 0.0, 1.0], (len(times), 1))
    tracks.pose(base, times, com, identity)
    tracks.visible(base, times, shown)
    levels = margin_level(margin, GIWC_MARGIN_COLOURS)
    for i, (_, colour) in enumerate(GIWC_MARGIN_COLOURS):
        material = mg.MeshLambertMaterial(color=colour, transparent=True, opacity=0.35, depthTest=False)
        vis[f"{base}/level{i}"].set_object(mg.Sphere(0.045), material)
        tracks.visible(f"{base}/level{i}", times, shown & (levels == i))
    bar = vis[f"{base}/bar"]
    bar["shape"].set_object(mg.Cylinder(1.0, 0.008), _xray(mg.MeshLambertMaterial, 0x333333))
    bar["shape"].set_transform(_translation(0.0, 0.0, 0.5) @ _ROT_Y_TO_Z)  # from z = 0 to 1
    length = np.clip(np.nan_to_num(margin) * GIWC_BAR_LENGTH, 1e-4, None)
    tracks.add(f"{base}/bar", times, "scale", "vector3", [(1.0, 1.0, s) for s in length])
    tracks.pose(f"{base}/bar", times, np.tile([0.0, 0.0, 0.06], (len(times), 1)), identity)
    for i, stance in enumerate(report.stances):
        if stance.region is None or len(stance.region) == 0:
            continue
        height = stance.positions[:, 2].max() + 3e-3
        outline = np.c_[stance.region, np.full(len(stance.region), height)]
        node = f"{STABILITY_NODE}/region/{i}"
        vis[node].set_object(_line_loop(outline, REGION_COLOUR))
        inside = np.zeros(len(times), dtype=bool)
        inside[stance.points] = True
        tracks.visible(node, times, inside)


def _set_camera(vis: meshcat.Visualizer, target: ArrayLike) -> None:
    """Look at ``target`` (world, m) from the robot's front left, slightly above.

    meshcat 0.3's orbit camera always looks at the scene origin, so the scene (the
    ``/meshcat`` tree, the ground grid and the axes) is shifted by ``-target`` instead.
    Call this first: a live viewer receives the nodes in the order they were created.
    """
    x, y, z = 1.6, 1.2, 0.4  # camera offset from the target, world frame
    # The camera node is rotated +90 deg about x (three.js is y up): world (x, y, z) = (x, -z', y').
    vis["/Cameras/default/rotated/<object>"].set_property("position", [x, z, -y])
    shift = _translation(*-np.asarray(target, dtype=float))
    for node in ("/Grid", "/Axes", "/meshcat"):
        vis[node].set_transform(shift)


def _keyframe_postures(solution: Any) -> list[NDArray[np.float64]]:
    return [np.asarray(k["q"], dtype=float) for k in solution.keyframes if "q" in k]


def _robot_of(solution: Any) -> Any:
    import robots

    return robots.load_for(solution.robot, solution.robot_source)


# seven-segment digits for step numbers: segments in a 1 x 2 box, (x right, y up)
_SEGMENTS = {
    "a": ((0, 2), (1, 2)), "b": ((1, 2), (1, 1)), "c": ((1, 1), (1, 0)), "d": ((0, 0), (1, 0)),
    "e": ((0, 0), (0, 1)), "f": ((0, 1), (0, 2)), "g": ((0, 1), (1, 1)),
}  # fmt: skip
_DIGITS = ("abcdef", "bc", "abged", "abgcd", "fgbc", "afgcd", "afgedc", "abc", "abcdefg", "abcdfg")
DIGIT_HEIGHT = 0.05
"""Height of a step number drawn on the ground (m)."""


def number_segments(number: int, centre: ArrayLike, height: float = DIGIT_HEIGHT) -> NDArray[np.float64]:
    """Line segments (2 n, 3) of ``number`` in seven-segment digits lying on the ground at ``centre``
    (world, m), read from behind the robot: the digits' up along world +x, their right along -y."""
    text = str(int(number))
    size = height / 2  # one segment
    width = 1.6 * size  # one digit with its gap
    points = []
    for i, digit in enumerate(text):
        offset = (i - (len(text) - 1) / 2) * width - size / 2
        for segment in _DIGITS[int(digit)]:
            for u, v in _SEGMENTS[segment]:
                right, up = offset + u * size, (v - 1) * size
                points.append([centre[0] + up, centre[1] - right, 2e-3])
    return np.array(points)


def _add_footsteps(vis: meshcat.Visualizer, robot: Any, solution: Any) -> None:
    """The footstep plan, static: every foothold's sole rectangle and step number (0 at the
    start, then the landings in time order; left sole green, right sole red) and the swing path
    of each sole centre at the knots (one line per swing)."""
    colours = [0x2CA02C, 0xD62728]
    colour = {c: colours[i % 2] for i, c in enumerate(robot.contacts)}
    numbers = geometry.stance_numbers(solution.footholds)
    for key in solution.footholds:
        contact = key.rpartition("@")[0]
        surface = robot.contacts[contact]
        placement = solution.foothold_placement(key).homogeneous
        node = vis[f"{FOOTSTEPS_NODE}/{key}"]
        node["outline"].set_object(
            _line_loop(geometry.rectangle(surface.half_length, surface.half_width) + [0.0, 0.0, 2e-3],
                       colour[contact])
        )  # fmt: skip
        node["outline"].set_transform(placement)
        digits = number_segments(numbers[key], placement[:3, 3])
        node["number"].set_object(
            mg.LineSegments(mg.PointsGeometry(digits.T), _xray(mg.LineBasicMaterial, colour[contact]))
        )
    for contact in solution.contacts:
        centres = geometry.frame_placements(robot.model, solution.q, robot.contacts[contact].frame)[:, :3, 3]
        active = np.asarray(solution.active[contact], dtype=bool)
        off = np.flatnonzero(~active)
        runs = np.split(off, np.flatnonzero(np.diff(off) > 1) + 1) if off.size else []
        for j, run in enumerate(runs):
            span = np.arange(max(run[0] - 1, 0), min(run[-1] + 2, len(active)))
            vis[f"{FOOTSTEPS_NODE}/swing/{contact}/{j}"].set_object(
                mg.Line(mg.PointsGeometry(centres[span].T), _xray(mg.LineBasicMaterial, colour[contact]))
            )


def _add_surfaces(vis: meshcat.Visualizer, solution: Any) -> None:
    """The surfaces the stances stand on besides the ground (stairs, ramps, stones, walls): grey
    boxes :func:`planner.environment.solid` (the simulator's), top face the surface rectangle."""
    for surface in solution.stance_surfaces():
        block = solid(surface)
        node = vis[f"{SURFACES_NODE}/{surface.name}"]
        node.set_object(
            mg.Box((2 * block.half_sizes).tolist()),
            mg.MeshLambertMaterial(color=0x9A9AA8, opacity=0.8, transparent=True),
        )
        pose = np.eye(4)
        pose[:3, :3] = block.rotation
        pose[:3, 3] = block.centre
        node.set_transform(pose)


# ------------------------------------------------------------------------- public
class Scene:
    """A meshcat scene showing one motion after another (the live page redraws it after each solve).

    The robot's visual meshes and the keyframe ghosts' collision meshes are sent once, by the first
    drawing that shows them; a later drawing only moves them (``set_transform``, the animation's
    tracks), so the browser parses no mesh again. The light nodes (contact overlays, CoM, stability,
    footsteps, surfaces: lines, spheres, cylinders, boxes) are deleted and drawn anew.
    :func:`draw_solution` and :func:`draw_preview` draw through a new one.
    """

    def __init__(self, vis: meshcat.Visualizer, robot: Any) -> None:
        self.vis, self.robot = vis, robot
        self._viz: MeshcatVisualizer | None = None
        self._ghosts: list[MeshcatVisualizer] = []

    def _robot(self) -> MeshcatVisualizer:
        """The robot's visual meshes, loaded when first asked for."""
        if self._viz is None:
            viz = MeshcatVisualizer(self.robot.model, None, self.robot.visual_model)
            viz.initViewer(viewer=self.vis)
            viz.loadViewerModel(rootNodeName=ROBOT_NODE)
            self._viz = viz
        return self._viz

    def _set_ghosts(self, postures: Sequence[ArrayLike]) -> None:
        """Translucent copies of the robot at each posture (collision meshes): one loaded per
        posture the first time there are that many, the others deleted."""
        for i in range(len(postures), len(self._ghosts)):
            self.vis[f"{GHOSTS_NODE}/{i}"].delete()
        del self._ghosts[len(postures) :]
        for i, q in enumerate(postures):
            if i == len(self._ghosts):
                ghost = MeshcatVisualizer(self.robot.model, None, self.robot.collision_model)
                ghost.initViewer(viewer=self.vis)
                ghost.loadViewerModel(rootNodeName=f"{GHOSTS_NODE}/{i}", visual_color=list(GHOST_RGBA))
                self._ghosts.append(ghost)
            self._ghosts[i].display(np.asarray(q, dtype=float))

    def _clear(self) -> None:
        for node in (OVERLAYS_NODE, STABILITY_NODE, SURFACES_NODE, FOOTSTEPS_NODE):
            self.vis[node].delete()

    def solution(self, solution: Any, force_scale: float | None = None) -> None:
        """Show a :class:`~planner.solution.Solution` of this scene's robot and start its animation;
        ``force_scale`` (m/N) defaults to :func:`planner.viz.geometry.force_scale` of its mass."""
        vis, robot = self.vis, self.robot
        scale = geometry.force_scale(robot.mass) if force_scale is None else force_scale
        _set_camera(vis, geometry.com_positions(robot.model, solution.q).mean(axis=0))
        self._clear()
        tracks = _Tracks(vis)
        _add_robot(self._robot(), robot, solution.t, solution.q, tracks)
        # a walk (a sole lands again) shows its footstep plan instead of its keyframe ghosts (a few
        # per step: they would hide the plan and the robot)
        walk = len(solution.footholds) > len(solution.contacts)
        self._set_ghosts([] if walk else _keyframe_postures(solution))
        for contact in solution.contacts:
            _add_contact(vis, tracks, robot, solution, contact, scale)
        _add_com(vis, tracks, robot, solution.t, solution.q)
        _add_stability(vis, tracks, robot, solution)
        _add_surfaces(vis, solution)
        if walk:
            _add_footsteps(vis, robot, solution)
        vis.set_animation(tracks, play=True, repetitions=REPETITIONS)

    def preview(self, keyframes: Sequence[tuple[float, ArrayLike]], t: ArrayLike, q: ArrayLike) -> None:
        """Show a problem before solving: keyframe postures as ghosts, the initial guess played.

        ``keyframes`` is a list of ``(time s, q (nq,))``; ``t`` (K,) and ``q`` (K, nq) the
        initial-guess trajectory."""
        vis, robot = self.vis, self.robot
        t = np.atleast_1d(np.asarray(t, dtype=float))
        q = np.atleast_2d(np.asarray(q, dtype=float))
        _set_camera(vis, geometry.com_positions(robot.model, q).mean(axis=0))
        self._clear()
        tracks = _Tracks(vis)
        _add_robot(self._robot(), robot, t, q, tracks)
        self._set_ghosts([posture for _, posture in keyframes])
        _add_com(vis, tracks, robot, t, q)
        vis.set_animation(tracks, play=True, repetitions=REPETITIONS)


def draw_solution(
    vis: meshcat.Visualizer, solution: Any, robot: Any = None, force_scale: float | None = None
) -> meshcat.Visualizer:
    """Draw a :class:`~planner.solution.Solution` into ``vis`` and start its animation
    (:meth:`Scene.solution`).

    ``robot`` defaults to ``robots.load_for(solution.robot, solution.robot_source)``; ``force_scale`` (m/N) to
    :func:`planner.viz.geometry.force_scale` of its mass. Returns ``vis``.
    """
    Scene(vis, _robot_of(solution) if robot is None else robot).solution(solution, force_scale)
    return vis


def draw_preview(
    vis: meshcat.Visualizer,
    robot: Any,
    keyframes: Sequence[tuple[float, ArrayLike]],
    t: ArrayLike,
    q: ArrayLike,
) -> meshcat.Visualizer:
    """Draw a problem before solving (:meth:`Scene.preview`): keyframe postures as ghosts, the
    initial guess played.

    ``keyframes`` is a list of ``(time s, q (nq,))``; ``t`` (K,) and ``q`` (K, nq) the
    initial-guess trajectory. Returns ``vis``.
    """
    Scene(vis, robot).preview(keyframes, t, q)
    return vis


def start_server() -> meshcat.Visualizer:
    """Start a meshcat server on 127.0.0.1 only (:mod:`planner.viz.server`) and connect to it.

    The server takes the first free ports from 7000 (HTTP) and 6000 (ZeroMQ), so a
    busy port moves it to the next one; the URL is ``vis.url()``, and
    ``vis.window.server_proc`` its process, which ends with this Python process.

    Raises
    ------
    ViewerError
        If the server cannot start; the message says why.
    """
    served = server.spawn()
    with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints the URL itself
        vis = meshcat.Visualizer(window=wire.Window(served.zmq_url, start_server=False, server_args=[]))
    vis.window.server_proc = served.process
    return vis


def show(solution: Any, open_browser: bool = False, robot: Any = None) -> str:
    """Play a solution in a new local meshcat server; returns the viewer's URL.

    The server lives as long as this Python process.
    """
    vis = draw_solution(start_server(), solution, robot)
    if open_browser:
        webbrowser.open(vis.url(), new=2)
    return vis.url()


def preview(
    robot: Any,
    keyframes: Sequence[tuple[float, ArrayLike]],
    t: ArrayLike,
    q: ArrayLike,
    open_browser: bool = False,
) -> str:
    """Show keyframes and an initial guess (see :func:`draw_preview`) in a new local
    meshcat server; returns the viewer's URL."""
    vis = draw_preview(start_server(), robot, keyframes, t, q)
    if open_browser:
        webbrowser.open(vis.url(), new=2)
    return vis.url()


def static_html(solution: Any, robot: Any = None) -> str:
    """A solution's view as one self-contained HTML page (no server; works offline)."""
    return draw_solution(
        recording_visualizer(f"cwc-planner: {solution.problem}"), solution, robot
    ).static_html()


def save_html(vis: meshcat.Visualizer, path: str | os.PathLike) -> Path:
    """Write ``vis.static_html()`` to ``path`` atomically; returns the path."""
    with atomic_open(path, "w") as f:
        f.write(vis.static_html())
    return Path(path)


def write_html(solution: Any, path: str | os.PathLike, robot: Any = None) -> Path:
    """Write :func:`static_html` of a solution to ``path`` atomically; returns the path."""
    with atomic_open(path, "w") as f:
        f.write(static_html(solution, robot))
    return Path(path)
