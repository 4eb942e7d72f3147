"""A biped walks straight ahead, ``steps`` footsteps from rest to rest (alias talos_walk).

The footsteps come from :func:`planner.gait.straight`: the right sole first, step ``i``
landing ``i * step_length`` ahead of the soles' start (so each lands ``step_length`` ahead of
the other sole), the soles keeping their lateral distance of the reference posture. Each step is
a double support then a swing (:func:`planner.gait.add_gait`: the CoM over the support sole at
lift-off, the swing sole ``clearance`` above the ground at mid-swing, flat landing); a last
double support brings the CoM between the last two footholds.

The parameters below, and the :class:`problems._common.Options` (robot, knots, scheme,
dynamics, contact_model, mu, cwc_scale, margin). Lengths left at ``None`` are Talos' scaled by the
robot's leg length over Talos' (:mod:`problems._common`; the numbers below on Talos).

Parameters
----------
steps : -
    Number of footsteps (right, left, right, ...).
step_length : m
    How far each footstep lands ahead of the other sole (along x; ``None``: 0.2 m scaled).
clearance : m
    Height of the swing sole at mid-swing (``None``: 0.05 m scaled).
double : s
    Duration of the double support before each lift-off.
swing : s
    Duration of each swing (single support).
start : s
    Duration of the first double support (the CoM moves over the left sole, from rest).
settle : s
    Duration of the last double support (the CoM moves between the last footholds).
knots : -
    Collocation intervals of each swing (rounded up to an even number, split in two halves);
    each double support gets half as many (at least 2).
"""

from __future__ import annotations

from planner import gait
from planner.problem import Problem
from problems._common import ROBOT, Options, biped_problem, fit

__all__ = ["OPTIONS", "ROBOT", "build"]

OPTIONS = Options(knots=6)
"""Default options of this problem (6 intervals per swing, 3 per double support)."""


def build(
    steps: int = 6,
    step_length: float | None = None,
    clearance: float | None = None,
    double: float = 0.4,
    swing: float = 0.8,
    start: float = 0.8,
    settle: float = 0.8,
    options: Options = OPTIONS,
) -> Problem:
    """See the module docstring; ``options`` are the :class:`problems._common.Options`."""
    fitted = fit(options)
    p = biped_problem(options, fitted)
    gait.walk(
        p,
        gait.straight,
        steps,
        fitted.length(step_length, 0.2),
        double=double,
        swing=swing,
        height=fitted.length(clearance, 0.05),
        start=start,
        settle=settle,
    )
    return p
