"""Centroidal OCP: every catalogue problem solves, and its result is checked with
pinocchio numerics written here (not the planner's own functions): dynamics, soles,
cones, keyframes, unloaded lift-off and touch-down, the interpolant between knots, files."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import planner
import problems
import robots
from planner import ContactWrenchCone, Solution

CENTROIDAL = ("talos_step", "talos_sway", "talos_single_support_twist")
CASES = [(name, scheme) for name in CENTROIDAL for scheme in ("trapezoidal", "hermite-simpson")]


@pytest.fixture(scope="module")
def solutions() -> dict[tuple[str, str], Solution]:
    return {}


def solved(solutions, name: str, scheme: str) -> Solution:
    if (name, scheme) not in solutions:
        solutions[(name, scheme)] = planner.solve(problems.build(name, scheme=scheme), verbose=False)
    return solutions[(name, scheme)]


@pytest.mark.slow
@pytest.mark.parametrize(("name", "scheme"), CASES)
def test_catalogue_problem_solves_and_checks_out(solutions, name: str, scheme: str) -> None:
    solution = solved(solutions, name, scheme)
    assert solution.success, solution.stats
    robot = robots.load(solution.robot)
    model, data = robot.model, robot.model.createData()
    weight = robot.mass * 9.81

    first_placement: dict[str, pin.SE3] = {}
    for k in range(len(solution.t)):
        q, v, a = solution.q[k], solution.v[k], solution.a[k]
        # first six rows of the equation of motion: rnea = sum_i J_i^T w_i
        tau = pin.rnea(model, data, q, v, a).copy()
        pin.computeJointJacobians(model, data, q)
        pin.framesForwardKinematics(model, data, q)
        for c in solution.contacts:
            fid = model.getFrameId(robot.contacts[c].frame)
            tau -= pin.getFrameJacobian(model, data, fid, pin.LOCAL).T @ solution.wrenches[c][k]
            if solution.active[c][k]:
                # soles of active contacts do not move, and lie flat on z = 0
                placement = data.oMf[fid]
                start = first_placement.setdefault(c, placement.copy())
                assert np.linalg.norm(placement.translation - start.translation) < 1e-6
                assert np.linalg.norm(pin.log3(start.rotation.T @ placement.rotation)) < 1e-6
                assert abs(placement.translation[2]) < 1e-6
                cone = ContactWrenchCone(**solution.cones[c])
                assert np.all(cone.face_matrix() @ solution.wrenches[c][k] <= 1e-6 * weight)
            else:
                first_placement.pop(c, None)
                np.testing.assert_allclose(solution.wrenches[c][k], 0.0, atol=1e-9)
        assert np.abs(tau[:6]).max() <= 1e-6 * weight, (k, tau[:6])
    for kf in solution.keyframes:
        pin.framesForwardKinematics(model, data, solution.q[kf["point"]])
        if kf["com"] is not None:
            target = np.array([np.nan if x is None else x for x in kf["com"]])
            com = pin.centerOfMass(model, data, solution.q[kf["point"]])
            assert np.nanmax(np.abs(com - target)) <= kf["tolerance"] + 1e-6
    assert planner.verify(solution).ok, str(planner.verify(solution))


def test_save_load_round_trip(solutions, tmp_path) -> None:
    solution = solved(solutions, "talos_sway", "trapezoidal")
    path = solution.save(tmp_path / "sway.npz")
    loaded = Solution.load(path)
    for key in ("t", "q", "v", "a"):
        np.testing.assert_array_equal(getattr(loaded, key), getattr(solution, key))
    for c in solution.contacts:
        np.testing.assert_array_equal(loaded.wrenches[c], solution.wrenches[c])
        np.testing.assert_array_equal(loaded.active[c], solution.active[c])
    assert loaded.stats == solution.stats
    assert loaded.footholds == solution.footholds
    assert loaded.parameters == solution.parameters


def test_feet_lift_off_and_touch_down_unloaded(solutions) -> None:
    """talos_step: the right foot breaks contact at t = 0.8 s and makes it at t = 1.6 s;
    at both instants its wrench is zero, and the left sole alone carries the robot
    (checked with pinocchio: the left wrench alone balances the base rows of RNEA)."""
    solution = solved(solutions, "talos_step", "trapezoidal")
    robot = robots.load("talos")
    model, data = robot.model, robot.model.createData()
    weight = robot.mass * 9.81
    for boundary in (0.8, 1.6):
        k = int(np.argmin(np.abs(solution.t - boundary)))
        assert abs(solution.t[k] - boundary) < 1e-9
        np.testing.assert_array_equal(solution.wrenches["right_foot"][k], 0.0)
        assert solution.wrenches["left_foot"][k][2] > 0.9 * weight
        q, left = solution.q[k], solution.wrenches["left_foot"][k]
        jacobian = pin.computeFrameJacobian(model, data, q, robot.frame_id("left_foot"), pin.LOCAL)
        base = pin.rnea(model, data, q, solution.v[k], solution.a[k])[:6]
        np.testing.assert_allclose(base, jacobian[:, :6].T @ left, atol=1e-5 * weight)
    # one knot inside the double-support phases, the right foot does carry load
    assert solution.wrenches["right_foot"][np.searchsorted(solution.t, 0.7)][2] > 0.05 * weight
    boundaries = np.isin(np.round(solution.t, 9), [0.8, 1.6])
    np.testing.assert_array_equal(solution.loaded("right_foot"), solution.active["right_foot"] & ~boundaries)
    assert solution.loaded("left_foot").all()


@pytest.mark.parametrize("scheme", ["trapezoidal", "hermite-simpson"])
def test_sample_is_continuous_at_the_knots(solutions, scheme: str) -> None:
    """Each interval's interpolant must end on the next knot (true only if the defects vanish)."""
    solution = solved(solutions, "talos_step", scheme)
    model = robots.load("talos").model
    stride = 2 if scheme == "hermite-simpson" else 1
    knots = solution.t[stride::stride]
    before = solution.sample(knots - 1e-9, model)
    at = solution.sample(knots, model)
    for k, t in enumerate(knots):
        index = (k + 1) * stride
        assert np.linalg.norm(pin.difference(model, before["q"][k], solution.q[index])) < 1e-6, t
        np.testing.assert_allclose(before["v"][k], solution.v[index], atol=1e-5)
        np.testing.assert_allclose(at["q"][k], solution.q[index], atol=1e-9)
    if scheme == "hermite-simpson":  # the midpoints lie on the interpolant too
        middle = solution.sample(solution.t[1::2], model)
        for k in range(len(middle["t"])):
            assert np.linalg.norm(pin.difference(model, middle["q"][k], solution.q[2 * k + 1])) < 1e-6
