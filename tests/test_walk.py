"""Walks solved end to end (tiny: 2 steps, 4 intervals per swing): the soles land where the
footsteps ask, checked with pinocchio's forward kinematics on the solution; the plotted CoP of
the total contact wrench is the ZMP of pinocchio's centroidal dynamics; replayed in MuJoCo, the
soles reach their last footholds within 2 cm and stay flat; the time-optimal walk is bang-bang,
so replayed 5 % faster (pinocchio's inverse dynamics) it leaves its cone."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import planner
import problems
import robots
from planner import timescaling
from planner.constants import GRAVITY
from planner.sim.simulate import simulate
from planner.sim.walk_report import walk_report
from planner.viz import plots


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
    model = talos.model
    data = model.createData()
    for contact, landing, yaw in expected(case, talos, params):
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
        # before touch-down, mid-swing: the sole is up in the air by at least the swing height
        heights = []
        for k in range(len(solution.t)):
            if not active[k]:
                pin.framesForwardKinematics(model, data, solution.q[k])
                heights.append(data.oMf[frame].translation[2])
        assert max(heights) >= (0.05 if case == "walk" else 0.04) - 1e-6


def expected(case: str, robot: robots.Robot, params: dict) -> list[tuple[str, np.ndarray, float]]:
    if case == "walk":
        return expected_walk(robot, params["step_length"])
    return expected_turn(robot, math.radians(params["angle"]))


def test_plotted_cop_is_the_zmp_of_the_centroidal_dynamics(solved, talos):
    _, _, solution = solved
    cop = plots.net_cop(solution, talos)
    model, data = talos.model, talos.model.createData()
    weight = talos.mass * GRAVITY
    for k in range(len(solution.t)):
        # contact wrench about the world origin = momentum rate about it + gravity's moment
        rate = pin.computeCentroidalMomentumTimeVariation(
            model, data, solution.q[k], solution.v[k], solution.a[k]
        )
        com = pin.centerOfMass(model, data, solution.q[k])
        force = rate.linear + [0.0, 0.0, weight]
        moment = rate.angular + np.cross(com, force)
        np.testing.assert_allclose(cop[k], [-moment[1] / force[2], moment[0] / force[2]], atol=1e-6)


def test_simulated_walk_reaches_its_footholds_flat(solved, talos):
    case, params, solution = solved
    (result,) = simulate(solution, [1.0], robot=talos)
    recording = result.recording
    for contact, landing, _ in expected(case, talos, params):
        # MuJoCo's own sole site at the end of the recording, against the asked foothold
        assert np.linalg.norm(recording.position[contact][-1, :2] - landing[:2]) < 0.02, contact
    report = walk_report(recording, solution.footholds, 1.0, talos.mass)
    assert [s.step for s in report.steps] == [0, 0, 1, 2]
    assert report.flat, report.steps
    assert max(report.final_errors.values()) < 0.02
    assert report.walked_distance == pytest.approx(report.planned_distance, abs=0.02)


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
