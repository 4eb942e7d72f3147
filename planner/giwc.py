r"""Multi-contact stability: the gravito-inertial wrench cone and the static CoM region.

The closed-form contact wrench cone (:mod:`planner.cwc`) tells whether one contact can
exert a wrench. With several contacts that are not coplanar (stairs, ramps, a hand on a
wall) the question is whether they can exert **together** the wrench the motion needs.
That set is the Minkowski sum of the contact cones moved to a common point: the
gravito-inertial wrench cone (GIWC) of [Caron2015b]_, computed here from the contacts' span
generators as the facets through the apex of a convex hull (Qhull, through scipy, imported
only when a cone is computed: nothing on the solve path needs it). The tests check it
against double description (pycddlib) and linear programs over the contact forces.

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

Contact = tuple[ContactWrenchCone, ArrayLike, ArrayLike]
"""``(cone, R, p)``: a contact's wrench cone and its contact frame's placement in the world."""

DUPLICATE_TOLERANCE = 1e-9
"""Two unit face rows closer than this (Euclidean) are one face."""


def _as_point(name: str, value: ArrayLike, size: int = 3) -> NDArray[np.float64]:
    return checks.vector(name, value, size, ContactError)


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


RANK_TOLERANCE = 1e-10
"""Singular values below this times the largest span no direction (unit generators, unit rows)."""

APEX_TOLERANCE = 1e-7
"""A facet of Qhull's hull of the apex and the unit generators is a candidate face of the cone
when its plane passes within this distance of the apex (Qhull joggles its input by ~1e-11)."""

FACET_TOLERANCE = 1e-9
"""A unit generator lies on a face of the cone when its distance to the face's plane is below
this; no generator may lie farther than this outside any face."""


def _cone_faces(unit: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit face rows U (U w <= 0) of the cone spanned by unit generators (6, N), no duplicates.

    In the generators' span (rank r, orthonormal basis B) the cone's facets are the facets
    of the hull of the apex and the generators whose plane holds the apex (a facet of a
    cone is a face of every polytope that contains the apex and spans the cone); the
    complement of the span gives the equalities, as pairs of opposite rows. The hull is
    Qhull's of joggled input (option QJ: contact cones are highly degenerate, many
    generators on each facet), and each candidate facet is then fitted again to the exact
    generators it holds (:func:`_fitted_face`), so the rows do not carry the joggle.
    """
    basis, singular, _ = np.linalg.svd(unit)
    rank = int(np.sum(singular > RANK_TOLERANCE * singular[0]))
    span_basis, complement = basis[:, :rank], basis[:, rank:]
    coordinates = span_basis.T @ unit  # (r, N)
    if rank == 1:  # a ray (one sign) or a line (both signs)
        signs = np.sign(coordinates[0])
        inequalities = -signs[0] * span_basis.T if np.all(signs == signs[0]) else np.zeros((0, 6))
    else:
        inequalities = _hull_faces(coordinates) @ span_basis.T
    rows = np.vstack([inequalities, complement.T, -complement.T])
    rows /= np.linalg.norm(rows, axis=1, keepdims=True)
    return rows[_first_unique(rows, DUPLICATE_TOLERANCE)]


