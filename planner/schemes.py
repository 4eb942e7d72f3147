"""Collocation schemes: one object per scheme, chosen by name at the API edge.

A scheme knows everything that depends on it: the points one interval adds
(``points_per_interval``), its quadrature rule, its collocation defects and their
row names, and the interpolant of a solution between its points. Both act on the
second-order system ``q' = v``, ``v' = a`` with ``q`` on the configuration Lie
group: defects are written with ``difference(q_k, .)`` (nv rows, in the tangent space
at ``q_k``), never as ``integrate(...) - q``.

Each scheme takes the acceleration as a polynomial through its points and integrates it
exactly, twice: its defects are those of its own interpolant (``s = (t - t_k) / h``).

* ``trapezoidal``: ``a`` linear, ``v`` quadratic, ``q`` cubic (a C² cubic spline)::

      difference(q_k, q_k+1) = h v_k + h²/6 (2 a_k + a_k+1)
      v_k+1 - v_k             = h/2 (a_k + a_k+1)

* ``hermite-simpson`` (midpoint ``m``): ``a`` quadratic through the ends and the midpoint,
  ``v`` cubic, ``q`` quartic; the ``v`` rows are the Hermite–Simpson ones (the Hermite
  midpoint of ``v`` and Simpson's rule)::

      difference(q_k, q_m)   = h/2 v_k + h²/96 (7 a_k + 6 a_m - a_k+1)
      difference(q_k, q_k+1) = h v_k + h²/6 (a_k + 2 a_m)
      v_m - v_k              = h/24 (5 a_k + 8 a_m - a_k+1)
      v_k+1 - v_k            = h/6 (a_k + 4 a_m + a_k+1)

Why ``q`` integrates ``v`` and ``a`` exactly, rather than by the trapezoid
``difference(q_k, q_k+1) = h/2 (v_k + v_k+1)`` (or the Hermite cubic of ``q`` from ``v`` at
the ends): a sole fixed at every point pins ``J dq`` at every point, ``J`` its Jacobian.
Under the trapezoid this leaves the sole velocity free to alternate, ``J v_k = (-1)^k c``
(Hermite–Simpson: ``J v`` equal at all knots), a neutral mode of the recurrence of
``(J v_k, J a_k)`` from point to point (eigenvalue -1, resp. 1). With rest at both ends the
pose rows and the defects are then linearly dependent wherever ``J`` is constant: the pose
rows' multipliers are ill-determined (they alternated ±14.5 and ±1481 on ``talos_sway``) and
Ipopt stalled on a dual-infeasibility plateau. With the rows above the recurrence has the
eigenvalues ``-2 ± √3`` (trapezoidal) and ``4 ± √15`` (Hermite–Simpson), one growing and
one decaying: with the sole at rest at both ends of its stance (the velocity bounds at the
ends of the motion, the NLP's sole velocity rows where it touches down and lifts off) its
velocity and acceleration are zero at every point and the rows are independent.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import casadi as ca
import numpy as np

from planner import checks
from planner.errors import ProblemError


@dataclass(frozen=True)
class Interpolant:
    """A solution inside one interval, at fraction ``s`` of its length ``h`` (s).

    ``dq`` (nv,) is the displacement from the interval's left point in its tangent
    space (``q = integrate(q_k, dq)``), ``v`` (nv,) and ``a`` (nv,) the velocity and
    acceleration, and ``weights`` the ``(point, weight)`` pairs that interpolate any
    channel stored at the points (wrenches, torques, the acceleration) in them.
    """

    dq: np.ndarray
    v: np.ndarray
    a: np.ndarray
    weights: tuple[tuple[int, float], ...]


class Scheme(ABC):
    """A collocation scheme (see the module docstring): the acceleration a polynomial in
    the points of an interval, with weights ``basis(s)``, integrated exactly."""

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

    @staticmethod
    @abstractmethod
    def basis(s: float) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
        """At fraction ``s`` of an interval, the weights of its points' accelerations in
        ``a(s)``, in ``(v(s) - v_k) / h`` and in ``(dq(s) - s h v_k) / h²``."""

    def interpolate(self, v: np.ndarray, a: np.ndarray, k: int, h: float, s: float) -> Interpolant:
        """The interpolant at fraction ``s`` of interval ``[k, k + points_per_interval]``:
        ``v`` and ``a`` the (K, nv) arrays at all points, ``h`` the interval's length (s)."""
        value, integral, double_integral = self.basis(s)
        points = range(k, k + self.points_per_interval + 1)
        return Interpolant(
            h * s * v[k] + h * h * sum(w * a[j] for j, w in zip(points, double_integral, strict=True)),
            v[k] + h * sum(w * a[j] for j, w in zip(points, integral, strict=True)),
            sum(w * a[j] for j, w in zip(points, value, strict=True)),
            tuple(zip(points, value, strict=True)),
        )


