"""Time grid and collocation schemes for direct transcription.

The horizon is a sequence of phases, phase ``p`` of duration ``T_p`` cut into
``N_p`` equal intervals of length ``h_p = T_p / N_p``. Decision variables live
at *points*: the knots (phase boundaries are shared by the two phases) and, for
Hermite–Simpson, the interval midpoints too. Path constraints (dynamics, cones,
contacts, limits) hold at every point; collocation constraints tie the points
of each interval together.

Both schemes act on the second-order system ``q' = v``, ``v' = a`` with ``q`` on
the configuration Lie group: the defects are written with
``difference(q_k, .)`` (nv rows), never as ``integrate(...) - q``.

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

from dataclasses import dataclass

import casadi as ca
import numpy as np

SCHEMES = ("trapezoidal", "hermite-simpson")


def check_scheme(scheme: str) -> str:
    if scheme not in SCHEMES:
        raise ValueError(f"unknown scheme {scheme!r}; choose one of {', '.join(SCHEMES)}")
    return scheme


@dataclass(frozen=True)
class TimeGrid:
    """Points of a multi-phase collocation grid.

    Attributes
    ----------
    scheme:
        ``"trapezoidal"`` or ``"hermite-simpson"``.
    intervals_per_phase:
        ``N_p`` for each phase.
    """

    scheme: str
    intervals_per_phase: tuple[int, ...]

    @property
    def points_per_interval(self) -> int:
        """Points added by one interval (1, or 2 with its midpoint)."""
        return 2 if self.scheme == "hermite-simpson" else 1

    @property
    def n_phases(self) -> int:
        return len(self.intervals_per_phase)

    @property
    def n_intervals(self) -> int:
        return sum(self.intervals_per_phase)

    @property
    def n_points(self) -> int:
        return self.n_intervals * self.points_per_interval + 1

    def phase_start_point(self, phase: int) -> int:
        """Index of the first point of a phase (``phase = n_phases`` gives the last point)."""
        return sum(self.intervals_per_phase[:phase]) * self.points_per_interval

    def interval_phase(self) -> np.ndarray:
        """Phase index of every interval, (n_intervals,)."""
        return np.repeat(np.arange(self.n_phases), self.intervals_per_phase)

    def interval_points(self) -> np.ndarray:
        """(n_intervals, 2 or 3) point indices: left, [midpoint,] right."""
        s = self.points_per_interval
        left = np.arange(self.n_intervals) * s
        return np.stack([left + j for j in range(s + 1)], axis=1)

    def point_phases(self) -> list[tuple[int, ...]]:
        """Phases each point belongs to (two at an inner phase boundary)."""
        phases: list[list[int]] = [[] for _ in range(self.n_points)]
        for p in range(self.n_phases):
            for k in range(self.phase_start_point(p), self.phase_start_point(p + 1) + 1):
                phases[k].append(p)
        return [tuple(ps) for ps in phases]

    def times_matrix(self) -> np.ndarray:
        """(n_phases, n_points) matrix ``M`` with point times ``t = durations @ M``."""
        k = np.arange(self.n_points)
        m = np.zeros((self.n_phases, self.n_points))
        for p, n in enumerate(self.intervals_per_phase):
            span = n * self.points_per_interval
            m[p] = np.clip((k - self.phase_start_point(p)) / span, 0.0, 1.0)
        return m

    def quadrature_matrix(self) -> np.ndarray:
        """(n_phases, n_points) matrix ``W``: ``integral of L dt ~ (durations @ W) . L``.

        Trapezoidal weights ``h/2`` at both ends of each interval, Simpson weights
        ``h/6, 4h/6, h/6`` with midpoints.
        """
        w = np.zeros((self.n_phases, self.n_points))
        rule = [0.5, 0.5] if self.scheme == "trapezoidal" else [1 / 6, 4 / 6, 1 / 6]
        for p, points in zip(self.interval_phase(), self.interval_points(), strict=True):
            n = self.intervals_per_phase[p]
            for weight, k in zip(rule, points, strict=True):
                w[p, k] += weight / n
        return w

    def times(self, durations: np.ndarray) -> np.ndarray:
        """Point times (n_points,), s, for given phase durations."""
        return np.asarray(durations, float) @ self.times_matrix()


def collocation_defects(
    scheme: str,
    difference: ca.Function,
    q: list[ca.SX],
    v: list[ca.SX],
    a: list[ca.SX],
    h: ca.SX,
) -> ca.SX:
    """Defects of one interval (2 nv rows trapezoidal, 4 nv Hermite–Simpson).

    ``q, v, a`` list the interval's points in time order (2 or 3 of them); ``h`` is
    the interval length (s). ``difference(q0, q1)`` is the Lie-group difference.
    """
    if scheme == "trapezoidal":
        (q0, q1), (v0, v1), (a0, a1) = q, v, a
        return ca.vertcat(
            difference(q0, q1) - h / 2 * (v0 + v1),
            v1 - v0 - h / 2 * (a0 + a1),
        )
    (q0, qm, q1), (v0, vm, v1), (a0, am, a1) = q, v, a
    d01 = difference(q0, q1)
    return ca.vertcat(
        difference(q0, qm) - d01 / 2 - h / 8 * (v0 - v1),
        d01 - h / 6 * (v0 + 4 * vm + v1),
        vm - (v0 + v1) / 2 - h / 8 * (a0 - a1),
        v1 - v0 - h / 6 * (a0 + 4 * am + a1),
    )
