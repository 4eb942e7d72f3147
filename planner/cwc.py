r"""Closed-form contact wrench cone of a rectangular surface contact.

This module implements Proposition 2 of [Caron2015]_: the set of wrenches that
four corner forces, each in its linearized friction pyramid, can produce on a
rectangular sole is the polyhedral cone

.. math::

    |f_x| \leq \mu f_z, \quad |f_y| \leq \mu f_z, \quad
    |\tau_x| \leq Y f_z, \quad |\tau_y| \leq X f_z, \quad
    \tau_z^{\min} \leq \tau_z \leq \tau_z^{\max},

    \tau_z^{\min} = -\mu (X + Y) f_z + |Y f_x - \mu \tau_x| + |X f_y - \mu \tau_y|,

    \tau_z^{\max} = +\mu (X + Y) f_z - |Y f_x + \mu \tau_x| - |X f_y + \mu \tau_y|,

where :math:`X` and :math:`Y` are the **half** length and **half** width of the
sole, so that its corners are :math:`C_1 = (X, Y)`, :math:`C_2 = (X, -Y)`,
:math:`C_3 = (-X, -Y)` and :math:`C_4 = (-X, Y)`. Expanding the absolute values
gives the face (halfspace) form :math:`U w \leq 0` with 16 rows, and the 16
generators (4 corners times 4 pyramid edges) give the span form :math:`w = V
\lambda, \lambda \geq 0`.

Conventions: SI units; a contact wrench :math:`w = (f_x, f_y, f_z, \tau_x,
\tau_y, \tau_z)` is the wrench the environment exerts on the foot, expressed in
the contact (sole) frame and taken at the origin of that frame, which is the
centre of the rectangle unless the cone is built with a ``center`` offset.

.. [Caron2015] S. Caron, Q.-C. Pham, Y. Nakamura, "Stability of surface
   contacts for humanoid robots: Closed-form formulae of the Contact Wrench
   Cone for rectangular support areas", ICRA 2015.
"""

from __future__ import annotations

import math
from typing import Literal

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from planner import checks
from planner.errors import ContactError

FRICTION_MODELS: tuple[str, ...] = ("pyramid", "inscribed")

ROW_NAMES: tuple[str, ...] = (
    "friction +x",
    "friction -x",
    "friction +y",
    "friction -y",
    "CoP +x",
    "CoP -x",
    "CoP +y",
    "CoP -y",
    "yaw-min 1",
    "yaw-min 2",
    "yaw-min 3",
    "yaw-min 4",
    "yaw-max 1",
    "yaw-max 2",
    "yaw-max 3",
    "yaw-max 4",
)
"""Human-readable name of each row of :meth:`ContactWrenchCone.face_matrix`.

In centred coordinates, "friction +x" is :math:`f_x \\leq \\mu' f_z`, "CoP +x"
is "the CoP is not past the front edge" (:math:`-\\tau_y \\leq X f_z`), "CoP +y"
the left edge (:math:`\\tau_x \\leq Y f_z`); "yaw-min k" and "yaw-max k" are the four linear
pieces of :math:`\\tau_z \\geq \\tau_z^{\\min}` and :math:`\\tau_z \\leq
\\tau_z^{\\max}`, with sign patterns :math:`(s_x, s_y) = (+,+), (+,-), (-,+),
(-,-)` for :math:`k = 1, 2, 3, 4`."""

_CORNER_SIGNS = np.array([[1.0, 1.0], [1.0, -1.0], [-1.0, -1.0], [-1.0, 1.0]])
_YAW_SIGNS = np.array([[1.0, 1.0], [1.0, -1.0], [-1.0, 1.0], [-1.0, -1.0]])


