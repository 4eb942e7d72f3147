"""What a user writes: a robot, contact phases, keyframes and costs.

>>> import robots
>>> from planner import Problem
>>> p = Problem(robots.load("talos"), dynamics="centroidal", scheme="trapezoidal")
>>> double = p.phase(contacts=["left_foot", "right_foot"], duration=1.0)
>>> p.keyframe(at=double.end, com=[0.0, 0.05, None], tolerance=0.01)  # doctest: +SKIP
>>> import planner
>>> solution = planner.solve(p)  # doctest: +SKIP

Contacts and footholds: an active contact keeps its sole fixed in the world, flat on
its surface (:class:`planner.environment.Surface` of the problem's ``environment``; the
ground plane z = 0 unless a phase names another), at the in-plane placement (x, y, yaw)
in the surface frame it has

1. from a keyframe ``frames={contact: target}`` at the stance's first point, or
2. in the initial posture ``q0`` (``robot.q0`` by default) for stances active at t = 0, or
3. free on the surface: the optimizer chooses x, y and yaw, the sole's corners inside
   the surface rectangle.

Everything here only records and validates the problem (a specification: it imports
no later stage); :func:`planner.solve` works out its schedule (:mod:`planner.schedule`),
its initial guess (:mod:`planner.guess`), transcribes it (:mod:`planner.nlp`) and solves
it (:mod:`planner.solver`).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

import robots
from planner import checks
from planner.contact import PLANNING_SOLE
from planner.cwc import FRICTION_MODELS, ContactWrenchCone
from planner.dynamics import check_contact_model, check_dynamics
from planner.environment import GROUND, Environment, check_support, fits
from planner.errors import ContactError, MarginError, ProblemError, RobotError
from planner.kinematics import QUATERNION_TOLERANCE, unit_norm_blocks
from planner.schemes import Scheme, scheme_named

DEFAULT_WEIGHTS: dict[str, float] = {
    "posture": 1e-1,  # (rad)^2 s: joints toward the reference posture
    "velocity": 1e-2,  # (rad/s)^2 s
    "acceleration": 1e-3,  # (rad/s^2)^2 s
    "wrench": 1e-2,  # (f / m g)^2 s, torques in m g times the sole's Y, X, X + Y (CoP shift)
    "wrench_rate": 1e-4,  # (dw/dt / m g)^2 s, torques in m g times 1 m (CoP units here made
    # talos_sway with Hermite-Simpson stall at Ipopt's acceptable level: 328 iterations)
    "jerk": 0.0,  # (da/dt)^2 s: rad/s^3 (joints, base rotation), m/s^3 (base translation)
    "torque": 1e-2,  # (tau / tau_max)^2 s, full dynamics only
    "time": 0.0,  # s: total duration (set by minimize_time)
}


PHASE_DURATIONS = (1e-3, 1e4)
"""s: the shortest and the longest phase (a phase of 1e-300 s makes the initial guess's
velocities overflow, one of 1e300 s the dynamics rows' derivatives)."""


@dataclass(frozen=True)
class Boundary:
    """The start or the end of a phase, usable as a keyframe time."""

    phase: int
    side: str

    def __str__(self) -> str:
        return f"{self.side} of phase {self.phase}"


@dataclass(frozen=True)
class Phase:
    """A contact phase.

    Attributes
    ----------
    contacts:
        Names of the supporting contacts (keys of ``robot.contacts``).
    surfaces:
        Name of the surface each of ``contacts`` is on (same order).
    duration:
        Fixed duration (s), or ``(T_min, T_max)`` bounds of a free duration.
    intervals:
        Number of collocation intervals.
    duration_guess:
        Duration used for the initial guess (the midpoint of free bounds by default).
    swing_height:
        Height (m) the soles that swing during this phase rise to at mid-swing, ``None`` for
        the problem's (:attr:`Problem.swing_height`).
    """

    index: int
    contacts: tuple[str, ...]
    surfaces: tuple[str, ...]
    duration: float | tuple[float, float]
    intervals: int
    duration_guess: float
    swing_height: float | None = None

    @property
    def free(self) -> bool:
        return isinstance(self.duration, tuple)

    @property
    def start(self) -> Boundary:
        return Boundary(self.index, "start")

    @property
    def end(self) -> Boundary:
        return Boundary(self.index, "end")


@dataclass(frozen=True)
class FrameTarget:
    """Target placement of a frame: position (3,) with NaN for free axes, optional rotation."""

    position: np.ndarray
    rotation: np.ndarray | None = None


@dataclass(frozen=True)
class Keyframe:
    """Targets at one point of the grid.

    ``posture`` maps joint names to positions (rad or m); ``com`` is the CoM
    position (m, world) with NaN for free axes; ``frames`` maps frame names to
    :class:`FrameTarget`; ``tolerance`` is the allowed error on every target
    (m or rad; 0 means equality).
    """

    at: float | str | Boundary
    posture: dict[str, float] = field(default_factory=dict)
    com: np.ndarray | None = None
    frames: dict[str, FrameTarget] = field(default_factory=dict)
    tolerance: float = 0.0


@dataclass(frozen=True)
class UserCost:
    """A running cost ``weight * integral of fn(knot) dt`` (see :class:`planner.nlp.Knot`)."""

    fn: Callable[[Any], Any]
    weight: float
    name: str


@dataclass(frozen=True)
class ContactOptions:
    """Planning margins of one contact: half sizes scaled by ``cwc_scale``, friction ``mu``."""

    cwc_scale: float
    mu: float


def _deprecated(old: str, new: str) -> None:
    """Warn that ``old`` is a deprecated name of ``new`` (at the caller of the public API)."""
    warnings.warn(f"{old} is deprecated: use {new} (they count intervals)", DeprecationWarning, stacklevel=3)


def _seconds(name: str, value: Any) -> float:
    """A phase's duration or duration bound (s), positive and in :data:`PHASE_DURATIONS`."""
    value = checks.positive(name, value, ProblemError, note="s")
    return checks.in_range(name, value, ProblemError, *PHASE_DURATIONS, note="s")


def check_margin(value: Any) -> float:
    """A tracking margin in [0, 1) (:class:`Problem` ``margin``), else a :class:`MarginError`."""
    return checks.in_range(
        "margin", value, MarginError, 0.0, 1.0, high_open=True,
        note="the fraction of the contact and torque limits kept for tracking",
    )  # fmt: skip


def _scale(value: Any) -> float:
    """A planning scale ``cwc_scale`` of the sole's half sizes, in (0, 1]."""
    return checks.in_range("cwc_scale", value, ProblemError, 0.0, 1.0, low_open=True, note=PLANNING_SOLE)


class Problem:
    """A multi-phase optimal-control problem for a humanoid.

    Parameters
    ----------
    robot:
        A :class:`robots.Robot` or its catalogue name.
    dynamics:
        ``"centroidal"`` (centroidal dynamics with full kinematics) or ``"full"``.
    scheme:
        ``"trapezoidal"`` or ``"hermite-simpson"``.
    intervals_per_phase:
        Default number of collocation intervals of a phase (``knots_per_phase``, the name it
        had, is accepted with a :class:`DeprecationWarning`).
    contact_model:
        ``"wrench"`` (the closed-form CWC), ``"corner_forces"`` or ``"corner_forces_naive"``.
    cwc_scale, mu:
        Default planning margins of every contact: half sizes scaled by
        ``cwc_scale``; friction ``mu`` (``None``: the surface's own mu).
    margin:
        Tracking margin ``m`` in [0, 1): the fraction of every contact and torque limit the plan
        leaves to the controller that tracks it. On top of ``cwc_scale`` and ``mu``, every
        planning cone has its friction coefficient and its half sizes times ``1 - m`` (the CoP
        kept ``m`` times the planning half sole inside the planning sole; the CWC's yaw-torque
        bounds, built from both, shrink with them), and the joint torques are bounded by
        ``(1 - m)`` times their limits (:attr:`torque_fraction`). ``0``: the plan may use the
        limits in full. Out of range: :class:`planner.errors.MarginError`.
    friction:
        ``"pyramid"`` or ``"inscribed"`` linearization of friction.
    q0:
        Initial posture (nq,); ``robot.q0`` by default.
    weights:
        Overrides of :data:`DEFAULT_WEIGHTS`.
    start_posture:
        Hold the joints at ``q0`` at t = 0 (unless a keyframe at the start sets a posture).
    start_at_rest, end_at_rest:
        Zero velocity at the first / last point.
    end_static:
        Zero velocity and acceleration at the last point: the final configuration is held in
        static equilibrium by the contact wrenches there (``end_at_rest`` alone lets the
        robot end at rest but falling, e.g. with its CoM beyond its toes).
    name:
        Problem name recorded in the solution.
    environment:
        The contact surfaces (:class:`planner.environment.Environment`); by default the
        ground alone, with the friction coefficient of the robot's first contact.
    swing_height:
        Default height (m, >= 0) a swing lifts its sole to. A *swing* is a run of phases in
        which a contact is off its surfaces between two stances of it (active before and
        after); at the grid point nearest mid-swing every corner of its sole (its centre for
        a point contact) is at least the swing's height above the plane of the surface it
        leaves and of the one it lands on (a lower bound: :mod:`planner.swing`). The swing's
        height is the largest ``swing_height`` set on its phases (:meth:`phase`), this one
        when none is; ``0`` lets the sole shuffle along the surface.
    """

    def __init__(
        self,
        robot: robots.Robot | str,
        dynamics: str = "centroidal",
        scheme: str = "trapezoidal",
        intervals_per_phase: int = 20,
        contact_model: str = "wrench",
        cwc_scale: float = 1.0,
        mu: float | None = None,
        friction: str = "pyramid",
        q0: Sequence[float] | None = None,
        weights: Mapping[str, float] | None = None,
        start_posture: bool = True,
        start_at_rest: bool = True,
        end_at_rest: bool = True,
        name: str = "",
        environment: Environment | None = None,
        end_static: bool = False,
        swing_height: float = 0.05,
        knots_per_phase: int | None = None,
        margin: float = 0.0,
    ) -> None:
        if knots_per_phase is not None:
            _deprecated("Problem(knots_per_phase=)", "Problem(intervals_per_phase=)")
            intervals_per_phase = knots_per_phase
        if isinstance(robot, str):
            robot = robots.load(robot)
        elif not isinstance(robot, robots.Robot):
            raise RobotError(
                f"robot must be a robots.Robot or a catalogue name, got {robot!r}", name="robot", value=robot
            )
        self.robot = robot
        if environment is None:
            environment = Environment(next(iter(robot.contacts.values())).mu)
        elif not isinstance(environment, Environment):
            raise ProblemError(
                f"environment must be a planner.environment.Environment, got {environment!r}",
                name="environment",
                value=environment,
            )
        self.environment = environment
        self.dynamics = check_dynamics(dynamics)
        self.scheme: Scheme = scheme_named(checks.text("scheme", scheme, ProblemError))
        self.intervals_per_phase = checks.integer("intervals_per_phase", intervals_per_phase, ProblemError, 1)
        self.contact_model = check_contact_model(contact_model)
        self.friction = checks.one_of("friction", friction, FRICTION_MODELS, ProblemError)
        self._default_contact = (
            _scale(cwc_scale),
            None if mu is None else checks.positive("mu", mu, ProblemError),
        )
        self._contact_overrides: dict[str, ContactOptions] = {}
        self.margin = check_margin(margin)
        self.q0 = self._configuration("q0", robot.q0 if q0 is None else q0)
        self.weights = dict(DEFAULT_WEIGHTS)
        if weights is not None and not isinstance(weights, Mapping):
            raise ProblemError(
                f"weights must be a mapping {{name: weight}}, got {weights!r}", name="weights", value=weights
            )
        for key, value in (weights or {}).items():
            self.set_weight(key, value)
        self.start_posture = checks.flag("start_posture", start_posture, ProblemError)
        self.start_at_rest = checks.flag("start_at_rest", start_at_rest, ProblemError)
        self.end_at_rest = checks.flag("end_at_rest", end_at_rest, ProblemError)
        self.end_static = checks.flag("end_static", end_static, ProblemError)
        self.swing_height = checks.non_negative("swing_height", swing_height, ProblemError, note="m")
        self.name = checks.text("name", name, ProblemError)
        self.parameters: dict[str, Any] = {}
        self.phases: list[Phase] = []
        self.keyframes: list[Keyframe] = []
        self.costs: list[UserCost] = []

    @property
    def knots_per_phase(self) -> int:
        """Deprecated name of :attr:`intervals_per_phase`."""
        _deprecated("Problem.knots_per_phase", "Problem.intervals_per_phase")
        return self.intervals_per_phase

    # ------------------------------------------------------------ building
    def contact(self, name: str, cwc_scale: float | None = None, mu: float | None = None) -> None:
        """Set the planning margins of one contact (defaults: the problem's)."""
        surface = self._surface(name)
        scale, default_mu = self._default_contact
        self._contact_overrides[name] = ContactOptions(
            _scale(scale if cwc_scale is None else cwc_scale),
            checks.positive("mu", (default_mu or surface.mu) if mu is None else mu, ProblemError),
        )

    def contact_options(self, name: str) -> ContactOptions:
        """Planning margins of a contact."""
        if name in self._contact_overrides:
            return self._contact_overrides[name]
        scale, mu = self._default_contact
        return ContactOptions(scale, mu if mu is not None else self._surface(name).mu)

    @property
    def torque_fraction(self) -> float:
        """The fraction ``1 - margin`` of the torque limits the plan may use."""
        return 1.0 - self.margin

    def planning_cone(self, name: str) -> ContactWrenchCone:
        """The planning cone of a contact: its sole's half sizes times ``cwc_scale``
        (:meth:`contact_options`) and :meth:`planning_mu`, both times ``1 - margin``."""
        keep = 1.0 - self.margin
        return self._surface(name).cone(
            self.contact_options(name).cwc_scale * keep, self.planning_mu(name) * keep, self.friction
        )

    def planning_mu(self, name: str) -> float:
        """Friction coefficient of a contact's planning cone: the least of its planning ``mu``
        (:meth:`contact_options`), its material's (``robot.contacts[name].mu``) and the ``mu`` of
        every surface it stands on in the phases so far (a pair of materials is taken to slip at
        the lower coefficient: a rubber sole on ice slips like ice).

        One cone per contact keeps every stance of it inside its own surface's Coulomb cone;
        a contact that stands on surfaces of different friction plans with the lowest.
        """
        surfaces = {ph.surfaces[ph.contacts.index(name)] for ph in self.phases if name in ph.contacts}
        own = [self.contact_options(name).mu, self._surface(name).mu]
        return min([*own, *(self.environment.surface(s).mu for s in surfaces)])

    def phase(
        self,
        contacts: Sequence[str] | Mapping[str, str],
        duration: float | tuple[float, float],
        intervals: int | None = None,
        duration_guess: float | None = None,
        swing_height: float | None = None,
        knots: int | None = None,
    ) -> Phase:
        """Append a contact phase.

        ``contacts`` lists the supporting contacts (on the ground), or maps each to the
        name of the environment surface it is on (``{"left_foot": "step_1",
        "right_foot": "ground"}``); an empty list is a flight phase (nothing supports the
        robot: its centre of mass falls freely), which a problem may have between phases with
        contacts. ``duration`` is a fixed duration (s) or ``(T_min, T_max)`` for a free one,
        within :data:`PHASE_DURATIONS`; ``intervals`` is the number of collocation intervals
        (``intervals_per_phase`` by default; ``knots``, the name it had, is accepted with a
        :class:`DeprecationWarning`). ``swing_height`` (m, >= 0) is the height the soles that
        swing during this phase rise to at mid-swing (the problem's ``swing_height`` by
        default; see :class:`Problem`).

        Raises
        ------
        ContactError
            Naming the surface: unknown, too small for the sole in any pose, or a
            ceiling or a slope steeper than its friction angle for a foot
            (:func:`planner.environment.check_support`).
        """
        if isinstance(contacts, str):
            contacts = [contacts]
        if isinstance(contacts, Mapping):
            contacts, surfaces = list(contacts), list(contacts.values())
        elif isinstance(contacts, (list, tuple)):
            surfaces = [GROUND] * len(contacts)
        else:
            raise ProblemError(
                "contacts must be a list of contact names or a mapping {contact: surface}, "
                f"got {contacts!r}",
                name="contacts",
                value=contacts,
            )
        for contact, surface in zip(contacts, surfaces, strict=True):
            self._check_stance(contact, surface)
        if len(set(contacts)) != len(contacts):
            raise ProblemError(
                f"phase {len(self.phases)} lists a contact twice in contacts: {list(contacts)}",
                name="contacts",
                value=list(contacts),
            )
        if isinstance(duration, (tuple, list)):
            if len(duration) != 2:
                raise ProblemError(
                    f"a free duration is (T_min, T_max), got {duration!r}", name="duration", value=duration
                )
            lo, hi = (_seconds("duration bound", d) for d in duration)
            if lo > hi:
                raise ProblemError(
                    f"duration bounds must satisfy T_min <= T_max, got {duration!r}",
                    name="duration",
                    value=duration,
                )
            duration = (lo, hi)
            guess = (lo + hi) / 2 if duration_guess is None else duration_guess
            guess = checks.positive("duration_guess", guess, ProblemError, note="s")
            if not lo <= guess <= hi:
                raise ProblemError(
                    f"duration_guess {guess} outside the bounds {duration}",
                    name="duration_guess",
                    value=guess,
                )
        else:
            duration = guess = _seconds("duration", duration)
            fixed = duration_guess is None or checks.positive("duration_guess", duration_guess, ProblemError)
            if fixed is not True and fixed != duration:
                raise ProblemError(
                    f"duration_guess {duration_guess!r} given for a fixed duration {duration}",
                    name="duration_guess",
                    value=duration_guess,
                )
        if knots is not None:
            _deprecated("phase(knots=)", "phase(intervals=)")
            if intervals is None:
                intervals = knots
        intervals = checks.integer(
            "intervals", self.intervals_per_phase if intervals is None else intervals, ProblemError, 1
        )
        height = None
        if swing_height is not None:
            height = checks.non_negative("swing_height", swing_height, ProblemError, note="m")
        phase = Phase(len(self.phases), tuple(contacts), tuple(surfaces), duration, intervals, guess, height)
        self.phases.append(phase)
        return phase

    def keyframe(
        self,
        at: float | str | Boundary,
        posture: Sequence[float] | Mapping[str, float] | None = None,
        com: Sequence[float | None] | None = None,
        frames: Mapping[str, Any] | None = None,
        tolerance: float = 0.0,
    ) -> Keyframe:
        """Add targets at a time (s), ``"start"``, ``"end"`` or a phase boundary.

        ``posture`` is a configuration (nq,) or ``{joint: position}``; it fixes the
        joints only (the support feet already fix the base). ``com`` is a CoM
        position in the world (m), ``None`` entries free. ``frames`` maps frame
        names to a position (3,) (``None`` entries free) or a ``pin.SE3``.
        """
        if isinstance(at, str):
            if at not in ("start", "end"):
                raise ProblemError(
                    f"keyframe 'at' must be a time, 'start', 'end' or a phase boundary, got {at!r}",
                    name="at",
                    value=at,
                )
        elif not isinstance(at, Boundary):
            at = checks.non_negative("keyframe time", at, ProblemError, note="s")
        tolerance = checks.non_negative("tolerance", tolerance, ProblemError)
        if frames is not None and not isinstance(frames, Mapping):
            raise ProblemError(
                f"frames must be a mapping {{frame: target}}, got {frames!r}", name="frames", value=frames
            )
        keyframe = Keyframe(
            at,
            self.joint_posture(posture),
            None if com is None else self._vector("com", com),
            {name: self._frame_target(name, target) for name, target in (frames or {}).items()},
            tolerance,
        )
        self.keyframes.append(keyframe)
        return keyframe

    def cost(self, fn: Callable[[Any], Any], weight: float = 1.0, name: str = "user") -> None:
        """Add ``weight * integral of fn(knot) dt``; ``fn`` gets a :class:`planner.nlp.Knot`."""
        if not callable(fn):
            raise ProblemError("cost fn must be callable (knot -> CasADi scalar)", name="fn", value=fn)
        weight = checks.finite(f"weight of cost {name!r}", weight, ProblemError)
        self.costs.append(UserCost(fn, weight, checks.text("cost name", name, ProblemError)))

    def minimize_time(self, weight: float = 1.0) -> None:
        """Add ``weight * total duration`` to the objective (give phases free durations)."""
        self.set_weight("time", weight)

    def set_weight(self, key: str, value: float) -> None:
        """Set a default cost's weight (:data:`DEFAULT_WEIGHTS` gives each one's units)."""
        if not isinstance(key, str) or key not in DEFAULT_WEIGHTS:
            raise ProblemError(
                f"unknown cost weight {key!r} (weights: {', '.join(DEFAULT_WEIGHTS)})",
                name="weights",
                value=key,
            )
        self.weights[key] = checks.non_negative(f"weight {key}", value, ProblemError)

    # ------------------------------------------------------------ helpers
    def duration_guesses(self) -> np.ndarray:
        """Phase durations (s) of the initial guess: fixed ones, or the guess of free ones."""
        return np.array([ph.duration_guess for ph in self.phases])

    @property
    def contacts(self) -> list[str]:
        """Contacts used by any phase, in the robot's order."""
        used = {c for phase in self.phases for c in phase.contacts}
        return [c for c in self.robot.contacts if c in used]

    def _check_stance(self, contact: str, surface: str) -> None:
        """A contact may stand on this environment surface (see :meth:`phase`)."""
        sole = self._surface(contact)
        where = self.environment.surface(surface)
        try:
            if not sole.is_point:
                fits(where, sole)
            check_support(where, sole.kind)
        except ContactError as exc:
            raise ContactError(f"{contact} on {surface!r}: {exc}", name=exc.name, value=exc.value) from exc

    def _surface(self, name: str):
        if not isinstance(name, str) or name not in self.robot.contacts:
            raise RobotError(
                f"unknown contact {name!r} for robot {self.robot.name!r}; "
                f"contacts: {', '.join(self.robot.contacts)}",
                name="contacts",
                value=name,
            )
        return self.robot.contacts[name]

    def _configuration(self, name: str, q: Any) -> np.ndarray:
        """A configuration (nq,): finite, its quaternions of unit norm within 1e-6 (then normalised)."""
        q = checks.numbers_of(name, q, ProblemError, bound=checks.WORLD_RADIUS)
        if q.shape != (self.robot.nq,):
            raise ProblemError(
                f"{name} must have nq = {self.robot.nq} entries, got {q.shape[0]}",
                name=name,
                value=q.shape[0],
            )
        for block in unit_norm_blocks(self.robot.model):
            norm = float(np.linalg.norm(q[block]))
            if abs(norm - 1) > QUATERNION_TOLERANCE:
                raise ProblemError(
                    f"{name}[{block.start}:{block.stop}] must be a unit quaternion (norm 1 within "
                    f"{QUATERNION_TOLERANCE:g}), got norm {norm:.9g}",
                    name=name,
                    value=q[block].tolist(),
                )
        return pin.normalize(self.robot.model, q)

    def _vector(self, name: str, value: Any) -> np.ndarray:
        """A point (3,) in m, ``None`` entries free (stored as NaN), each coordinate within
        :data:`planner.checks.WORLD_RADIUS`."""
        array = checks.numbers_of(name, value, ProblemError, free=True, bound=checks.WORLD_RADIUS)
        if array.shape != (3,):
            raise ProblemError(
                f"{name} must have 3 entries (None for free), got {value!r}", name=name, value=value
            )
        return array

    def joint_posture(self, posture: Sequence[float] | Mapping[str, float] | None) -> dict[str, float]:
        """``{joint: position}`` (rad or m) of the 1-DoF joints of a configuration (nq,) or of
        a ``{joint: position}`` mapping, checked against the robot (named errors)."""
        if posture is None:
            return {}
        model = self.robot.model
        if isinstance(posture, Mapping):
            out = {}
            for joint, value in posture.items():
                if not isinstance(joint, str):
                    raise RobotError(
                        f"posture joint must be a joint name, got {joint!r}", name="posture", value=joint
                    )
                self.robot.joint_index(joint)  # raises with the list of joints
                if model.nqs[model.getJointId(joint)] != 1:
                    raise ProblemError(
                        f"posture keyframes need 1-DoF joints; {joint!r} is not", name="posture", value=joint
                    )
                out[joint] = checks.finite(f"posture[{joint}]", value, ProblemError, note="rad or m")
            return out
        q = self._configuration("posture", posture)
        return {
            name: float(q[model.idx_qs[j]])
            for j, name in enumerate(model.names)
            if j > 1 and model.nqs[j] == 1
        }

    def _frame_target(self, name: str, target: Any) -> FrameTarget:
        if not isinstance(name, str):
            raise RobotError(f"frames keys must be frame names, got {name!r}", name="frames", value=name)
        self.robot.frame_id(name)
        if isinstance(target, pin.SE3):
            rotation = checks.numbers_of(f"frames[{name}].rotation", target.rotation, ProblemError)
            rotation = rotation.reshape(3, 3)
            if not np.allclose(rotation.T @ rotation, np.eye(3), atol=1e-9) or np.linalg.det(rotation) <= 0:
                raise ProblemError(
                    f"frames[{name}].rotation must be a rotation matrix (orthonormal, det +1)",
                    name=f"frames[{name}]",
                    value=rotation.tolist(),
                )
            return FrameTarget(self._vector(f"frames[{name}]", target.translation), rotation)
        return FrameTarget(self._vector(f"frames[{name}]", target))
