"""Talos walks up two steps: right foot on step 1, left foot on step 2, right foot on step 2.

The stairs (:meth:`planner.environment.Environment.stairs`) start 0.15 m ahead of the feet in
``q0``; every landing is a fixed foothold at the centre of its tread, at the foot's own y
(:class:`planner.gait.Footstep` on the tread's surface; :func:`planner.gait.add_gait` with the
swing in one phase, the CoM and mid-swing keyframes within 2 cm).
The parameters below, and the Talos :class:`problems._talos.Options` (knots, scheme,
dynamics, contact_model, mu, cwc_scale).

Parameters
----------
rise : m
    Height of each step.
run : m
    Depth of each tread (along x).
clearance : m
    Sole height at mid-swing above the higher tread.
support, swing : s
    Durations of each double-support and each swing phase.
"""

from __future__ import annotations

from planner.environment import Environment
from planner.gait import Footstep
from planner.problem import Problem
from problems._talos import ROBOT, Options, talos_problem, terrain_gait

__all__ = ["OPTIONS", "ROBOT", "build"]

OPTIONS = Options(knots=6)
"""Default options of this problem: 6 knots per phase (with 3 the swing still cuts a tread's corner
by 6.3 mm inside a lift-off interval, where no clearance row holds between the points; with 6 by
none, and the toe no longer touches a riser in MuJoCo)."""


def build(
    rise: float = 0.12,
    run: float = 0.3,
    clearance: float = 0.1,
    support: float = 0.8,
    swing: float = 0.9,
    options: Options = OPTIONS,
) -> Problem:
    """See the module docstring; ``options`` are the :class:`problems._talos.Options`."""
    start_x = 0.15
    environment = Environment.stairs(2, rise=rise, run=run, width=0.8, mu=options.mu, start_x=start_x)
    p, left, right = talos_problem(options, environment=environment)
    tread = [start_x + (k - 0.5) * run for k in (1, 2)]
    timing = {"double_support": support, "single_support": swing, "height": clearance}
    steps = [
        Footstep("right_foot", tread[0], right[1], surface="step_1", **timing),
        Footstep("left_foot", tread[1], left[1], surface="step_2", **timing),
        Footstep("right_foot", tread[1], right[1], surface="step_2", **timing),
    ]
    terrain_gait(p, steps, support, options)
    return p
