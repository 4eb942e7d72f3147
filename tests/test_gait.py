"""The footstep helper (planner.gait) against the phases and keyframes it must produce, its
generators against closed-form foothold geometry, its terrain footholds against the surfaces' own
planes (and pinocchio's quaternion between two vectors for the tilted sole), and one tiny solved
terrain gait against pinocchio forward kinematics."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin
import pytest

import planner
import robots
from planner import gait
from planner.environment import Environment, Surface
from planner.errors import ContactError, ProblemError
from planner.problem import Boundary, Problem
from planner.scenes import rotation_rpy
from planner.schedule import schedule

FEET = ["left_foot", "right_foot"]


@pytest.fixture(scope="module")
def talos() -> robots.Robot:
    return robots.load("talos")


def sole_placements(robot: robots.Robot, q: np.ndarray | None = None) -> dict[str, pin.SE3]:
    """World placement of each sole frame in ``q`` (``robot.q0`` by default), pinocchio FK."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.q0 if q is None else q)
    return {c: data.oMf[robot.frame_id(robot.contacts[c].frame)].copy() for c in FEET}


def test_phases_and_keyframes_of_two_steps(talos):
    p = Problem(talos, intervals_per_phase=6)
    steps = [
        gait.Footstep(
            "right_foot", 0.2, -0.09, 0.1, double_support=0.5, single_support=(0.4, 1.2), height=0.07
        ),
        gait.Footstep(
            "left_foot", 0.4, 0.08, -0.05, double_support=(0.2, 0.6), single_support=0.9, height=0.03
        ),
    ]
    g = gait.add_gait(p, steps, settle=0.7, com_tolerance=0.02, swing_tolerance=0.005, knots_double=3)
    # phases: (double, swing half, swing half) per step, then the settle
    assert [ph.contacts for ph in p.phases] == [
        tuple(FEET),
        ("left_foot",),
        ("left_foot",),
        tuple(FEET),
        ("right_foot",),
        ("right_foot",),
        tuple(FEET),
    ]
    assert [ph.duration for ph in p.phases] == [0.5, (0.2, 0.6), (0.2, 0.6), (0.2, 0.6), 0.45, 0.45, 0.7]
    assert [ph.intervals for ph in p.phases] == [3, 3, 3, 3, 3, 3, 3]
    start = sole_placements(talos)
    lift_offs = [start["right_foot"].translation, start["left_foot"].translation]
    supports = [start["left_foot"].translation, np.array([0.2, -0.09, 0.0])]
    for i, (step, footstep) in enumerate(zip(g.steps, steps, strict=True)):
        com, middle, landing = step.keyframes
        first = 3 * i
        assert com.at == Boundary(first, "end") and com.tolerance == 0.02
        np.testing.assert_allclose(com.com[:2], supports[i][:2], atol=1e-12)
        assert np.isnan(com.com[2])
        assert middle.at == Boundary(first + 1, "end") and middle.tolerance == 0.005
        expected = [(lift_offs[i][0] + footstep.x) / 2, (lift_offs[i][1] + footstep.y) / 2]
        position = middle.frames[footstep.contact].position
        np.testing.assert_allclose(position[:2], expected, atol=1e-12)
        assert np.isnan(position[2])  # the height is a lower bound: the swing's (planner.swing)
        assert [ph.swing_height for ph in step.swing] == [footstep.height] * 2
        assert landing.at == Boundary(first + 2, "end") and landing.tolerance == 0.0
        target = landing.frames[footstep.contact]
        np.testing.assert_allclose(target.position, [footstep.x, footstep.y, 0.0], atol=1e-12)
        np.testing.assert_allclose(target.rotation, pin.rpy.rpyToMatrix(0.0, 0.0, footstep.yaw), atol=1e-12)
    (end,) = g.keyframes
    assert end.at == "end"
    np.testing.assert_allclose(end.com[:2], [(0.2 + 0.4) / 2, (-0.09 + 0.08) / 2], atol=1e-12)
    assert p.keyframes == [kf for s in g.steps for kf in s.keyframes] + [end]


