r"""Multi-contact stability: the gravito-inertial wrench cone and the static CoM region.

The closed-form contact wrench cone (:mod:`planner.cwc`) tells whether one contact can
exert a wrench. With several contacts that are not coplanar (stairs, ramps, a hand on a
wall) the question is whether they can exert **together** the wrench the motion needs.
That set is the Minkowski sum of the contact cones moved to a common point: the
gravito-inertial wrench cone (GIWC) of [Caron2015b]_, a :class:`~planner.wrench_cone.WrenchCone`
spanned by the contacts' generators. The tests check it against double description (pycddlib)
and linear programs over the contact forces.

Conventions: SI units, world z up, gravity :math:`g = (0, 0, -9.81)` m/s². A wrench
:math:`w = (f, \tau)` is expressed in the world frame and taken at a point :math:`O`
given in world coordinates (m); contact wrenches are exerted by the environment on the
robot. Each contact is a tuple ``(cone, R, p)``: its :class:`~planner.cwc.ContactWrenchCone`
and the placement of its contact frame in the world (rotation :math:`R` whose columns
are the contact axes, origin :math:`p`).

.. [Caron2015b] S. Caron, Q.-C. Pham, Y. Nakamura, "Leveraging cone double description
   for multi-contact stability of humanoids with applications to statics and dynamics",
   RSS 2015.
.. [BretlLall2008] T. Bretl, S. Lall, "Testing static equilibrium for legged robots",
   IEEE Transactions on Robotics 24(4), 2008.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planner import checks
from planner.constants import GRAVITY_VECTOR
from planner.cwc import ContactWrenchCone
from planner.errors import ContactError
from planner.wrench_cone import DUPLICATE_TOLERANCE, RANK_TOLERANCE, WrenchCone, first_unique

Contact = tuple[ContactWrenchCone, ArrayLike, ArrayLike]
"""``(cone, R, p)``: a contact's wrench cone and its contact frame's placement in the world."""


def _as_point(name: str, value: ArrayLike, size: int = 3) -> NDArray[np.float64]:
    return checks.vector(name, value, size, ContactError)


def _contact_spans(contacts: Sequence[Contact], origin: NDArray[np.float64]) -> NDArray[np.float64]:
    if len(contacts) == 0:
        raise ContactError("contacts must hold at least one (cone, R, p)", name="contacts", value=contacts)
    spans = []
    for i, contact in enumerate(contacts):
        try:
            cone, R, p = contact
        except (TypeError, ValueError) as exc:
            raise ContactError(
                f"contacts[{i}] must be a (cone, R, p) tuple, got {contact!r}",
                name=f"contacts[{i}]",
                value=contact,
            ) from exc
        if not isinstance(cone, ContactWrenchCone):
            raise ContactError(
                f"contacts[{i}][0] must be a ContactWrenchCone, got {cone!r}",
                name=f"contacts[{i}]",
                value=cone,
            )
        try:
            spans.append(cone.span_matrix_in(R, _as_point("p", p) - origin))
        except ContactError as exc:
            raise ContactError(f"contacts[{i}]: {exc}", name=f"contacts[{i}]", value=exc.value) from exc
    return np.hstack(spans)


def giwc(contacts: Sequence[Contact], origin: ArrayLike = (0.0, 0.0, 0.0)) -> WrenchCone:
    r"""Gravito-inertial wrench cone: the sums of contact wrenches the contacts can exert.

    .. math::

        \mathrm{GIWC}_O = \bigoplus_i \mathrm{Ad}^*_{{}^O M_{C_i}} \mathrm{CWC}_i
        = \{ \textstyle\sum_i \mathrm{Ad}^*_{{}^O M_{C_i}} V_i \lambda_i, \lambda_i \geq 0 \},

    where :math:`{}^O M_{C_i} = (R_i, p_i - O)` places contact frame :math:`C_i` in the
    frame with the world's axes at :math:`O`, and :math:`V_i` is contact i's span matrix.
    A motion is contact-stable (some contact wrenches in their cones make it) iff its
    :func:`gravito_inertial_wrench` at :math:`O` is in this cone.

    Parameters
    ----------
    contacts :
        ``(cone, R, p)`` per contact: its CWC (wrenches in the contact frame at its origin),
        and the contact frame's rotation (3, 3) and origin (3,) (m) in the world.
    origin :
        Point :math:`O` (world, m) at which the wrenches are taken, e.g. the origin or the CoM.

    Returns
    -------
    :
        The cone in face form.

    Raises
    ------
    ContactError
        No contact, a contact that is not ``(ContactWrenchCone, rotation, position)``, a
        rotation that is not one, or a non-finite position (named ``contacts[i]``).
    """
    origin = _as_point("origin", origin)
    return WrenchCone.spanned_by(_contact_spans(contacts, origin), origin)


def gravito_inertial_wrench(
    mass: float,
    com: ArrayLike,
    com_acceleration: ArrayLike = (0.0, 0.0, 0.0),
    angular_momentum_rate: ArrayLike = (0.0, 0.0, 0.0),
    origin: ArrayLike = (0.0, 0.0, 0.0),
    gravity: ArrayLike = GRAVITY_VECTOR,
) -> NDArray[np.float64]:
    r"""The total contact wrench a motion needs, at :math:`O`, in the world frame.

    Newton-Euler for the whole robot, with the contact wrenches :math:`w_i` summed at
    :math:`O`: :math:`\sum_i w_i + (m g, (p_G - O) \times m g) = (m \ddot p_G, \dot L_O)`,
    hence

    .. math::

        w_{gi} = \sum_i w_i = \begin{bmatrix} m (\ddot p_G - g) \\
        \dot L_G + (p_G - O) \times m (\ddot p_G - g) \end{bmatrix},

    with :math:`\dot L_O = \dot L_G + (p_G - O) \times m \ddot p_G`. For a static robot
    with :math:`g = (0, 0, -g_0)` and :math:`O = 0`: :math:`w_{gi} = m g_0 (0, 0, 1, y_G,
    -x_G, 0)`. (This is minus the wrench of gravity and inertia; [Caron2015b]_ calls
    that one the gravito-inertial wrench, with the opposite sign convention for its cone.)
    The motion is contact-stable iff :math:`w_{gi}` is in :func:`giwc` at the same :math:`O`.

    Parameters
    ----------
    mass :
        Robot mass m, kg.
    com :
        CoM position :math:`p_G` (world, m).
    com_acceleration :
        CoM acceleration :math:`\ddot p_G` (world, m/s²).
    angular_momentum_rate :
        Rate :math:`\dot L_G` of the angular momentum about the CoM (world axes, N m).
    origin :
        Point :math:`O` (world, m).
    gravity :
        Gravity :math:`g` (world, m/s²).

    Returns
    -------
    :
        Wrench (6,): force in N, torque at :math:`O` in N m.
    """
    mass = checks.positive("mass", mass, ContactError, note="kg")
    force = mass * (_as_point("com_acceleration", com_acceleration) - _as_point("gravity", gravity))
    lever = _as_point("com", com) - _as_point("origin", origin)
    torque = _as_point("angular_momentum_rate", angular_momentum_rate) + np.cross(lever, force)
    return np.concatenate([force, torque])


def static_com_region(contacts: Sequence[Contact] | WrenchCone) -> NDArray[np.float64]:
    r"""Horizontal CoM positions where the contacts can hold the robot static [BretlLall2008]_.

    The robot is static when its :func:`gravito_inertial_wrench` at :math:`O`,
    :math:`m g_0 (0, 0, 1, y - O_y, -(x - O_x), 0)` for the CoM at :math:`(x, y, z)` and
    gravity :math:`(0, 0, -g_0)`, is in the :func:`giwc` at :math:`O`: with the GIWC face
    rows :math:`F_k` (components 1-6), that is :math:`-F_{k,5} (x - O_x) + F_{k,4} (y -
    O_y) \leq -F_{k,3}` for every k, a convex polygon in (x, y). It depends neither on
    the CoM height (it is a vertical prism) nor on :math:`m g_0` (the GIWC is a cone).

    Parameters
    ----------
    contacts :
        ``(cone, R, p)`` per contact, as for :func:`giwc`; or their GIWC, already computed
        (at any origin).

    Returns
    -------
    :
        Vertices (N, 2) (world x, y, m) in counter-clockwise order; (0, 2) if no CoM
        position is statically stable; fewer than 3 vertices for a degenerate region
        (a segment when all contacts are points on one line, a point).

    Raises
    ------
    ContactError
        As :func:`giwc`; and, naming ``contacts``, when the region is unbounded (contacts
        that can squeeze, e.g. hands on two facing walls, hold the robot anywhere).
    """
    cone = contacts if isinstance(contacts, WrenchCone) else giwc(contacts)
    F, (ox, oy, _) = cone.faces, cone.origin
    unbounded = ContactError(
        "the static CoM region of these contacts is unbounded: they can hold the robot "
        "with its CoM arbitrarily far",
        name="contacts",
        value=cone.face_count,
    )
    if cone.face_count == 0:
        raise unbounded
    A = np.stack([-F[:, 4], F[:, 3]], axis=1)
    b = -F[:, 2] + F[:, 3] * oy - F[:, 4] * ox
    return _polygon(A, b, unbounded)


FEASIBILITY_TOLERANCE = 1e-9
"""A point satisfies ``a.x <= b`` when ``a.x - b <= this * (1 + |x|)`` (rows of norm <= 1, m)."""

ROUNDOFF = 1e-14
"""Relative rounding of a cross product of points: three points whose cross product is below
this times the squared size of the polygon are on one line."""

PAIR_CHUNK = 4096
"""Candidate vertices checked against all half-planes at once (memory bound)."""


def _polygon(A: NDArray[np.float64], b: NDArray[np.float64], unbounded: ContactError) -> NDArray[np.float64]:
    """Vertices (N, 2), counter-clockwise, of the polygon ``A x <= b`` (rows of norm <= 1).

    Every vertex is where two boundary lines cross: the crossings of all pairs of lines that
    satisfy every half-plane are the vertices, and their convex hull the polygon (also when
    it is a segment or a point). Only the lines :func:`_irredundant` keeps are crossed. When
    two lines cross, a non-empty polygon has a vertex, so no feasible crossing means empty.
    Raises ``unbounded`` for a non-empty polygon with a direction of recession (the normals
    in one closed half-plane: the largest angle between neighbouring normals is at least pi)
    or made of parallel lines only.
    """
    norms = np.linalg.norm(A, axis=1)
    lines = norms > RANK_TOLERANCE
    angles = np.sort(np.arctan2(A[lines, 1], A[lines, 0]))
    gaps = np.diff(np.r_[angles, angles[:1] + 2.0 * np.pi]) if len(angles) else np.array([2.0 * np.pi])
    recedes = gaps.max() >= np.pi - RANK_TOLERANCE
    candidates = lines if recedes else _irredundant(A, b, lines)
    if candidates is None:
        return np.zeros((0, 2))
    i, j = np.triu_indices(len(A), 1)
    i, j = i[candidates[i] & candidates[j]], j[candidates[i] & candidates[j]]
    det = A[i, 0] * A[j, 1] - A[i, 1] * A[j, 0]
    crossing = np.abs(det) > RANK_TOLERANCE
    i, j, det = i[crossing], j[crossing], det[crossing]
    vertices = []
    for start in range(0, len(i), PAIR_CHUNK):
        chunk = slice(start, start + PAIR_CHUNK)
        a, c, d = i[chunk], j[chunk], det[chunk]
        x = np.stack([(b[a] * A[c, 1] - b[c] * A[a, 1]) / d, (A[a, 0] * b[c] - A[c, 0] * b[a]) / d], axis=1)
        slack = (x @ A.T - b).max(axis=1)
        vertices.append(x[slack <= FEASIBILITY_TOLERANCE * (1.0 + np.abs(x).max(axis=1))])
    points = np.concatenate(vertices) if vertices else np.zeros((0, 2))
    if len(points) == 0:
        if len(i) == 0 and _parallel_strip_is_feasible(A, b, lines):
            raise unbounded
        return points
    if recedes:
        raise unbounded
    scale = max(1.0, float(np.abs(points).max()))
    return _convex_hull_2d(points[first_unique(points, DUPLICATE_TOLERANCE * scale)])


def _irredundant(
    A: NDArray[np.float64], b: NDArray[np.float64], lines: NDArray[np.bool_]
) -> NDArray[np.bool_] | None:
    """Mask of the lines that may bound the bounded polygon ``A x <= b``; None if it is empty.

    With a point x0 at distance r > 0 inside every half-plane (Chebyshev centre, HiGHS) the
    polygon is the polar of the hull of the dual points ``a_k / (b_k - a_k . x0)`` (about x0):
    its edges lie on the lines whose dual points are hull vertices (Qhull). A polygon
    without interior (r = 0: a segment, a point) keeps every line.
    """
    from scipy.optimize import linprog
    from scipy.spatial import ConvexHull, QhullError

    # variables (x, y, r): maximise r with a_k . x + r |a_k| <= b_k, r <= 1
    result = linprog(
        [0.0, 0.0, -1.0],
        A_ub=np.c_[A, np.linalg.norm(A, axis=1)],
        b_ub=b,
        bounds=[(None, None), (None, None), (None, 1.0)],
        method="highs",
    )
    if result.status != 0:
        return lines
    radius, centre = -result.fun, result.x[:2]
    if radius < -FEASIBILITY_TOLERANCE:
        return None
    if radius <= FEASIBILITY_TOLERANCE:
        return lines
    index = np.flatnonzero(lines)
    try:
        hull = ConvexHull(A[index] / (b[index] - A[index] @ centre)[:, None])
    except QhullError:
        return lines
    mask = np.zeros(len(A), dtype=bool)
    mask[index[hull.vertices]] = True
    return mask


def _parallel_strip_is_feasible(
    A: NDArray[np.float64], b: NDArray[np.float64], lines: NDArray[np.bool_]
) -> bool:
    """Whether ``A x <= b`` holds somewhere when its boundary lines are all parallel (or none).

    Along the lines' common normal u the polygon is then the interval
    ``max(b_k / s_k, s_k < 0) <= t <= min(b_k / s_k, s_k > 0)`` with ``s_k = a_k . u``
    (a strip, a half-plane, a line or the plane, if not empty).
    """
    if np.any(b[~lines] < -FEASIBILITY_TOLERANCE):
        return False
    if not np.any(lines):
        return True
    first = A[np.flatnonzero(lines)[0]]
    s = A[lines] @ (first / np.linalg.norm(first))
    bound = b[lines] / s
    low, high = bound[s < 0].max(initial=-np.inf), bound[s > 0].min(initial=np.inf)
    return bool(low <= high + FEASIBILITY_TOLERANCE)


def _convex_hull_2d(points: NDArray[np.float64]) -> NDArray[np.float64]:
    """Counter-clockwise hull vertices of distinct points (Andrew's monotone chain); collinear
    points give the two ends of their segment, one point itself."""
    if len(points) < 3:
        return points
    points = points[np.lexsort((points[:, 1], points[:, 0]))]
    scale = float(np.ptp(points, axis=0).max()) ** 2

    def chain(sequence: NDArray[np.float64]) -> list[NDArray[np.float64]]:
        out: list[NDArray[np.float64]] = []
        for p in sequence:
            while len(out) >= 2:
                (ax, ay), (bx, by) = out[-1] - out[-2], p - out[-2]
                if ax * by - ay * bx > ROUNDOFF * scale:
                    break
                out.pop()
            out.append(p)
        return out

    lower, upper = chain(points), chain(points[::-1])
    return np.array(lower[:-1] + upper[:-1])
