r"""Multi-contact stability: the gravito-inertial wrench cone and the static CoM region.

The closed-form contact wrench cone (:mod:`planner.cwc`) tells whether one contact can
exert a wrench. With several contacts that are not coplanar (stairs, ramps, a hand on a
wall) the question is whether they can exert **together** the wrench the motion needs.
That set is the Minkowski sum of the contact cones moved to a common point: the
gravito-inertial wrench cone (GIWC) of [Caron2015b]_, computed here by double description
(pycddlib) from the contacts' span generators.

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

import cdd
import numpy as np
from numpy.typing import ArrayLike, NDArray

from planner.cwc import ContactWrenchCone
from planner.errors import ContactError

GRAVITY: NDArray[np.float64] = np.array([0.0, 0.0, -9.81])
"""Gravity vector in the world frame, m/s²."""

Contact = tuple[ContactWrenchCone, ArrayLike, ArrayLike]
"""``(cone, R, p)``: a contact's wrench cone and its contact frame's placement in the world."""

DUPLICATE_TOLERANCE = 1e-9
"""Two unit face rows closer than this (Euclidean) are one face."""


def _as_point(name: str, value: ArrayLike, size: int = 3) -> NDArray[np.float64]:
    try:
        point = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ContactError(f"{name} must be {size} numbers, got {value!r}", name=name, value=value) from exc
    if point.shape != (size,) or not np.all(np.isfinite(point)):
        raise ContactError(f"{name} must be {size} finite numbers, got {value!r}", name=name, value=value)
    return point


ROW_ORDERS = (
    cdd.RowOrderType.MAX_INDEX,
    cdd.RowOrderType.MIN_INDEX,
    cdd.RowOrderType.LEX_MIN,
    cdd.RowOrderType.RANDOM_ROW,
)
"""Orders in which cdd adds the generators (see :meth:`WrenchCone.spanned_by`): the first
two are the fastest on contact generators, the third is cdd's default."""

RAY_TOLERANCE = 1e-8
"""An extreme ray of the face form matches a generator when 1 - cos(angle) <= this."""


def _generators(mat: cdd.Matrix) -> cdd.Matrix:
    """Generators of the polyhedron of an inequality matrix, retrying row orders when cdd gives up."""
    for order in ROW_ORDERS[:-1]:
        try:
            return cdd.copy_generators(cdd.polyhedron_from_matrix(mat, order))
        except RuntimeError:  # cdd: "numerical inconsistency"
            continue
    return cdd.copy_generators(cdd.polyhedron_from_matrix(mat, ROW_ORDERS[-1]))


def _unit_face_rows(H: cdd.Matrix) -> NDArray[np.float64]:
    """Unit rows U (U w <= 0) of a cdd cone inequality matrix, equalities as pairs, duplicates removed."""
    # cdd's inequality rows (b, a) mean b + a.x >= 0, with b = 0 for a cone: (-a).x <= 0
    array = np.array(H.array, dtype=float).reshape(-1, 7)
    rows = -array[:, 1:]
    rows = np.vstack([rows, -rows[sorted(H.lin_set)]])
    rows = rows[np.linalg.norm(rows, axis=1) > 0.0]
    rows /= np.linalg.norm(rows, axis=1, keepdims=True)
    return rows[_first_unique(rows, DUPLICATE_TOLERANCE)]


def _same_rows(a: NDArray[np.float64], b: NDArray[np.float64]) -> bool:
    """Whether two sets of unit rows are equal up to order (1 - cos(angle) <= RAY_TOLERANCE)."""
    if a.shape != b.shape:
        return False
    return len(a) == 0 or bool(np.all((a @ b.T).max(axis=1) >= 1.0 - RAY_TOLERANCE))


def _is_complete(rows: NDArray[np.float64], unit_generators: NDArray[np.float64]) -> bool:
    """Whether every extreme ray of {w : rows w <= 0} is one of the (unit) generators.

    Each face row is checked against the generators elsewhere; this catches the faces that
    floating-point double description may drop, which leave extreme rays of the face form
    that no generator makes. A cone with lines (or no faces) is accepted unchecked.
    """
    if len(rows) == 0:
        return True
    mat = cdd.matrix_from_array(np.hstack([np.zeros((len(rows), 1)), -rows]), rep_type=cdd.RepType.INEQUALITY)
    try:
        G = cdd.copy_generators(cdd.polyhedron_from_matrix(mat))
    except RuntimeError:
        return False
    if G.lin_set:
        return True
    array = np.array(G.array, dtype=float).reshape(-1, 7)
    rays = array[array[:, 0] == 0.0, 1:]  # the other generator is the apex, w = 0
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    return bool(np.all((rays @ unit_generators).max(axis=1, initial=-1.0) >= 1.0 - RAY_TOLERANCE))


