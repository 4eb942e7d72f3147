"""Collocation schemes: one object per scheme, chosen by name at the API edge.

A scheme knows everything that depends on it: the points one interval adds
(``points_per_interval``), its quadrature rule, its collocation defects and their
row names, and the interpolant of a solution between its points. Both act on the
second-order system ``q' = v``, ``v' = a`` with ``q`` on the configuration Lie
group: defects are written with ``difference(q_k, .)`` (nv rows), never as
``integrate(...) - q``.

* ``trapezoidal``::

      difference(q_k, q_k+1) = h/2 (v_k + v_k+1)
      v_k+1 - v_k             = h/2 (a_k + a_k+1)

* ``hermite-simpson`` (separated form, midpoint ``m``)::

      difference(q_k, q_m)   = difference(q_k, q_k+1)/2 + h/8 (v_k - v_k+1)
      difference(q_k, q_k+1) = h/6 (v_k + 4 v_m + v_k+1)
      v_m                    = (v_k + v_k+1)/2 + h/8 (a_k - a_k+1)
      v_k+1 - v_k            = h/6 (a_k + 4 a_m + a_k+1)
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import casadi as ca
import numpy as np

from planner.errors import ProblemError


@dataclass(frozen=True)
class Interpolant:
    """A solution inside one interval, at fraction ``s`` of its length ``h`` (s).

    ``dq`` (nv,) is the displacement from the interval's left point in its tangent
    space (``q = integrate(q_k, dq)``), ``v`` (nv,) and ``a`` (nv,) the velocity and
    acceleration, and ``weights`` the ``(point, weight)`` pairs that interpolate any
    channel stored at the points (wrenches, torques) linearly in them.
    """

    dq: np.ndarray
    v: np.ndarray
    a: np.ndarray
    weights: tuple[tuple[int, float], ...]


class Scheme(ABC):
    """A collocation scheme (see the module docstring)."""

    name: str
    points_per_interval: int
    quadrature: tuple[float, ...]  # weights of an interval's points, fractions of h
    defect_parts: tuple[str, ...]  # the nv-row groups of one interval's defects, in order

    def __repr__(self) -> str:
        return f"<scheme {self.name}>"

    def __str__(self) -> str:
        return self.name

    def row_names(self, nv: int) -> list[str]:
        """Names of one interval's defect rows (``len(defect_parts) * nv`` of them)."""
        return [f"collocation {part} row {r}" for part in self.defect_parts for r in range(nv)]

    @abstractmethod
    def defects(
        self, difference: ca.Function, q: list[ca.SX], v: list[ca.SX], a: list[ca.SX], h: ca.SX
    ) -> ca.SX:
        """Defects of one interval; ``q, v, a`` list its points in time order, ``h`` its
        length (s); ``difference(q0, q1)`` is the Lie-group difference."""

    @abstractmethod
    def interpolate(
        self, delta: np.ndarray, v: np.ndarray, a: np.ndarray, k: int, h: float, s: float
    ) -> Interpolant:
        """The interpolant at fraction ``s`` of interval ``[k, k + points_per_interval]``.

        ``delta = difference(q_k, q_right)`` (nv,) (only Hermite–Simpson reads it), ``v``
        and ``a`` the (K, nv) arrays at all points, ``h`` the interval's length (s).
        """


class Trapezoidal(Scheme):
    """Trapezoidal collocation: ``a`` and the wrenches linear, ``v`` quadratic (integral of
    the linear ``a``), ``q = q_k (+) (s h v_k + (s h)^2/(2h) (v_k+1 - v_k))``."""

    name = "trapezoidal"
    points_per_interval = 1
    quadrature = (0.5, 0.5)
    defect_parts = ("q", "v")

    def defects(self, difference, q, v, a, h):  # noqa: D102 (see Scheme)
        (q0, q1), (v0, v1), (a0, a1) = q, v, a
        return ca.vertcat(difference(q0, q1) - h / 2 * (v0 + v1), v1 - v0 - h / 2 * (a0 + a1))

    def interpolate(self, delta, v, a, k, h, s):  # noqa: D102 (see Scheme)
        v0, v1, a0, a1 = v[k], v[k + 1], a[k], a[k + 1]
        return Interpolant(
            h * (s * v0 + s * s / 2 * (v1 - v0)),
            v0 + h * (s * a0 + s * s / 2 * (a1 - a0)),
            (1 - s) * a0 + s * a1,
            ((k, 1 - s), (k + 1, s)),
        )


class HermiteSimpson(Scheme):
    """Hermite–Simpson collocation (separated form): ``q`` and ``v`` cubic Hermite
    interpolants of the interval ends (in the tangent space at ``q_k``), ``a`` and the
    wrenches quadratic through the ends and the midpoint."""

    name = "hermite-simpson"
    points_per_interval = 2
    quadrature = (1 / 6, 4 / 6, 1 / 6)
    defect_parts = ("q midpoint", "q", "v midpoint", "v")

    def defects(self, difference, q, v, a, h):  # noqa: D102 (see Scheme)
        (q0, qm, q1), (v0, vm, v1), (a0, am, a1) = q, v, a
        d01 = difference(q0, q1)
        return ca.vertcat(
            difference(q0, qm) - d01 / 2 - h / 8 * (v0 - v1),
            d01 - h / 6 * (v0 + 4 * vm + v1),
            vm - (v0 + v1) / 2 - h / 8 * (a0 - a1),
            v1 - v0 - h / 6 * (a0 + 4 * am + a1),
        )

    def interpolate(self, delta, v, a, k, h, s):  # noqa: D102 (see Scheme)
        h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
        weights = ((k, 2 * (s - 0.5) * (s - 1)), (k + 1, -4 * s * (s - 1)), (k + 2, 2 * s * (s - 0.5)))
        return Interpolant(
            h10 * h * v[k] + h01 * delta + h11 * h * v[k + 2],
            h00 * v[k] + h10 * h * a[k] + h01 * v[k + 2] + h11 * h * a[k + 2],
            sum(w * a[i] for i, w in weights),
            weights,
        )


SCHEMES: dict[str, Scheme] = {scheme.name: scheme for scheme in (Trapezoidal(), HermiteSimpson())}


def scheme_named(name: str) -> Scheme:
    """The scheme called ``name`` (a key of :data:`SCHEMES`).

    Raises
    ------
    ProblemError
        If no scheme has that name (the message lists them).
    """
    if not isinstance(name, str) or name not in SCHEMES:
        raise ProblemError(
            f"unknown scheme {name!r}; choose one of {', '.join(SCHEMES)}", name="scheme", value=name
        )
    return SCHEMES[name]
