"""Solid terrain: the body of each surface in MuJoCo and the viewer (``planner.environment.solid``).

Oracles: the surface rectangle's corners computed here from ``Surface.rotation`` and
``Surface.translation`` (no pinocchio, not ``Surface.corners``); MuJoCo's compiled model
(geom sizes, world positions and orientations after ``mj_forward``), its ray casts
(``mj_ray``: hit distance, geom and face normal) against closed-form plane intersections, and
its collision detection (which geoms the standing soles touch).
"""

from __future__ import annotations

import itertools
import math

import mujoco
import numpy as np
import pytest

import problems
import robots
from planner.environment import (
    GROUND,
    SURFACE_THICKNESS,
    Environment,
    Surface,
    solid,
    surface_record,
)
from planner.scenes import rotation_rpy
from planner.sim.mjcf import SimModel, build_model

TERRAIN = {  # catalogue problem -> its surfaces that stand on the ground (filled down to z = 0)
    "talos_stairs": ("step_1", "step_2"),
    "talos_slope": ("ramp",),
    "talos_stepping_stones": ("stone_1", "stone_2"),
    "talos_hand_support": (),
}
DOWN, FORWARD = np.array([0.0, 0.0, -1.0]), np.array([1.0, 0.0, 0.0])
SIGNS = np.array(list(itertools.product((1.0, -1.0), repeat=3)))  # box vertex signs (x, y, z)


@pytest.fixture(scope="module")
def talos() -> robots.Robot:
    return robots.load("talos")


def _surfaces(problem: str) -> list[Surface]:
    """The catalogue problem's surfaces other than the ground (knots=3: only the terrain is read)."""
    return [s for s in problems.build(problem, knots=3).environment if s.name != GROUND]


def _rectangle(surface: Surface) -> np.ndarray:
    """The surface rectangle's corners (4, 3), m, from its pose: p + R (+-L, +-W, 0)."""
    corners = [[sx * surface.half_length, sy * surface.half_width, 0.0] for sx, sy in SIGNS[::2, :2]]
    return surface.translation + np.array(corners) @ surface.rotation.T


