"""What the Talos problems share: the robot, its feet in the reference posture, a Problem."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

import robots
from planner.problem import Problem

ROBOT = "talos"


def talos_problem(**options) -> tuple[Problem, np.ndarray, np.ndarray]:
    """A Talos :class:`Problem` with ``options``, and the left and right sole centres in ``q0`` (m)."""
    robot = robots.load(ROBOT)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.q0)
    left, right = (data.oMf[robot.frame_id(f)].translation.copy() for f in ("left_foot", "right_foot"))
    return Problem(robot, **options), left, right
