"""Constraint blocks each dynamics model adds at every point of the grid."""

from planner import checks
from planner.dynamics.centroidal import centroidal_residual
from planner.dynamics.contacts import CONTACT_MODELS, ContactVariables, check_contact_model
from planner.dynamics.whole_body import whole_body_residual
from planner.errors import ProblemError

DYNAMICS = ("centroidal", "full")


def check_dynamics(name: str) -> str:
    """``name`` if it is one of :data:`DYNAMICS`, else a :class:`ProblemError` listing them."""
    return checks.one_of("dynamics", name, DYNAMICS, ProblemError)


__all__ = [
    "CONTACT_MODELS",
    "DYNAMICS",
    "ContactVariables",
    "centroidal_residual",
    "check_contact_model",
    "check_dynamics",
    "whole_body_residual",
]