def skew(v: ArrayLike) -> NDArray[np.float64]:
    r"""Skew-symmetric matrix :math:`[v]_\times` such that :math:`[v]_\times u = v \times u`.

    Parameters
    ----------
    v :
        Vector of shape (3,).

    Returns
    -------
    :
        Matrix of shape (3, 3).
    """
    x, y, z = np.asarray(v, dtype=float)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def wrench_transform(rotation: ArrayLike, translation: ArrayLike) -> NDArray[np.float64]:
    r"""Dual adjoint matrix :math:`\mathrm{Ad}^*_{{}^A M_B}` mapping wrenches from B to A.

    Let :math:`{}^A M_B = (R, p)` be the placement of frame B in frame A:
    the columns of :math:`R` are B's axes in A's coordinates and :math:`p` is B's
    origin in A's coordinates. A wrench :math:`w_B = (f_B, \tau_B)` expressed in
    B and taken at B's origin is, expressed in A and taken at A's origin,

    .. math::

        f_A = R f_B, \qquad \tau_A = R \tau_B + p \times R f_B,

    that is :math:`w_A = \mathrm{Ad}^*_{{}^A M_B} w_B` with

    .. math::

        \mathrm{Ad}^*_{{}^A M_B} = \begin{bmatrix} R & 0 \\ [p]_\times R & R \end{bmatrix}.

    This is pinocchio's ``pin.SE3(R, p).act(pin.Force(f_B, tau_B))``.

    Parameters
    ----------
    rotation :
        Rotation matrix :math:`R` of shape (3, 3).
    translation :
        Translation :math:`p` of shape (3,).

    Returns
    -------
    :
        Matrix of shape (6, 6).
    """
    R = np.asarray(rotation, dtype=float).reshape(3, 3)
    ad = np.zeros((6, 6))
    ad[:3, :3] = R
    ad[3:, 3:] = R
    ad[3:, :3] = skew(translation) @ R
    return ad


ROTATION_TOLERANCE = 1e-9
"""Largest entry of :math:`R^T R - I` and of :math:`\\det R - 1` accepted for a rotation matrix."""


def _is_zero(value: object) -> bool:
    """A number (not a boolean) equal to zero."""
    return checks.is_number(value) and value == 0


