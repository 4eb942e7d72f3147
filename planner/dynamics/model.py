"""The interface of a dynamics model: the rows it adds at every point of the grid.

A model is one object (:data:`planner.dynamics.DYNAMICS` maps the user-facing names to them):
its residual rows (SX in, SX out, each row scaled to order one), their names, and whether the
joint torques are decision variables (``tau / tau_max`` at every point, bounded to [-1, 1]).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence

import casadi as ca
import numpy as np

from planner.symbolic import SymbolicModel


class DynamicsModel(ABC):
    """A dynamics model of the NLP: residual rows, their names, its torque variables."""

    name: str
    torques: bool  # whether the joint torques (nv - 6 of them) are decision variables

    def __repr__(self) -> str:
        return f"<dynamics {self.name}>"

    def __str__(self) -> str:
        return self.name

    def n_torques(self, nv: int) -> int:
        """Number of torque variables per point for a model with ``nv`` velocity coordinates."""
        return nv - 6 if self.torques else 0

    @abstractmethod
    def residual(
        self,
        sym: SymbolicModel,
        frames: Sequence[str],
        q: ca.SX,
        v: ca.SX,
        a: ca.SX,
        wrenches: Sequence[ca.SX],
        tau: ca.SX,
        weight: float,
        tau_scale: np.ndarray,
    ) -> ca.SX:
        """The residual rows at one point (zero when the dynamics hold).

        ``wrenches`` are the contact wrenches divided by ``weight = m g`` (N), one per sole frame
        of ``frames``, in that frame at its origin; ``tau`` (:meth:`n_torques` rows) the joint
        torques divided by ``tau_scale`` (nv - 6,), the torque limits (N m)."""

    @abstractmethod
    def row_names(self, joint_names: Sequence[str]) -> list[str]:
        """The name of each row of :meth:`residual` (``joint_names``: the robot's actuated joints)."""


NEWTON_EULER_ROWS = ("Newton-Euler force x", "force y", "force z", "torque x", "torque y", "torque z")
"""Names of the six unactuated (floating-base) rows, after ``dynamics``."""