def _first_unique(rows: NDArray[np.float64], tolerance: float) -> NDArray[np.bool_]:
    """Mask of the rows farther than ``tolerance`` (Euclidean) from every earlier row."""
    squares = np.einsum("ij,ij->i", rows, rows)
    # squared distances from the Gram matrix (cheap, rounding ~1e-16 of the squares) pick
    # the candidate pairs, whose distance is then computed directly
    gram_distances = squares[:, None] + squares[None, :] - 2.0 * rows @ rows.T
    loose = tolerance**2 + 1e-12 * max(1.0, float(squares.max(initial=0.0)))
    first, second = np.nonzero(np.triu(gram_distances <= loose, 1))
    duplicate = np.zeros(len(rows), dtype=bool)
    duplicate[second[np.linalg.norm(rows[first] - rows[second], axis=1) <= tolerance]] = True
    return ~duplicate


class WrenchCone:
    r"""Polyhedral cone of wrenches in the world frame, at a point :math:`O`, in face form.

    :math:`w \in C \iff F w \leq 0`, where the rows of the face matrix :math:`F` have
    unit Euclidean norm (torques counted in N m per metre, so the row space is that of
    forces in N) and none is redundant. A cone that is not full-dimensional (e.g. the
    cone of one point contact, 3-dimensional) has its equalities :math:`a^T w = 0` as
    the pairs of rows :math:`\pm a`.

    Build it with :meth:`spanned_by` or :func:`giwc`.

    Parameters
    ----------
    faces :
        Face matrix :math:`F` of shape (K, 6), rows of unit norm.
    span :
        Generators (6, N) whose non-negative combinations make the cone.
    origin :
        Point :math:`O` (world, m) at which the wrenches are taken.
    """

    def __init__(self, faces: NDArray[np.float64], span: NDArray[np.float64], origin: ArrayLike) -> None:
        self._faces = np.array(faces, dtype=float).reshape(-1, 6)
        self._span = np.array(span, dtype=float).reshape(6, -1)
        self._origin = _as_point("origin", origin)
        for array in (self._faces, self._span, self._origin):
            array.flags.writeable = False

    @classmethod
    def spanned_by(cls, span: ArrayLike, origin: ArrayLike = (0.0, 0.0, 0.0)) -> WrenchCone:
        r"""Face form of the cone :math:`\{V \lambda, \lambda \geq 0\}` by double description.

        Parameters
        ----------
        span :
            Generators :math:`V`, shape (6, N): wrenches (N, N m) in the world frame at ``origin``.
        origin :
            Point :math:`O` (world, m) at which the generators are taken.

        Returns
        -------
        :
            The cone, with unit face rows, duplicates removed.

        Raises
        ------
        ContactError
            If ``span`` is not a finite (6, N) array with N >= 1; or if cdd's floating-point
            double description is incomplete in every row order of :data:`ROW_ORDERS`.

        Notes
        -----
        cdd works in floating point and can drop a face on nearly degenerate inputs (about
        one random stance in 25, in any row order). The face form is therefore computed in
        two row orders of :data:`ROW_ORDERS`, and accepted when both agree; otherwise a
        result is accepted only once checked by the converse double description (every
        extreme ray of the face form must be a generator, :data:`RAY_TOLERANCE`), which
        costs some 20 times more.
        """
        try:
            V = np.array(span, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ContactError(f"span must be a (6, N) array, got {span!r}", name="span", value=span) from exc
        if V.ndim != 2 or V.shape[0] != 6 or V.shape[1] < 1 or not np.all(np.isfinite(V)):
            raise ContactError(
                f"span must be a finite (6, N) array with N >= 1, got shape {V.shape}", name="span", value=V
            )
        norms = np.linalg.norm(V, axis=0)
        V = V[:, norms > 0.0]
        if V.shape[1] == 0:
            return cls(np.vstack([np.eye(6), -np.eye(6)]), np.zeros((6, 1)), origin)
        unit = V / np.linalg.norm(V, axis=0)
        # cdd's generator rows are (t, x): t = 0 for a ray
        mat = cdd.matrix_from_array(
            np.hstack([np.zeros((unit.shape[1], 1)), unit.T]), rep_type=cdd.RepType.GENERATOR
        )
        results = []
        for order in ROW_ORDERS:
            try:
                results.append(_unit_face_rows(cdd.copy_inequalities(cdd.polyhedron_from_matrix(mat, order))))
            except RuntimeError:  # cdd: "numerical inconsistency"
                continue
            if len(results) == 2 and _same_rows(*results):
                return cls(results[0], V, origin)
            if len(results) > 2 and _is_complete(results[-1], unit):
                return cls(results[-1], V, origin)
        for rows in results[:2]:
            if _is_complete(rows, unit):
                return cls(rows, V, origin)
        raise ContactError(
            f"the double description of the cone of these {V.shape[1]} generators failed in floating "
            f"point for every row order {[order.name for order in ROW_ORDERS]}",
            name="span",
            value=V,
        )

    @property
    def faces(self) -> NDArray[np.float64]:
        """Read-only face matrix (K, 6), unit rows: ``w`` is in the cone iff ``faces @ w <= 0``."""
        return self._faces

    @property
    def face_count(self) -> int:
        """Number K of face rows (an equality counts as two)."""
        return len(self._faces)

    @property
    def span(self) -> NDArray[np.float64]:
        """Read-only generators (6, N), wrenches (N, N m) at :attr:`origin`, world frame."""
        return self._span

    @property
    def origin(self) -> NDArray[np.float64]:
        """Read-only point O (world, m) at which the wrenches are taken."""
        return self._origin

    def margin(self, w: ArrayLike) -> NDArray[np.float64]:
        r"""Smallest slack :math:`\min_k -F_k w` of the face rows, in N.

        Inside the cone this is the Euclidean distance from :math:`w` to the cone's
        boundary in the metric :math:`\|(f, \tau / 1\,\mathrm{m})\|` (N); it is zero
        on the boundary (and for every wrench of a cone that is not full-dimensional)
        and negative outside, where it is minus the largest face violation; infinite for
        a cone without faces (the whole space: contacts that can squeeze, e.g. a hand on a
        wall and feet with high friction, can exert any wrench).

        Parameters
        ----------
        w :
            Wrenches (f in N, tau in N m), world frame, at :attr:`origin`: shape (6,) or (K, 6).

        Returns
        -------
        :
            Array of shape () or (K,).
        """
        w = np.asarray(w, dtype=float)
        if w.ndim == 0 or w.shape[-1] != 6:
            raise ContactError(f"w must have shape (6,) or (K, 6), got {w.shape}", name="w", value=w.shape)
        return -np.max(w @ self._faces.T, axis=-1, initial=-np.inf)

    def contains(self, w: ArrayLike, tol: float = 0.0) -> NDArray[np.bool_]:
        """Whether wrenches are in the cone: :meth:`margin` ``>= -tol`` (tol in N) and finite.

        Parameters
        ----------
        w :
            Wrenches, world frame, at :attr:`origin`: shape (6,) or (K, 6).
        tol :
            Allowed violation of each face row, in N (see :meth:`margin`).

        Returns
        -------
        :
            Boolean array of shape () or (K,).
        """
        if isinstance(tol, (bool, np.bool_)) or not (isinstance(tol, (int, float)) and tol >= 0):
            raise ContactError(f"tol must be a number >= 0 (N), got {tol!r}", name="tol", value=tol)
        w = np.asarray(w, dtype=float)
        with np.errstate(invalid="ignore"):
            inside = self.margin(w) >= -tol
        return inside & np.all(np.isfinite(w), axis=-1)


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
    gravity: ArrayLike = GRAVITY,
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
    if isinstance(mass, (bool, np.bool_)) or not (
        isinstance(mass, (int, float)) and np.isfinite(mass) and mass > 0
    ):
        raise ContactError(
            f"mass must be a finite positive number (kg), got {mass!r}", name="mass", value=mass
        )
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
    # cdd inequality rows (b, -A): b - A x >= 0
    mat = cdd.matrix_from_array(np.hstack([b[:, None], -A]), rep_type=cdd.RepType.INEQUALITY)
    V = _generators(mat)
    array = np.array(V.array, dtype=float).reshape(-1, 3)
    if V.lin_set or np.any(array[:, 0] == 0.0):
        raise unbounded
    points = array[:, 1:] / array[:, :1]
    if len(points) == 0:
        return np.zeros((0, 2))
    scale = max(1.0, float(np.abs(points).max()))
    points = points[_first_unique(points, DUPLICATE_TOLERANCE * scale)]
    centre = points.mean(axis=0)
    order = np.argsort(np.arctan2(points[:, 1] - centre[1], points[:, 0] - centre[0]))
    return points[order]
