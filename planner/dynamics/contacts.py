"""How a contact's wrench is parametrized in the NLP: one class per contact model.

All models describe the same set of wrenches (Proposition 2 of Caron, Pham and
Nakamura): four corner forces in linearized friction pyramids, or one 6-D
wrench in the closed-form CWC. Decision variables are scaled by ``m g`` (a
variable value of 1 is a force of one body weight, or a torque of one body
weight times one metre).

* ``wrench`` (:class:`WrenchVariables`): ``z = w / (m g)`` (6 variables), 16 CWC rows ``U z <= 0``.
* ``corner_forces`` (:class:`CornerForces`): ``z = (w, f_1..f_4) / (m g)`` (18 variables),
  16 pyramid rows on the corner forces and 6 linear equalities ``w = G f`` lifting the net
  wrench into its own variables (the careful formulation: costs and dynamics see ``w``).
* ``corner_forces_naive`` (:class:`NaiveCornerForces`): ``z = (f_1..f_4) / (m g)``
  (12 variables), ``w = G f`` substituted wherever the wrench appears (denser Hessian).

``G`` (6 x 12) maps corner forces, expressed in the sole frame at the corners
``C1 = (X, Y), C2 = (X, -Y), C3 = (-X, -Y), C4 = (-X, Y)``, to the wrench at the
sole centre: ``w = sum_i (f_i, c_i x f_i)``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from typing import ClassVar

import casadi as ca
import numpy as np

from planner import checks
from planner.assembly import Constants
from planner.cwc import ContactWrenchCone
from planner.errors import ProblemError
from planner.wrench import skew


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


PYRAMID_ROW_NAMES = tuple(
    f"pyramid C{i} {edge}" for i in range(1, 5) for edge in ("+fx", "-fx", "+fy", "-fy")
)
"""Names of the 16 pyramid rows of the four corner forces (:func:`pyramid_rows` per corner)."""


@dataclass(frozen=True)
class ContactVariables(ABC):
    """Parametrization of one contact's wrench by scaled decision variables ``z``.

    Attributes
    ----------
    cone:
        The planning cone (its sizes and friction slope are used by every model).

    The rows are linear in the model's :meth:`matrices` (the cone's face matrix, the pyramid
    rows, the corner force map). The SX methods take them as ``m``: the SX matrices of
    :meth:`symbolic` (block parameters, so that another friction or cone scale builds the same
    function), or, by default, the numbers.
    """

    name: ClassVar[str]  # the contact model's name (a key of CONTACT_MODELS)
    size: ClassVar[int]  # number of variables z

    cone: ContactWrenchCone

    @property
    def model(self) -> str:
        """The contact model's name (:attr:`name`)."""
        return self.name

    @abstractmethod
    def matrices(self) -> dict[str, np.ndarray]:
        """The numeric matrices the rows are linear in, by name."""

    def symbolic(self, constants: Constants) -> Mapping[str, ca.SX]:
        """:meth:`matrices` as parameters of ``constants`` (their zeros structural), each when
        first used."""
        return constants.sparse_each(self.matrices())

    def _m(self, m: Mapping[str, ca.SX] | None) -> Mapping[str, ca.SX | ca.DM]:
        return m if m is not None else {name: ca.DM(value) for name, value in self.matrices().items()}

    def wrench(self, z: ca.SX, m: Mapping[str, ca.SX] | None = None) -> ca.SX:
        """Scaled wrench ``w / (m g)`` at the sole centre, in the sole frame."""
        return z[:6]

    @abstractmethod
    def inequalities(self, z: ca.SX, m: Mapping[str, ca.SX] | None = None) -> ca.SX:
        """Rows that must be ``<= 0``."""

    @abstractmethod
    def inequality_names(self) -> list[str]:
        """The name of each row of :meth:`inequalities`."""

    def kept_inequality_names(self) -> list[str]:
        """Names of the rows of :meth:`inequalities` the NLP keeps, the first ones (all of them)."""
        return self.inequality_names()

    def zero_columns(self) -> range:
        """The variables held at 0 by their bounds (none)."""
        return range(0)

    def equalities(self, z: ca.SX, m: Mapping[str, ca.SX] | None = None) -> ca.SX:
        """Rows that must be ``= 0`` (none)."""
        return ca.SX(0, 1)

    def equality_names(self) -> list[str]:
        """The name of each row of :meth:`equalities`."""
        return []

    @abstractmethod
    def guess(self, share: float) -> np.ndarray:
        """Scaled variables carrying ``share`` of the body weight straight up."""


