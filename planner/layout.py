"""Where each variable sits in the NLP's decision vector.

The vector is, in order (scaled variables, see :mod:`planner.nlp`):

* per point ``k`` a column ``x_k`` of ``n_x`` entries: ``dq`` (nv), ``v`` (nv), ``a`` (nv), each
  contact's variables ``z_c`` (:attr:`planner.dynamics.ContactVariables.size`) in the schedule's
  order, then ``tau / tau_max`` (the dynamics model's torque variables, possibly none);
* the phase durations ``T`` (s), one per phase;
* ``(x, y, yaw)`` of every stance's foothold in its surface frame (three zeros if there is no
  stance, so that the block of the point rows has the same inputs everywhere).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np


class Layout:
    """The decision vector's layout: ``slices`` of a point's column ``x_k`` and the global indices.

    Parameters
    ----------
    nv:
        Velocity coordinates of the robot.
    contact_sizes:
        Number of variables of each contact, in order.
    n_tau:
        Torque variables per point.
    n_points, n_phases, n_stances:
        Points of the grid, phases, stances of the schedule.
    """

    def __init__(
        self,
        nv: int,
        contact_sizes: Mapping[str, int],
        n_tau: int,
        n_points: int,
        n_phases: int,
        n_stances: int,
    ) -> None:
        self.slices: dict[str, slice] = {"dq": slice(0, nv), "v": slice(nv, 2 * nv)}
        self.slices["a"] = slice(2 * nv, 3 * nv)
        offset = 3 * nv
        for c, size in contact_sizes.items():
            self.slices[c] = slice(offset, offset + size)
            offset += size
        self.slices["tau"] = slice(offset, offset + n_tau)
        self.n_x, self.n_tau = offset + n_tau, n_tau
        self.n_points, self.n_phases = n_points, n_phases
        self.n_stance_columns = max(n_stances, 1)
        self.n_variables = self.n_x * n_points + n_phases + 3 * self.n_stance_columns

    def x_index(self, k: int) -> np.ndarray:
        """Indices (n_x,) of point ``k``'s column."""
        return k * self.n_x + np.arange(self.n_x)

    def t_index(self, phase: int) -> int:
        """Index of a phase's duration."""
        return self.n_x * self.n_points + phase

    def s_index(self, stance: int) -> np.ndarray:
        """Indices (3,) of a stance's foothold ``(x, y, yaw)``."""
        return self.n_x * self.n_points + self.n_phases + 3 * stance + np.arange(3)

    def interval_index(self, phase: int, points: np.ndarray) -> np.ndarray:
        """Indices of an interval's variables: its points' columns, then its phase's duration."""
        return np.concatenate([*(self.x_index(k) for k in points), [self.t_index(phase)]])

    def pack(self, columns: np.ndarray, durations: np.ndarray, footholds: np.ndarray) -> np.ndarray:
        """The decision vector of the point columns (n_points, n_x), the durations (n_phases,)
        and the footholds (n_stance_columns, 3)."""
        return np.concatenate([np.ravel(columns), durations, np.ravel(footholds)])

    def split(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The inverse of :meth:`pack`: point columns (n_points, n_x), durations, footholds (-1, 3)."""
        n = self.n_x * self.n_points
        columns = np.asarray(x[:n]).reshape(self.n_points, self.n_x)
        durations = np.asarray(x[n : n + self.n_phases])
        footholds = np.asarray(x[n + self.n_phases :]).reshape(-1, 3)
        return columns, durations, footholds
