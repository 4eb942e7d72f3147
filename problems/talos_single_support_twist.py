"""Talos on its left foot leans, twists and swings its arms, loading all six wrench directions.

Double support (CoM over the left foot), then single support on the left foot:
the right foot lifts, the CoM moves forward then sideways (CoP forward and
sideways: pitch and roll torques), the torso yaws while the arms swing out
(yaw torque), and the CoM comes back (tangential force from its acceleration).

Parameters
----------
lean:
    Forward CoM excursion over the support foot (m).
side:
    Lateral CoM excursion over the support foot (m).
yaw:
    Torso yaw angle at the twist keyframe (rad).
shift, balance:
    Durations of the double- and single-support phases (s).
knots:
    Collocation intervals per phase.
scheme, dynamics, contact_model:
    See :class:`planner.Problem`.
mu, cwc_scale:
    Planning friction coefficient and safety scale on the sole half sizes.
"""

from __future__ import annotations

import numpy as np

from planner.problem import Problem
from problems._talos import talos_problem


def build(
    lean: float = 0.04,
    side: float = 0.02,
    yaw: float = 0.5,
    shift: float = 0.8,
    balance: float = 2.0,
    knots: int = 8,
    scheme: str = "trapezoidal",
    dynamics: str = "centroidal",
    contact_model: str = "wrench",
    mu: float = 0.8,
    cwc_scale: float = 0.9,
) -> Problem:
    p, left, right = talos_problem(
        dynamics=dynamics,
        scheme=scheme,
        knots_per_phase=knots,
        contact_model=contact_model,
        mu=mu,
        cwc_scale=cwc_scale,
    )
    double = p.phase(["left_foot", "right_foot"], shift)
    single = p.phase(["left_foot"], balance, knots=2 * knots)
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