class WrenchVariables(ContactVariables):
    """``z = w / (m g)``: the 6-D wrench, in the closed-form CWC (16 rows ``U z <= 0``).

    On a point contact the torque variables are held at 0 by their bounds and only the 4
    friction rows are kept: the other 12 CWC rows would be the pairs ``+-t <= 0``,
    degenerate constraints for the solver."""

    name = "wrench"
    size = 6

    def matrices(self) -> dict[str, np.ndarray]:
        """The cone's face matrix ``U``."""
        return {"U": self.cone.face_matrix()}

    def inequalities(self, z: ca.SX, m: Mapping[str, ca.SX] | None = None) -> ca.SX:  # noqa: D102
        return ca.mtimes(self._m(m)["U"], z)

    def inequality_names(self) -> list[str]:  # noqa: D102 (see ContactVariables)
        return [f"CWC {name}" for name in self.cone.row_names()]

    def kept_inequality_names(self) -> list[str]:  # noqa: D102 (see the class docstring)
        names = self.inequality_names()
        return names[:4] if self.cone.is_point else names

    def zero_columns(self) -> range:  # noqa: D102 (see the class docstring)
        return range(3, 6) if self.cone.is_point else range(0)

    def guess(self, share: float) -> np.ndarray:  # noqa: D102 (see ContactVariables)
        return np.array([0, 0, share, 0, 0, 0], float)


def _corner_matrices(cone: ContactWrenchCone) -> dict[str, np.ndarray]:
    """The 16 pyramid rows ``P`` (``P f <= 0``) of the four corner forces and their map ``G``."""
    return {"P": np.kron(np.eye(4), pyramid_rows(cone.friction_slope)), "G": corner_force_map(cone)}


class CornerForces(ContactVariables):
    """``z = (w, f_1..f_4) / (m g)``: the net wrench lifted into its own variables by the 6
    equalities ``w = G f``, the corner forces in their friction pyramids."""

    name = "corner_forces"
    size = 18

    def matrices(self) -> dict[str, np.ndarray]:
        """The pyramid rows ``P`` and the corner force map ``G``."""
        return _corner_matrices(self.cone)

    def inequalities(self, z: ca.SX, m: Mapping[str, ca.SX] | None = None) -> ca.SX:  # noqa: D102
        return ca.mtimes(self._m(m)["P"], z[6:])

    def inequality_names(self) -> list[str]:  # noqa: D102 (see ContactVariables)
        return list(PYRAMID_ROW_NAMES)

    def equalities(self, z: ca.SX, m: Mapping[str, ca.SX] | None = None) -> ca.SX:
        """The lifted net wrench: ``w - G f`` (6 rows)."""
        return z[:6] - ca.mtimes(self._m(m)["G"], z[6:])

    def equality_names(self) -> list[str]:  # noqa: D102 (see ContactVariables)
        return [f"net wrench lift row {r}" for r in range(6)]

    def guess(self, share: float) -> np.ndarray:  # noqa: D102 (see ContactVariables)
        return np.concatenate([[0, 0, share, 0, 0, 0], np.tile([0.0, 0.0, share / 4], 4)])


class NaiveCornerForces(ContactVariables):
    """``z = (f_1..f_4) / (m g)``: the corner forces in their friction pyramids, the wrench
    ``G z`` substituted wherever it appears."""

    name = "corner_forces_naive"
    size = 12

    def matrices(self) -> dict[str, np.ndarray]:
        """The pyramid rows ``P`` and the corner force map ``G``."""
        return _corner_matrices(self.cone)

    def wrench(self, z: ca.SX, m: Mapping[str, ca.SX] | None = None) -> ca.SX:  # noqa: D102
        return ca.mtimes(self._m(m)["G"], z)

    def inequalities(self, z: ca.SX, m: Mapping[str, ca.SX] | None = None) -> ca.SX:  # noqa: D102
        return ca.mtimes(self._m(m)["P"], z)

    def inequality_names(self) -> list[str]:  # noqa: D102 (see ContactVariables)
        return list(PYRAMID_ROW_NAMES)

    def guess(self, share: float) -> np.ndarray:  # noqa: D102 (see ContactVariables)
        return np.tile([0.0, 0.0, share / 4], 4)


CONTACT_MODELS: dict[str, type[ContactVariables]] = {
    model.name: model for model in (WrenchVariables, CornerForces, NaiveCornerForces)
}
"""The contact models by name (the values of ``Problem(contact_model=...)``)."""


def check_contact_model(name: str) -> str:
    """``name`` if it is a key of :data:`CONTACT_MODELS` (else a :class:`ProblemError` listing them)."""
    return checks.one_of("contact_model", name, CONTACT_MODELS, ProblemError)


def contact_variables(name: str, cone: ContactWrenchCone) -> ContactVariables:
    """The variables of contact model ``name`` (a key of :data:`CONTACT_MODELS`) for ``cone``."""
    return CONTACT_MODELS[check_contact_model(name)](cone)
