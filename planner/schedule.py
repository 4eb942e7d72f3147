"""The contact schedule of a problem on its collocation grid, before any NLP.

The horizon is a sequence of phases, phase ``p`` of duration ``T_p`` cut into
``N_p`` equal intervals of length ``h_p = T_p / N_p``. Decision variables live at
*points*: the knots (phase boundaries are shared by the two phases) and, for
Hermite–Simpson, the interval midpoints too (:class:`TimeGrid`).

On that grid, :func:`schedule` works out which contact is on the ground at each
point (``active``: the union at a phase boundary), which carries load (``loaded``:
not where it is made or broken), the stances (a contact continuously on the ground)
and their footholds, and the grid point of every keyframe; it refuses schedules
where nothing carries the robot.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from planner.contact import loaded_points
from planner.environment import GROUND
from planner.errors import ProblemError
from planner.kinematics import in_plane_pose
from planner.problem import Boundary, Keyframe, Problem
from planner.schemes import Scheme


@dataclass(frozen=True)
class TimeGrid:
    """Points of a multi-phase collocation grid.

    Attributes
    ----------
    scheme:
        The collocation :class:`~planner.schemes.Scheme`.
    intervals_per_phase:
        ``N_p`` for each phase.
    """

    scheme: Scheme
    intervals_per_phase: tuple[int, ...]

    @property
    def points_per_interval(self) -> int:
        """Points added by one interval (1, or 2 with its midpoint)."""
        return self.scheme.points_per_interval

    @property
    def n_phases(self) -> int:
        return len(self.intervals_per_phase)

    @property
    def n_intervals(self) -> int:
        return sum(self.intervals_per_phase)

    @property
    def n_points(self) -> int:
        return self.n_intervals * self.points_per_interval + 1

    def phase_start_point(self, phase: int) -> int:
        """Index of the first point of a phase (``phase = n_phases`` gives the last point)."""
        return sum(self.intervals_per_phase[:phase]) * self.points_per_interval

    def interval_phase(self) -> np.ndarray:
        """Phase index of every interval, (n_intervals,)."""
        return np.repeat(np.arange(self.n_phases), self.intervals_per_phase)

    def interval_points(self) -> np.ndarray:
        """(n_intervals, 2 or 3) point indices: left, [midpoint,] right."""
        s = self.points_per_interval
        left = np.arange(self.n_intervals) * s
        return np.stack([left + j for j in range(s + 1)], axis=1)

    def point_phases(self) -> list[tuple[int, ...]]:
        """Phases each point belongs to (two at an inner phase boundary)."""
        phases: list[list[int]] = [[] for _ in range(self.n_points)]
        for p in range(self.n_phases):
            for k in range(self.phase_start_point(p), self.phase_start_point(p + 1) + 1):
                phases[k].append(p)
        return [tuple(ps) for ps in phases]

    def times_matrix(self) -> np.ndarray:
        """(n_phases, n_points) matrix ``M`` with point times ``t = durations @ M``."""
        k = np.arange(self.n_points)
        m = np.zeros((self.n_phases, self.n_points))
        for p, n in enumerate(self.intervals_per_phase):
            span = n * self.points_per_interval
            m[p] = np.clip((k - self.phase_start_point(p)) / span, 0.0, 1.0)
        return m

    def quadrature_matrix(self) -> np.ndarray:
        """(n_phases, n_points) matrix ``W``: ``integral of L dt ~ (durations @ W) . L``.

        The scheme's rule on every interval: trapezoidal weights ``h/2`` at both ends,
        Simpson weights ``h/6, 4h/6, h/6`` with midpoints.
        """
        w = np.zeros((self.n_phases, self.n_points))
        for p, points in zip(self.interval_phase(), self.interval_points(), strict=True):
            n = self.intervals_per_phase[p]
            for weight, k in zip(self.scheme.quadrature, points, strict=True):
                w[p, k] += weight / n
        return w

    def times(self, durations: np.ndarray) -> np.ndarray:
        """Point times (n_points,), s, for given phase durations."""
        return np.asarray(durations, float) @ self.times_matrix()


@dataclass(frozen=True)
class Stance:
    """A contact continuously on the surface named ``surface`` from point ``first`` to ``last``.

    ``placement`` is its in-plane pose (x, y, yaw) in the surface frame (m, m, rad) when
    fixed, None when free (:mod:`planner.environment`).
    """

    contact: str
    first: int
    last: int
    placement: np.ndarray | None
    surface: str = GROUND


@dataclass(frozen=True)
class Schedule:
    """Where and when each contact is on the ground, on the problem's grid.

    Attributes
    ----------
    grid:
        The collocation grid.
    contacts:
        Contacts used by any phase, in the robot's order.
    active, loaded:
        (n_contacts, n_points) bool: on the ground (the union at phase boundaries), and
        carrying load (active, but not where the contact is made or broken).
    keyframes, keyframe_points:
        The keyframes (with the start posture when the problem holds it, and postures
        reduced to the joints the supporting soles leave free) and their grid points.
    stances:
        Every stance, contact by contact in time order.
    """

    grid: TimeGrid
    contacts: list[str]
    active: np.ndarray
    loaded: np.ndarray
    keyframes: list[Keyframe]
    keyframe_points: list[int]
    stances: list[Stance]

    def stance_at(self, contact: str, k: int) -> int:
        """Stance of a contact at point k (its first stance where it is off the ground)."""
        own = [j for j, s in enumerate(self.stances) if s.contact == contact]
        for j in own:
            if self.stances[j].first <= k <= self.stances[j].last:
                return j
        return own[0] if own else 0


def resolve_point(problem: Problem, grid: TimeGrid, at: float | str | Boundary) -> int:
    """Grid point of a keyframe time: a phase boundary, ``"start"``/``"end"`` or a time (s).

    A time must fall on a grid point (within 1e-9 s) of phases of fixed duration.

    Raises
    ------
    ProblemError
        If the time is outside the horizon, not on a grid point, or after a phase
        of free duration (use a phase boundary there).
    """
    if at == "start":
        return 0
    if at == "end":
        return grid.n_points - 1
    if isinstance(at, Boundary):
        if not 0 <= at.phase < grid.n_phases:
            raise ProblemError(
                f"keyframe at the {at}: the problem has {grid.n_phases} phases", name="at", value=at
            )
        return grid.phase_start_point(at.phase + (at.side == "end"))
    times = grid.times(problem.duration_guesses())
    if at > times[-1] + 1e-9:
        raise ProblemError(
            f"keyframe at t = {at} s is after the end of the horizon ({times[-1]:.3f} s)", name="at", value=at
        )
    k = int(np.argmin(np.abs(times - at)))
    if abs(times[k] - at) > 1e-9:
        raise ProblemError(
            f"keyframe at t = {at} s is not on a grid point (nearest {times[k]:.4f} s); "
            "use a phase boundary or change the knots",
            name="at",
            value=at,
        )
    phases_before = [p for p in range(grid.n_phases) if grid.phase_start_point(p) < k]
    if any(problem.phases[p].free for p in phases_before):
        raise ProblemError(
            f"keyframe at t = {at} s lies after a phase of free duration; give it as a phase boundary",
            name="at",
            value=at,
        )
    return k


def schedule(problem: Problem) -> Schedule:
    """The contact schedule of ``problem`` (see the module docstring).

    Raises
    ------
    ProblemError
        If the problem has no phase or no contact in any phase, a keyframe is misplaced, a
        foothold is off the ground, or lift-off and touch-down leave nothing to carry the robot.
    """
    if not problem.phases:
        raise ProblemError("the problem has no phase: add one with Problem.phase()", name="phases", value=0)
    grid = TimeGrid(problem.scheme, tuple(ph.intervals for ph in problem.phases))
    contacts = problem.contacts
    if not contacts:
        raise ProblemError(
            "no phase has a contact: nothing ever supports the robot (flight phases go between "
            "phases with contacts)",
            name="contacts",
            value=[],
        )
    phases = grid.point_phases()
    active = np.array(
        [[any(c in problem.phases[p].contacts for p in ps) for ps in phases] for c in contacts],
        dtype=bool,
    ).reshape(len(contacts), grid.n_points)
    loaded = loaded_points(active)
    keyframes = list(problem.keyframes)
    points = [resolve_point(problem, grid, kf.at) for kf in keyframes]
    posed_at_start = any(kf.posture for kf, k in zip(keyframes, points, strict=True) if k == 0)
    if problem.start_posture and not posed_at_start:
        keyframes.append(Keyframe("start", problem.joint_posture(problem.q0)))
        points.append(0)
    keyframes = [
        dataclasses.replace(kf, posture=_independent_posture(problem, contacts, active, kf.posture, k))
        for kf, k in zip(keyframes, points, strict=True)
    ]
    stances = _stances(problem, contacts, active, keyframes, points)
    result = Schedule(grid, contacts, active, loaded, keyframes, points, stances)
    _check_support(problem, result)
    return result


def _independent_posture(
    problem: Problem, contacts: list[str], active: np.ndarray, posture: dict[str, float], k: int
) -> dict[str, float]:
    """The joints of a posture keyframe that the supporting soles leave free at point k.

    One support sole and the joints fix the base; with more soles on the ground,
    the joints of every other support chain are set by the soles, and fixing them
    too would duplicate rows (6 per extra sole). Those joints are left out.
    """
    model = problem.robot.model
    supports = [problem.robot.contacts[c].frame for i, c in enumerate(contacts) if active[i, k]]
    chained = {
        model.names[j]
        for frame in supports[1:]
        for j in model.supports[model.frames[model.getFrameId(frame)].parentJoint]
        if j > 1
    }
    return {joint: value for joint, value in posture.items() if joint not in chained}


def _stances(
    problem: Problem, contacts: list[str], active: np.ndarray, keyframes: list[Keyframe], points: list[int]
) -> list[Stance]:
    stances = []
    n_points = active.shape[1]
    for i, c in enumerate(contacts):
        row = active[i]
        k = 0
        while k < n_points:
            if not row[k]:
                k += 1
                continue
            first = k
            while k + 1 < n_points and row[k + 1]:
                k += 1
            surface = _stance_surface(problem, c, first, k)
            placement = _foothold_target(problem, keyframes, points, c, first, surface)
            stances.append(Stance(c, first, k, placement, surface))
            k += 1
    return stances


def _stance_surface(problem: Problem, contact: str, first: int, last: int) -> str:
    """The one surface a contact is on from point ``first`` to ``last`` (a stance)."""
    grid = TimeGrid(problem.scheme, tuple(ph.intervals for ph in problem.phases))
    phases = grid.point_phases()
    named = {
        ph.surfaces[ph.contacts.index(contact)]
        for k in range(first, last + 1)
        for ph in (problem.phases[p] for p in phases[k])
        if contact in ph.contacts
    }
    if len(named) != 1:
        raise ProblemError(
            f"{contact} stays in contact across phases but on different surfaces {sorted(named)}: "
            "put a phase without it in between",
            name="contacts",
            value=sorted(named),
        )
    return named.pop()


def _foothold_target(
    problem: Problem, keyframes: list[Keyframe], points: list[int], contact: str, first: int, surface: str
) -> np.ndarray | None:
    """In-plane (x, y, yaw) on ``surface`` fixed by a keyframe at the stance's first point, or by
    q0 at t = 0; the sole's corners must then be on the surface."""
    plane = problem.environment.surface(surface)
    sole = problem.robot.contacts[contact]
    for kf, k in zip(keyframes, points, strict=True):
        if contact in kf.frames and k == first:
            target = kf.frames[contact]
            position = target.position
            if surface == GROUND and np.isnan(position[2]):
                position = np.array([position[0], position[1], 0.0])
            if not np.isfinite(position).all() and surface != GROUND:
                raise ProblemError(
                    f"foothold of {contact} on {surface!r} at point {k} needs x, y and z (world, m)",
                    name=f"frames[{contact}]",
                    value=target.position.tolist(),
                )
            if not np.isfinite(position[:2]).all():
                raise ProblemError(
                    f"foothold of {contact} at point {k} needs x and y",
                    name=f"frames[{contact}]",
                    value=target.position.tolist(),
                )
            rotation = plane.rotation if target.rotation is None else target.rotation
            pose, height = in_plane_pose(plane, pin.SE3(rotation, position))
            if abs(height) > 1e-9:
                where = (
                    f"at z = {height:.3f} m; the ground is z = 0"
                    if surface == GROUND
                    else f"{height:.3f} m off the plane of surface {surface!r}"
                )
                raise ProblemError(
                    f"{contact} lands {where}",
                    name=f"frames[{contact}]",
                    value=target.position.tolist(),
                )
            return _on_surface(problem, contact, surface, pose, f"frames[{contact}]")
    if first == 0:
        model = problem.robot.model
        data = model.createData()
        pin.framesForwardKinematics(model, data, problem.q0)
        placement = data.oMf[model.getFrameId(sole.frame)]
        pose, height = in_plane_pose(plane, placement)
        if abs(height) > 1e-4:
            raise ProblemError(
                f"{contact} is active at t = 0 but its sole is {height:.4f} m off surface {surface!r} in q0",
                name="q0",
                value=height,
            )
        return _on_surface(problem, contact, surface, pose, "q0")
    return None


