"""On its left foot, a humanoid leans, twists, swings its arms (alias talos_single_support_twist).

The motion loads all six directions of the contact wrench.

Double support (CoM over the left foot), then single support on the left foot:
the right foot lifts, the CoM moves forward then sideways (CoP forward and
sideways: pitch and roll torques), the torso yaws while the arms swing out
(yaw torque), and the CoM comes back (tangential force from its acceleration).

The torso yaws by the robot's waist yaw joint and the arms swing out by its shoulder roll joints
(:func:`upper_body`: ``torso_1_joint``, ``arm_left_2_joint`` and ``arm_right_2_joint`` on
Talos); a robot without them (``talos_legs``) gets a :class:`~planner.errors.ProblemError`.
The parameters below, and the :class:`problems._common.Options` (robot, knots, scheme,
dynamics, contact_model, mu, cwc_scale, margin).

Parameters
----------
lean : m
    Forward CoM excursion over the support foot (``None``: 0.04 m scaled by the robot's leg
    length over Talos', :mod:`problems._common`).
side : m
    Lateral CoM excursion over the support foot (``None``: 0.02 m scaled likewise).
yaw : rad
    Torso yaw angle at the twist keyframe.
shift : s
    Duration of the double-support phase (the CoM moves over the left foot).
balance : s
    Duration of the single-support phase (lean, side shift, twist, back).
knots : -
    Collocation intervals of the double-support phase, any positive integer; the
    single-support phase has twice as many, rounded up to a multiple of four, so that
    its keyframes (at a quarter and at half of ``balance``) are grid points.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

import robots
from planner.errors import ProblemError
from planner.problem import Problem
from problems._common import FEET, ROBOT, Options, biped_problem, fit

__all__ = ["OPTIONS", "ROBOT", "build"]

OPTIONS = Options()
"""Default options of this problem."""

ARMS_OUT = 0.8
"""Shoulder roll (rad) of the arms swung out, each away from the body."""

YAW_AXIS, ROLL_AXIS = np.cos(np.radians(20.0)), np.cos(np.radians(30.0))
"""Least cosine between a joint's axis and the world z (waist yaw) or x axis (shoulder roll)."""


def upper_body(robot: robots.Robot) -> tuple[str, dict[str, float]]:
    """The waist yaw joint of ``robot`` and its arms-out posture ``{shoulder roll joint: angle}``.

    Among the joints on no leg (no chain from the root to a foot), in ``q0``: the waist yaw joint
    is the one nearest the root whose axis is within 20 deg of the world z axis; on each side
    (joint more than 1 cm off the world x-z plane) the shoulder roll joint is the one nearest the
    root whose axis is within 30 deg of the world x axis, at :data:`ARMS_OUT` away from the body
    (clipped to its limits).

    Raises
    ------
    ProblemError
        If the robot has no such waist joint or no such joint on each side.
    """
    model, data = robot.model, robot.model.createData()
    pin.computeJointJacobians(model, data, robot.q0)
    legs = {j for foot in FEET for j in model.supports[model.frames[robot.frame_id(foot)].parentJoint]}
    upper = sorted(
        (j for j in range(2, model.njoints) if j not in legs and model.nvs[j] == 1),
        key=lambda j: len(model.supports[j]),
    )
    axis = {j: data.J[3:, model.idx_vs[j]] for j in upper}
    side = {j: data.oMi[j].translation[1] for j in upper}
    yaw = next((j for j in upper if abs(side[j]) <= 0.01 and abs(axis[j][2]) >= YAW_AXIS), None)
    rolls = {}
    for sign in (1.0, -1.0):  # left, right
        roll = next((j for j in upper if sign * side[j] > 0.01 and abs(axis[j][0]) >= ROLL_AXIS), None)
        if roll is not None:
            q = model.idx_qs[roll]
            angle = sign * ARMS_OUT * np.sign(axis[roll][0])
            lo, hi = model.lowerPositionLimit[q], model.upperPositionLimit[q]
            rolls[model.names[roll]] = float(np.clip(angle, lo, hi))
    if yaw is None or len(rolls) != 2:
        raise ProblemError(
            f"twist needs a robot with a waist yaw joint and two arms with a shoulder roll joint; "
            f"{robot.name!r} has {'no waist yaw joint' if yaw is None else 'no such arm joints'}",
            name="robot",
            value=robot.name,
        )
    return model.names[yaw], rolls


def build(
    lean: float | None = None,
    side: float | None = None,
    yaw: float = 0.5,
    shift: float = 0.8,
    balance: float = 2.0,
    options: Options = OPTIONS,
) -> Problem:
    """See the module docstring; ``options`` are the :class:`problems._common.Options`."""
    fitted = fit(options)
    waist, arms = upper_body(fitted.robot)
    lean, side = fitted.length(lean, 0.04), fitted.length(side, 0.02)
    left, right = fitted.stance.left, fitted.stance.right
    p = biped_problem(options, fitted)
    double = p.phase(["left_foot", "right_foot"], shift)
    single = p.phase(["left_foot"], balance, intervals=4 * -(-options.knots // 2))
    p.keyframe(at=double.end, com=[None, left[1], None], tolerance=0.01)
    quarter = balance / 4
    p.keyframe(
        at=shift + quarter,
        com=[left[0] + lean, left[1], None],
        tolerance=0.005,
        frames={"right_foot": right + np.array([0.0, 0.0, fitted.length(None, 0.05)])},
    )
    p.keyframe(
        at=shift + 2 * quarter,
        com=[left[0], left[1] + side, None],
        tolerance=0.005,
        posture={waist: yaw, **arms},
    )
    p.keyframe(at=single.end, com=[left[0], left[1], None], tolerance=0.005, posture={waist: 0.0})
    return p
