r"""Polyhedral cones of wrenches at a point: the face form of a cone given by its generators.

A :class:`WrenchCone` holds a cone of 6-D wrenches :math:`w = (f, \tau)` (world frame, taken
at a point :math:`O`) in face form :math:`F w \leq 0` and in span form :math:`w = V \lambda,
\lambda \geq 0`. :meth:`WrenchCone.spanned_by` computes the faces from the generators as the
facets through the apex of a convex hull (Qhull, through scipy, imported only when a cone is
computed: nothing on the solve path needs it). The gravito-inertial wrench cone of a stance
(:func:`planner.giwc.giwc`) is one; the closed-form cone of one rectangular contact, in its own
frame, is :class:`planner.cwc.ContactWrenchCone`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planner import checks
from planner.errors import ContactError

DUPLICATE_TOLERANCE = 1e-9
"""Two unit face rows closer than this (Euclidean) are one face."""


def first_unique(rows: NDArray[np.float64], tolerance: float) -> NDArray[np.bool_]:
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
    return rows[first_unique(rows, DUPLICATE_TOLERANCE)]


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

    Build it with :meth:`spanned_by` or :func:`planner.giwc.giwc`.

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
        self._origin = checks.vector("origin", origin, 3, ContactError)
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
