"""The models of the NLP's per-point rows: dynamics models and contact models, by name.

``Problem(dynamics=..., contact_model=...)`` takes the names; :data:`DYNAMICS` and
:data:`CONTACT_MODELS` map them to the objects (a dynamics model) and classes (a contact
model, instantiated with a contact's cone) the NLP asks for rows.
"""

from planner import checks
from planner.dynamics.centroidal import Centroidal
from planner.dynamics.contacts import (
    CONTACT_MODELS,
    ContactVariables,
    CornerForces,
    NaiveCornerForces,
    WrenchVariables,
    check_contact_model,
    contact_variables,
)
from planner.dynamics.model import DynamicsModel
from planner.dynamics.whole_body import FullDynamics
from planner.errors import ProblemError

DYNAMICS: dict[str, DynamicsModel] = {model.name: model for model in (Centroidal(), FullDynamics())}
"""The dynamics models by name (the values of ``Problem(dynamics=...)``)."""


def check_dynamics(name: str) -> str:
    """``name`` if it is a key of :data:`DYNAMICS` (else a :class:`ProblemError` listing them)."""
    return checks.one_of("dynamics", name, DYNAMICS, ProblemError)


def dynamics_named(name: str) -> DynamicsModel:
    """The dynamics model called ``name`` (a key of :data:`DYNAMICS`)."""
    return DYNAMICS[check_dynamics(name)]


__all__ = [
    "CONTACT_MODELS",
    "DYNAMICS",
    "Centroidal",
    "ContactVariables",
    "CornerForces",
    "DynamicsModel",
    "FullDynamics",
    "NaiveCornerForces",
    "WrenchVariables",
    "check_contact_model",
    "check_dynamics",
    "contact_variables",
    "dynamics_named",
]
