"""Configurations, footholds and the IK, checked with pinocchio's forward kinematics."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import robots
from planner import Problem
from planner.kinematics import foothold_of, foothold_placement, solve_ik, unit_norm_blocks, yaw_of

ROBOT = robots.load("talos")


def test_foothold_round_trip() -> None:
    for foothold in ([0.1, -0.2, 0.3], [0.0, 0.0, -3.0], [1.5, 2.0, np.pi - 1e-3]):
        placement = foothold_placement(np.array(foothold))
        np.testing.assert_allclose(placement.rotation[:, 2], [0, 0, 1], atol=1e-15)  # flat on z = 0
        assert placement.translation[2] == 0.0
        np.testing.assert_allclose(foothold_of(placement), foothold, atol=1e-12)
    tilted = pin.SE3(pin.rpy.rpyToMatrix(0.1, -0.2, 0.7), np.array([0.3, 0.4, 0.05]))
    # R = Rz(yaw) Ry(pitch) Rx(roll) keeps its x axis in the vertical plane at heading yaw
    assert yaw_of(tilted.rotation) == pytest.approx(0.7, abs=1e-14)


def test_unit_norm_blocks_of_the_free_flyer() -> None:
    assert unit_norm_blocks(ROBOT.model) == [slice(3, 7)]


def placements(q: np.ndarray) -> dict[str, pin.SE3]:
    data = ROBOT.model.createData()
    pin.framesForwardKinematics(ROBOT.model, data, q)
    return {f: data.oMf[ROBOT.frame_id(f)].copy() for f in ("left_foot", "right_foot", "arm_left_7_link")}


def test_ik_meets_sole_com_frame_and_posture_targets() -> None:
    """Both soles stay on their footholds, the CoM moves 4 cm over the left foot (x, z free),
    the left hand reaches 10 cm higher, and the torso joint named in the posture is held."""
    start = placements(ROBOT.q0)
    soles = {f: foothold_placement(foothold_of(start[f])) for f in ("left_foot", "right_foot")}
    com0 = pin.centerOfMass(ROBOT.model, ROBOT.model.createData(), ROBOT.q0)
    p = Problem(ROBOT)
    hand = start["arm_left_7_link"].translation + [0.0, 0.0, 0.1]
    p.phase(["left_foot", "right_foot"], 1.0)
    keyframe = p.keyframe(
        at="end", com=[None, com0[1] + 0.04, None], frames={"arm_left_7_link": hand},
        posture={"torso_1_joint": 0.2},
    )  # fmt: skip
    q = solve_ik(ROBOT.model, ROBOT.q0, soles, keyframe)
    reached = placements(q)
    for frame, target in soles.items():
        assert np.linalg.norm(pin.log6(target.actInv(reached[frame])).vector) < 1e-8, frame
    com = pin.centerOfMass(ROBOT.model, ROBOT.model.createData(), q)
    assert com[1] == pytest.approx(com0[1] + 0.04, abs=1e-8)
    np.testing.assert_allclose(reached["arm_left_7_link"].translation, hand, atol=1e-8)
    assert q[ROBOT.joint_index("torso_1_joint")] == 0.2
    lo, hi = ROBOT.model.lowerPositionLimit[7:], ROBOT.model.upperPositionLimit[7:]
    assert np.all(q[7:] >= lo) and np.all(q[7:] <= hi)
    assert np.linalg.norm(q[3:7]) == pytest.approx(1.0, abs=1e-12)


def test_ik_without_targets_keeps_a_configuration_that_meets_them() -> None:
    start = placements(ROBOT.q0)
    soles = {f: start[f] for f in ("left_foot", "right_foot")}
    np.testing.assert_array_equal(solve_ik(ROBOT.model, ROBOT.q0, soles), ROBOT.q0)
