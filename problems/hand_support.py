"""A humanoid leans on a wall with its right hand, its CoM ahead of its toes (alias talos_hand_support).

A vertical wall panel (oriented like :meth:`planner.environment.Environment.wall`) stands
``distance`` ahead of the world origin, facing the robot. In a first phase on both feet the
right hand reaches the wall: its pad (``right_hand``, :func:`robots.measure.measure_hand`)
lands flat on it at (``distance``, ``hand_y``, ``hand_z``). In a second phase the hand pushes
on the wall while the CoM moves forward to ``com_x``, where the robot ends in static
equilibrium (``Problem(end_static=True)``: zero velocity and acceleration at the last point).
``com_x`` lies beyond the front edge of the soles, outside the static CoM region of the feet
alone (their support polygon): with ``use_hand=False`` (the hand still reaches the wall but
makes no contact) the same target is infeasible, and Ipopt says so, naming the worst violated
row at the last point.
The robot needs hand contacts (``right_hand``; Talos has them): another raises a
:class:`~planner.errors.ProblemError` naming the robots that do. Lengths left at ``None`` are
Talos' fitted to the robot (:mod:`problems._common`: x as far ahead of its toes, heights scaled
by its leg length, y by its stance width, over Talos'; the numbers below on Talos).
The plan uses full dynamics by default: on Talos the arm's torque limits (17.9 N m at
``arm_right_3``/``arm_right_4``, 3 N m at ``arm_right_5``) decide how hard and in which
direction the hand can push; a centroidal plan (``-p dynamics=centroidal``) asks them for
more than they have. The hand's planning cone keeps its centre of pressure within
``hand_scale`` of the pad's half sizes (the pad is only 4.0 x 8.5 cm; at the feet's 0.9 the
plan leans the wrist's load on the pad's edge, which rocks in MuJoCo).
The parameters below, and the :class:`problems._common.Options` (robot, knots, scheme,
dynamics, contact_model, mu, cwc_scale, margin).

Parameters
----------
com_x : m
    CoM target along x (world) at the end, in static equilibrium (``None``: 0.16 m on Talos).
distance : m
    Distance of the wall from the world z axis, along +x (``None``: 0.6 m on Talos).
hand_y, hand_z : m
    World y and z of the hand pad's centre on the wall (``None``: -0.3 and 1.15 m on Talos).
wall_mu : -
    Friction coefficient of the wall.
panel : m
    Half size of the square wall panel, centred where the hand lands.
use_hand : -
    Whether the right hand holds on the wall in the second phase (False: feet only).
reach, lean : s
    Durations of the reaching phase and of the leaning phase.
hand_scale : -
    Safety scale on the hand pad's half sizes in its planning cone (its ``cwc_scale``).
"""

from __future__ import annotations

from planner.environment import Environment, Surface
from planner.problem import Problem
from problems._common import FEET, ROBOT, Options, biped_problem, fit, with_hands

__all__ = ["OPTIONS", "ROBOT", "build"]

OPTIONS = Options(knots=3, dynamics="full")
"""Default options of this problem."""

HAND = "right_hand"


def build(
    com_x: float | None = None,
    distance: float | None = None,
    hand_y: float | None = None,
    hand_z: float | None = None,
    wall_mu: float = 0.6,
    panel: float = 0.4,
    use_hand: bool = True,
    reach: float = 1.0,
    lean: float = 1.2,
    hand_scale: float = 0.7,
    options: Options = OPTIONS,
) -> Problem:
    """See the module docstring; ``options`` are the :class:`problems._common.Options`."""
    fitted = fit(options)
    with_hands(fitted, "hand_support")
    com_x = fitted.ahead(0.16) if com_x is None else com_x
    distance = fitted.ahead(0.6) if distance is None else distance
    hand_y = -0.3 * fitted.width if hand_y is None else hand_y
    hand_z = fitted.length(hand_z, 1.15)
    facing = Environment.wall(distance, mu=wall_mu).surface("wall").rotation  # normal -x, y up
    wall = Surface("wall", facing, [distance, hand_y, hand_z], panel, panel, wall_mu)
    environment = Environment(options.mu, [wall])
    p = biped_problem(options, fitted, environment)
    p.end_static = True
    p.contact(HAND, cwc_scale=hand_scale)
    reaching = p.phase(list(FEET), reach)
    stance = {**{foot: "ground" for foot in FEET}, **({HAND: "wall"} if use_hand else {})}
    p.phase(stance, lean)
    p.keyframe(at=reaching.end, frames={HAND: [distance, hand_y, hand_z]})
    p.keyframe(at="end", com=[com_x, None, None])
    return p