def _box(rotation: np.ndarray, centre: np.ndarray, half_sizes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Top (local z = +h) and bottom vertices (4, 3 each) of a box, in the world, m."""
    vertices = centre + (SIGNS * half_sizes) @ np.asarray(rotation).T
    return vertices[SIGNS[:, 2] > 0], vertices[SIGNS[:, 2] < 0]


def _same_points(a: np.ndarray, b: np.ndarray, atol: float) -> None:
    """``a`` and ``b`` (n, 3) are the same points in some order."""
    order = lambda p: p[np.lexsort(np.round(p / atol).T[::-1])]  # noqa: E731
    np.testing.assert_allclose(order(a), order(b), atol=atol)


def _ground_point(surface: Surface) -> np.ndarray:
    """The point on z = 0 straight under the rectangle's centre."""
    return np.array([*surface.translation[:2], 0.0])


@pytest.mark.parametrize("problem", list(TERRAIN))
def test_block_top_face_is_the_surface_rectangle(problem: str) -> None:
    for surface in _surfaces(problem):
        block = solid(surface)
        top, bottom = _box(block.rotation, block.centre, block.half_sizes)
        _same_points(top, _rectangle(surface), atol=1e-12)
        # the box's axes are the surface's: its side faces are perpendicular to the rectangle
        np.testing.assert_allclose(block.rotation, surface.rotation, atol=1e-15)
        np.testing.assert_allclose(block.half_sizes[:2], [surface.half_length, surface.half_width])
        _same_points(block.vertices(), np.vstack([top, bottom]), atol=1e-12)


@pytest.mark.parametrize("problem", list(TERRAIN))
def test_treads_and_stones_reach_the_ground_walls_are_panels(problem: str) -> None:
    for surface in _surfaces(problem):
        block = solid(surface)
        _, bottom = _box(block.rotation, block.centre, block.half_sizes)
        if surface.name in TERRAIN[problem]:
            # under the whole rectangle: the bottom face is below z = 0, its highest vertex on it
            assert bottom[:, 2].max() == pytest.approx(0.0, abs=1e-12)
            # the vertical segment from the rectangle's centre down to the ground is inside the box
            for z in np.linspace(0.0, surface.translation[2], 7):
                local = block.rotation.T @ (np.array([*surface.translation[:2], z]) - block.centre)
                assert np.all(np.abs(local) <= block.half_sizes + 1e-12), (surface.name, z)
        else:
            # a wall: a panel SURFACE_THICKNESS deep behind its rectangle, off the ground
            _same_points(bottom, _rectangle(surface) - SURFACE_THICKNESS * surface.normal, atol=1e-12)
            assert bottom[:, 2].min() > 0.5


def _pitched(degrees: float) -> Surface:
    """A 0.4 m square centred 1 m above the origin, its normal ``degrees`` from up."""
    return Surface(
        f"pitched_{degrees:g}", rotation_rpy(0.0, math.radians(degrees), 0.0), [0, 0, 1], 0.2, 0.2, 0.5
    )


@pytest.mark.parametrize(
    ("surface", "filled"),
    [
        (Environment.table(0.75, mu=0.5).surface("table"), True),
        (_pitched(44.0), True),
        (_pitched(46.0), False),
        (Environment.ramp(-10.0, mu=0.5).surface("ramp"), False),  # going down, under the ground
        (Surface("pad", np.eye(3), [0.5, 0.0, 0.0], 0.2, 0.2, 0.5), False),  # on the ground itself
        (Surface("ceiling", rotation_rpy(math.pi, 0.0, 0.0), [0.0, 0.0, 2.0], 0.5, 0.5, 0.5), False),
    ],
    ids=lambda v: v.name if isinstance(v, Surface) else str(v),
)
def test_only_up_facing_rectangles_above_the_ground_are_filled(surface: Surface, filled: bool) -> None:
    """Filled down to z = 0 when the normal is at most 45 deg from up and the rectangle is above the
    ground; else a slab :data:`SURFACE_THICKNESS` deep behind the rectangle."""
    block = solid(surface)
    top, bottom = _box(block.rotation, block.centre, block.half_sizes)
    _same_points(top, _rectangle(surface), atol=1e-12)
    if filled:
        assert bottom[:, 2].max() == pytest.approx(0.0, abs=1e-12)
    else:
        _same_points(bottom, _rectangle(surface) - SURFACE_THICKNESS * surface.normal, atol=1e-12)


def test_level_treads_are_exact_prisms_down_to_the_ground() -> None:
    """A level tread's block is the prism between the rectangle and its projection on z = 0."""
    for surface in _surfaces("talos_stairs"):
        block = solid(surface)
        _, bottom = _box(block.rotation, block.centre, block.half_sizes)
        _same_points(bottom, _rectangle(surface) * [1.0, 1.0, 0.0], atol=1e-12)


def _sim(talos: robots.Robot, problem: str) -> SimModel:
    return build_model(talos, surfaces=_surfaces(problem))


@pytest.fixture(scope="module")
def sims(talos: robots.Robot) -> dict[str, SimModel]:
    return {problem: _sim(talos, problem) for problem in TERRAIN}


def _data(sim: SimModel, shift: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> mujoco.MjData:
    """MuJoCo data with the robot in its reference posture ``q0``, moved by ``shift`` (m)."""
    q = sim.robot.q0.copy()
    q[:3] += shift
    data = mujoco.MjData(sim.model)
    data.qpos[:], data.qvel[:] = sim.state_map.to_mujoco(q)
    mujoco.mj_forward(sim.model, data)
    return data


@pytest.mark.parametrize("problem", list(TERRAIN))
def test_mujoco_holds_the_blocks(sims: dict[str, SimModel], problem: str) -> None:
    sim = sims[problem]
    data = _data(sim)
    for surface in _surfaces(problem):
        geom = sim.model.geom(f"surface_{surface.name}")
        rotation = data.geom_xmat[geom.id].reshape(3, 3)
        top, bottom = _box(rotation, data.geom_xpos[geom.id], geom.size)
        _same_points(top, _rectangle(surface), atol=1e-9)
        np.testing.assert_allclose(rotation, surface.rotation, atol=1e-9)
        np.testing.assert_allclose(geom.size, solid(surface).half_sizes, atol=1e-12)
        assert geom.type == mujoco.mjtGeom.mjGEOM_BOX
        assert geom.friction[0] == pytest.approx(surface.mu)
        assert (geom.contype, geom.conaffinity) == (0, 1)  # touched by the soles, not by each other
        if surface.name in TERRAIN[problem]:
            assert bottom[:, 2].max() == pytest.approx(0.0, abs=1e-9)


def _ray(sim: SimModel, data: mujoco.MjData, start: np.ndarray, direction: np.ndarray) -> tuple:
    """MuJoCo's ray cast: (hit point, geom name, face normal), or (None, None, None) on no hit."""
    geomid, normal = np.zeros(1, np.int32), np.zeros(3)
    start, direction = np.asarray(start, float), np.asarray(direction, float)
    distance = mujoco.mj_ray(sim.model, data, start, direction, None, True, -1, geomid, normal)
    if distance < 0:
        return None, None, None
    return start + distance * direction, sim.model.geom(int(geomid[0])).name, normal


def _plane_hit(start: np.ndarray, direction: np.ndarray, point: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Intersection of the line start + t direction with the plane through ``point`` of ``normal``."""
    t = np.dot(point - start, normal) / np.dot(direction, normal)
    return start + t * direction


@pytest.mark.parametrize("problem", ["talos_stairs", "talos_stepping_stones"])
def test_rays_from_above_hit_the_top_face_and_beside_it_the_floor(
    sims: dict[str, SimModel], problem: str
) -> None:
    sim = sims[problem]
    data = _data(sim, shift=(-5.0, 0.0, 0.0))  # the robot out of the way
    for surface in _surfaces(problem):
        # onto the centre of the rectangle: the surface plane, at its height, with its normal
        hit, name, normal = _ray(sim, data, [*surface.translation[:2], 2.0], DOWN)
        assert name == f"surface_{surface.name}"
        np.testing.assert_allclose(hit, surface.translation, atol=1e-9)
        np.testing.assert_allclose(normal, surface.normal, atol=1e-9)
    # 5 cm behind the first block's back edge: the floor, at z = 0
    first = _surfaces(problem)[0]
    beside = first.translation - (first.half_length + 0.05) * first.rotation[:, 0]
    hit, name, _ = _ray(sim, data, [*beside[:2], 2.0], DOWN)
    assert name == "floor"
    assert hit[2] == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize(
    ("problem", "surface", "over", "side"),
    [
        ("talos_stairs", "step_1", GROUND, -1.0),
        ("talos_stairs", "step_2", "step_1", -1.0),  # a toe on step 1 moving forward
        ("talos_stepping_stones", "stone_1", GROUND, 1.0),  # its -x edge is low: the slab reached z = 0
        ("talos_stepping_stones", "stone_2", GROUND, -1.0),
    ],
)
def test_rays_hit_the_riser(
    sims: dict[str, SimModel], problem: str, surface: str, over: str, side: float
) -> None:
    """A horizontal ray towards the block's ``side`` (-1: its face through the rectangle's -x edge,
    +1: the +x edge), at the block's y, 1 cm above the surface it skims (``over``), hits that face,
    perpendicular to the rectangle (normal: ``side`` times the surface's x axis), where a thin slab
    (:data:`SURFACE_THICKNESS` under the rectangle) would leave a gap."""
    sim = sims[problem]
    data = _data(sim, shift=(-5.0, 0.0, 0.0))  # the robot out of the way
    surfaces = {s.name: s for s in _surfaces(problem)}
    target = surfaces[surface]
    axis = side * target.rotation[:, 0]
    below = np.zeros(3) if over == GROUND else surfaces[over].translation
    start = np.array([2.0 * side if over == GROUND else below[0], target.translation[1], below[2] + 0.01])
    direction = -side * FORWARD
    hit, name, normal = _ray(sim, data, start, direction)
    assert name == f"surface_{surface}"
    edge = target.translation + target.half_length * axis
    np.testing.assert_allclose(hit, _plane_hit(start, direction, edge, axis), atol=1e-9)
    np.testing.assert_allclose(normal, axis, atol=1e-9)
    assert target.normal @ (hit - target.translation) < -SURFACE_THICKNESS


@pytest.mark.parametrize("problem", list(TERRAIN))
def test_standing_soles_touch_only_the_floor(sims: dict[str, SimModel], problem: str) -> None:
    """In ``q0`` sunk by 0.5 mm, each sole box has its four corner contacts, all with the floor:
    the blocks next to the feet (stone 1's back face is 3 mm ahead of the right toe) touch none."""
    sim = sims[problem]
    data = _data(sim, shift=(0.0, 0.0, -5e-4))
    floor = sim.model.geom("floor").id
    for contact, sole in sim.sole_geoms.items():
        touched = [
            int(c.geom2 if c.geom1 == sole else c.geom1)
            for c in data.contact[: data.ncon]
            if sole in (c.geom1, c.geom2)
        ]
        assert touched == [floor] * 4, (contact, [sim.model.geom(g).name for g in touched])


def test_viewer_draws_the_simulator_blocks_once_each(sims: dict[str, SimModel]) -> None:
    """meshcat's boxes (sizes, poses) are MuJoCo's geoms, for every catalogue terrain surface,
    each drawn once however many stances stand on it."""
    from planner.solution import Solution
    from planner.viz import meshcat_viewer

    for problem, sim in sims.items():
        surfaces = _surfaces(problem)
        solution = Solution.__new__(Solution)
        solution.surfaces = {
            f"{contact}@{i}": surface_record(s)
            for i, s in enumerate(surfaces)
            for contact in ("left_foot", "right_foot")
        }
        scene: dict = {}
        meshcat_viewer._add_surfaces(_Node(scene, ""), solution)
        assert sorted(scene) == sorted(f"/{meshcat_viewer.SURFACES_NODE}/{s.name}" for s in surfaces)
        data = _data(sim)
        for surface in surfaces:
            drawn = scene[f"/{meshcat_viewer.SURFACES_NODE}/{surface.name}"]
            geom = sim.model.geom(f"surface_{surface.name}")
            np.testing.assert_allclose(drawn["object"].lengths, 2 * geom.size, atol=1e-12)
            np.testing.assert_allclose(drawn["transform"][:3, 3], data.geom_xpos[geom.id], atol=1e-9)
            np.testing.assert_allclose(
                drawn["transform"][:3, :3], data.geom_xmat[geom.id].reshape(3, 3), atol=1e-9
            )


class _Node:
    """A meshcat node stub recording what the viewer sets (object, transform)."""

    def __init__(self, scene: dict, path: str) -> None:
        self.scene, self.path = scene, path

    def __getitem__(self, name: str) -> _Node:
        return _Node(self.scene, f"{self.path}/{name}")

    def set_object(self, geometry, material=None) -> None:
        self.scene.setdefault(self.path, {})["object"] = geometry

    def set_transform(self, matrix) -> None:
        self.scene.setdefault(self.path, {})["transform"] = np.asarray(matrix)
