"""The paper's experiment: Talos on its left foot through eleven key postures, time-optimal.

Caron, Pham and Nakamura (ICRA 2015), section V, on Talos instead of HRP-4: the
robot stands on its left foot only (right foot lifted) and passes through
eleven hand-designed key postures that load all six directions of the contact
wrench: pitch (leaning forward and back moves the CoP along the sole), roll
(raising one arm, then the other, sideways), yaw (chest yaw through
``torso_1_joint`` with the arms out) and tangential force (the waist follows
an ellipse, back and forth and up and down, over the whole motion). Each of
the ten segments between key postures is a phase of free duration; the
objective is the total duration plus a small regularization, under full
dynamics with the URDF torque limits and the CWC with the paper's safety
margins (half sizes scaled by ``cwc_scale``, friction ``mu``).

The motion starts and ends at rest in single support, in a posture with the
CoM over the centre of the left sole (solved by inverse kinematics from
Talos' half-sitting posture, right sole lifted by ``lift``).

Time-optimal plans push the grid: the constraints hold at the collocation points only,
and without a smoothness cost the optimum exploits it (the normal force peaks at the
points, where the cone is checked, and sags between them; joint accelerations alternate
in sign from knot to knot). Replayed in MuJoCo that plan tips the foot onto an edge even
as planned. A small jerk cost (``jerk``, 1.2e-7) and Hermite-Simpson remove the chatter
for a longer motion. docs/paper.md has the measured plan, its replays and the study of the
jerk weight, scheme and resolution.

The tracking margin (``margin``) is 0: the experiment keeps the paper's margins, and the QP
controller tracks the plan flat at 1.0x without one; ``-p margin=0.1`` costs 0.4 % of T* and
keeps the replay's joints off their torque limits but for 0.07 s (1.5 s without;
docs/simulator.md, "The price of a margin").

Parameters
----------
knots : -
    Collocation intervals in total, shared equally by the ten segments
    (rounded up to a multiple of ten).
cwc_scale : -
    Planning margin: factor on the sole half sizes.
margin : -
    Tracking margin in [0, 1): the planning cone's friction and half sizes and the torque
    limits times ``1 - margin`` (``Problem(margin=)``).
mu : -
    Planning friction coefficient.
true_mu : -
    Friction coefficient of the robot's soles on the ground (the solution's
    ``true_cones``: full-size soles with this mu).
ellipse : m
    Half axes of the CoM ellipse, forward and vertical.
lift : m
    Height of the lifted right sole above the ground.
regularization : -
    Factor on :data:`planner.problem.DEFAULT_WEIGHTS` (the time weight is 1).
jerk : (rad/s^3)^2 s
    Weight of the jerk cost (not scaled by ``regularization``); see above.
scheme : -
    Collocation scheme: ``trapezoidal`` or ``hermite-simpson``.
contact_model : -
    ``wrench`` (the closed-form CWC), ``corner_forces`` or ``corner_forces_naive``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin

import robots
from planner.kinematics import solve_ik
from planner.problem import DEFAULT_WEIGHTS, Keyframe, Problem

ROBOT = "talos"
SUPPORT = "left_foot"
SEGMENTS = 10
SEGMENT_BOUNDS = (0.05, 3.0)  # s, bounds of each segment's duration
SEGMENT_GUESS = 0.6  # s

# Key postures of the upper body (rad): chest yaw and pitch, shoulder roll and elbow of each arm.
JOINTS = (
    "torso_1_joint",
    "torso_2_joint",
    "arm_left_2_joint",
    "arm_right_2_joint",
    "arm_left_4_joint",
    "arm_right_4_joint",
)
POSTURES = (
    # yaw, pitch, L roll, R roll, L elbow, R elbow
    (0.0, 0.0, 0.17, -0.17, -0.52, -0.52),  # 0 start: half-sitting arms
    (0.0, 0.45, 0.17, -0.17, -0.52, -0.52),  # 1 lean forward (pitch)
    (0.0, 0.2, 1.5, -0.17, -0.3, -0.52),  # 2 left arm out (roll)
    (0.0, 0.0, 0.17, -1.5, -0.52, -0.3),  # 3 right arm out (roll)
    (0.0, 0.0, 1.5, -1.5, -0.3, -0.3),  # 4 both arms out
    (0.6, 0.1, 1.5, -1.5, -0.3, -0.3),  # 5 chest yaw left (yaw)
    (-0.6, 0.1, 1.5, -1.5, -0.3, -0.3),  # 6 chest yaw right
    (0.6, 0.0, 1.5, -1.5, -0.3, -0.3),  # 7 chest yaw left
    (0.0, -0.2, 0.17, -0.17, -0.52, -0.52),  # 8 arms down, lean back (pitch)
    (0.0, 0.35, 0.17, -0.17, -0.52, -0.52),  # 9 lean forward
    (0.0, 0.0, 0.17, -0.17, -0.52, -0.52),  # 10 back to the start
)


def start_posture(robot: robots.Robot, lift: float) -> np.ndarray:
    """Single-support posture (nq,): CoM over the left sole centre, right sole ``lift`` m up."""
    model, data = robot.model, robot.model.createData()
    pin.framesForwardKinematics(model, data, robot.q0)
    left = data.oMf[robot.frame_id(SUPPORT)].copy()
    right = data.oMf[robot.frame_id("right_foot")].copy()
    right.translation += np.array([0.0, 0.0, lift])
    target = Keyframe(
        "start",
        posture=dict(zip(JOINTS, POSTURES[0], strict=True)),
        com=np.array([left.translation[0], left.translation[1], np.nan]),
    )
    soles = {robot.contacts[SUPPORT].frame: left, robot.contacts["right_foot"].frame: right}
    return solve_ik(model, robot.q0, soles, target)


def build(
    knots: int = 40,
    cwc_scale: float = 0.7,
    margin: float = 0.0,
    mu: float = 0.4,
    true_mu: float = 0.8,
    ellipse: tuple[float, float] = (0.03, 0.03),
    lift: float = 0.05,
    regularization: float = 1e-3,
    jerk: float = 1.2e-7,
    scheme: str = "hermite-simpson",
    contact_model: str = "wrench",
) -> Problem:
    catalogued = robots.load(ROBOT)
    contacts = {
        name: dataclasses.replace(surface, mu=true_mu) for name, surface in catalogued.contacts.items()
    }
    robot = dataclasses.replace(catalogued, contacts=contacts)
    q0 = start_posture(robot, lift)
    p = Problem(
        robot,
        dynamics="full",
        scheme=scheme,
        intervals_per_phase=-(-knots // SEGMENTS),
        contact_model=contact_model,
        cwc_scale=cwc_scale,
        margin=margin,
        mu=mu,
        q0=q0,
        weights={**{key: regularization * value for key, value in DEFAULT_WEIGHTS.items()}, "jerk": jerk},
    )
    data = robot.model.createData()
    com0 = pin.centerOfMass(robot.model, data, q0)
    right_leg = {
        name: float(q0[robot.joint_index(name)]) for name in robot.joint_names if name.startswith("leg_right")
    }
    for i in range(SEGMENTS):
        phase = p.phase([SUPPORT], SEGMENT_BOUNDS, duration_guess=SEGMENT_GUESS)
        angle = 2 * np.pi * (i + 1) / SEGMENTS
        com = com0 + np.array([ellipse[0] * np.sin(angle), 0.0, ellipse[1] * (np.cos(angle) - 1)])
        p.keyframe(
            at=phase.end,
            posture={**right_leg, **dict(zip(JOINTS, POSTURES[i + 1], strict=True))},
            com=com,
            tolerance=0.005,
        )
    p.minimize_time()
    return p
