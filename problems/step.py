"""A biped takes one step forward with its right foot (the default problem; alias talos_step).

Double support (shift the CoM over the left foot), single support on the left
foot (the right foot swings over the ground and lands ``step`` ahead), double
support (CoM back between the feet).

The parameters below, and the :class:`problems._common.Options` (robot, knots, scheme,
dynamics, contact_model, mu, cwc_scale, margin). Lengths left at ``None`` are Talos' fitted to the
robot (:mod:`problems._common`): scaled by its leg length over Talos' (the numbers below on Talos).

Parameters
----------
step : m
    Step length of the right foot along x (``None``: 0.2 m scaled by the leg length).
clearance : m
    Least height of the right sole's corners at mid-swing (the swing's ``swing_height``;
    ``None``: 0.05 m scaled by the leg length).
shift : s
    Duration of the first double-support phase (the CoM moves over the left foot).
swing : s
    Duration of the single-support phase (the right foot swings).
settle : s
    Duration of the last double-support phase (the CoM moves between the feet).
knots : -
    Collocation intervals per phase, any positive integer; the swing phase gets
    ``knots`` rounded up to an even number, so that the mid-swing keyframe is a grid point.
"""

from __future__ import annotations

import numpy as np

from planner.problem import Problem
from problems._common import ROBOT, Options, biped_problem, fit

__all__ = ["OPTIONS", "ROBOT", "build"]

OPTIONS = Options()
"""Default options of this problem."""


def build(
    step: float | None = None,
    clearance: float | None = None,
    shift: float = 0.8,
    swing: float = 0.8,
    settle: float = 0.8,
    options: Options = OPTIONS,
) -> Problem:
    """See the module docstring; ``options`` are the :class:`problems._common.Options`."""
    fitted = fit(options)
    step, clearance = fitted.length(step, 0.2), fitted.length(clearance, 0.05)
    left, right = fitted.stance.left, fitted.stance.right
    p = biped_problem(options, fitted)
    double = p.phase(["left_foot", "right_foot"], shift)
    single = p.phase(
        ["left_foot"], swing, intervals=options.knots + options.knots % 2, swing_height=clearance
    )
    p.phase(["left_foot", "right_foot"], settle)
    p.keyframe(at=double.end, com=[None, left[1], None], tolerance=0.01)
    landing = right + np.array([step, 0.0, 0.0])
    p.keyframe(at=single.end, frames={"right_foot": landing})
    midswing = [right[0] + step / 2, right[1], None]  # its height: the swing's, a lower bound
    p.keyframe(at=shift + swing / 2, frames={"right_foot": midswing}, tolerance=0.01)
    p.keyframe(at="end", com=[(left[0] + landing[0]) / 2, (left[1] + landing[1]) / 2, None], tolerance=0.01)
    return p