def test_schedule_puts_each_foot_on_its_footholds(talos):
    p = Problem(talos, intervals_per_phase=4)
    steps = gait.straight(3, 0.15, half_width=0.085, start=(0.0, 0.0))
    gait.add_gait(p, steps)
    s = schedule(p)
    start = sole_placements(talos)
    for contact in FEET:
        stances = [st for st in s.stances if st.contact == contact]
        rotation = start[contact].rotation
        initial = np.array([*start[contact].translation[:2], math.atan2(rotation[1, 0], rotation[0, 0])])
        planned = [initial] + [f.foothold for f in steps if f.contact == contact]
        assert len(stances) == len(planned)
        for stance, foothold in zip(stances, planned, strict=True):
            np.testing.assert_allclose(stance.placement, foothold, atol=1e-9)
    # the swing sole is off the ground for the whole swing, the other one loaded throughout
    i_right = s.contacts.index("right_foot")
    swing = range(s.grid.phase_start_point(1) + 1, s.grid.phase_start_point(3))
    assert not s.active[i_right, list(swing)].any()
    assert s.loaded[1 - i_right, list(swing)].all()
    assert p.start_at_rest and p.end_at_rest


def test_straight_footholds():
    steps = gait.straight(5, 0.2, half_width=0.09, start=(0.1, 0.02), height=0.06)
    assert [f.contact for f in steps] == ["right_foot", "left_foot"] * 2 + ["right_foot"]
    np.testing.assert_allclose([f.x for f in steps], 0.1 + 0.2 * np.arange(1, 6))
    np.testing.assert_allclose([f.y for f in steps], [0.02 - 0.09, 0.02 + 0.09] * 2 + [0.02 - 0.09])
    assert all(f.yaw == 0.0 and f.height == 0.06 for f in steps)


@pytest.mark.parametrize("angle", [math.pi / 2, -math.pi / 3])
def test_turn_in_place(angle):
    steps = gait.turn(angle, 6, half_width=0.085, start=(0.3, -0.1))
    assert steps[0].contact == ("left_foot" if angle > 0 else "right_foot")
    assert [f.contact for f in steps[::2]] == [steps[0].contact] * 3
    heading = {"left_foot": 0.0, "right_foot": 0.0}
    for f in steps:
        heading[f.contact] = f.yaw
        # both soles 0.085 m from the centre, on the line through it at right angles to the heading
        offset = np.array([f.x - 0.3, f.y + 0.1])
        side = 1.0 if f.contact == "left_foot" else -1.0
        np.testing.assert_allclose(
            offset, side * 0.085 * np.array([-math.sin(f.yaw), math.cos(f.yaw)]), atol=1e-12
        )
        assert abs(heading["left_foot"] - heading["right_foot"]) <= abs(angle) / 3 + 1e-12
    assert heading["left_foot"] == pytest.approx(angle) and heading["right_foot"] == pytest.approx(angle)


def test_arc_footholds():
    radius, angle, width = 1.0, math.pi / 2, 0.085
    steps = gait.arc(radius, angle, 4, half_width=width)
    centre = np.array([0.0, radius])  # a turn to the left about (0, r)
    for i, f in enumerate(steps, start=1):
        assert f.yaw == pytest.approx(angle * i / 4)
        inner = f.contact == "left_foot"
        distance = np.linalg.norm(np.array([f.x, f.y]) - centre)
        assert distance == pytest.approx(radius - width if inner else radius + width)
        # the heading is the tangent: perpendicular to the radius
        radial = (np.array([f.x, f.y]) - centre) / distance
        assert abs(radial @ [math.cos(f.yaw), math.sin(f.yaw)]) < 1e-12
    assert steps[0].contact == "right_foot"  # the outer sole first


