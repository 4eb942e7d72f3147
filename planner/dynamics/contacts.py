"""How a contact's wrench is parametrized in the NLP.

All models describe the same set of wrenches (Proposition 2 of Caron, Pham and
Nakamura): four corner forces in linearized friction pyramids, or one 6-D
wrench in the closed-form CWC. Decision variables are scaled by ``m g`` (a
variable value of 1 is a force of one body weight, or a torque of one body
weight times one metre).

* ``wrench``: ``z = w / (m g)`` (6 variables), 16 CWC rows ``U z <= 0``.
* ``corner_forces``: ``z = (w, f_1..f_4) / (m g)`` (18 variables), 16 pyramid rows
  on the corner forces and 6 linear equalities ``w = G f`` lifting the net wrench
  into its own variables (the careful formulation: costs and dynamics see ``w``).
* ``corner_forces_naive``: ``z = (f_1..f_4) / (m g)`` (12 variables), ``w = G f``
  substituted wherever the wrench appears (denser Hessian).

``G`` (6 x 12) maps corner forces, expressed in the sole frame at the corners
``C1 = (X, Y), C2 = (X, -Y), C3 = (-X, -Y), C4 = (-X, Y)``, to the wrench at the
sole centre: ``w = sum_i (f_i, c_i x f_i)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from planner import checks
from planner.cwc import ContactWrenchCone, skew
from planner.errors import ProblemError

CONTACT_MODELS = ("wrench", "corner_forces", "corner_forces_naive")


def check_contact_model(name: str) -> str:
    """``name`` if it is one of :data:`CONTACT_MODELS`, else a :class:`ProblemError` listing them."""
    return checks.one_of("contact_model", name, CONTACT_MODELS, ProblemError)


def corner_force_map(cone: ContactWrenchCone) -> np.ndarray:
    """``G`` (6 x 12): corner forces (f_1..f_4 stacked) to the wrench at the sole centre."""
    x, y = cone.half_length, cone.half_width
    corners = [(x, y), (x, -y), (-x, -y), (-x, y)]
    return np.hstack([np.vstack([np.eye(3), skew(np.array([cx, cy, 0.0]))]) for cx, cy in corners])


def pyramid_rows(slope: float) -> np.ndarray:
    """(4, 3) rows ``P`` with ``P f <= 0`` iff ``|fx|, |fy| <= slope fz``."""
    return np.array(
        [[1.0, 0.0, -slope], [-1.0, 0.0, -slope], [0.0, 1.0, -slope], [0.0, -1.0, -slope]]
    )


@dataclass(frozen=True)
class ContactVariables:
    """Parametrization of one contact's wrench by scaled decision variables ``z``.

    Attributes
    ----------
    model:
        One of :data:`CONTACT_MODELS`.
    cone:
        The planning cone (its sizes and friction slope are used by every model).
    """

    model: str
    cone: ContactWrenchCone

    @property
    def size(self) -> int:
        return {"wrench": 6, "corner_forces": 18, "corner_forces_naive": 12}[self.model]

    def wrench(self, z: ca.SX) -> ca.SX:
        """Scaled wrench ``w / (m g)`` at the sole centre, in the sole frame."""
        if self.model == "corner_forces_naive":
            return ca.mtimes(ca.DM(corner_force_map(self.cone)), z)
        return z[:6]

    def inequalities(self, z: ca.SX) -> ca.SX:
        """Rows that must be ``<= 0``: the CWC (wrench) or the corner pyramids."""
        if self.model == "wrench":
            return self.cone.rows(z)
        forces = z[6:] if self.model == "corner_forces" else z
        p = ca.DM(np.kron(np.eye(4), pyramid_rows(self.cone.friction_slope)))
        return ca.mtimes(p, forces)

    def inequality_names(self) -> list[str]:
        if self.model == "wrench":
            return [f"CWC {name}" for name in self.cone.row_names()]
        return [
            f"pyramid C{i} {edge}" for i in range(1, 5) for edge in ("+fx", "-fx", "+fy", "-fy")
        ]

    def equalities(self, z: ca.SX) -> ca.SX:
        """Rows that must be ``= 0`` (the lifted net wrench of ``corner_forces``)."""
        if self.model != "corner_forces":
            return ca.SX(0, 1)
        return z[:6] - ca.mtimes(ca.DM(corner_force_map(self.cone)), z[6:])

    def guess(self, share: float) -> np.ndarray:
        """Scaled variables carrying ``share`` of the body weight straight up."""
        if self.model == "wrench":
            return np.array([0, 0, share, 0, 0, 0], float)
        corners = np.tile([0.0, 0.0, share / 4], 4)
        if self.model == "corner_forces_naive":
            return corners
        return np.concatenate([[0, 0, share, 0, 0, 0], corners])
