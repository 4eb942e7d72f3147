"""Gaits from footstep sequences: a list of footsteps becomes phases and keyframes of a :class:`Problem`.

A :class:`Footstep` says which sole moves and where it lands on the ground z = 0: the foothold
``(x, y, yaw)`` (m, m, rad; the sole frame's origin in the world, its x axis at heading ``yaw``),
the durations of the double support before its lift-off and of its swing (each fixed, s, or
``(T_min, T_max)`` bounds of a free duration), and its swing height (m). :func:`add_gait` appends,
for every footstep in turn::

    double support ──► swing, first half ──► swing, second half      (then the next footstep)
    (both soles)       (the other sole)      (the other sole)

and a last double support, with these keyframes:

- at lift-off (the end of the double support): the CoM over the support sole, x and y within
  ``com_tolerance`` (m) of its foothold (``None``: no CoM keyframe);
- at mid-swing (the boundary of the two halves, so that it is a grid point whether the durations
  are fixed or free): the sole centre at the midpoint of its lift-off and landing footholds,
  ``height`` above the ground, within ``swing_tolerance`` (m);
- at touch-down (the end of the swing): the sole on its foothold, flat, at ``yaw``: the
  foothold of the stance it starts (:mod:`planner.schedule`);
- at the end, when the robot ends at rest: the CoM over the midpoint of the last two footholds,
  within ``com_tolerance``.

The swing halves share the swing's duration bounds (each gets half of them), so a free swing
may come out asymmetric. Generators give the usual patterns as footstep lists:
:func:`straight` (n steps of length l), :func:`turn` (in place by an angle) and :func:`arc`
(along a circle); :func:`walk` lays one of them out from the feet in ``problem.q0`` and adds it.
Footholds start from the robot's reference posture ``problem.q0``.

Footsteps here land on the ground; the terrain problems (stairs, ramps, stones) step from surface
to surface with ``problems/_terrain.py``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from planner.errors import ProblemError
from planner.kinematics import foothold_of, foothold_placement
from planner.problem import Keyframe, Phase, Problem

Duration = float | tuple[float, float]


@dataclass(frozen=True)
class Footstep:
    """One step: ``contact`` lifts off, swings ``height`` (m) above the ground at mid-swing and
    lands flat at the foothold ``(x, y, yaw)`` (m, m, rad, world).

    ``double_support`` is the duration of the double support before the lift-off and
    ``single_support`` that of the swing: fixed (s) or ``(T_min, T_max)`` bounds (s).
    """

    contact: str
    x: float
    y: float
    yaw: float = 0.0
    double_support: Duration = 0.4
    single_support: Duration = 0.8
    height: float = 0.05

    @property
    def foothold(self) -> np.ndarray:
        """``(x, y, yaw)`` in m, m, rad."""
        return np.array([self.x, self.y, self.yaw], dtype=float)


@dataclass(frozen=True)
class Step:
    """What :func:`add_gait` made of one footstep: its phases, keyframes and footholds."""

    footstep: Footstep
    support: str
    double: Phase
    swing: tuple[Phase, Phase]
    lift_off: np.ndarray  # (x, y, yaw) the swing sole leaves, m, m, rad
    keyframes: tuple[Keyframe, ...]


@dataclass(frozen=True)
class Gait:
    """The phases and keyframes :func:`add_gait` appended, step by step."""

    steps: tuple[Step, ...]
    settle: Phase
    start_footholds: dict[str, np.ndarray]  # contact -> (x, y, yaw) in q0
    keyframes: tuple[Keyframe, ...] = field(default_factory=tuple)  # after the steps (the end)

    def final_footholds(self) -> dict[str, np.ndarray]:
        """Foothold ``(x, y, yaw)`` of every contact at the end of the gait."""
        out = {c: f.copy() for c, f in self.start_footholds.items()}
        for step in self.steps:
            out[step.footstep.contact] = step.footstep.foothold
        return out

    def metadata(self) -> list[dict[str, object]]:
        """The footstep plan as plain data (for result files and the viewer): per step the
        contact, number (1-based), lift-off and landing footholds ``(x, y, yaw)`` and height."""
        return [
            {
                "step": i + 1,
                "contact": s.footstep.contact,
                "lift_off": [float(v) for v in s.lift_off],
                "landing": [float(v) for v in s.footstep.foothold],
                "height": float(s.footstep.height),
            }
            for i, s in enumerate(self.steps)
        ]


def start_footholds(problem: Problem, contacts: Sequence[str]) -> dict[str, np.ndarray]:
    """``(x, y, yaw)`` of each contact's sole in the problem's initial posture ``q0``."""
    model = problem.robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, problem.q0)
    return {
        c: foothold_of(data.oMf[problem.robot.frame_id(problem.robot.contacts[c].frame)]) for c in contacts
    }


def _halves(duration: Duration) -> Duration:
    """The duration (or bounds) of each half of a swing."""
    if isinstance(duration, tuple):
        return (duration[0] / 2, duration[1] / 2)
    return duration / 2


def add_gait(
    problem: Problem,
    footsteps: Sequence[Footstep],
    settle: Duration = 0.8,
    start_at_rest: bool = True,
    end_at_rest: bool = True,
    com_tolerance: float | None = 0.03,
    swing_tolerance: float = 0.01,
    knots_double: int | None = None,
    knots_swing: int | None = None,
) -> Gait:
    """Append the phases and keyframes of ``footsteps`` to ``problem`` (see the module docstring).

    Parameters
    ----------
    problem:
        A problem with no phase yet, whose robot has two feet (``robot.feet``); both start on
        the ground at their placement in ``problem.q0``.
    footsteps:
        The steps in order (at least one).
    settle:
        Duration of the last double support (s, or bounds).
    start_at_rest, end_at_rest:
        Zero velocity at the first / last point (set on the problem).
    com_tolerance:
        Half size (m) of the box, in x and y, around the support foothold where the CoM is at
        lift-off (and around the midpoint of the last footholds at the end, at rest); ``None``
        leaves the CoM free.
    swing_tolerance:
        Allowed error (m) of the mid-swing sole position.
    knots_double, knots_swing:
        Collocation intervals of each double support and of each swing (split between its halves,
        rounded up to an even number); defaults: half of ``problem.knots_per_phase`` (at least 2)
        and ``problem.knots_per_phase``.

    Raises
    ------
    ProblemError
        If the problem already has phases, the robot does not have two feet, the list is
        empty, a footstep names an unknown contact or has a negative height, or a knot count is
        not a positive integer.
    """
    if problem.phases:
        raise ProblemError(
            f"add_gait needs a problem without phases; it has {len(problem.phases)}",
            name="phases",
            value=len(problem.phases),
        )
    contacts = problem.robot.feet
    if len(contacts) != 2:
        raise ProblemError(
            f"a gait needs a robot with two feet; {problem.robot.name} has contacts {contacts}",
            name="contacts",
            value=contacts,
        )
    if isinstance(footsteps, Footstep) or not footsteps:
        raise ProblemError(
            "footsteps must be a non-empty list of Footstep", name="footsteps", value=footsteps
        )
    for i, step in enumerate(footsteps):
        if not isinstance(step, Footstep):
            raise ProblemError(
                f"footsteps[{i}] must be a Footstep, got {step!r}", name="footsteps", value=step
            )
        if step.contact not in contacts:
            raise ProblemError(
                f"footsteps[{i}].contact {step.contact!r} is not a contact of {problem.robot.name}"
                f" ({', '.join(contacts)})",
                name=f"footsteps[{i}].contact",
                value=step.contact,
            )
        if not (math.isfinite(step.height) and step.height >= 0):
            raise ProblemError(
                f"footsteps[{i}].height must be >= 0 (m), got {step.height!r}",
                name=f"footsteps[{i}].height",
                value=step.height,
            )
        if not all(math.isfinite(v) for v in (step.x, step.y, step.yaw)):
            raise ProblemError(
                f"footsteps[{i}] foothold must be finite, got {(step.x, step.y, step.yaw)}",
                name=f"footsteps[{i}]",
                value=(step.x, step.y, step.yaw),
            )
    default_double = max(2, problem.knots_per_phase // 2)
    n_double = problem._intervals("knots_double", default_double if knots_double is None else knots_double)
    n_swing = problem._intervals(
        "knots_swing", problem.knots_per_phase if knots_swing is None else knots_swing
    )
    n_half = (n_swing + n_swing % 2) // 2
    problem.start_at_rest = bool(start_at_rest)
    problem.end_at_rest = bool(end_at_rest)
    first = start_footholds(problem, contacts)
    where = {c: f.copy() for c, f in first.items()}
    steps = []
    for step in footsteps:
        support = next(c for c in contacts if c != step.contact)
        double = problem.phase(contacts, step.double_support, knots=n_double)
        halves = (
            problem.phase([support], _halves(step.single_support), knots=n_half),
            problem.phase([support], _halves(step.single_support), knots=n_half),
        )
        keyframes = []
        if com_tolerance is not None:
            s = where[support]
            keyframes.append(problem.keyframe(at=double.end, com=[s[0], s[1], None], tolerance=com_tolerance))
        lift_off, landing = where[step.contact], step.foothold
        middle = [(lift_off[0] + landing[0]) / 2, (lift_off[1] + landing[1]) / 2, step.height]
        keyframes.append(
            problem.keyframe(at=halves[0].end, frames={step.contact: middle}, tolerance=swing_tolerance)
        )
        keyframes.append(
            problem.keyframe(at=halves[1].end, frames={step.contact: foothold_placement(landing)})
        )
        steps.append(Step(step, support, double, halves, lift_off.copy(), tuple(keyframes)))
        where[step.contact] = landing
    last = problem.phase(contacts, settle, knots=max(n_double, 2))
    final = []
    if end_at_rest and com_tolerance is not None:
        a, b = (where[c] for c in contacts)
        middle = [(a[0] + b[0]) / 2, (a[1] + b[1]) / 2, None]
        final.append(problem.keyframe(at="end", com=middle, tolerance=com_tolerance))
    return Gait(tuple(steps), last, first, tuple(final))


def walk(
    problem: Problem,
    pattern: Callable[..., list[Footstep]],
    *args: Any,
    double: Duration,
    swing: Duration,
    height: float,
    start: Duration,
    settle: Duration,
) -> Gait:
    """:func:`add_gait` of the footsteps ``pattern(*args, half_width=, start=, ...)`` (:func:`straight`,
    :func:`turn`, :func:`arc`) laid out from the feet in ``problem.q0``: the centreline through the
    midpoint of the soles, half their distance apart (m); each double support lasts ``double``, each
    swing ``swing`` (s or bounds), the sole ``height`` (m) above the ground at mid-swing; the first
    double support lasts ``start`` and the last one ``settle``."""
    left, right = (start_footholds(problem, problem.robot.feet)[c] for c in problem.robot.feet)
    footsteps = pattern(
        *args,
        half_width=float(left[1] - right[1]) / 2,
        start=(float(left[0] + right[0]) / 2, float(left[1] + right[1]) / 2),
        double_support=double,
        single_support=swing,
        height=height,
    )
    footsteps[0] = dataclasses.replace(footsteps[0], double_support=start)
    return add_gait(problem, footsteps, settle=settle)


def _lateral(yaw: float) -> np.ndarray:
    """Unit vector (2,) to the left of heading ``yaw``."""
    return np.array([-math.sin(yaw), math.cos(yaw)])


def _on_centreline(
    poses: Sequence[tuple[float, float, float]],
    first: str,
    half_width: float,
    timing: dict[str, Duration],
) -> list[Footstep]:
    """Footsteps alternating from ``first`` (``"left_foot"`` or ``"right_foot"``), step i landing
    ``half_width`` (m) to its side of the centreline pose ``poses[i]`` ``(x, y, yaw)``."""
    if first not in ("left_foot", "right_foot"):
        raise ProblemError(
            f"first must be 'left_foot' or 'right_foot', got {first!r}", name="first", value=first
        )
    out = []
    foot = first
    for x, y, yaw in poses:
        side = 1.0 if foot == "left_foot" else -1.0
        px, py = np.array([x, y]) + side * half_width * _lateral(yaw)
        out.append(Footstep(foot, float(px), float(py), float(yaw), **timing))
        foot = "right_foot" if foot == "left_foot" else "left_foot"
    return out


def _count(name: str, value: int, minimum: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ProblemError(f"{name} must be an integer >= {minimum}, got {value!r}", name=name, value=value)
    return value


def straight(
    steps: int,
    length: float,
    half_width: float,
    first: str = "right_foot",
    start: tuple[float, float] = (0.0, 0.0),
    **timing: Duration,
) -> list[Footstep]:
    """``steps`` steps straight ahead along x, each landing ``length`` (m) ahead of the other sole
    (step ``i`` at ``x = start[0] + i * length``), the soles ``half_width`` (m) on each side of
    ``y = start[1]``; ``timing`` sets the :class:`Footstep` durations and height."""
    _count("steps", steps)
    x0, y0 = start
    return _on_centreline(
        [(x0 + i * length, y0, 0.0) for i in range(1, steps + 1)], first, half_width, timing
    )


def turn(
    angle: float,
    steps: int,
    half_width: float,
    start: tuple[float, float] = (0.0, 0.0),
    **timing: Duration,
) -> list[Footstep]:
    """Turn in place by ``angle`` (rad, positive to the left) in ``steps`` steps (even): pair ``j``
    turns both soles to heading ``angle * j / (steps / 2)`` about ``start`` (m), the sole on the
    side of the turn first, so the soles never differ by more than ``angle / (steps / 2)``."""
    _count("steps", steps, 2)
    if steps % 2:
        raise ProblemError(
            f"a turn in place takes an even number of steps, got {steps}", name="steps", value=steps
        )
    pairs = steps // 2
    x0, y0 = start
    poses = [(x0, y0, angle * (i // 2 + 1) / pairs) for i in range(steps)]
    return _on_centreline(poses, "left_foot" if angle >= 0 else "right_foot", half_width, timing)


def arc(
    radius: float,
    angle: float,
    steps: int,
    half_width: float,
    start: tuple[float, float] = (0.0, 0.0),
    **timing: Duration,
) -> list[Footstep]:
    """Walk along a circle of ``radius`` (m) through ``angle`` (rad, positive to the left) in
    ``steps`` steps: step ``i`` lands at arc angle ``angle * i / steps`` from ``start`` (m, heading
    along x), at its side of the centreline, heading along the tangent; the outer sole first."""
    _count("steps", steps)
    if not radius > 0:
        raise ProblemError(f"radius must be > 0 (m), got {radius!r}", name="radius", value=radius)
    x0, y0 = start
    sign = 1.0 if angle >= 0 else -1.0
    poses = []
    for i in range(1, steps + 1):
        phi = angle * i / steps
        poses.append((x0 + radius * math.sin(abs(phi)), y0 + sign * radius * (1 - math.cos(phi)), phi))
    return _on_centreline(poses, "right_foot" if angle >= 0 else "left_foot", half_width, timing)