def test_named_errors(talos):
    step = gait.Footstep("right_foot", 0.2, -0.085)
    with pytest.raises(ProblemError) as error:
        gait.add_gait(Problem(talos), [gait.Footstep("hand", 0.2, 0.0)])
    assert error.value.name == "footsteps[0].contact"
    with pytest.raises(ProblemError) as error:
        gait.add_gait(Problem(talos), [step, gait.Footstep("left_foot", 0.4, 0.085, height=-0.01)])
    assert error.value.name == "footsteps[1].height"
    with pytest.raises(ProblemError) as error:
        gait.add_gait(Problem(talos), [])
    assert error.value.name == "footsteps"
    p = Problem(talos)
    p.phase(FEET, 1.0)
    with pytest.raises(ProblemError) as error:
        gait.add_gait(p, [step])
    assert error.value.name == "phases"
    with pytest.raises(ProblemError) as error:
        gait.turn(1.0, 5, half_width=0.085)
    assert error.value.name == "steps"
    with pytest.raises(ProblemError) as error:
        gait.add_gait(Problem(talos), [step], knots_swing=0)
    assert error.value.name == "knots_swing"


def test_talos_legs_is_talos_with_only_its_legs(talos):
    legs = robots.load("talos_legs")
    assert legs.nv == 18 and legs.nq == 19
    assert list(legs.model.names[2:]) == [n for n in talos.model.names[2:] if n.startswith("leg_")]
    assert legs.mass == pytest.approx(talos.mass, rel=1e-12)  # the locked links are welded, not dropped
    full, reduced = sole_placements(talos), sole_placements(legs)
    for contact in FEET:
        np.testing.assert_allclose(reduced[contact].homogeneous, full[contact].homogeneous, atol=1e-6)
        assert legs.contacts[contact] == talos.contacts[contact]


# ------------------------------------------------------------------ terrain: footsteps onto surfaces


def _stones(mu: float = 0.8) -> Environment:
    """The ground and two stones (0.26 x 0.18 m, tilted by 6 degrees in roll and pitch): stone 1
    just ahead of the right sole, 5 cm high; stone 2 ahead of the left sole, 8 cm high."""
    stones = [(0.22, -0.085, 0.05, 6.0, -6.0), (0.42, 0.085, 0.08, -6.0, 6.0)]
    return Environment.stepping_stones(stones, mu=mu, half_length=0.13, half_width=0.09, ground=True)


def _tilted_sole(normal: np.ndarray, yaw: float) -> np.ndarray:
    """The level sole at heading yaw turned by the smallest rotation taking z to ``normal``
    (pinocchio's quaternion between two vectors, not the helper's Rodrigues formula)."""
    tilt = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), normal).matrix()
    return tilt @ pin.rpy.rpyToMatrix(0.0, 0.0, yaw)


# right foot onto stone 1 (fixed, turned), left foot anywhere on stone 2, right foot down to the ground
TERRAIN_STEPS = [
    gait.Footstep("right_foot", 0.24, -0.09, 0.05, surface="stone_1", height=0.05),
    gait.Footstep("left_foot", surface="stone_2", height=0.04),
    gait.Footstep("right_foot", 0.62, -0.085, height=0.03),
]


