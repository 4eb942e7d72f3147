"""Dimensionless measures of where contact wrenches sit in their contact wrench cones.

Wrenches ``w = (fx, fy, fz, tx, ty, tz)`` (N, N m) are the ground's wrench on the foot,
in the sole frame at the sole centre, shape (K, 6). All results are NaN where
``fz <= 0`` (no contact force: the ratios are undefined).

The **normalized margin** of face row i of the cone (``U w <= 0``,
:meth:`~planner.cwc.ContactWrenchCone.normalized_margins`) divides the row's slack
``-U_i w`` by the part of it that the normal force buys, ``-U_i[fz] * fz``:

    m_i = -U_i w / (-U_i[fz] fz) = 1 - (U_i w - U_i[fz] fz) / (-U_i[fz] fz)

so that m_i = 1 for a pure normal force at the sole centre, 0 on the face, negative
outside the cone. For the friction rows this is ``1 -+ fx / (mu fz)``, for the CoP rows
``1 -+ cop_x / X``; every row is in the same unit-free scale, so their minimum
(:func:`smallest_margin`) says how close the wrench is to the cone's boundary.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planner.contact import cone_from_spec
from planner.cwc import ContactWrenchCone
from planner.errors import ResultFileError

COMPONENTS: tuple[str, ...] = ("fx/(mu fz)", "fy/(mu fz)", "cop_x/X", "cop_y/Y")
"""Keys of :func:`normalized_components` that are inside [-1, 1] in the cone."""


def solution_cone(solution: Any, contact: str, true: bool = False) -> ContactWrenchCone:
    """Planning cone (or, with ``true=True``, the physical sole's cone) of one contact.

    Raises
    ------
    ValueError
        If the solution does not record that cone.
    """
    specs = solution.true_cones if true else solution.cones
    if contact not in specs:
        kind = "true_cones" if true else "cones"
        raise ResultFileError(
            f"the solution has no {kind} entry for contact {contact!r}", name=kind, value=contact
        )
    return cone_from_spec(specs[contact])


def _normal_force(w: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.where(w[..., 2] > 0.0, w[..., 2], np.nan)


def smallest_margin(cone: ContactWrenchCone, w: ArrayLike) -> NDArray[np.float64]:
    """Smallest normalized margin over the face rows, (K,): 1 at the cone's centre line,
    0 on its boundary, negative outside."""
    return np.min(cone.normalized_margins(w), axis=-1)


def normalized_components(cone: ContactWrenchCone, w: ArrayLike) -> dict[str, NDArray[np.float64]]:
    """The wrench's components scaled by the cone's limits.

    Returns ``{"fx/(mu fz)", "fy/(mu fz)", "cop_x/X", "cop_y/Y"}`` (unit-free, inside
    [-1, 1] in the cone; ``mu`` is the cone's friction slope, X and Y its half sizes) and
    ``{"tz", "tz_min", "tz_max", "tz_safe"}`` (N m): the yaw torque, its bounds and the
    safe yaw torque halfway between them. Arrays of shape (K,).
    """
    w = np.asarray(w, dtype=float)
    fz = _normal_force(w)
    undefined = np.isnan(fz)
    cop = cone.cop(w)
    tz_min, tz_max = cone.yaw_bounds(w)
    mu = cone.friction_slope

    def defined(x: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.where(undefined, np.nan, x)

    return {
        "fx/(mu fz)": w[..., 0] / (mu * fz),
        "fy/(mu fz)": w[..., 1] / (mu * fz),
        "cop_x/X": cop[..., 0] / cone.half_length,
        "cop_y/Y": cop[..., 1] / cone.half_width,
        "tz": defined(w[..., 5]),
        "tz_min": defined(tz_min),
        "tz_max": defined(tz_max),
        "tz_safe": defined(cone.safe_yaw(w)),
    }
