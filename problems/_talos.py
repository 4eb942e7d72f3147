"""What the Talos problems share: the robot, their options, its feet in the reference posture, a Problem."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

import robots
from planner.environment import Environment
from planner.gait import Footstep, Gait, add_gait
from planner.problem import Problem

ROBOT = "talos"


@dataclass(frozen=True)
class Options:
    """The options every Talos catalogue problem takes (its ``build(..., options=)``);
    ``problems.build(name, knots=4)`` sets them by name like the problem's own parameters.

    Parameters
    ----------
    knots : -
        Collocation intervals per phase (any positive integer).
    scheme : -
        Collocation scheme: ``trapezoidal`` or ``hermite-simpson``.
    dynamics : -
        ``centroidal`` (centroidal dynamics, full kinematics) or ``full`` (rigid-body dynamics,
        torque limits).
    contact_model : -
        ``wrench`` (the closed-form CWC), ``corner_forces`` or ``corner_forces_naive``.
    mu : -
        Planning friction coefficient.
    cwc_scale : -
        Safety scale on the sole half sizes (planning cone).
    """

    knots: int = 8
    scheme: str = "trapezoidal"
    dynamics: str = "centroidal"
    contact_model: str = "wrench"
    mu: float = 0.8
    cwc_scale: float = 0.9


def talos_problem(
    options: Options, robot_name: str = ROBOT, environment: Environment | None = None
) -> tuple[Problem, np.ndarray, np.ndarray]:
    """A Talos :class:`Problem` with ``options`` (on ``robot_name``: ``talos`` or ``talos_legs``;
    in ``environment``, the ground alone by default), and the left and right sole centres in
    ``q0`` (m)."""
    robot = robots.load(robot_name)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.q0)
    left, right = (data.oMf[robot.frame_id(f)].translation.copy() for f in ("left_foot", "right_foot"))
    problem = Problem(
        robot,
        dynamics=options.dynamics,
        scheme=options.scheme,
        knots_per_phase=options.knots,
        contact_model=options.contact_model,
        mu=options.mu,
        cwc_scale=options.cwc_scale,
        environment=environment,
    )
    return problem, left, right


def terrain_gait(problem: Problem, steps: list[Footstep], support: float, options: Options) -> Gait:
    """The terrain problems' gait (stairs, slope, stones): ``steps`` with one phase per swing,
    ``options.knots`` intervals in every phase, a last double support of ``support`` s, CoM and
    mid-swing keyframes within 2 cm (:func:`planner.gait.add_gait`)."""
    return add_gait(
        problem,
        steps,
        settle=support,
        com_tolerance=0.02,
        swing_tolerance=0.02,
        knots_double=options.knots,
        knots_swing=options.knots,
        split_swing=False,
    )