def test_terrain_keyframes_are_where_the_surfaces_say(talos):
    environment = _stones()
    p = Problem(talos, intervals_per_phase=4, environment=environment)
    g = gait.add_gait(p, TERRAIN_STEPS)
    assert [ph.surfaces for ph in p.phases] == [
        ("ground", "ground"),
        ("ground",),
        ("ground",),
        ("ground", "stone_1"),
        ("stone_1",),
        ("stone_1",),
        ("stone_2", "stone_1"),
        ("stone_2",),
        ("stone_2",),
        ("stone_2", "ground"),
    ]
    start = sole_placements(talos)
    centres = {c: start[c].translation for c in FEET}  # sole centres before each swing
    for step in g.steps:
        footstep = step.footstep
        surface = environment.surface(footstep.surface)
        if footstep.anywhere:
            com, middle = step.keyframes  # no touch-down target: the optimizer chooses the foothold
            landing = surface.translation  # the surface centre stands for it
        else:
            com, middle, touch_down = step.keyframes
            target = touch_down.frames[footstep.contact]
            landing = target.position
            # on the surface's plane right above (x, y); the sole's z axis along the normal
            np.testing.assert_allclose(landing[:2], [footstep.x, footstep.y], atol=1e-12)
            assert abs((landing - surface.translation) @ surface.normal) < 1e-12
            np.testing.assert_allclose(
                target.rotation, _tilted_sole(surface.normal, footstep.yaw or 0.0), atol=1e-12
            )
        lift_off = centres[footstep.contact]
        np.testing.assert_allclose(com.com[:2], centres[step.support][:2], atol=1e-12)
        position = middle.frames[footstep.contact].position
        np.testing.assert_allclose(position[:2], (lift_off[:2] + landing[:2]) / 2, atol=1e-12)
        # the height is the swing's, a lower bound above both surfaces (planner.swing)
        assert np.isnan(position[2])
        assert [ph.swing_height for ph in step.swing] == [footstep.height] * len(step.swing)
        centres[footstep.contact] = landing
    # the stances: fixed on stone 1 and on the ground (their in-plane pose), free on stone 2
    stances = {(st.contact, st.surface): st.placement for st in schedule(p).stances}
    assert stances[("left_foot", "stone_2")] is None
    np.testing.assert_allclose(stances[("right_foot", "ground")][:2], [0.62, -0.085], atol=1e-12)
    stone = environment.surface("stone_1")
    x_axis = stone.rotation.T @ _tilted_sole(stone.normal, 0.05)[:, 0]  # the sole's x axis on the stone
    pose = stances[("right_foot", "stone_1")]
    np.testing.assert_allclose(stone.placement(*pose)[1][:2], [0.24, -0.09], atol=1e-12)
    assert pose[2] == pytest.approx(math.atan2(x_axis[1], x_axis[0]), abs=1e-12)


def test_a_swing_in_one_phase(talos):
    environment = _stones()
    step = gait.Footstep("right_foot", 0.24, -0.09, double_support=0.6, single_support=0.9, surface="stone_1")
    split, one = (Problem(talos, intervals_per_phase=3, environment=environment) for _ in range(2))
    gait.add_gait(split, [step], knots_double=3)
    g = gait.add_gait(one, [step], knots_double=3, split_swing=False)
    (swing,) = g.steps[0].swing
    assert swing.duration == 0.9 and swing.intervals == 4  # 3 rounded up: the middle is a knot
    assert [ph.intervals for ph in split.phases] == [3, 2, 2, 3]
    assert g.steps[0].keyframes[1].at == pytest.approx(0.6 + 0.45)
    # the same grid and keyframes at the same points, one phase fewer
    a, b = schedule(split), schedule(one)
    assert a.grid.n_points == b.grid.n_points and a.keyframe_points == b.keyframe_points
    free = dataclasses.replace(step, single_support=(0.5, 1.0))
    with pytest.raises(ProblemError) as error:
        gait.add_gait(Problem(talos, environment=environment), [free], split_swing=False)
    assert error.value.name == "footsteps[0].single_support"


def test_terrain_errors_are_named_before_any_phase(talos):
    pebble = Surface("pebble", np.eye(3), [0.3, 0.085, 0.05], 0.05, 0.05, 0.8)
    ceiling = Surface("ceiling", rotation_rpy(np.pi, 0.0, 0.0), [0.3, 0.0, 2.0], 1.0, 1.0, 0.8)
    environment = _stones().with_surfaces(pebble, ceiling)
    left = gait.Footstep("left_foot", 0.42, 0.085, surface="stone_2")
    cases = [
        (dataclasses.replace(left, surface="stone_3"), ContactError, "unknown surface"),
        (dataclasses.replace(left, x=0.6), ProblemError, "lands off surface"),
        (dataclasses.replace(left, x=0.5), ProblemError, "corner outside"),
        (dataclasses.replace(left, yaw=1.0), ProblemError, "corner outside"),
        (dataclasses.replace(left, surface="pebble"), ContactError, "cannot fit"),
        (dataclasses.replace(left, surface="ceiling"), ContactError, "cannot stand"),
        (gait.Footstep("left_foot"), ProblemError, "anywhere on the ground"),
        (dataclasses.replace(left, y=None), ProblemError, "finite numbers"),
        (gait.Footstep("left_foot", yaw=0.2, surface="stone_2"), ProblemError, "finite numbers"),
        (dataclasses.replace(left, y=float("nan")), ProblemError, "finite numbers"),
        (dataclasses.replace(left, x="0.42"), ProblemError, "finite numbers"),
    ]
    fine = gait.Footstep("right_foot", 0.22, -0.085, surface="stone_1")  # first: nothing may be added
    for footstep, error, message in cases:
        p = Problem(talos, environment=environment)
        with pytest.raises(error, match=message) as raised:
            gait.add_gait(p, [fine, footstep])
        expected = "footsteps[1].surface" if error is ContactError else "footsteps[1]"
        assert raised.value.name == expected, (footstep, raised.value)
        assert p.phases == [] and p.keyframes == []


