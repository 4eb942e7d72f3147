"""In double support, a biped sways its CoM to the left, then to the right (alias talos_sway).

The CoM goes to ``y = sway`` then ``y = -sway`` (world; the robots stand about the world x
axis in their reference posture) and back.
The parameters below, and the :class:`problems._common.Options` (robot, knots, scheme,
dynamics, contact_model, mu, cwc_scale, margin).

Parameters
----------
sway : m
    Lateral CoM excursion from the middle (``None``: 0.06 m scaled by the robot's stance width
    over Talos', :mod:`problems._common`; 0.06 on Talos).
duration : s
    Duration of each of the three phases: to the left, to the right, back.
"""

from __future__ import annotations

from planner.problem import Problem
from problems._common import FEET, ROBOT, Options, biped_problem, fit

__all__ = ["OPTIONS", "ROBOT", "build"]

OPTIONS = Options(knots=10)
"""Default options of this problem."""


def build(
    sway: float | None = None,
    duration: float = 0.8,
    options: Options = OPTIONS,
) -> Problem:
    """See the module docstring; ``options`` are the :class:`problems._common.Options`."""
    fitted = fit(options)
    sway = 0.06 * fitted.width if sway is None else sway
    p = biped_problem(options, fitted)
    left = p.phase(list(FEET), duration)
    right = p.phase(list(FEET), duration)
    p.phase(list(FEET), duration)
    p.keyframe(at=left.end, com=[None, sway, None], tolerance=1e-3)
    p.keyframe(at=right.end, com=[None, -sway, None], tolerance=1e-3)
    return p
