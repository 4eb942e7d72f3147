"""Talos crosses two tilted stepping stones: right foot on stone 1, left foot on stone 2.

The stones (:meth:`planner.environment.Environment.stepping_stones`, with the ground under the
start) are small (``half_length`` x ``half_width``, m) and tilted by a few degrees; each foot
lands anywhere on its stone (a free foothold: x, y and yaw chosen by the optimizer, the
sole's four corners inside the stone; :class:`planner.gait.Footstep` anywhere on its stone,
:func:`planner.gait.add_gait` with the swing in one phase, the CoM and mid-swing keyframes within
2 cm, the stone's centre standing for the landing in them).
The parameters below, and the Talos :class:`problems._talos.Options` (knots, scheme,
dynamics, contact_model, mu, cwc_scale).

Parameters
----------
half_length, half_width : m
    Half sizes of every stone (the Talos sole is 0.104 x 0.062).
tilt : deg
    Roll and pitch of the stones (alternating signs).
clearance : m
    Sole height at mid-swing above the higher surface.
support, swing : s
    Durations of each double-support and each swing phase.
"""

from __future__ import annotations

from planner.environment import Environment
from planner.gait import Footstep
from planner.problem import Problem
from problems._talos import ROBOT, Options, talos_problem, terrain_gait

__all__ = ["OPTIONS", "ROBOT", "build"]

OPTIONS = Options(knots=3)
"""Default options of this problem: 3 knots per phase (38 iterations, flat in MuJoCo at 1.0x with 0.4 deg
of joint error; 6 take 37 iterations and track to 0.1 deg)."""


def build(
    half_length: float = 0.13,
    half_width: float = 0.08,
    tilt: float = 6.0,
    clearance: float = 0.06,
    support: float = 0.8,
    swing: float = 0.9,
    options: Options = OPTIONS,
) -> Problem:
    """See the module docstring; ``options`` are the :class:`problems._talos.Options`."""
    _, left, right = talos_problem(options)
    # stone 1's back face 4 cm ahead of the right toe: at 0.22 m it was 4 mm ahead and the lifting
    # toe hit it in MuJoCo (lift-off intervals have no clearance rows between their points); the
    # stones 1 cm apart in y (half_width 0.08): at 0.09 they overlapped and stone 2's back corner,
    # 3 cm higher, touched the right sole standing on stone 1
    stones = [
        (0.26, right[1], 0.05, tilt, -tilt),
        (0.46, left[1], 0.08, -tilt, tilt),
    ]
    environment = Environment.stepping_stones(
        stones, mu=options.mu, half_length=half_length, half_width=half_width, ground=True
    )
    p, _, _ = talos_problem(options, environment=environment)
    timing = {"double_support": support, "single_support": swing, "height": clearance}
    steps = [
        Footstep("right_foot", surface="stone_1", **timing),
        Footstep("left_foot", surface="stone_2", **timing),
    ]
    terrain_gait(p, steps, support, options)
    return p
