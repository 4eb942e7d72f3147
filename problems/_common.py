"""What the catalogue problems share: their options, the robot's stance in its reference posture,
the lengths of a problem fitted to the robot, and a :class:`Problem`.

Every length a problem's defaults give (step lengths, swing heights, terrain sizes) is given for
Talos, the catalogue's default robot, and fitted to the robot a problem is built for
(:class:`Fit`): a length along the legs (a step, a swing height, a stair's rise and run) is
scaled by the robot's leg length over Talos' (:attr:`Stance.leg_length`), a lateral one about
the stance (a CoM sway) by its stance width over Talos', a size of a foothold (a stepping stone)
by its sole over Talos'. Positions come from the robot's own stance (its soles' centres in
``q0``), never from Talos': on Talos every default is the number it is given as.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

import robots
from planner.environment import Environment
from planner.errors import ProblemError
from planner.gait import Footstep, Gait, add_gait
from planner.problem import Problem

ROBOT = "talos"
"""The catalogue's default robot, the one its default lengths are given for."""

FEET = ("left_foot", "right_foot")
HANDS = ("left_hand", "right_hand")


@dataclass(frozen=True)
class Options:
    """The options every biped catalogue problem takes (its ``build(..., options=)``);
    ``problems.build(name, knots=4)`` sets them by name like the problem's own parameters.

    Parameters
    ----------
    robot : -
        The robot: a catalogue name (``planner robots``) or what :func:`robots.load` takes.
        The problem's footholds come from its stance in its reference posture and its default
        lengths are fitted to it (:mod:`problems._common`).
    knots : -
        Collocation intervals per phase (``Problem(intervals_per_phase=)``; any positive integer).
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
    margin : -
        Tracking margin in [0, 1): the planning cones' friction and half sizes and the torque
        limits times ``1 - margin`` (``Problem(margin=)``).
    """

    robot: str = ROBOT
    knots: int = 8
    scheme: str = "trapezoidal"
    dynamics: str = "centroidal"
    contact_model: str = "wrench"
    mu: float = 0.8
    cwc_scale: float = 0.9
    margin: float = 0.0


@dataclass(frozen=True)
class Stance:
    """A biped's feet in its reference posture ``q0`` (world frame).

    Attributes
    ----------
    left, right:
        Centres (3,) of the left and right soles (m).
    com:
        Centre of mass (3,) (m).
    leg_length:
        Height (m) of the hips above the soles, the mean over both legs: a hip is the first joint
        below the root on the chain from the root to the foot.
    sole_length, sole_width:
        Half sizes (m) of the left sole.
    """

    left: np.ndarray
    right: np.ndarray
    com: np.ndarray
    leg_length: float
    sole_length: float
    sole_width: float

    @property
    def half_width(self) -> float:
        """Half the lateral distance (m) between the sole centres."""
        return float(self.left[1] - self.right[1]) / 2

    @property
    def toe(self) -> float:
        """World x (m) of the front edge of the soles (the one further ahead)."""
        return float(max(self.left[0], self.right[0])) + self.sole_length


def stance(robot: robots.Robot) -> Stance:
    """The :class:`Stance` of ``robot`` in ``robot.q0``.

    Raises
    ------
    RobotError
        If the robot has no ``left_foot`` or ``right_foot`` contact (not a biped).
    """
    model, data = robot.model, robot.model.createData()
    pin.framesForwardKinematics(model, data, robot.q0)
    soles = [data.oMf[robot.frame_id(foot)].translation.copy() for foot in FEET]
    hips = []
    for foot, sole in zip(FEET, soles, strict=True):
        chain = model.supports[model.frames[robot.frame_id(foot)].parentJoint]
        hips.append(data.oMi[chain[2]].translation[2] - sole[2])  # chain: universe, root, hip, ...
    com = pin.centerOfMass(model, data, robot.q0)
    sole = robot.contacts[FEET[0]]
    return Stance(*soles, com.copy(), float(np.mean(hips)), sole.half_length, sole.half_width)


@dataclass(frozen=True)
class Fit:
    """A robot, its :class:`Stance` and Talos' (the reference of the catalogue's lengths)."""

    robot: robots.Robot
    stance: Stance
    talos: Stance

    @property
    def leg(self) -> float:
        """The robot's leg length over Talos' (1 on Talos)."""
        return self.stance.leg_length / self.talos.leg_length

    @property
    def width(self) -> float:
        """The robot's stance half width over Talos' (1 on Talos)."""
        return self.stance.half_width / self.talos.half_width

    @property
    def sole(self) -> float:
        """The robot's sole half length over Talos' (1 on Talos)."""
        return self.stance.sole_length / self.talos.sole_length

    def length(self, value: float | None, talos: float) -> float:
        """``value`` (m) when given, else the length ``talos`` (m) scaled by :attr:`leg`."""
        return talos * self.leg if value is None else value

    def ahead(self, talos_x: float) -> float:
        """World x (m) as far ahead of the robot's toes (:attr:`Stance.toe`) as ``talos_x`` is
        ahead of Talos', that distance scaled by :attr:`leg` (``talos_x`` on Talos)."""
        toe = self.stance.toe - self.talos.toe
        return talos_x + toe + (talos_x - self.talos.toe) * (self.leg - 1)


def fit(options: Options) -> Fit:
    """Load ``options.robot`` and fit it to Talos (:class:`Fit`)."""
    robot = robots.load(options.robot)
    own = stance(robot)
    return Fit(robot, own, own if robot.name == ROBOT else stance(robots.load(ROBOT)))


def with_hands(fitted: Fit, problem: str) -> None:
    """Refuse a robot without hand contacts (``left_hand``, ``right_hand``) for ``problem``.

    Raises
    ------
    ProblemError
        Naming the robot and the catalogued robots that have hands.
    """
    if all(hand in fitted.robot.contacts for hand in HANDS):
        return
    handed = [name for name in robots.available() if all(h in robots.load(name).contacts for h in HANDS)]
    raise ProblemError(
        f"{problem} needs a robot with hand contacts ({', '.join(HANDS)}); {fitted.robot.name!r} has "
        f"{', '.join(fitted.robot.contacts)}: use robot={' or '.join(handed)}",
        name="robot",
        value=fitted.robot.name,
    )


def biped_problem(options: Options, fitted: Fit, environment: Environment | None = None) -> Problem:
    """A :class:`Problem` of the fitted robot with ``options`` (in ``environment``, the ground alone
    by default)."""
    return Problem(
        fitted.robot,
        dynamics=options.dynamics,
        scheme=options.scheme,
        intervals_per_phase=options.knots,
        contact_model=options.contact_model,
        mu=options.mu,
        cwc_scale=options.cwc_scale,
        margin=options.margin,
        environment=environment,
    )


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
