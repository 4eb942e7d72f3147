"""cwc-planner: whole-body motion planning with the closed-form Contact Wrench Cone.

>>> from planner import Problem, ContactWrenchCone, Solution
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from planner.contact import ContactSurface
    from planner.cwc import ContactWrenchCone
    from planner.problem import Boundary, Keyframe, Phase, Problem
    from planner.trajectory import Solution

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
    "Solution": "planner.trajectory",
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
]