class Trapezoidal(Scheme):
    """Trapezoidal collocation: ``a`` and the wrenches linear, ``v`` quadratic, ``q`` cubic."""

    name = "trapezoidal"
    points_per_interval = 1
    quadrature = (0.5, 0.5)
    defect_parts = ("q", "v")

    def defects(self, difference, q, v, a, h):  # noqa: D102 (see Scheme)
        (q0, q1), (v0, v1), (a0, a1) = q, v, a
        return ca.vertcat(
            difference(q0, q1) - h * v0 - h * h / 6 * (2 * a0 + a1),
            v1 - v0 - h / 2 * (a0 + a1),
        )

    @staticmethod
    def basis(s):  # noqa: D102 (see Scheme)
        return (1 - s, s), (s - s * s / 2, s * s / 2), (s * s / 2 - s**3 / 6, s**3 / 6)


class HermiteSimpson(Scheme):
    """Hermite–Simpson collocation (separated form): ``a`` and the wrenches quadratic through
    the ends and the midpoint, ``v`` cubic, ``q`` quartic (in the tangent space at ``q_k``)."""

    name = "hermite-simpson"
    points_per_interval = 2
    quadrature = (1 / 6, 4 / 6, 1 / 6)
    defect_parts = ("q midpoint", "q", "v midpoint", "v")

    def defects(self, difference, q, v, a, h):  # noqa: D102 (see Scheme)
        (q0, qm, q1), (v0, vm, v1), (a0, am, a1) = q, v, a
        return ca.vertcat(
            difference(q0, qm) - h / 2 * v0 - h * h / 96 * (7 * a0 + 6 * am - a1),
            difference(q0, q1) - h * v0 - h * h / 6 * (a0 + 2 * am),
            vm - v0 - h / 24 * (5 * a0 + 8 * am - a1),
            v1 - v0 - h / 6 * (a0 + 4 * am + a1),
        )

    @staticmethod
    def basis(s):  # noqa: D102 (see Scheme)
        # Lagrange polynomials on the nodes 0, 1/2, 1 and their first and second integrals from 0
        return (
            (2 * (s - 0.5) * (s - 1), -4 * s * (s - 1), 2 * s * (s - 0.5)),
            (s * (4 * s * s - 9 * s + 6) / 6, s * s * (6 - 4 * s) / 3, s * s * (4 * s - 3) / 6),
            (s * s * (s * s - 3 * s + 3) / 6, s**3 * (2 - s) / 3, s**3 * (s - 1) / 6),
        )


SCHEMES: dict[str, Scheme] = {scheme.name: scheme for scheme in (Trapezoidal(), HermiteSimpson())}


def scheme_named(name: str) -> Scheme:
    """The scheme called ``name`` (a key of :data:`SCHEMES`).

    Raises
    ------
    ProblemError
        If no scheme has that name (the message lists them).
    """
    return SCHEMES[checks.one_of("scheme", name, SCHEMES, ProblemError)]
