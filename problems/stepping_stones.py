"""A biped crosses two tilted stepping stones, right foot first (alias talos_stepping_stones).

The right foot lands on stone 1, the left foot on stone 2.

The stones (:meth:`planner.environment.Environment.stepping_stones`, with the ground under the
start) are small (``half_length`` x ``half_width``, m) and tilted by a few degrees; each foot
lands anywhere on its stone (a free foothold: x, y and yaw chosen by the optimizer, the
sole's four corners inside the stone; :class:`planner.gait.Footstep` anywhere on its stone,
:func:`planner.gait.add_gait` with the swing in one phase, the CoM and mid-swing keyframes within
2 cm, the stone's centre standing for the landing in them).
The stones' centres are 0.26 and 0.46 m ahead of the world origin and 5 and 8 cm high on Talos;
for another robot they are as far ahead of its toes as they are of Talos' and as high, scaled by
its leg length over Talos', each at the y of its foot (:mod:`problems._common`).
The parameters below, and the :class:`problems._common.Options` (robot, knots, scheme,
dynamics, contact_model, mu, cwc_scale, margin).

Parameters
----------
half_length, half_width : m
    Half sizes of every stone (``None``: 0.13 x 0.08 m, for the Talos sole's 0.104 x 0.062,
    scaled by the robot's sole half length over Talos').
tilt : deg
    Roll and pitch of the stones (alternating signs).
clearance : m
    Sole height at mid-swing above the higher surface (``None``: 0.06 m scaled by the leg
    length).
support, swing : s
    Durations of each double-support and each swing phase.
"""

from __future__ import annotations

from planner.environment import Environment
from planner.gait import Footstep
from planner.problem import Problem
from problems._common import ROBOT, Options, biped_problem, fit, terrain_gait

__all__ = ["OPTIONS", "ROBOT", "build"]

OPTIONS = Options(knots=3)
"""Default options of this problem: 3 knots per phase (flat in MuJoCo at 1.0x; 6 track the joints
more closely for a slower solve: docs/benchmarks.md, "MuJoCo replays")."""


def build(
    half_length: float | None = None,
    half_width: float | None = None,
    tilt: float = 6.0,
    clearance: float | None = None,
    support: float = 0.8,
    swing: float = 0.9,
    options: Options = OPTIONS,
) -> Problem:
    """See the module docstring; ``options`` are the :class:`problems._common.Options`."""
    fitted = fit(options)
    left, right = fitted.stance.left, fitted.stance.right
    half_length = 0.13 * fitted.sole if half_length is None else half_length
    half_width = 0.08 * fitted.sole if half_width is None else half_width
    clearance = fitted.length(clearance, 0.06)
    # stone 1's back face 4 cm ahead of the right toe: at 0.22 m it would be 4 mm ahead and the
    # lifting toe hits it in MuJoCo (lift-off intervals have no clearance rows between their
    # points); the stones 1 cm apart in y (half_width 0.08): at 0.09 they overlap and stone 2's
    # back corner, 3 cm higher, touches the right sole standing on stone 1
    stones = [
        (fitted.ahead(0.26), right[1], fitted.length(None, 0.05), tilt, -tilt),
        (fitted.ahead(0.46), left[1], fitted.length(None, 0.08), -tilt, tilt),
    ]
    environment = Environment.stepping_stones(
        stones, mu=options.mu, half_length=half_length, half_width=half_width, ground=True
    )
    p = biped_problem(options, fitted, environment)
    timing = {"double_support": support, "single_support": swing, "height": clearance}
    steps = [
        Footstep("right_foot", surface="stone_1", **timing),
        Footstep("left_foot", surface="stone_2", **timing),
    ]
    terrain_gait(p, steps, support, options)
    return p
