"""A biped walks up two steps: right foot on step 1, left and right foot on step 2 (alias talos_stairs).

The stairs (:meth:`planner.environment.Environment.stairs`) start 6.0 cm ahead of the toes in
``q0`` (scaled like the treads); every landing is a fixed foothold at the centre of its tread,
at the foot's own y (:class:`planner.gait.Footstep` on the tread's surface;
:func:`planner.gait.add_gait` with the swing in one phase, the CoM and mid-swing keyframes within
2 cm).
The parameters below, and the :class:`problems._common.Options` (robot, knots, scheme,
dynamics, contact_model, mu, cwc_scale, margin). Lengths left at ``None`` are Talos' scaled by the
robot's leg length over Talos' (:mod:`problems._common`; the numbers below on Talos).

Parameters
----------
rise : m
    Height of each step (``None``: 0.12 m scaled).
run : m
    Depth of each tread along x (``None``: 0.3 m scaled).
clearance : m
    Sole height at mid-swing above the higher tread (``None``: 0.1 m scaled).
support, swing : s
    Durations of each double-support and each swing phase.
"""

from __future__ import annotations

from planner.environment import Environment
from planner.gait import Footstep
from planner.problem import Problem
from problems._common import ROBOT, Options, biped_problem, fit, terrain_gait

__all__ = ["OPTIONS", "ROBOT", "build"]

OPTIONS = Options(knots=6)
"""Default options of this problem: 6 knots per phase (with 3 the swing still cuts a tread's corner
by 6.3 mm inside a lift-off interval, where no clearance row holds between the points; with 6 by
none, and the toe does not touch a riser in MuJoCo)."""

TALOS_START = 0.15
"""World x (m) where the stairs start for Talos (6.0 cm ahead of its toes in ``q0``)."""


def build(
    rise: float | None = None,
    run: float | None = None,
    clearance: float | None = None,
    support: float = 0.8,
    swing: float = 0.9,
    options: Options = OPTIONS,
) -> Problem:
    """See the module docstring; ``options`` are the :class:`problems._common.Options`."""
    fitted = fit(options)
    rise, run = fitted.length(rise, 0.12), fitted.length(run, 0.3)
    clearance = fitted.length(clearance, 0.1)
    left, right = fitted.stance.left, fitted.stance.right
    start_x = fitted.ahead(TALOS_START)
    environment = Environment.stairs(
        2, rise=rise, run=run, width=fitted.length(None, 0.8), mu=options.mu, start_x=start_x
    )
    p = biped_problem(options, fitted, environment)
    tread = [start_x + (k - 0.5) * run for k in (1, 2)]
    timing = {"double_support": support, "single_support": swing, "height": clearance}
    steps = [
        Footstep("right_foot", tread[0], right[1], surface="step_1", **timing),
        Footstep("left_foot", tread[1], left[1], surface="step_2", **timing),
        Footstep("right_foot", tread[1], right[1], surface="step_2", **timing),
    ]
    terrain_gait(p, steps, support, options)
    return p
