"""Footsteps from surface to surface (stairs, ramps, stepping stones) as phases and keyframes.

A :class:`Foothold` says which foot lands on which surface of the problem's environment,
where (the world position of the sole centre, m, on the surface's plane) or anywhere on it
(``None``: the optimizer chooses x, y and yaw in the surface frame, the sole's corners kept
inside the rectangle). :func:`add_footsteps` appends double support, then per footstep a
swing of the foot and a double support, with the CoM over the foot that stays before each
swing and over the midpoint of the feet at the end.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from planner.environment import GROUND
from planner.problem import Phase, Problem

FEET = ("left_foot", "right_foot")


@dataclass(frozen=True)
class Foothold:
    """A foot (``left_foot`` / ``right_foot``) landing on ``surface``: at the world sole centre
    ``position`` (m), or anywhere on it (``None``)."""

    contact: str
    surface: str
    position: Sequence[float] | None = None


def add_footsteps(
    problem: Problem,
    start: dict[str, np.ndarray],
    steps: Sequence[Foothold],
    support: float,
    swing: float,
    clearance: float,
    knots: int,
) -> list[Phase]:
    """Phases and keyframes of ``steps`` from the feet's world sole centres ``start`` (m, on the ground).

    ``support`` and ``swing`` are the phase durations (s); ``clearance`` (m) is the sole height
    at mid-swing above the higher of the two surfaces (keyframe, 2 cm tolerance); swings get
    ``knots`` rounded up to an even number so mid-swing is a grid point. Returns the phases.
    """
    where = {c: GROUND for c in FEET}
    at = {c: np.asarray(start[c], float) for c in FEET}
    phases = [problem.phase(dict(where), support, knots=knots)]
    t = support
    for step in steps:
        stays = next(c for c in FEET if c != step.contact)
        problem.keyframe(at=phases[-1].end, com=[*at[stays][:2], None], tolerance=0.02)
        phases.append(problem.phase({stays: where[stays]}, swing, knots=knots + knots % 2))
        surface = problem.environment.surface(step.surface)
        landing = surface.translation if step.position is None else np.asarray(step.position, float)
        top = max(at[step.contact][2], landing[2]) + clearance
        midswing = [*(at[step.contact][:2] + landing[:2]) / 2, top]
        problem.keyframe(at=t + swing / 2, frames={step.contact: midswing}, tolerance=0.02)
        if step.position is not None:
            problem.keyframe(at=phases[-1].end, frames={step.contact: landing})
        t += swing + support
        where[step.contact], at[step.contact] = step.surface, landing
        phases.append(problem.phase(dict(where), support, knots=knots))
    middle = (at["left_foot"] + at["right_foot"]) / 2
    problem.keyframe(at="end", com=[*middle[:2], None], tolerance=0.02)
    return phases
