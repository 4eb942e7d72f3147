r"""Terrain layouts: the rectangles of stairs, a ramp, stepping stones, a table and a wall.

Each function returns the placed rectangles of one scene (:class:`Rectangle`: a name, the
rotation and centre of its frame in the world, its half sizes);
:class:`planner.environment.Environment` makes them contact surfaces with a friction
coefficient (``Environment.stairs(...)`` and its siblings). A rectangle's frame is a surface's
(:class:`planner.environment.Surface`): origin at the centre, x and y along the length and the
width, z along the outward normal.

Conventions: SI units (m, rad unless a parameter says ``_deg``), world z up. Every number is
checked (:mod:`planner.checks`): a bad one raises :class:`~planner.errors.ContactError` naming it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from planner import checks
from planner.errors import ContactError

MAX_STEPS = 1000
"""Treads of a staircase, at most."""


class Rectangle(NamedTuple):
    """A named rectangle placed in the world (a :class:`~planner.environment.Surface` without
    its friction coefficient: ``Surface(*rectangle, mu)``)."""

    name: str
    rotation: NDArray[np.float64]
    """(3, 3): columns are the rectangle frame's axes in the world; the third the outward normal."""
    translation: NDArray[np.float64]
    """(3,): centre of the rectangle in the world, m."""
    half_length: float
    half_width: float


def rotation_rpy(roll: float, pitch: float, yaw: float) -> NDArray[np.float64]:
    r"""Rotation :math:`R_z(\text{yaw}) R_y(\text{pitch}) R_x(\text{roll})` (angles in rad).

    Returns
    -------
    :
        Matrix (3, 3) whose columns are the rotated frame's axes in the world.
    """
    cr, sr, cp, sp, cy, sy = (f(a) for a in (roll, pitch, yaw) for f in (math.cos, math.sin))
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def stairs(
    n: int, rise: float, run: float, width: float, start_x: float = 0.3, y: float = 0.0
) -> list[Rectangle]:
    """``n`` stair treads going up along world +x.

    Step k (named ``"step_k"``, k = 1..n) is the horizontal tread at z = k ``rise``
    spanning x in [``start_x`` + (k - 1) ``run``, ``start_x`` + k ``run``], centred
    at world y = ``y``, ``width`` wide (full sizes, m).
    """
    n = checks.integer("n", n, ContactError, 1, MAX_STEPS, note="steps")
    sizes = (("rise", rise), ("run", run), ("width", width))
    rise, run, width = (checks.positive(k, v, ContactError, note="m") for k, v in sizes)
    start_x, y = _coordinates(start_x=start_x, y=y)
    centres = [np.array([start_x + (k - 0.5) * run, y, k * rise]) for k in range(1, n + 1)]
    return [Rectangle(f"step_{k}", np.eye(3), c, run / 2, width / 2) for k, c in enumerate(centres, start=1)]


def ramp(
    angle_deg: float, length: float = 2.0, width: float = 1.0, start_x: float = 0.3, y: float = 0.0
) -> list[Rectangle]:
    """A plane ``"ramp"`` rising along world +x by ``angle_deg`` degrees.

    Its lower edge is the line x = ``start_x``, z = 0; ``length`` (along the slope)
    and ``width`` are full sizes in m. The ramp frame's x axis points up the slope,
    (cos a, 0, sin a); its normal is (-sin a, 0, cos a).
    """
    angle = checks.finite("angle_deg", angle_deg, ContactError, note="degrees")
    if not -90.0 < angle < 90.0:
        raise ContactError(
            f"angle_deg must be in (-90, 90) degrees, got {angle_deg!r}", name="angle_deg", value=angle_deg
        )
    length = checks.positive("length", length, ContactError, note="m")
    width = checks.positive("width", width, ContactError, note="m")
    start_x, y = _coordinates(start_x=start_x, y=y)
    R = rotation_rpy(0.0, -math.radians(angle), 0.0)
    centre = np.array([start_x, y, 0.0]) + 0.5 * length * R[:, 0]
    return [Rectangle("ramp", R, centre, length / 2, width / 2)]


def stepping_stones(
    stones: Sequence[Sequence[float]], half_length: float = 0.15, half_width: float = 0.15
) -> list[Rectangle]:
    """Stones ``"stone_1"``, ... each ``(x, y, z)`` or ``(x, y, z, roll_deg, pitch_deg[, yaw_deg])``.

    ``(x, y, z)`` is the centre of the stone's top face in the world, m; the angles
    (degrees) tilt it (:func:`rotation_rpy`). Half sizes in m.
    """
    if not isinstance(stones, (list, tuple, np.ndarray)):
        raise ContactError(f"stones must be a list of stones, got {stones!r}", name="stones", value=stones)
    rectangles = []
    for i, stone in enumerate(stones, start=1):
        values = checks.numbers_of(f"stone_{i}", stone, ContactError, bound=checks.WORLD_RADIUS)
        if values.size not in (3, 5, 6):
            raise ContactError(
                f"stone {i} must be (x, y, z[, roll_deg, pitch_deg[, yaw_deg]]), got {stone!r}",
                name=f"stone_{i}",
                value=stone,
            )
        angles = np.radians(np.r_[values[3:], np.zeros(6 - max(values.size, 3))][:3])
        rectangles.append(Rectangle(f"stone_{i}", rotation_rpy(*angles), values[:3], half_length, half_width))
    if not rectangles:
        raise ContactError("stones must hold at least one stone", name="stones", value=stones)
    return rectangles


def table(
    height: float, x: float = 0.5, y: float = 0.0, half_length: float = 0.4, half_width: float = 0.6
) -> list[Rectangle]:
    """A horizontal ``"table"`` top at z = ``height`` (m), centred at (x, y), normal up."""
    height = checks.positive("height", height, ContactError, note="m")
    x, y = _coordinates(x=x, y=y)
    return [Rectangle("table", np.eye(3), np.array([x, y, height]), half_length, half_width)]


def wall(
    distance: float,
    yaw_deg: float = 0.0,
    height: float = 1.0,
    half_length: float = 1.0,
    half_width: float = 1.0,
) -> list[Rectangle]:
    """A vertical ``"wall"`` at ``distance`` (m) from the world z axis, facing it.

    The wall's centre is ``distance`` (cos yaw, sin yaw, 0) + (0, 0, ``height``) with
    ``yaw_deg`` in degrees (0: the wall is ahead, along +x); its outward normal is
    -(cos yaw, sin yaw, 0), its x axis horizontal, (sin yaw, -cos yaw, 0), half size
    ``half_length``, and its y axis vertical, up, half size ``half_width`` (m).
    """
    distance = checks.positive("distance", distance, ContactError, note="m")
    yaw = math.radians(checks.finite("yaw_deg", yaw_deg, ContactError, note="degrees"))
    c, s = math.cos(yaw), math.sin(yaw)
    (height,) = _coordinates(height=height)
    R = np.array([[s, 0.0, -c], [-c, 0.0, -s], [0.0, 1.0, 0.0]])
    return [Rectangle("wall", R, np.array([distance * c, distance * s, height]), half_length, half_width)]


def _coordinates(**values: float) -> list[float]:
    """World coordinates (m) of a scene's placement, each a finite number."""
    return [checks.finite(name, value, ContactError, note="m") for name, value in values.items()]
