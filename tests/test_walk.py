"""Walks solved end to end (tiny: 2 steps, 4 intervals per swing): the soles land where the
footsteps ask, checked with pinocchio's forward kinematics on the solution; the time-optimal
walk is bang-bang, so replayed 5 % faster (pinocchio's inverse dynamics) it leaves its cone."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import planner
import problems
import robots
from planner import timescaling


@pytest.fixture(scope="module")
def talos() -> robots.Robot:
    return robots.load("talos")


def q0_soles(robot: robots.Robot) -> dict[str, pin.SE3]:
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.q0)
    return {c: data.oMf[robot.frame_id(robot.contacts[c].frame)].copy() for c in robot.contacts}


def expected_walk(robot: robots.Robot, step_length: float) -> list[tuple[str, np.ndarray, float]]:
    """(contact, landing position (3,), yaw) of talos_walk's 2 steps, from the q0 soles."""
    soles = q0_soles(robot)
    x = (soles["left_foot"].translation[0] + soles["right_foot"].translation[0]) / 2
    return [
        ("right_foot", np.array([x + step_length, soles["right_foot"].translation[1], 0.0]), 0.0),
        ("left_foot", np.array([x + 2 * step_length, soles["left_foot"].translation[1], 0.0]), 0.0),
    ]


def expected_turn(robot: robots.Robot, angle: float) -> list[tuple[str, np.ndarray, float]]:
    """(contact, landing, yaw) of talos_turn's 2 steps: both soles turned about their midpoint."""
    soles = q0_soles(robot)
    middle = (soles["left_foot"].translation + soles["right_foot"].translation) / 2
    rotation = pin.rpy.rpyToMatrix(0.0, 0.0, angle)
    out = []
    for contact in ("left_foot", "right_foot"):
        landing = middle + rotation @ (soles[contact].translation - middle)
        landing[2] = 0.0
        out.append((contact, landing, angle))
    return out


CASES = {
    "walk": ("talos_walk", {"steps": 2, "step_length": 0.2}),
    "turn": ("talos_turn", {"steps": 2, "angle": 30.0}),
}


@pytest.fixture(scope="module", params=list(CASES))
def solved(request):
    name, params = CASES[request.param]
    solution = planner.solve(problems.build(name, knots=4, **params), verbose=False)
    return request.param, params, solution


def test_soles_land_on_their_footholds(solved, talos):
    case, params, solution = solved
    assert solution.success, solution.stats
    expected = (
        expected_walk(talos, params["step_length"])
        if case == "walk"
        else expected_turn(talos, math.radians(30.0))
    )
    model = talos.model
    data = model.createData()
    for contact, landing, yaw in expected:
        frame = talos.frame_id(talos.contacts[contact].frame)
        active = solution.active_at(contact, solution.t)
        # the last stance of the sole: from its touch-down to the end
        touch_down = len(active) - int(np.argmin(active[::-1]))
        assert 0 < touch_down < len(active) - 1
        for k in range(touch_down, len(solution.t)):
            pin.framesForwardKinematics(model, data, solution.q[k])
            placement = data.oMf[frame]
            np.testing.assert_allclose(placement.translation, landing, atol=1e-6)
            # flat, at the asked heading: the sole's rotation is the yaw about world z
            np.testing.assert_allclose(placement.rotation, pin.rpy.rpyToMatrix(0.0, 0.0, yaw), atol=1e-6)
        # before touch-down, mid-swing: the sole is up in the air by the swing height, 1 cm tolerance
        heights = []
        for k in range(len(solution.t)):
            if not active[k]:
                pin.framesForwardKinematics(model, data, solution.q[k])
                heights.append(data.oMf[frame].translation[2])
        assert max(heights) >= (0.05 if case == "walk" else 0.04) - 0.01 - 1e-6


@pytest.fixture(scope="module")
def fast():
    problem = problems.build("talos_walk_fast", steps=2, knots=4)
    return planner.solve(problem, verbose=False)


def test_time_optimal_walk_breaks_when_replayed_faster(fast):
    assert fast.success, fast.stats
    scaling = timescaling.time_scaling(fast, robots.load(fast.robot), [1.0, 1.05])
    as_planned, faster = scaling.table
    # as planned, the single-support wrenches that pinocchio's inverse dynamics requires are in
    # the planning cone; 5 % faster they are not
    assert as_planned["planning_violation"] <= scaling.tolerance
    assert faster["planning_violation"] > scaling.tolerance
    assert scaling.breaks("planning")["factor"] == 1.05
