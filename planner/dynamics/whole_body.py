"""Full rigid-body dynamics: every row of the equation of motion.

``M(q) a + b(q, v) = S^T tau + sum_i J_i(q)^T w_i``, with ``S = [0 I]`` selecting
the actuated joints and ``J_i`` the Jacobian of sole frame ``i`` in its own
frame. The contact wrenches enter inverse dynamics as external forces on the
soles' parent joints, so no symbolic Jacobian is formed.
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np

from planner.dynamics.model import NEWTON_EULER_ROWS, DynamicsModel
from planner.symbolic import SymbolicModel


class FullDynamics(DynamicsModel):
    """Every row of the equation of motion (see the module docstring); the joint torques are
    variables."""

    name = "full"
    torques = True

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
        """Residual (nv,) of the equation of motion, row-scaled: the six base rows divided by
        ``m g``, each joint row by its ``tau_scale``."""
        rnea = sym.rnea_with_wrenches(tuple(frames))
        generalized = rnea(q, v, a, *[weight * w for w in wrenches])
        scale = ca.DM(tau_scale)
        return ca.vertcat(
            generalized[:6] / weight,
            generalized[6:] / scale - tau,
        )

    def row_names(self, joint_names: Sequence[str]) -> list[str]:  # noqa: D102 (see DynamicsModel)
        return [f"dynamics {n}" for n in NEWTON_EULER_ROWS] + [f"dynamics joint {n}" for n in joint_names]
