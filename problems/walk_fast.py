"""A biped walks ``steps`` footsteps as fast as it can: time-optimal walking (alias talos_walk_fast).

The footsteps of :mod:`problems.walk` (:func:`planner.gait.straight`), every double
support and swing of free duration within bounds, under full rigid-body dynamics with the URDF
torque limits and the CWC on every support sole; the objective is the total duration plus
the default costs scaled by ``regularization``. From rest to rest. The CoM keyframes at lift-off
are loose (``com_tolerance``) so that the optimizer chooses the sway.

The fastest motion is not one a controller tracks: at no margin (``margin=0``, double supports
from 0.02 s) the QP controller tips both soles and the robot falls at 1.0x. The defaults leave
it room: a tracking margin of 0.2 (planning cones and torque limits times 0.8,
:class:`planner.problem.Problem`) and double supports of at least 0.1 s, with which the replay
at 1.0x stays flat and survives a 200 N push (docs/simulator.md, "The price of a margin", has
T* against the margin).

The parameters below, and the :class:`problems._common.Options` (robot, knots, scheme,
contact_model, mu, cwc_scale, margin; ``dynamics`` is ``full`` here). Lengths left at ``None`` are
Talos' scaled by the robot's leg length over Talos' (:mod:`problems._common`; the numbers below
on Talos).

Parameters
----------
steps : -
    Number of footsteps (right, left, ...).
step_length : m
    How far each footstep lands ahead of the other sole (along x; ``None``: 0.2 m scaled).
clearance : m
    Height of the swing sole at mid-swing (``None``: 0.05 m scaled).
double : s
    Bounds (T_min, T_max) of each double support.
swing : s
    Bounds (T_min, T_max) of each swing.
com_tolerance : m
    Half size of the box (x, y) around the support foothold where the CoM is at lift-off.
regularization : -
    Scale of the default costs (posture, velocity, ..., torque) next to the duration.
knots : -
    Collocation intervals of each swing (rounded up to an even number, split in two halves);
    each double support gets half as many (at least 2).
"""

from __future__ import annotations

from planner import gait
from planner.problem import DEFAULT_WEIGHTS, Problem
from problems._common import ROBOT, Options, biped_problem, fit

__all__ = ["OPTIONS", "ROBOT", "build"]

OPTIONS = Options(knots=6, dynamics="full", margin=0.2)
"""Default options of this problem (full dynamics; 6 intervals per swing, 3 per double support; a
tracking margin of 0.2)."""


def build(
    steps: int = 4,
    step_length: float | None = None,
    clearance: float | None = None,
    double: tuple[float, float] = (0.1, 1.5),
    swing: tuple[float, float] = (0.1, 1.5),
    com_tolerance: float = 0.05,
    regularization: float = 1e-2,
    options: Options = OPTIONS,
) -> Problem:
    """See the module docstring; ``options`` are the :class:`problems._common.Options`."""
    fitted = fit(options)
    left, right = fitted.stance.left, fitted.stance.right
    p = biped_problem(options, fitted)
    for key, value in DEFAULT_WEIGHTS.items():
        p.set_weight(key, regularization * value)
    footsteps = gait.straight(
        steps,
        fitted.length(step_length, 0.2),
        half_width=(left[1] - right[1]) / 2,
        start=((left[0] + right[0]) / 2, (left[1] + right[1]) / 2),
        double_support=tuple(double),
        single_support=tuple(swing),
        height=fitted.length(clearance, 0.05),
    )
    gait.add_gait(p, footsteps, settle=tuple(double), com_tolerance=com_tolerance)
    p.minimize_time()
    return p