def _point(p: Problem, keyframe) -> int:
    """Grid point of one of the problem's keyframes (by identity)."""
    i = next(i for i, kf in enumerate(p.keyframes) if kf is keyframe)
    return schedule(p).keyframe_points[i]


def test_solved_terrain_gait_lands_on_the_surfaces(talos):
    """pinocchio FK of a solved plan (3 knots per phase): every stance sole on its surface's plane,
    its z axis along the surface normal, its corners inside the rectangle; the fixed footholds
    where the footsteps say; the swing sole at mid-swing above the higher of its two sole centres
    (the free landing: its surface's centre) by the step's height, within the swing tolerance."""
    environment = _stones()
    p = Problem(talos, intervals_per_phase=3, cwc_scale=0.9, environment=environment)
    steps = [dataclasses.replace(s, double_support=0.8, single_support=0.9) for s in TERRAIN_STEPS[:2]]
    g = gait.add_gait(p, steps, com_tolerance=0.02, swing_tolerance=0.02, knots_double=3)
    solution = planner.solve(p, verbose=False)
    assert solution.success, solution.stats
    s = schedule(p)
    corners = np.array([[sx, sy, 0.0] for sx, sy in ((1, 1), (1, -1), (-1, -1), (-1, 1))])
    for stance in s.stances:
        surface = environment.surface(stance.surface)
        sole = talos.contacts[stance.contact]
        for k in range(stance.first, stance.last + 1):
            placement = sole_placements(talos, solution.q[k])[stance.contact]
            world = (
                placement.translation
                + (corners * [sole.half_length, sole.half_width, 0.0]) @ placement.rotation.T
            )
            local = (world - surface.translation) @ surface.rotation
            np.testing.assert_allclose(local[:, 2], 0.0, atol=1e-6)
            np.testing.assert_allclose(placement.rotation[:, 2], surface.normal, atol=1e-6)
            assert np.all(np.abs(local[:, 0]) <= surface.half_length + 1e-6), (stance, k)
            assert np.all(np.abs(local[:, 1]) <= surface.half_width + 1e-6), (stance, k)
    start = sole_placements(talos)
    below = {c: start[c].translation[2] for c in FEET}  # sole centre height before each swing
    for step in g.steps:
        footstep, surface = step.footstep, environment.surface(step.footstep.surface)
        landed = s.grid.phase_start_point(step.swing[-1].index + 1)
        sole = sole_placements(talos, solution.q[landed])[footstep.contact]
        if not footstep.anywhere:
            np.testing.assert_allclose(sole.translation[:2], [footstep.x, footstep.y], atol=1e-6)
            np.testing.assert_allclose(sole.rotation, _tilted_sole(surface.normal, footstep.yaw), atol=1e-6)
        landing = surface.translation[2] if footstep.anywhere else sole.translation[2]
        middle = sole_placements(talos, solution.q[_point(p, step.keyframes[1])])[footstep.contact]
        assert middle.translation[2] >= max(below[footstep.contact], landing) + footstep.height - 0.02 - 1e-6
        below[footstep.contact] = sole.translation[2]
