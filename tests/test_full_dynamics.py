"""Full dynamics: results checked with pinocchio numerics written here, and the three
contact models (closed-form wrench, careful and naive corner forces) reach the same optimum."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import planner
import problems
import robots
from planner import ContactWrenchCone, Solution
from planner.dynamics import CONTACT_MODELS

GRAVITY = 9.81


@pytest.fixture(scope="module")
def sway() -> dict[str, Solution]:
    """Full-dynamics talos_sway (12 intervals) with each contact model, solved to tol 1e-8."""
    return {
        model: planner.solve(
            problems.build("talos_sway", knots=4, dynamics="full", contact_model=model),
            verbose=False,
            tol=1e-8,
        )
        for model in CONTACT_MODELS
    }


def equation_of_motion_residual(solution: Solution, k: int) -> np.ndarray:
    """``rnea(q, v, a) - S^T tau - sum_i J_i^T w_i`` (nv,) at knot k, with J_i in the sole frame."""
    robot = robots.load(solution.robot)
    model, data = robot.model, robot.model.createData()
    q, v, a = solution.q[k], solution.v[k], solution.a[k]
    residual = pin.rnea(model, data, q, v, a).copy()
    residual[6:] -= solution.tau[k]
    pin.computeJointJacobians(model, data, q)
    pin.framesForwardKinematics(model, data, q)
    for c in solution.contacts:
        jacobian = pin.getFrameJacobian(model, data, model.getFrameId(robot.contacts[c].frame), pin.LOCAL)
        residual -= jacobian.T @ solution.wrenches[c][k]
    return residual


@pytest.mark.slow
@pytest.mark.parametrize("model", CONTACT_MODELS)
def test_full_dynamics_checks_out_with_pinocchio(sway, model: str) -> None:
    solution = sway[model]
    assert solution.success, solution.stats
    assert solution.dynamics == "full"
    robot = robots.load(solution.robot)
    weight = robot.mass * GRAVITY
    assert solution.tau.shape == (len(solution.t), robot.nv - 6)
    for k in range(len(solution.t)):
        residual = equation_of_motion_residual(solution, k)
        assert np.abs(residual[:6]).max() <= 1e-6 * weight, (k, residual[:6])
        np.testing.assert_array_less(np.abs(residual[6:]), 1e-6 * robot.tau_max)
        np.testing.assert_array_less(np.abs(solution.tau[k]), robot.tau_max * (1 + 1e-6))
        for c in solution.contacts:
            w = solution.wrenches[c][k]
            if solution.active[c][k]:
                cone = ContactWrenchCone(**solution.cones[c])
                assert np.all(cone.face_matrix() @ w <= 1e-6 * weight), (k, c)
            else:
                np.testing.assert_allclose(w, 0.0, atol=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("model", ["corner_forces", "corner_forces_naive"])
def test_corner_forces_reach_the_wrench_optimum(sway, model: str) -> None:
    reference = sway["wrench"].stats["objective"]
    assert abs(sway[model].stats["objective"] - reference) <= 1e-6 * abs(reference)
    # the optimal motions agree too (same problem, same set of wrenches)
    np.testing.assert_allclose(sway[model].t, sway["wrench"].t, atol=1e-6)
    np.testing.assert_allclose(sway[model].v, sway["wrench"].v, atol=1e-3)


@pytest.mark.slow
@pytest.mark.parametrize("model", ["corner_forces", "corner_forces_naive"])
def test_corner_forces_net_wrench_lies_in_the_cwc(sway, model: str) -> None:
    solution = sway[model]
    weight = robots.load(solution.robot).mass * GRAVITY
    for c in solution.contacts:
        cone = ContactWrenchCone(**solution.cones[c])
        rows = cone.rows(solution.wrenches[c][solution.active[c]]) / weight
        assert rows.max() <= 1e-7, rows.max()
