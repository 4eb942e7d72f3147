"""A biped turns in place by ``angle`` (90° by default), from rest to rest (alias talos_turn).

The footsteps come from :func:`planner.gait.turn`: ``steps`` steps in pairs about the midpoint
of the soles, the left sole first for a turn to the left (positive), each pair turning both soles
by ``angle / (steps / 2)``; every landing is flat at its new heading. Each step is a double
support then a swing (:func:`planner.gait.add_gait`).

The parameters below, and the :class:`problems._common.Options` (robot, knots, scheme,
dynamics, contact_model, mu, cwc_scale, margin).

Parameters
----------
angle : deg
    Turning angle, positive to the left (about the world z axis).
steps : -
    Number of footsteps (even).
clearance : m
    Height of the swing sole at mid-swing (``None``: 0.04 m scaled by the robot's leg length
    over Talos', :mod:`problems._common`; 0.04 on Talos).
double : s
    Duration of the double support before each lift-off.
swing : s
    Duration of each swing (single support).
start : s
    Duration of the first double support (from rest).
settle : s
    Duration of the last double support.
knots : -
    Collocation intervals of each swing (rounded up to an even number, split in two halves);
    each double support gets half as many (at least 2).
"""

from __future__ import annotations

import math

from planner import gait
from planner.problem import Problem
from problems._common import ROBOT, Options, biped_problem, fit

__all__ = ["OPTIONS", "ROBOT", "build"]

OPTIONS = Options(knots=6)
"""Default options of this problem (6 intervals per swing, 3 per double support)."""


def build(
    angle: float = 90.0,
    steps: int = 6,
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
        gait.turn,
        math.radians(angle),
        steps,
        double=double,
        swing=swing,
        height=fitted.length(clearance, 0.04),
        start=start,
        settle=settle,
    )
    return p