def _as_wrenches(w: ArrayLike) -> NDArray[np.float64]:
    try:
        w = np.asarray(w, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ContactError(f"w must be numbers of shape (..., 6), got {w!r}", name="w", value=w) from exc
    if w.ndim == 0 or w.shape[-1] != 6:
        raise ContactError(f"w must have shape (..., 6), got {w.shape}", name="w", value=w.shape)
    return w


def _pressing(w: NDArray[np.float64]) -> NDArray[np.float64]:
    """The normal forces f_z of wrenches (..., 6) where they press (f_z > 0), NaN elsewhere."""
    return np.where(w[..., 2] > 0.0, w[..., 2], np.nan)


def centre_of_pressure(w: ArrayLike) -> NDArray[np.float64]:
    r"""Centre of pressure :math:`(-\tau_y / f_z, \tau_x / f_z)` of wrenches taken at a frame's origin.

    The point of the frame's xy plane where the wrench's moment has no x and y component
    (for a sole wrench: the CoP in the sole frame).

    Parameters
    ----------
    w :
        Wrenches :math:`(f, \tau)` at the frame's origin, shape (..., 6), N and N m.

    Returns
    -------
    :
        Array of shape (..., 2), m, in the frame; NaN where :math:`f_z \leq 0` (no pressure).
    """
    w = _as_wrenches(w)
    with np.errstate(invalid="ignore", over="ignore"):  # infinite or tiny normal forces
        return np.stack([-w[..., 4], w[..., 3]], axis=-1) / _pressing(w)[..., None]


def _as_placement(
    rotation: ArrayLike, translation: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(R, p)`` checked: R a rotation matrix (orthonormal, det +1 within 1e-9), p a finite 3-vector
    (m) within :data:`planner.checks.WORLD_RADIUS` of the origin along each axis."""
    try:
        R = np.array(rotation, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ContactError(
            f"rotation must be a (3, 3) matrix, got {rotation!r}", name="rotation", value=rotation
        ) from exc
    if R.shape != (3, 3) or not np.all(np.isfinite(R)):
        raise ContactError(
            f"rotation must be a finite (3, 3) matrix, got {R.tolist()}", name="rotation", value=R
        )
    error = max(np.abs(R.T @ R - np.eye(3)).max(), abs(np.linalg.det(R) - 1.0))
    if not error <= ROTATION_TOLERANCE:
        raise ContactError(
            f"rotation must be a rotation matrix (orthonormal, det +1 within {ROTATION_TOLERANCE:g}; "
            f"off by {error:.3g}), got {R.tolist()}",
            name="rotation",
            value=R,
        )
    p = checks.vector("translation", translation, 3, ContactError, bound=checks.WORLD_RADIUS, note="m")
    return R, p


class ContactWrenchCone:
    r"""Contact wrench cone of a rectangular sole (closed form of [Caron2015]_).

    The cone contains the wrenches :math:`w = (f, \tau)`, expressed in the
    contact frame and taken at its origin, that four forces applied at the
    corners :math:`c + (\pm X, \pm Y)` of the sole rectangle can produce while
    each stays in its linearized friction pyramid :math:`|f^x_i|, |f^y_i| \leq
    \mu' f^z_i`. The friction slope :math:`\mu'` is the same in every row.

    A **point contact** is the rectangle of zero size, ``half_length =
    half_width = 0`` (or :meth:`point`): a single force in its friction pyramid,
    applied at ``center``, with no torque about that point.

    Parameters
    ----------
    half_length :
        Half length :math:`X` of the rectangle along the contact x axis, in m
        (half of the sole's length, not the full length); 0 together with
        ``half_width`` for a point contact.
    half_width :
        Half width :math:`Y` of the rectangle along the contact y axis, in m
        (half of the sole's width, not the full width); 0 together with
        ``half_length`` for a point contact.
    mu :
        Coulomb friction coefficient.
    friction :
        ``"pyramid"`` for the paper's pyramid :math:`\mu' = \mu`, which
        contains the circular Coulomb cone of coefficient :math:`\mu`; or
        ``"inscribed"`` for :math:`\mu' = \mu / \sqrt{2}`, the largest
        axis-aligned pyramid inside the circular cone.
    center :
        Position :math:`c = (c_x, c_y)` of the rectangle's centre in the
        contact frame, in m. With a non-zero centre the cone is for wrenches
        taken at the contact frame's origin, not at the centre.

    Raises
    ------
    ContactError
        If a half size (unless both are 0) or ``mu`` is not a finite positive
        number (booleans included), ``friction`` is unknown, or ``center`` is not two finite
        numbers; the message and ``name`` name the parameter.
    """

    ROW_NAMES = ROW_NAMES

    def __init__(
        self,
        half_length: float,
        half_width: float,
        mu: float,
        friction: Literal["pyramid", "inscribed"] = "pyramid",
        center: ArrayLike = (0.0, 0.0),
    ) -> None:
        if _is_zero(half_length) and _is_zero(half_width):
            self._half_length = self._half_width = 0.0
        else:
            self._half_length = checks.positive("half_length", half_length, ContactError, note="m")
            self._half_width = checks.positive("half_width", half_width, ContactError, note="m")
        self._mu = checks.positive("mu", mu, ContactError)
        self._friction = checks.one_of("friction", friction, FRICTION_MODELS, ContactError)
        c = checks.vector("center", center, 2, ContactError, note="x, y in m")
        c.flags.writeable = False
        self._center = c
        c3 = np.array([c[0], c[1], 0.0])
        # U w_center with w_center = Ad*(I, -c) w_origin, the wrench at the centre
        self._U = self._centered_face_matrix() @ wrench_transform(np.eye(3), -c3)
        self._V = wrench_transform(np.eye(3), c3) @ self._centered_span_matrix()
        self._U.flags.writeable = False
        self._V.flags.writeable = False

    @classmethod
    def point(
        cls,
        mu: float,
        friction: Literal["pyramid", "inscribed"] = "pyramid",
        center: ArrayLike = (0.0, 0.0),
    ) -> ContactWrenchCone:
        r"""Cone of a point contact at ``center``: ``ContactWrenchCone(0, 0, mu, friction, center)``.

        The wrenches are those of one force :math:`f` in the friction pyramid
        :math:`|f_x|, |f_y| \leq \mu' f_z` applied at the point :math:`c`
        (m, in the contact frame): at the contact frame origin,
        :math:`\tau = c \times f`, so at the point itself the torque is zero.
        """
        return cls(0.0, 0.0, mu, friction=friction, center=center)

    @property
    def is_point(self) -> bool:
        """Whether this is a point contact (both half sizes 0)."""
        return self._half_length == 0.0 and self._half_width == 0.0

    def __repr__(self) -> str:
        return (
            f"ContactWrenchCone(half_length={self.half_length!r}, "
            f"half_width={self.half_width!r}, mu={self.mu!r}, "
            f"friction={self.friction!r}, center={tuple(self.center.tolist())!r})"
        )

    @property
    def half_length(self) -> float:
        """Half length :math:`X` of the rectangle along the contact x axis, in m."""
        return self._half_length

    @property
    def half_width(self) -> float:
        """Half width :math:`Y` of the rectangle along the contact y axis, in m."""
        return self._half_width

    @property
    def mu(self) -> float:
        """Coulomb friction coefficient."""
        return self._mu

    @property
    def friction(self) -> str:
        """Friction model, ``"pyramid"`` or ``"inscribed"``."""
        return self._friction

    @property
    def center(self) -> NDArray[np.float64]:
        """Read-only position (2,) of the rectangle's centre in the contact frame, in m."""
        return self._center

    @property
    def friction_slope(self) -> float:
        r"""Slope :math:`\mu'` of the friction pyramids, used in every row.

        :math:`\mu` for ``"pyramid"``, :math:`\mu / \sqrt{2}` for ``"inscribed"``.
        """
        return self.mu if self.friction == "pyramid" else self.mu / math.sqrt(2.0)

    def _centered_face_matrix(self) -> NDArray[np.float64]:
        X, Y, mu = self.half_length, self.half_width, self.friction_slope
        rows = [
            [1.0, 0.0, -mu, 0.0, 0.0, 0.0],
            [-1.0, 0.0, -mu, 0.0, 0.0, 0.0],
            [0.0, 1.0, -mu, 0.0, 0.0, 0.0],
            [0.0, -1.0, -mu, 0.0, 0.0, 0.0],
            [0.0, 0.0, -X, 0.0, -1.0, 0.0],
            [0.0, 0.0, -X, 0.0, 1.0, 0.0],
            [0.0, 0.0, -Y, 1.0, 0.0, 0.0],
            [0.0, 0.0, -Y, -1.0, 0.0, 0.0],
        ]
        # tz_min <= tz:  sx (Y fx - mu tx) + sy (X fy - mu ty) - mu (X + Y) fz - tz <= 0
        # tz <= tz_max:  sx (Y fx + mu tx) + sy (X fy + mu ty) - mu (X + Y) fz + tz <= 0
        for sign in (-1.0, 1.0):
            for sx, sy in _YAW_SIGNS:
                rows.append([sx * Y, sy * X, -mu * (X + Y), sign * sx * mu, sign * sy * mu, sign])
        return np.array(rows)

    def _centered_span_matrix(self) -> NDArray[np.float64]:
        X, Y, mu = self.half_length, self.half_width, self.friction_slope
        columns = []
        corners = np.zeros((1, 2)) if self.is_point else _CORNER_SIGNS * (X, Y)
        for x, y in corners:
            for ex, ey in _CORNER_SIGNS * mu:
                # force (ex, ey, 1) at (x, y, 0): torque = (x, y, 0) x (ex, ey, 1)
                columns.append([ex, ey, 1.0, y, -x, x * ey - y * ex])
        return np.array(columns).T

    def face_matrix(self) -> NDArray[np.float64]:
        r"""Face matrix :math:`U` of the cone: :math:`w \in \mathrm{CWC} \iff U w \leq 0`.

        Rows, in order (names in :data:`ROW_NAMES`): friction +x, -x, +y, -y;
        CoP +x, -x, +y, -y; yaw-min 1-4; yaw-max 1-4. In centred coordinates,
        with :math:`X, Y` the half sizes, :math:`\mu'` the friction slope and
        :math:`s_x, s_y = \pm 1`:

        .. math::

            \pm f_x - \mu' f_z \leq 0, \quad \pm f_y - \mu' f_z \leq 0, \quad
            \mp \tau_y - X f_z \leq 0, \quad \pm \tau_x - Y f_z \leq 0,

            s_x (Y f_x - \mu' \tau_x) + s_y (X f_y - \mu' \tau_y)
            - \mu' (X + Y) f_z - \tau_z \leq 0,

            s_x (Y f_x + \mu' \tau_x) + s_y (X f_y + \mu' \tau_y)
            - \mu' (X + Y) f_z + \tau_z \leq 0.

        :math:`f_z \geq 0` follows from the friction rows. With a ``center``
        offset the matrix is for wrenches taken at the contact frame origin.

        For a point contact (:math:`X = Y = 0`) the same 16 rows hold: the CoP
        rows are the pairs :math:`\pm \tau_x \leq 0`, :math:`\pm \tau_y
        \leq 0` (so :math:`\tau_x = \tau_y = 0` at the point), and the yaw
        rows then reduce to :math:`\pm \tau_z \leq 0` (so :math:`\tau_z = 0`).

        Returns
        -------
        :
            Read-only array of shape (16, 6).
        """
        return self._U

    def row_names(self) -> tuple[str, ...]:
        """Name of each row of :meth:`face_matrix` (see :data:`ROW_NAMES`).

        Returns
        -------
        :
            Tuple of 16 strings.
        """
        return ROW_NAMES

    def span_matrix(self) -> NDArray[np.float64]:
        r"""Span matrix :math:`V`: the cone is :math:`\{V \lambda, \lambda \geq 0\}`.

        Column :math:`4 i + j` is the wrench, at the contact frame origin, of the
        force :math:`(\pm \mu', \pm \mu', 1)` (pyramid edge :math:`j` in the
        corner order of signs) applied at corner :math:`C_{i+1}` of the
        rectangle, whose half sizes are :math:`X, Y`: :math:`C_1 = c + (X, Y)`,
        :math:`C_2 = c + (X, -Y)`, :math:`C_3 = c + (-X, -Y)`, :math:`C_4 = c +
        (-X, Y)`. A point contact has the four edges at :math:`c` only.

        Returns
        -------
        :
            Read-only array of shape (6, 16), or (6, 4) for a point contact.
        """
        return self._V

    def face_matrix_in(self, rotation: ArrayLike, translation: ArrayLike) -> NDArray[np.float64]:
        r"""Face matrix for wrenches expressed in another frame A, at A's origin.

        Parameters
        ----------
        rotation :
            Rotation :math:`R` of the placement :math:`{}^A M_C = (R, p)` of the
            contact frame C in frame A (columns: C's axes in A's coordinates),
            e.g. ``data.oMf[sole].rotation`` for A = world.
        translation :
            Position :math:`p` of the contact frame's origin in A, e.g.
            ``data.oMf[sole].translation``.

        Returns
        -------
        :
            Matrix :math:`U_A = U \, \mathrm{Ad}^*_{{}^C M_A}` of shape (16, 6)
            such that :math:`U_A w_A \leq 0` iff :math:`w_A`, the wrench
            expressed in A and taken at A's origin, is in the cone. Here
            :math:`w_C = \mathrm{Ad}^*_{{}^C M_A} w_A` is
            ``pin.SE3(R, p).actInv(pin.Force(w_A))``: :math:`f_C = R^T f_A`,
            :math:`\tau_C = R^T (\tau_A - p \times f_A)`.

        Raises
        ------
        ContactError
            If ``rotation`` is not a rotation matrix (orthonormal with determinant +1
            within :data:`ROTATION_TOLERANCE`) or ``translation`` not a finite 3-vector.
        """
        R, p = _as_placement(rotation, translation)
        return self._U @ wrench_transform(R.T, -R.T @ p)

    def span_matrix_in(self, rotation: ArrayLike, translation: ArrayLike) -> NDArray[np.float64]:
        r"""Span matrix for wrenches expressed in another frame A, at A's origin.

        Parameters
        ----------
        rotation :
            Rotation :math:`R` of the placement :math:`{}^A M_C = (R, p)` of the
            contact frame C in frame A.
        translation :
            Position :math:`p` of the contact frame's origin in A.

        Returns
        -------
        :
            Matrix :math:`\mathrm{Ad}^*_{{}^A M_C} V` of shape (6, 16) ((6, 4) for a
            point contact), see
            :func:`wrench_transform`.

        Raises
        ------
        ContactError
            As :meth:`face_matrix_in`.
        """
        return wrench_transform(*_as_placement(rotation, translation)) @ self._V

    def rows(self, w: ca.SX | ca.MX | ca.DM | ArrayLike) -> ca.SX | ca.MX | ca.DM | NDArray:
        r"""Left-hand sides :math:`U w` of the face inequalities :math:`U w \leq 0`.

        Parameters
        ----------
        w :
            Wrench in the contact frame at its origin: a CasADi SX, MX or DM
            column of 6 entries, or a numpy array of shape (..., 6).

        Returns
        -------
        :
            ``casadi.mtimes(U, w)`` (16 x 1, same CasADi type) for a CasADi
            input, otherwise the numpy array ``w @ U.T`` of shape (..., 16).

        Raises
        ------
        ContactError
            If a CasADi ``w`` is not 6 x n, or a numpy one not of shape (..., 6).
        """
        if isinstance(w, (ca.SX, ca.MX, ca.DM)):
            if w.size1() != 6 or w.size2() < 1:
                raise ContactError(f"w must be a 6 x 1 CasADi column, got {w.shape}", name="w", value=w.shape)
            return ca.mtimes(ca.DM(self._U), w)
        # an explicit sum, not a matrix product, so that a wrench gets bit-identical
        # rows whatever the batch it comes in (BLAS kernels sum in varying orders)
        return np.sum(_as_wrenches(w)[..., None, :] * self._U, axis=-1)

    def margins(self, w: ArrayLike) -> NDArray[np.float64]:
        r"""Slack :math:`-U w` of each face inequality, in physical units.

        Friction rows are in N, CoP and yaw rows in N m. Non-negative inside
        the cone.

        Parameters
        ----------
        w :
            Wrenches in the contact frame at its origin, shape (..., 6).

        Returns
        -------
        :
            Array of shape (..., 16), rows ordered as :data:`ROW_NAMES`.
        """
        return -self.rows(w)

    def normalized_margins(self, w: ArrayLike) -> NDArray[np.float64]:
        r"""Margins in the unit-free scale of the normal force: :math:`m_i = -U_i w / (-U_{i, f_z} f_z)`.

        Each row's slack is divided by the part of it the normal force buys, so that
        :math:`m_i = 1` for a pure normal force at the rectangle centre, 0 on the face and
        negative outside the cone: :math:`1 \mp f_x / (\mu' f_z)` for the friction rows,
        :math:`1 \mp \mathrm{cop}_x / X` and :math:`1 \mp \mathrm{cop}_y / Y` (centred) for the
        CoP rows; the smallest of the four yaw-min rows is
        :math:`(\tau_z - \tau_z^{\min}) / (\mu' (X + Y) f_z)`, of the yaw-max rows
        :math:`(\tau_z^{\max} - \tau_z) / (\mu' (X + Y) f_z)`.

        Parameters
        ----------
        w :
            Wrenches in the contact frame at its origin, shape (..., 6).

        Returns
        -------
        :
            Array of shape (..., 16), rows ordered as :data:`ROW_NAMES`; NaN where
            :math:`f_z \leq 0` (the ratios are undefined).
        """
        w = _as_wrenches(w)
        return self.margins(w) / (-self._U[:, 2] * _pressing(w)[..., None])

    def contains(self, w: ArrayLike, tol: float = 0.0) -> NDArray[np.bool_]:
        r"""Whether wrenches are in the cone, i.e. :math:`U w \leq \mathrm{tol}`.

        Parameters
        ----------
        w :
            Wrenches in the contact frame at its origin, shape (..., 6).
        tol :
            Allowed violation of each row, in the rows' units (N, N m).

        Returns
        -------
        :
            Boolean array of shape (...): False for a wrench with a NaN or infinite
            component (an infinite normal force would satisfy every row).
        """
        if isinstance(tol, (bool, np.bool_)) or not (isinstance(tol, (int, float)) and tol >= 0):
            raise ContactError(f"tol must be a number >= 0 (N, N m), got {tol!r}", name="tol", value=tol)
        w = _as_wrenches(w)
        with np.errstate(invalid="ignore"):  # inf * 0 in the rows of a non-finite wrench
            inside = np.all(self.margins(w) >= -tol, axis=-1)
        return inside & np.all(np.isfinite(w), axis=-1)

    def yaw_bounds(self, w: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        r"""Bounds :math:`(\tau_z^{\min}, \tau_z^{\max})` on the yaw torque.

        With :math:`X, Y` the half sizes and :math:`\mu'` the friction slope,
        for a wrench at the rectangle centre

        .. math::

            \tau_z^{\min} = -\mu' (X + Y) f_z + |Y f_x - \mu' \tau_x|
            + |X f_y - \mu' \tau_y|,

            \tau_z^{\max} = +\mu' (X + Y) f_z - |Y f_x + \mu' \tau_x|
            - |X f_y + \mu' \tau_y|.

        With a ``center`` offset, the bounds are on the :math:`\tau_z` of the
        given wrench, taken at the contact frame origin. They depend on all
        components but :math:`\tau_z`; the interval is empty
        (:math:`\tau_z^{\min} > \tau_z^{\max}`) when the friction or CoP
        conditions fail.

        Parameters
        ----------
        w :
            Wrenches in the contact frame at its origin, shape (..., 6).

        Returns
        -------
        :
            Two arrays of shape (...).
        """
        fx, fy, fz, tx, ty, _ = np.moveaxis(_as_wrenches(w), -1, 0)
        X, Y, mu = self.half_length, self.half_width, self.friction_slope
        cx, cy = self.center
        # moments at the centre: tau_center = tau_origin - c x f
        tx, ty = tx - cy * fz, ty + cx * fz
        offset = cx * fy - cy * fx  # tz_origin - tz_center
        tz_min = -mu * (X + Y) * fz + np.abs(Y * fx - mu * tx) + np.abs(X * fy - mu * ty)
        tz_max = mu * (X + Y) * fz - np.abs(Y * fx + mu * tx) - np.abs(X * fy + mu * ty)
        return tz_min + offset, tz_max + offset

    def safe_yaw(self, w: ArrayLike) -> NDArray[np.float64]:
        r"""Safest yaw torque :math:`(\tau_z^{\min} + \tau_z^{\max}) / 2`.

        In centred coordinates, with half sizes :math:`X, Y`, it equals
        :math:`\mathrm{sgn}(-f_x \tau_x) \min(Y |f_x|, \mu' |\tau_x|) +
        \mathrm{sgn}(-f_y \tau_y) \min(X |f_y|, \mu' |\tau_y|)`.

        Parameters
        ----------
        w :
            Wrenches in the contact frame at its origin, shape (..., 6); their
            :math:`\tau_z` is ignored.

        Returns
        -------
        :
            Array of shape (...).
        """
        tz_min, tz_max = self.yaw_bounds(w)
        return 0.5 * (tz_min + tz_max)

    def yaw_slack(self, w: ArrayLike) -> NDArray[np.float64]:
        r"""How far :math:`\tau_z` may deviate from :meth:`safe_yaw`.

        Equals :math:`(\tau_z^{\max} - \tau_z^{\min}) / 2 = \mu' (X + Y) f_z -
        \max(Y |f_x|, \mu' |\tau_x|) - \max(X |f_y|, \mu' |\tau_y|)` in
        centred coordinates, with half sizes :math:`X, Y`. Negative when no yaw
        torque is admissible.

        Parameters
        ----------
        w :
            Wrenches in the contact frame at its origin, shape (..., 6).

        Returns
        -------
        :
            Array of shape (...).
        """
        tz_min, tz_max = self.yaw_bounds(w)
        return 0.5 * (tz_max - tz_min)

    def cop(self, w: ArrayLike) -> NDArray[np.float64]:
        r"""Centre of pressure of wrenches in the contact frame (:func:`centre_of_pressure`).

        Since the wrench is taken at the contact frame origin, this is the CoP's
        position in the contact frame, i.e. the ``center`` offset plus the CoP
        relative to the rectangle centre. It lies in the rectangle
        :math:`c + [-X, X] \times [-Y, Y]` (half sizes :math:`X, Y`) for every
        wrench of the cone with :math:`f_z > 0`.

        Returns
        -------
        :
            Array of shape (..., 2), m; NaN where :math:`f_z \leq 0`.
        """
        return centre_of_pressure(w)

    def scaled(self, scale: float, mu: float | None = None) -> ContactWrenchCone:
        """Smaller cone for planning with safety margins.

        The paper's experiment scaled the half sizes to 70% and planned with
        :math:`\\mu = 0.4` while the true :math:`\\mu` was 0.8:
        ``cone.scaled(0.7, mu=0.4)``.

        Parameters
        ----------
        scale :
            Factor applied to both half sizes (the centre is kept).
        mu :
            Friction coefficient of the new cone; the same as this one if None.

        Returns
        -------
        :
            New cone with the same friction model and centre.
        """
        scale = checks.positive("scale", scale, ContactError)
        return ContactWrenchCone(
            scale * self.half_length,
            scale * self.half_width,
            self.mu if mu is None else mu,
            friction=self.friction,
            center=self.center,
        )