def _hull_faces(points: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit normals (K, r) of the facets of the full-dimensional cone spanned by points (r, N), r >= 2.

    A pointed cone (some unit ``c`` with ``c . p > 0`` for every point) is cut by the plane
    ``c . x = 1``: its facets are those of the (r-1)-dimensional polytope of the cut points
    (Qhull, merging coplanar facets), each kept when every point is on its negative side and
    r - 1 of them on it (:data:`FACET_TOLERANCE`). When Qhull's merging fails or gives a facet
    that is not one (nearly degenerate input), the cut goes again through Qhull on joggled
    input (option QJ), each candidate then fitted again to the exact points it holds
    (:func:`_fitted_face`). A cone with lines goes that way through the hull of the apex and
    the points (without a cut the apex is a vertex of huge degree).
    """
    from scipy.spatial import ConvexHull, QhullError

    rank = len(points)
    direction = _inside_direction(points)
    try:
        if direction is None:
            hull = ConvexHull(np.vstack([np.zeros(rank), points.T]), qhull_options="QJ")
            return _fitted_faces(hull.equations[np.abs(hull.equations[:, -1]) <= APEX_TOLERANCE, :-1], points)
        if rank == 2:  # the cut is a segment: its ends are the cone's two edges
            across = np.array([-direction[1], direction[0]]) @ points / (direction @ points)
            edges = points[:, [across.argmin(), across.argmax()]].T
            candidates = np.stack([edges[:, 1], -edges[:, 0]], axis=1)  # normal to each edge
            return _fitted_faces(candidates * -np.sign(candidates @ direction)[:, None], points)  # outward
        cut_basis = np.linalg.svd(direction[:, None])[0][:, 1:]  # (r, r-1), orthogonal to c
        cut = (cut_basis.T @ points / (direction @ points)).T

        def normals(hull: ConvexHull) -> NDArray[np.float64]:
            rows = hull.equations[:, :-1] @ cut_basis.T + hull.equations[:, -1:] * direction
            return _distinct(rows / np.linalg.norm(rows, axis=1, keepdims=True))

        try:
            candidates = normals(ConvexHull(cut))
        except QhullError:
            candidates = None
        if candidates is not None:
            distances = candidates @ points
            on_face = (np.abs(distances) <= FACET_TOLERANCE).sum(axis=1)
            if np.all((distances.max(axis=1) <= FACET_TOLERANCE) & (on_face >= rank - 1)):
                return candidates
        return _fitted_faces(normals(ConvexHull(cut, qhull_options="QJ")), points)
    except QhullError as exc:
        message = f"Qhull failed on the cone of these {points.shape[1]} generators: {exc}"
        raise ContactError(message, name="span", value=points) from exc


def _fitted_faces(candidates: NDArray[np.float64], points: NDArray[np.float64]) -> NDArray[np.float64]:
    """The candidate normals (K, r) that :func:`_fitted_face` fits to facets, fitted, each once."""
    fitted = [_fitted_face(normal, points) for normal in _distinct(candidates)]
    return np.array([normal for normal in fitted if normal is not None]).reshape(-1, len(points))


def _distinct(rows: NDArray[np.float64]) -> NDArray[np.float64]:
    """The rows once each (Qhull repeats a merged facet's plane on each simplex of it)."""
    return rows[np.sort(np.unique(np.round(rows, 12), axis=0, return_index=True)[1])]


POINTED_MARGIN = 0.05
"""The unit generators' mean direction cuts the cone well when every unit generator makes at
least this cosine with it; otherwise a linear program looks for the best direction."""


def _inside_direction(points: NDArray[np.float64]) -> NDArray[np.float64] | None:
    """A unit ``c`` with ``c . p > 0`` for every unit point (r, N), or None if the cone has lines.

    The points' mean direction when it makes a cosine of at least :data:`POINTED_MARGIN` with
    each; else the maximiser of ``min_i c . p_i`` over ``|c|_inf <= 1`` (HiGHS).
    """
    from scipy.optimize import linprog

    mean = points.sum(axis=1)
    if np.linalg.norm(mean) > 0.0 and (mean @ points).min() >= POINTED_MARGIN * np.linalg.norm(mean):
        return mean / np.linalg.norm(mean)
    rank, count = points.shape
    # variables (c, s): maximise s with s - p_i . c <= 0, -1 <= c <= 1, s <= 1
    result = linprog(
        np.r_[np.zeros(rank), -1.0],
        A_ub=np.hstack([-points.T, np.ones((count, 1))]),
        b_ub=np.zeros(count),
        bounds=[(-1.0, 1.0)] * rank + [(None, 1.0)],
        method="highs",
    )
    if result.status != 0 or -result.fun <= RANK_TOLERANCE:
        return None
    c = result.x[:rank]
    return c / np.linalg.norm(c)


def _fitted_face(normal: NDArray[np.float64], points: NDArray[np.float64]) -> NDArray[np.float64] | None:
    """The facet through the apex near ``normal`` fitted to the points (r, N) it holds, or None.

    The points within :data:`APEX_TOLERANCE` of the candidate plane, then within
    :data:`FACET_TOLERANCE` of the fitted one, must span a hyperplane (rank r - 1: the
    facet's normal is their null direction) that leaves every point on its negative side.
    """
    rank = len(normal)
    for tolerance in (APEX_TOLERANCE, FACET_TOLERANCE):  # the candidate carries Qhull's joggle
        on_face = points[:, np.abs(normal @ points) <= tolerance]
        if on_face.shape[1] < rank - 1:
            return None
        _, singular, vt = np.linalg.svd(on_face.T)
        if singular[rank - 2] <= RANK_TOLERANCE * singular[0] or (
            len(singular) == rank and singular[-1] > FACET_TOLERANCE
        ):
            return None  # not rank r - 1
        normal = vt[-1] if vt[-1] @ normal > 0.0 else -vt[-1]
    return normal if (normal @ points).max() <= FACET_TOLERANCE else None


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
        r"""Face form of the cone :math:`\{V \lambda, \lambda \geq 0\}`.

        The generators are scaled to unit norm; the cone's faces are the facets through the
        apex of the convex hull of the apex and the unit generators (Qhull, through
        ``scipy.spatial.ConvexHull``), computed in the generators' linear span, whose
        orthogonal complement gives the equalities.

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
            If ``span`` is not a finite (6, N) array with N >= 1, or Qhull fails on it.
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
        return cls(_cone_faces(V / np.linalg.norm(V, axis=0)), V, origin)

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
    return _convex_hull_2d(points[_first_unique(points, DUPLICATE_TOLERANCE * scale)])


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
