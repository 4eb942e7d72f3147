"""Centroidal dynamics with full kinematics: the six unactuated Newton–Euler rows.

The rate of centroidal momentum ``h_G = (p, L_G)`` (linear momentum, angular
momentum about the CoM ``c``, world-aligned axes) equals the sum of the contact
wrenches moved to the CoM plus gravity::

    d/dt p   = sum_i R_i f_i + m g
    d/dt L_G = sum_i (p_i - c) x (R_i f_i) + R_i tau_i

where contact ``i`` has its sole frame at ``(p_i, R_i)`` in the world and its
wrench ``(f_i, tau_i)`` in that frame at its origin. No joint torques appear:
any motion of the joints is allowed as long as these six rows hold.
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np

from planner.dynamics.model import NEWTON_EULER_ROWS, DynamicsModel
from planner.symbolic import SymbolicModel


class Centroidal(DynamicsModel):
    """The six Newton–Euler rows (see the module docstring); no torque variables."""

    name = "centroidal"
    torques = False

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
        """Residual (6,) of the centroidal equations, divided by the body weight ``m g``
        (``tau`` and ``tau_scale`` are not used)."""
        gravity = ca.DM(sym.model.gravity.linear)
        mass = sum(inertia.mass for inertia in sym.model.inertias)
        com = sym.com(q)
        force = mass * gravity / weight
        torque = ca.SX.zeros(3)
        for frame, w in zip(frames, wrenches, strict=True):
            position, rotation = sym.frame_placement(frame)(q)
            f_world = ca.mtimes(rotation, w[:3])
            force += f_world
            torque += ca.cross(position - com, f_world) + ca.mtimes(rotation, w[3:])
        return sym.centroidal_momentum_rate(q, v, a) / weight - ca.vertcat(force, torque)

    def row_names(self, joint_names: Sequence[str]) -> list[str]:  # noqa: D102 (see DynamicsModel)
        return [f"dynamics {n}" for n in NEWTON_EULER_ROWS]
