"""Talos leans on a wall with its right hand to hold its CoM ahead of its toes.

A vertical wall (:meth:`planner.environment.Environment.wall`) stands ``distance`` ahead of
the world origin, facing the robot. In a first phase on both feet the right hand reaches the
wall (its pad, :data:`robots.catalogue.HAND_NAMES`, lands flat on it at ``hand``); in a
second phase the hand pushes on the wall while the CoM moves forward to ``com_x``, where the
robot ends in static equilibrium (``Problem(end_static=True)``: zero velocity and
acceleration at the last point). ``com_x`` lies beyond the front edge of the soles, outside the static CoM
region of the feet alone (their support polygon, :func:`planner.stability.static_com_region`):
with ``use_hand=False`` the hand still reaches the wall but does not touch it (no contact),
and the same target is infeasible (Ipopt reports it, naming the worst violated row).
The parameters below, and the Talos :class:`problems._talos.Options` (knots, scheme,
dynamics, contact_model, mu, cwc_scale).

Parameters
----------
com_x : m
    CoM target along x (world) at the end, at rest.
distance : m
    Distance of the wall from the world z axis, along +x.
hand_y, hand_z : m
    World y and z of the hand pad's centre on the wall.
wall_mu : -
    Friction coefficient of the wall.
use_hand : -
    Whether the right hand holds on the wall in the second phase (False: feet only).
reach, lean : s
    Durations of the reaching phase and of the leaning phase.
"""

from __future__ import annotations

from planner.environment import Environment
from planner.problem import Problem
from problems._talos import ROBOT, Options, talos_problem

__all__ = ["OPTIONS", "ROBOT", "build"]

OPTIONS = Options(knots=3)
"""Default options of this problem."""

FEET = ("left_foot", "right_foot")
HAND = "right_hand"


def build(
    com_x: float = 0.16,
    distance: float = 0.6,
    hand_y: float = -0.3,
    hand_z: float = 1.15,
    wall_mu: float = 0.6,
    use_hand: bool = True,
    reach: float = 1.0,
    lean: float = 1.2,
    options: Options = OPTIONS,
) -> Problem:
    """See the module docstring; ``options`` are the :class:`problems._talos.Options`."""
    environment = Environment.wall(distance, mu=wall_mu, height=hand_z)
    p, _, _ = talos_problem(options, environment=environment)
    p.end_static = True
    reaching = p.phase(list(FEET), reach)
    stance = {**{foot: "ground" for foot in FEET}, **({HAND: "wall"} if use_hand else {})}
    p.phase(stance, lean)
    p.keyframe(at=reaching.end, frames={HAND: [distance, hand_y, hand_z]})
    p.keyframe(at="end", com=[com_x, None, None])
    return p
