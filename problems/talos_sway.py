"""Talos in double support sways its CoM over the left foot, then over the right foot.

The parameters below, and the Talos :class:`problems._talos.Options` (knots, scheme,
dynamics, contact_model, mu, cwc_scale).

Parameters
----------
sway : m
    Lateral CoM excursion from the middle.
duration : s
    Duration of each of the three phases: to the left, to the right, back.
"""

from __future__ import annotations

from planner.problem import Problem
from problems._talos import ROBOT, Options, talos_problem

__all__ = ["OPTIONS", "ROBOT", "build"]

OPTIONS = Options(knots=10)
"""Default options of this problem."""

FEET = ["left_foot", "right_foot"]


def build(
    sway: float = 0.06,
    duration: float = 0.8,
    options: Options = OPTIONS,
) -> Problem:
    """See the module docstring; ``options`` are the :class:`problems._talos.Options`."""
    p, _, _ = talos_problem(options)
    left = p.phase(FEET, duration)
    right = p.phase(FEET, duration)
    p.phase(FEET, duration)
    p.keyframe(at=left.end, com=[None, sway, None], tolerance=1e-3)
    p.keyframe(at=right.end, com=[None, -sway, None], tolerance=1e-3)
    return p
