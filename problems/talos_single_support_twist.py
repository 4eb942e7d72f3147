"""Talos on its left foot leans, twists and swings its arms, loading all six wrench directions.

Double support (CoM over the left foot), then single support on the left foot:
the right foot lifts, the CoM moves forward then sideways (CoP forward and
sideways: pitch and roll torques), the torso yaws while the arms swing out
(yaw torque), and the CoM comes back (tangential force from its acceleration).

The parameters below, and the Talos :class:`problems._talos.Options` (knots, scheme,
dynamics, contact_model, mu, cwc_scale).

Parameters
----------
lean : m
    Forward CoM excursion over the support foot.
side : m
    Lateral CoM excursion over the support foot.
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

from planner.problem import Problem
from problems._talos import ROBOT, Options, talos_problem

__all__ = ["OPTIONS", "ROBOT", "build"]

OPTIONS = Options()
"""Default options of this problem."""


def build(
    lean: float = 0.04,
    side: float = 0.02,
    yaw: float = 0.5,
    shift: float = 0.8,
    balance: float = 2.0,
    options: Options = OPTIONS,
) -> Problem:
    """See the module docstring; ``options`` are the :class:`problems._talos.Options`."""
    p, left, right = talos_problem(options)
    double = p.phase(["left_foot", "right_foot"], shift)
    single = p.phase(["left_foot"], balance, knots=4 * -(-options.knots // 2))
    p.keyframe(at=double.end, com=[None, left[1], None], tolerance=0.01)
    quarter = balance / 4
    p.keyframe(
        at=shift + quarter,
        com=[left[0] + lean, left[1], None],
        tolerance=0.005,
        frames={"right_foot": right + np.array([0.0, 0.0, 0.05])},
    )
    p.keyframe(
        at=shift + 2 * quarter,
        com=[left[0], left[1] + side, None],
        tolerance=0.005,
        posture={"torso_1_joint": yaw, "arm_left_2_joint": 0.8, "arm_right_2_joint": -0.8},
    )
    p.keyframe(at=single.end, com=[left[0], left[1], None], tolerance=0.005, posture={"torso_1_joint": 0.0})
    return p
