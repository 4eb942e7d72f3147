"""The footstep helper (planner.gait) against the phases and keyframes it must produce, and its
generators against closed-form foothold geometry. No solve: these build problems only."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import robots
from planner import gait
from planner.errors import ProblemError
from planner.problem import Boundary, Problem
from planner.schedule import schedule

FEET = ["left_foot", "right_foot"]


@pytest.fixture(scope="module")
def talos() -> robots.Robot:
    return robots.load("talos")


def sole_placements(robot: robots.Robot) -> dict[str, pin.SE3]:
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.q0)
    return {c: data.oMf[robot.frame_id(robot.contacts[c].frame)] for c in FEET}


def test_phases_and_keyframes_of_two_steps(talos):
    p = Problem(talos, knots_per_phase=6)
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
        expected = [(lift_offs[i][0] + footstep.x) / 2, (lift_offs[i][1] + footstep.y) / 2, footstep.height]
        np.testing.assert_allclose(middle.frames[footstep.contact].position, expected, atol=1e-12)
        assert landing.at == Boundary(first + 2, "end") and landing.tolerance == 0.0
        target = landing.frames[footstep.contact]
        np.testing.assert_allclose(target.position, [footstep.x, footstep.y, 0.0], atol=1e-12)
        np.testing.assert_allclose(target.rotation, pin.rpy.rpyToMatrix(0.0, 0.0, footstep.yaw), atol=1e-12)
    (end,) = g.keyframes
    assert end.at == "end"
    np.testing.assert_allclose(end.com[:2], [(0.2 + 0.4) / 2, (-0.09 + 0.08) / 2], atol=1e-12)
    assert p.keyframes == [kf for s in g.steps for kf in s.keyframes] + [end]


def test_schedule_puts_each_foot_on_its_footholds(talos):
    p = Problem(talos, knots_per_phase=4)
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
