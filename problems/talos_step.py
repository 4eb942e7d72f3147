"""Talos takes one step forward with its right foot (the default problem).

Double support (shift the CoM over the left foot), single support on the left
foot (the right foot swings over the ground and lands ``step`` ahead), double
support (CoM back between the feet).

Parameters
----------
step:
    Step length of the right foot along x (m).
clearance:
    Height of the right sole at mid-swing (m).
shift, swing, settle:
    Durations of the three phases (s).
knots:
    Collocation intervals per phase.
scheme, dynamics, contact_model:
    See :class:`planner.Problem`.
mu, cwc_scale:
    Planning friction coefficient and safety scale on the sole half sizes.
"""

from __future__ import annotations

import numpy as np

from planner.problem import Problem
from problems._talos import talos_problem


def build(
    step: float = 0.2,
    clearance: float = 0.05,
    shift: float = 0.8,
    swing: float = 0.8,
    settle: float = 0.8,
    knots: int = 8,
    scheme: str = "trapezoidal",
    dynamics: str = "centroidal",
    contact_model: str = "wrench",
    mu: float = 0.8,
    cwc_scale: float = 0.9,
) -> Problem:
    p, left, right = talos_problem(
        dynamics=dynamics,
        scheme=scheme,
        knots_per_phase=knots,
        contact_model=contact_model,
        mu=mu,
        cwc_scale=cwc_scale,
    )
    double = p.phase(["left_foot", "right_foot"], shift)
    single = p.phase(["left_foot"], swing)
    p.phase(["left_foot", "right_foot"], settle)
    p.keyframe(at=double.end, com=[None, left[1], None], tolerance=0.01)
    landing = right + np.array([step, 0.0, 0.0])
    p.keyframe(at=single.end, frames={"right_foot": landing})
    midswing = right + np.array([step / 2, 0.0, clearance])
    p.keyframe(at=shift + swing / 2, frames={"right_foot": midswing}, tolerance=0.01)
    p.keyframe(at="end", com=[(left[0] + landing[0]) / 2, (left[1] + landing[1]) / 2, None], tolerance=0.01)
    return p
