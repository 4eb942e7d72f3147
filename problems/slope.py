"""A biped steps with its right foot onto a ramp, friction-limited (alias talos_slope).

The ramp (:meth:`planner.environment.Environment.ramp`) rises along +x from 3.0 cm ahead of
the toes in ``q0`` (scaled by the leg length over Talos'; x = 0.12 m on Talos); the right foot
lands anywhere on it (a free foothold, its corners on the ramp), its sole normal along the
ramp's (:class:`planner.gait.Footstep` anywhere on ``"ramp"``; :func:`planner.gait.add_gait`
with the swing in one phase, the CoM and mid-swing keyframes within 2 cm, the ramp's centre
standing for the landing in them). The planning friction coefficient
``mu`` (option) is also the ramp's and the ground's: low enough that the friction rows of
the cone on the ramp saturate (``planner verify`` lists the active rows).
The parameters below, and the :class:`problems._common.Options` (robot, knots, scheme,
dynamics, contact_model, mu, cwc_scale, margin).

Parameters
----------
angle : deg
    Slope of the ramp.
clearance : m
    Sole height at mid-swing above the higher surface (``None``: 0.06 m scaled by the robot's
    leg length over Talos', :mod:`problems._common`; 0.06 on Talos).
support, swing : s
    Durations of each double-support and the swing phase.
"""

from __future__ import annotations

from planner.environment import Environment
from planner.gait import Footstep
from planner.problem import Problem
from problems._common import ROBOT, Options, biped_problem, fit, terrain_gait

__all__ = ["OPTIONS", "ROBOT", "build"]

OPTIONS = Options(knots=6, mu=0.3)
"""Default options of this problem (mu = 0.3 against tan 15 deg = 0.268 to stand on the slope:
the friction rows still saturate at the standing sole while the weight shifts, and the QP
replay at 1.0x is flat; at mu = 0.27 the plan with its limits between the points tips the
standing sole onto an edge at 2.2 s and falls (docs/simulator.md); 6 knots per phase: with 3
the resting sole slips 4.9 mm in MuJoCo at 1.0x)."""


def build(
    angle: float = 15.0,
    clearance: float | None = None,
    support: float = 0.8,
    swing: float = 0.9,
    options: Options = OPTIONS,
) -> Problem:
    """See the module docstring; ``options`` are the :class:`problems._common.Options`."""
    fitted = fit(options)
    clearance = fitted.length(clearance, 0.06)
    environment = Environment.ramp(angle, mu=options.mu, start_x=fitted.ahead(0.12))
    p = biped_problem(options, fitted, environment)
    steps = [
        Footstep("right_foot", surface="ramp", double_support=support, single_support=swing, height=clearance)
    ]
    terrain_gait(p, steps, support, options)
    return p
