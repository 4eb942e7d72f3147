"""Gaits from footstep sequences: a list of footsteps becomes phases and keyframes of a :class:`Problem`.

A :class:`Footstep` says which sole moves, onto which surface of the problem's environment
(:mod:`planner.environment`; ``"ground"`` by default) and where it lands there, the durations of
the double support before its lift-off and of its swing (each fixed, s, or ``(T_min, T_max)``
bounds of a free duration), and its swing height (m). Where it lands is either

- a **fixed foothold** ``(x, y, yaw)``: the sole centre is the point of the surface plane right
  above or below the world point ``(x, y)`` (m), and the sole's x axis has heading ``yaw`` (rad,
  about the world z axis): the level sole at that heading, tilted onto the surface by the
  smallest rotation that takes the world z axis to the surface normal. On the ground (and on any
  level surface) that is the foothold ``(x, y, yaw)`` on the plane; on a ramp rising along x,
  ``yaw = 0`` points the toes up the slope; or
- **anywhere** on the surface (``x = y = yaw = None``): the optimizer chooses the in-plane pose
  ``(x, y, yaw)`` in the surface frame, with the sole's four corners kept inside the rectangle.
  The surface centre then stands for the landing point in the keyframes below.

:func:`add_gait` appends, for every footstep in turn::

    double support ──► swing, first half ──► swing, second half      (then the next footstep)
    (both soles)       (the other sole)      (the other sole)

(or, with ``split_swing=False``, the swing as one phase) and a last double support, with these
keyframes:

- at lift-off (the end of the double support): the CoM over the support sole, x and y within
  ``com_tolerance`` (m) of its sole centre (``None``: no CoM keyframe);
- at mid-swing (the boundary of the two halves, so that it is a grid point whether the durations
  are fixed or free; the middle time of the one swing phase otherwise): the sole centre at the
  midpoint (x, y) of its lift-off and landing sole centres, within ``swing_tolerance`` (m); its
  swing phases have ``swing_height=height``, so that there the sole's corners are at least
  ``height`` above the planes of both surfaces (a lower bound, :mod:`planner.swing`);
- at touch-down (the end of the swing), for a fixed foothold: the sole on it, flat on the
  surface: the foothold of the stance it starts (:mod:`planner.schedule`);
- at the end, when the robot ends at rest: the CoM over the midpoint of the last two sole
  centres, within ``com_tolerance``.

The swing halves share the swing's duration bounds (each gets half of them), so a free swing
may come out asymmetric. Generators give the usual patterns on the ground as footstep lists:
:func:`straight` (n steps of length l), :func:`turn` (in place by an angle) and :func:`arc`
(along a circle); :func:`walk` lays one of them out from the feet in ``problem.q0`` and adds it.
Both feet start on the ground at their placement in ``problem.q0``; the terrain problems
(``stairs``, ``slope``, ``stepping_stones``) are footstep lists onto their
surfaces.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from planner import checks
from planner.environment import GROUND, Surface
from planner.errors import ContactError, ProblemError
from planner.kinematics import foothold_of, in_plane_pose
from planner.problem import Boundary, Keyframe, Phase, Problem

Duration = float | tuple[float, float]


@dataclass(frozen=True)
class Footstep:
    """One step: ``contact`` lifts off, swings at least ``height`` (m) above the surfaces of its
    lift-off and landing at mid-swing (its corners, :mod:`planner.swing`) and lands flat on
    ``surface`` (a name in the problem's environment, the ground by default): at the fixed
    foothold ``(x, y, yaw)`` (world m, m, rad, ``yaw`` 0 when ``None``; the sole centre on the
    surface plane above ``(x, y)``, see the module docstring), or anywhere on the surface when
    ``x``, ``y`` and ``yaw`` are all ``None``.

    ``double_support`` is the duration of the double support before the lift-off and
    ``single_support`` that of the swing: fixed (s) or ``(T_min, T_max)`` bounds (s).
    """

    contact: str
    x: float | None = None
    y: float | None = None
    yaw: float | None = None
    double_support: Duration = 0.4
    single_support: Duration = 0.8
    height: float = 0.05
    surface: str = GROUND

    @property
    def anywhere(self) -> bool:
        """Whether the optimizer chooses the foothold on the surface (no x, y, yaw given)."""
        return self.x is None and self.y is None and self.yaw is None

    @property
    def foothold(self) -> np.ndarray:
        """``(x, y, yaw)`` in m, m, rad (world; yaw 0 when not given); NaN for a foothold anywhere."""
        if self.anywhere:
            return np.full(3, np.nan)
        return np.array([self.x, self.y, 0.0 if self.yaw is None else self.yaw], dtype=float)


@dataclass(frozen=True)
class Foothold:
    """Where a sole is between swings: on ``surface``, its centre at ``position`` (3,) (world, m;
    the surface centre when the optimizer chooses it) with heading ``yaw`` (rad; ``None`` when the
    optimizer chooses it)."""

    surface: str
    position: np.ndarray
    yaw: float | None


@dataclass(frozen=True)
class Step:
    """What :func:`add_gait` made of one footstep: its phases, keyframes and footholds."""

    footstep: Footstep
    support: str
    double: Phase
    swing: tuple[Phase, ...]  # the two halves, or the one swing phase (split_swing=False)
    lift_off: Foothold
    landing: Foothold
    keyframes: tuple[Keyframe, ...]


@dataclass(frozen=True)
class Gait:
    """The phases and keyframes :func:`add_gait` appended, step by step."""

    steps: tuple[Step, ...]
    settle: Phase
    start_footholds: dict[str, Foothold]  # contact -> its foothold on the ground in q0
    keyframes: tuple[Keyframe, ...] = field(default_factory=tuple)  # after the steps (the end)


def start_footholds(problem: Problem, contacts: Sequence[str]) -> dict[str, np.ndarray]:
    """``(x, y, yaw)`` of each contact's sole in the problem's initial posture ``q0``."""
    model = problem.robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, problem.q0)
    return {
        c: foothold_of(data.oMf[problem.robot.frame_id(problem.robot.contacts[c].frame)]) for c in contacts
    }


def on_plane(surface: Surface, x: float, y: float) -> np.ndarray:
    """The point (3,) of the surface's plane right above or below the world point ``(x, y)`` (m)."""
    n, c = surface.normal, surface.translation
    return np.array([x, y, c[2] - (n[0] * (x - c[0]) + n[1] * (y - c[1])) / n[2]])


def tilted(surface: Surface, yaw: float) -> np.ndarray:
    """Rotation (3, 3) of a sole at heading ``yaw`` (rad) on ``surface``: ``R_z(yaw)`` turned by
    the smallest rotation taking the world z axis to the surface normal (Rodrigues; the identity
    on level surfaces). The surface must not face down."""
    v = np.cross([0.0, 0.0, 1.0], surface.normal)
    skew = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    tilt = np.eye(3) + skew + skew @ skew / (1.0 + surface.normal[2])
    return tilt @ pin.rpy.rpyToMatrix(0.0, 0.0, yaw)


def _halves(duration: Duration) -> Duration:
    """The duration (or bounds) of each half of a swing."""
    if isinstance(duration, tuple):
        return (duration[0] / 2, duration[1] / 2)
    return duration / 2


def _landing(problem: Problem, i: int, step: Footstep) -> Foothold:
    """The foothold of footstep ``i`` on its surface, checked (named errors, see :func:`add_gait`)."""
    try:
        problem._check_stance(step.contact, step.surface)
    except ContactError as exc:
        raise ContactError(
            f"footsteps[{i}].surface: {exc}", name=f"footsteps[{i}].surface", value=step.surface
        ) from exc
    surface = problem.environment.surface(step.surface)
    if step.anywhere:
        if step.surface == GROUND:
            raise ProblemError(
                f"footsteps[{i}] lands anywhere on the ground: give its foothold x, y (the ground "
                "has no centre near the robot to stand for it in the keyframes)",
                name=f"footsteps[{i}]",
                value=None,
            )
        return Foothold(step.surface, surface.translation.copy(), None)
    finite = checks.is_finite_number
    if not (finite(step.x) and finite(step.y) and (step.yaw is None or finite(step.yaw))):
        raise ProblemError(
            f"footsteps[{i}] foothold (x, y, yaw) must be finite numbers (all None: anywhere on "
            f"{step.surface!r}), got {(step.x, step.y, step.yaw)}",
            name=f"footsteps[{i}]",
            value=(step.x, step.y, step.yaw),
        )
    position = on_plane(surface, float(step.x), float(step.y))
    yaw = float(step.foothold[2])
    pose, _ = in_plane_pose(surface, pin.SE3(tilted(surface, yaw), position))
    sole = problem.robot.contacts[step.contact]
    if abs(pose[0]) > surface.half_length or abs(pose[1]) > surface.half_width:
        raise ProblemError(
            f"footsteps[{i}] at (x, y) = ({step.x}, {step.y}) lands off surface {step.surface!r}: its "
            f"sole centre is at ({pose[0]:.4f}, {pose[1]:.4f}) m in the surface frame, the rectangle "
            f"is {surface.half_length:g} x {surface.half_width:g} m (half sizes)",
            name=f"footsteps[{i}]",
            value=(step.x, step.y, step.yaw),
        )
    margins = problem.environment.corners_rows(surface, sole.half_length, sole.half_width).margins(*pose)
    if margins.min() < -1e-6:
        raise ProblemError(
            f"footsteps[{i}] at (x, y, yaw) = ({step.x}, {step.y}, {yaw}) on surface {step.surface!r}: "
            f"the sole has a corner outside it (worst by {-margins.min():.4f} m)",
            name=f"footsteps[{i}]",
            value=(step.x, step.y, step.yaw),
        )
    return Foothold(step.surface, position, yaw)


def _check(problem: Problem, footsteps: Sequence[Footstep], split_swing: bool) -> list[Foothold]:
    """The landing footholds of ``footsteps``, after every check of :func:`add_gait`."""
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
    landings = []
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
        checks.non_negative(f"footsteps[{i}].height", step.height, ProblemError, note="m")
        if not split_swing:
            for key in ("double_support", "single_support"):
                if isinstance(getattr(step, key), (tuple, list)):
                    raise ProblemError(
                        f"footsteps[{i}].{key} is free {getattr(step, key)!r}: a swing in one phase "
                        "(split_swing=False) needs fixed durations to time its mid-swing keyframe",
                        name=f"footsteps[{i}].{key}",
                        value=getattr(step, key),
                    )
        landings.append(_landing(problem, i, step))
    return landings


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
    split_swing: bool = True,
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
        Half size (m) of the box, in x and y, around the support sole centre where the CoM is at
        lift-off (and around the midpoint of the last sole centres at the end, at rest); ``None``
        leaves the CoM free.
    swing_tolerance:
        Allowed error (m) of the mid-swing sole position.
    knots_double, knots_swing:
        Collocation intervals of each double support and of each swing (split between its halves,
        rounded up to an even number); defaults: half of ``problem.intervals_per_phase`` (at least 2)
        and ``problem.intervals_per_phase``.
    split_swing:
        Each swing as two phases, the mid-swing keyframe at their boundary (fixed or free
        durations); ``False``: one phase, the keyframe at its middle time (fixed durations only).

    Raises
    ------
    ProblemError
        Before any phase is added: if the problem already has phases, the robot does not have
        two feet, the list is empty, a footstep names an unknown contact, has a negative
        height, a foothold that is not finite, off its surface or with a sole corner outside
        it, lands anywhere on the ground, or has a free duration with ``split_swing=False``,
        or a knot count is not a positive integer.
    ContactError
        Naming ``footsteps[i].surface``: an unknown surface, one the sole cannot fit on in any
        pose, or one a foot cannot stand on (a ceiling, a wall, a slope steeper than its
        friction angle: :func:`planner.environment.check_support`).
    """
    landings = _check(problem, footsteps, split_swing)
    contacts = problem.robot.feet
    default_double = max(2, problem.intervals_per_phase // 2)
    n_double = checks.integer(
        "knots_double", default_double if knots_double is None else knots_double, ProblemError, 1
    )
    n_swing = checks.integer(
        "knots_swing", problem.intervals_per_phase if knots_swing is None else knots_swing, ProblemError, 1
    )
    n_swing += n_swing % 2
    problem.start_at_rest = bool(start_at_rest)
    problem.end_at_rest = bool(end_at_rest)
    first = {
        c: Foothold(GROUND, on_plane(problem.environment.surface(GROUND), f[0], f[1]), float(f[2]))
        for c, f in start_footholds(problem, contacts).items()
    }
    where = dict(first)
    steps = []
    for step, landing in zip(footsteps, landings, strict=True):
        support = next(c for c in contacts if c != step.contact)
        stances = {c: where[c].surface for c in contacts}
        double = problem.phase(stances, step.double_support, intervals=n_double)
        stays = {support: where[support].surface}
        if split_swing:
            swing = tuple(
                problem.phase(
                    stays, _halves(step.single_support), intervals=n_swing // 2, swing_height=step.height
                )
                for _ in "12"
            )
            middle_at: float | Boundary = swing[0].end
        else:
            middle_at = sum(ph.duration for ph in problem.phases) + step.single_support / 2
            swing = (problem.phase(stays, step.single_support, intervals=n_swing, swing_height=step.height),)
        keyframes = []
        if com_tolerance is not None:
            s = where[support].position
            keyframes.append(problem.keyframe(at=double.end, com=[s[0], s[1], None], tolerance=com_tolerance))
        lift_off = where[step.contact]
        a, b = lift_off.position, landing.position
        middle = [(a[0] + b[0]) / 2, (a[1] + b[1]) / 2, None]  # the height: the swing's (planner.swing)
        keyframes.append(
            problem.keyframe(at=middle_at, frames={step.contact: middle}, tolerance=swing_tolerance)
        )
        if landing.yaw is not None:
            surface = problem.environment.surface(landing.surface)
            target = pin.SE3(tilted(surface, landing.yaw), landing.position)
            keyframes.append(problem.keyframe(at=swing[-1].end, frames={step.contact: target}))
        steps.append(Step(step, support, double, swing, lift_off, landing, tuple(keyframes)))
        where[step.contact] = landing
    last = problem.phase({c: where[c].surface for c in contacts}, settle, intervals=max(n_double, 2))
    final = []
    if end_at_rest and com_tolerance is not None:
        a, b = (where[c].position for c in contacts)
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
    steps = checks.integer("steps", steps, ProblemError, 1)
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
    angle = checks.finite("angle", angle, ProblemError, note="rad")
    steps = checks.integer("steps", steps, ProblemError, 2)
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
    steps = checks.integer("steps", steps, ProblemError, 1)
    radius = checks.positive("radius", radius, ProblemError, note="m")
    angle = checks.finite("angle", angle, ProblemError, note="rad")
    x0, y0 = start
    sign = 1.0 if angle >= 0 else -1.0
    poses = []
    for i in range(1, steps + 1):
        phi = angle * i / steps
        poses.append((x0 + radius * math.sin(abs(phi)), y0 + sign * radius * (1 - math.cos(phi)), phi))
    return _on_centreline(poses, "right_foot" if angle >= 0 else "left_foot", half_width, timing)
