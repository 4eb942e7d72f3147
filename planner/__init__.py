"""cwc-planner: whole-body motion planning with the closed-form Contact Wrench Cone.

>>> from planner import Problem, ContactWrenchCone, Solution
>>> import planner
>>> planner.solve, planner.verify  # doctest: +SKIP

The package's names are those of its stages (see ``docs/architecture.md``); ``solve``,
``verify``, ``transcribe`` and ``initial_guess`` come from :mod:`planner.api`, the top.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from planner.api import initial_guess, solve, transcribe, verify
    from planner.contact import ContactSurface
    from planner.cwc import ContactWrenchCone
    from planner.problem import Boundary, Keyframe, Phase, Problem
    from planner.solution import Solution

__version__ = "0.1.0"

# imported on first use, so that ``planner`` (the CLI) starts without loading CasADi and
# pinocchio: its first line appears at once
_HOME = {
    "Boundary": "planner.problem",
    "ContactSurface": "planner.contact",
    "ContactWrenchCone": "planner.cwc",
    "Keyframe": "planner.problem",
    "Phase": "planner.problem",
    "Problem": "planner.problem",
    "Solution": "planner.solution",
    "initial_guess": "planner.api",
    "solve": "planner.api",
    "transcribe": "planner.api",
    "verify": "planner.api",
}


def __getattr__(name: str) -> Any:
    if name in _HOME:
        return getattr(importlib.import_module(_HOME[name]), name)
    raise AttributeError(f"module 'planner' has no attribute {name!r}")

__all__ = [
    "Boundary",
    "ContactSurface",
    "ContactWrenchCone",
    "Keyframe",
    "Phase",
    "Problem",
    "Solution",
    "initial_guess",
    "solve",
    "transcribe",
    "verify",
]