def _on_surface(problem: Problem, contact: str, surface: str, pose: np.ndarray, name: str) -> np.ndarray:
    """The in-plane pose, if the sole's four corners are inside the surface rectangle (1e-6 m)."""
    sole = problem.robot.contacts[contact]
    rows = problem.environment.corners_rows(surface, sole.half_length, sole.half_width)
    if not rows.inside(*pose, tol=1e-6):
        raise ProblemError(
            f"{contact} at (x, y, yaw) = {np.round(pose, 4).tolist()} on surface {surface!r} has a corner "
            f"outside it (worst by {-rows.margins(*pose).min():.4f} m)",
            name=name,
            value=pose.tolist(),
        )
    return pose


def _check_support(problem: Problem, schedule: Schedule) -> None:
    """Refuse grids where lift-off and touch-down leave nothing to carry a load."""
    times = schedule.grid.times(problem.duration_guesses())
    for stance in schedule.stances:
        i = schedule.contacts.index(stance.contact)
        if not schedule.loaded[i, stance.first : stance.last + 1].any():
            raise ProblemError(
                f"{stance.contact} is on the ground only from t = {times[stance.first]:.3f} to"
                f" {times[stance.last]:.3f} s, one interval: it lifts off and touches down"
                " unloaded, so it never carries load; give that phase more knots",
                name="knots",
                value=stance.contact,
            )
    for k, phases in enumerate(schedule.grid.point_phases()):
        with_contacts = all(problem.phases[p].contacts for p in phases)
        if len(phases) == 2 and with_contacts and not schedule.loaded[:, k].any():
            raise ProblemError(
                f"at t = {times[k]:.3f} s (point {k}) every contact is made or broken at once"
                " and nothing supports the robot; put a phase with both contacts in between",
                name="phases",
                value=k,
            )
