r"""Wrenches between frames: the dual adjoint of a placement and the centre of pressure.

A wrench :math:`w = (f, \tau)` (N, N m) is expressed in a frame and taken at its origin.
:func:`wrench_transform` maps it to another frame (pinocchio's ``SE3.act`` on a ``Force``),
:func:`centre_of_pressure` gives the point of a frame's xy plane where its moment has no x and
y component, and :func:`placement` checks a frame's placement ``(R, p)`` given as input.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planner import checks
from planner.errors import ContactError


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


def placement(rotation: ArrayLike, translation: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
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


def as_wrenches(w: ArrayLike) -> NDArray[np.float64]:
    """``w`` as a float array of wrenches, shape (..., 6); else a :class:`ContactError` naming ``w``."""
    try:
        w = np.asarray(w, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ContactError(f"w must be numbers of shape (..., 6), got {w!r}", name="w", value=w) from exc
    if w.ndim == 0 or w.shape[-1] != 6:
        raise ContactError(f"w must have shape (..., 6), got {w.shape}", name="w", value=w.shape)
    return w


def pressing_force(w: NDArray[np.float64]) -> NDArray[np.float64]:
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
    w = as_wrenches(w)
    with np.errstate(invalid="ignore", over="ignore"):  # infinite or tiny normal forces
        return np.stack([-w[..., 4], w[..., 3]], axis=-1) / pressing_force(w)[..., None]
