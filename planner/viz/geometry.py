"""World-frame geometry of the viewer's overlays, with pinocchio numerics only (no meshcat).

World frame: z up, metres. A placement ``oMf`` is a (4, 4) homogeneous matrix whose
rotation columns are the frame's axes in world coordinates. Contact wrenches are the
ground's wrench on the foot (N, N m), in the sole frame at the sole centre, as in
:class:`planner.solution.Solution`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from planner.constants import GRAVITY
from planner.wrench import centre_of_pressure

ARROW_LENGTH_PER_WEIGHT = 0.6
"""Length of a force arrow (m) for a force equal to the robot's weight m g."""


def force_scale(mass: float) -> float:
    """Arrow length per unit force (m/N) for a robot of ``mass`` kg."""
    return ARROW_LENGTH_PER_WEIGHT / (mass * GRAVITY)


def frame_placements(model: pin.Model, q: ArrayLike, frame: str) -> NDArray[np.float64]:
    """Placements ``oMf`` of ``frame`` at each configuration of ``q`` (K, nq): (K, 4, 4)."""
    data = model.createData()
    fid = model.getFrameId(frame)
    out = []
    for qk in np.atleast_2d(q):
        pin.framesForwardKinematics(model, data, qk)
        out.append(data.oMf[fid].homogeneous)
    return np.array(out)


def com_positions(model: pin.Model, q: ArrayLike) -> NDArray[np.float64]:
    """Centre of mass in the world at each configuration of ``q`` (K, nq): (K, 3), m."""
    data = model.createData()
    return np.array([pin.centerOfMass(model, data, qk) for qk in np.atleast_2d(q)])


def cops_in_sole(wrenches: ArrayLike) -> NDArray[np.float64]:
    """Centre of pressure ``(-ty/fz, tx/fz, 0)`` in the sole frame (:func:`planner.wrench.centre_of_pressure`
    at z = 0), (K, 3), m; NaN where fz <= 0."""
    cop = centre_of_pressure(wrenches)
    return np.hstack([cop, np.zeros((len(cop), 1))])


def cops_world(placements: ArrayLike, wrenches: ArrayLike) -> NDArray[np.float64]:
    """CoP in the world, (K, 3), m, from sole placements (K, 4, 4) and sole wrenches (K, 6)."""
    M = np.asarray(placements, dtype=float)
    return np.einsum("kij,kj->ki", M[:, :3, :3], cops_in_sole(wrenches)) + M[:, :3, 3]


def forces_world(placements: ArrayLike, wrenches: ArrayLike) -> NDArray[np.float64]:
    """Contact force in world coordinates, (K, 3), N."""
    M = np.asarray(placements, dtype=float)
    return np.einsum("kij,kj->ki", M[:, :3, :3], np.asarray(wrenches, dtype=float)[:, :3])


def arrow_pose(start: ArrayLike, vector: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """Pose of a unit arrow along +z that covers ``start -> start + vector``.

    Returns the position (3,), the quaternion ``(x, y, z, w)`` of the smallest rotation
    taking z onto the vector's direction, and the vector's length (m).
    """
    vector = np.asarray(vector, dtype=float)
    length = float(np.linalg.norm(vector))
    if length > 0.0:
        rotation = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), vector / length)
    else:
        rotation = pin.Quaternion.Identity()
    return np.asarray(start, dtype=float), rotation.coeffs().copy(), length


def rectangle(half_length: float, half_width: float) -> NDArray[np.float64]:
    """Corners C1..C4 = (X, Y), (X, -Y), (-X, -Y), (-X, Y) at z = 0 in the sole frame, (4, 3)."""
    x, y = half_length, half_width
    return np.array([[x, y, 0.0], [x, -y, 0.0], [-x, -y, 0.0], [-x, y, 0.0]])


def friction_pyramid(mu: float, height: float) -> NDArray[np.float64]:
    """Line segments of the friction pyramid ``|fx|, |fy| <= mu fz`` drawn ``height`` m tall.

    Apex at the sole-frame origin, axis along +z. Returns (16, 3): pairs of segment end
    points (4 edges from the apex, 4 sides of the top square).
    """
    top = rectangle(mu * height, mu * height) + [0.0, 0.0, height]
    edges = [p for corner in top for p in (np.zeros(3), corner)]
    sides = [p for i in range(4) for p in (top[i], top[(i + 1) % 4])]
    return np.array(edges + sides)


def sample_configurations(
    model: pin.Model, t: ArrayLike, q: ArrayLike, times: ArrayLike
) -> NDArray[np.float64]:
    """Configurations at ``times`` (s), interpolated on the Lie group between the knots.

    Between knots ``t_k <= s <= t_{k+1}``, ``q(s) = interpolate(q_k, q_{k+1}, alpha)`` with
    ``alpha = (s - t_k) / (t_{k+1} - t_k)``; outside ``[t_0, t_K]`` the end knots are held.
    Returns (len(times), nq).
    """
    t, q = np.asarray(t, dtype=float), np.atleast_2d(np.asarray(q, dtype=float))
    if len(t) == 1:
        return np.repeat(q, len(np.atleast_1d(times)), axis=0)
    out = []
    for s in np.clip(np.asarray(times, dtype=float), t[0], t[-1]):
        k = int(np.clip(np.searchsorted(t, s, side="right") - 1, 0, len(t) - 2))
        span = t[k + 1] - t[k]
        alpha = 0.0 if span <= 0.0 else (s - t[k]) / span
        out.append(pin.interpolate(model, q[k], q[k + 1], alpha))
    return np.array(out)


def stance_numbers(footholds: Mapping[str, Sequence[float]]) -> dict[str, int]:
    """Step number of each stance of ``Solution.footholds`` (``"<contact>@<first point>"``): 0 for
    the soles on the ground at the start, then 1, 2, ... for the landings in time order."""
    numbers, step = {}, 0
    for point, key in sorted((int(key.rpartition("@")[2]), key) for key in footholds):
        step += point > 0
        numbers[key] = step if point > 0 else 0
    return numbers
