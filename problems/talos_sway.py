"""Talos in double support sways its CoM over the left foot, then over the right foot.

Parameters
----------
sway : m
    Lateral CoM excursion from the middle.
duration : s
    Duration of each of the three phases: to the left, to the right, back.
knots : -
    Collocation intervals per phase (any positive integer).
scheme : -
    Collocation scheme: ``trapezoidal`` or ``hermite-simpson``.
dynamics : -
    ``centroidal`` (centroidal dynamics, full kinematics) or ``full`` (rigid-body dynamics, torque limits).
contact_model : -
    ``wrench`` (the closed-form CWC), ``corner_forces`` or ``corner_forces_naive``.
mu : -
    Planning friction coefficient.
cwc_scale : -
    Safety scale on the sole half sizes (planning cone).
"""

from __future__ import annotations

from planner.problem import Problem
from problems._talos import ROBOT, talos_problem

__all__ = ["ROBOT", "build"]

FEET = ["left_foot", "right_foot"]


def build(
    sway: float = 0.06,
    duration: float = 0.8,
    knots: int = 10,
    scheme: str = "trapezoidal",
    dynamics: str = "centroidal",
    contact_model: str = "wrench",
    mu: float = 0.8,
    cwc_scale: float = 0.9,
) -> Problem:
    p, _, _ = talos_problem(
        dynamics=dynamics,
        scheme=scheme,
        knots_per_phase=knots,
        contact_model=contact_model,
        mu=mu,
        cwc_scale=cwc_scale,
    )
    left = p.phase(FEET, duration)
    right = p.phase(FEET, duration)
    p.phase(FEET, duration)
    p.keyframe(at=left.end, com=[None, sway, None], tolerance=1e-3)
    p.keyframe(at=right.end, com=[None, -sway, None], tolerance=1e-3)
    return p
