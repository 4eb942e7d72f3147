"""cwc-planner: whole-body motion planning with the closed-form Contact Wrench Cone.

>>> from planner import Problem, ContactWrenchCone, Solution
"""

from planner.contact import ContactSurface
from planner.cwc import ContactWrenchCone
from planner.problem import Boundary, Keyframe, Phase, Problem
from planner.trajectory import Solution

__version__ = "0.1.0"

__all__ = [
    "Boundary",
    "ContactSurface",
    "ContactWrenchCone",
    "Keyframe",
    "Phase",
    "Problem",
    "Solution",
]
