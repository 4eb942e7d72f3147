"""Robot catalogue: real humanoids with flat soles at z = 0 and plausible contact surfaces."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import robots
from planner.cli import main


@pytest.fixture(scope="module", params=robots.available())
def robot(request) -> robots.Robot:
    return robots.load(request.param)


def test_catalogue_has_talos_first_and_three_more() -> None:
    assert robots.available()[0] == "talos"
    assert len(robots.available()) >= 4


def test_soles_are_level_at_ground_height(robot: robots.Robot) -> None:
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.q0)
    for name in robot.feet:
        surface = robot.contacts[name]
        placement = data.oMf[robot.frame_id(surface.frame)]
        assert abs(placement.translation[2]) < 1e-9, name
        np.testing.assert_allclose(placement.rotation[:, 2], [0, 0, 1], atol=1e-9)
        # the sole rectangle's corners are on the ground too
        for x, y in surface.corners():
            corner = placement.act(np.array([x, y, 0.0]))
            assert abs(corner[2]) < 1e-9


def test_reference_posture_is_a_valid_configuration(robot: robots.Robot) -> None:
    q = robot.q0
    assert q.shape == (robot.nq,)
    assert abs(np.linalg.norm(q[3:7]) - 1) < 1e-12
    assert np.all(q[7:] >= robot.q_min - 1e-9) and np.all(q[7:] <= robot.q_max + 1e-9)
    data = robot.model.createData()
    com = pin.centerOfMass(robot.model, data, q)
    pin.framesForwardKinematics(robot.model, data, q)
    soles = [robot.contacts[c] for c in robot.feet]
    feet = [data.oMf[robot.frame_id(s.frame)].translation for s in soles]
    # the CoM is above the support polygon's bounding box (the robot can stand)
    lo = np.min(feet, axis=0) - max(s.half_length for s in soles)
    hi = np.max(feet, axis=0) + max(s.half_length for s in soles)
    assert np.all(com[:2] > lo[:2]) and np.all(com[:2] < hi[:2]) and com[2] > 0.3


def test_contact_surfaces_are_plausible_feet(robot: robots.Robot) -> None:
    assert robot.feet == ["left_foot", "right_foot"]
    for surface in (robot.contacts[c] for c in robot.feet):
        assert 0.05 < surface.half_length < 0.2  # 10-40 cm long
        assert 0.02 < surface.half_width < 0.1  # 4-20 cm wide
        assert surface.half_length > surface.half_width
        assert 0 < surface.mu <= 1.5
    left, right = robot.contacts["left_foot"], robot.contacts["right_foot"]
    assert left.half_length == pytest.approx(right.half_length, rel=1e-3)


def test_mass_equals_the_urdf_total(robot: robots.Robot) -> None:
    independent = pin.buildModelFromUrdf(str(robot.urdf_path), pin.JointModelFreeFlyer())
    assert robot.mass == pytest.approx(sum(i.mass for i in independent.inertias), rel=1e-12)


def test_limits_have_joint_sizes(robot: robots.Robot) -> None:
    n = robot.nv - 6
    assert robot.v_max.shape == robot.tau_max.shape == (n,)
    assert np.all(robot.tau_max > 0) and np.all(robot.v_max > 0)


def test_unknown_robot_lists_the_catalogue() -> None:
    with pytest.raises(ValueError, match="unknown robot 'hrp4'; available: talos, romeo"):
        robots.load("hrp4")


def test_unknown_frame_is_named() -> None:
    with pytest.raises(ValueError, match="no frame 'nose'"):
        robots.load("talos").frame_id("nose")


def test_cli_robots_prints_the_table(capsys) -> None:
    assert main(["robots"]) == 0
    out = capsys.readouterr().out
    for name in robots.available():
        assert name in out
    assert "0.1041" in out  # Talos sole half-length measured from its mesh
