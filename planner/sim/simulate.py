"""Check a planned motion in a physics simulator (MuJoCo) that knows nothing of the CWC.

``simulate(solution, speeds)`` replays a :class:`~planner.solution.Solution` at each
speed factor ``k`` (``q_k(t) = q(k t)``) on a MuJoCo model of the robot with the **true**
soles (``solution.true_cones`` when present, else the robot's catalogue soles), tracking it
with a controller, and reports what the soles did: measured contact wrench, CoP, tilt,
slip, yaw, the events "tilts onto an edge", "slips", "falls", and which joints reached
their torque limits for how long. Controllers (``controller=``): ``"qp"`` (default), the
whole-body QP of :mod:`planner.sim.qp_controller` (momentum, sole and posture tasks under
the floating-base dynamics, the true CWC of each active sole and the torque limits), or
``"pd"``, inverse-dynamics feedforward plus joint PD (:mod:`planner.sim.tracking`).

:func:`robustness` measures, per controller, the largest speed factor at which the soles
stay flat and the largest horizontal push on the pelvis (0.1 s at mid-motion) the replay
at 1.0x survives, by coarse bisections.

The pieces live in :mod:`planner.sim`: ``mjcf`` (model building), ``mapping``
(pinocchio <-> MuJoCo states), ``reference`` (time scaling, inverse dynamics),
``tracking`` (run loop, joint PD), ``qp_controller`` (whole-body QP), ``measure``
(contact data), ``report`` (events, tables, plots).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

import robots
from planner import checks
from planner.contact import ContactSurface
from planner.errors import SimulationError
from planner.files import atomic_open, atomic_write
from planner.kinematics import foothold_of
from planner.sim.events import Thresholds, summarize
from planner.sim.measure import Recording
from planner.sim.mjcf import SimModel, SimOptions, build_model
from planner.sim.plots import plot_cop, plot_tilt
from planner.sim.qp_controller import QPGains, WholeBodyQP
from planner.sim.reference import Reference, from_solution
from planner.sim.report import SimReport, report_table
from planner.sim.tracking import Gains, JointPD, Push, track
from planner.sim.walk_report import WalkReport, walk_report, walk_table
from planner.solution import Solution
from robots import Robot


@dataclass(frozen=True)
class SimResult:
    """One replay: the speed factor, the controller's name, the push (if any), what was
    tracked, what was measured, the report."""

    speed: float
    controller: str
    push: Push | None
    reference: Reference
    recording: Recording
    report: SimReport


#: Controllers by name: ``(sim, reference, gains) -> controller`` (see :mod:`planner.sim.tracking`).
CONTROLLERS: dict[str, Callable] = {"qp": WholeBodyQP, "pd": JointPD}

#: Duration of a push on the pelvis, s (applied from mid-motion minus half of it).
PUSH_DURATION = 0.1


SPEEDS = (0.05, 20.0)
"""Speed factors a replay takes (from 20 times slower to 20 times faster than planned): a
replay lasts the plan's duration divided by the factor, and the soles' question is answered
well inside this range."""

MAX_PUSH = 1e4
"""Largest push, N (for :data:`PUSH_DURATION` s: 1 kN s, about 10 m/s on a 100 kg robot)."""

MAX_STEPS = 20
"""Halvings of a robustness bisection, at most (20 halve the range a million times)."""

REPLAY = (0.01, 600.0)
"""Seconds a replay (the plan's duration over the speed factor) lasts, at least and at most: ten
simulator steps (a 3 ns plan, which a failed solve can leave, has nothing to replay), and ten
minutes of simulated time (tens of minutes of computing); also the bounds of ``settle`` and
``hold``, from 0."""


def check_speed(speed: float) -> float:
    """``speed`` as a float, or a :class:`SimulationError` unless it is a finite number in
    :data:`SPEEDS`."""
    low, high = SPEEDS
    return checks.in_range("speed", speed, SimulationError, low, high, note="the speed factor")


def check_push(magnitude: float, direction_deg: float = 0.0) -> tuple[float, float]:
    """``(magnitude, direction_deg)`` as floats, or a :class:`SimulationError` unless the
    magnitude is in [0, :data:`MAX_PUSH`] N and the heading finite (deg)."""
    magnitude = checks.in_range("push", magnitude, SimulationError, 0.0, MAX_PUSH, note="N")
    return magnitude, checks.finite("push_direction", direction_deg, SimulationError, note="deg")


def check_replay(duration: float, speed: float) -> float:
    """The length (s) of the replay of a ``duration`` s plan at ``speed``, or a
    :class:`SimulationError` naming ``duration`` unless it is within :data:`REPLAY`."""
    low, high = REPLAY
    replay = duration / check_speed(speed)
    if not low <= replay <= high:
        raise SimulationError(
            f"the replay of this {duration:.3g} s motion at {speed:g}x would last {replay:.3g} s: a replay "
            f"lasts from {low:g} to {high:g} s (a result of a failed solve may have no motion)",
            name="duration",
            value=duration,
        )
    return replay


def check_controller(controller: str) -> str:
    """``controller`` if it names one of :data:`CONTROLLERS`, else a :class:`SimulationError`."""
    return checks.one_of("controller", controller, CONTROLLERS, SimulationError)


def pelvis_push(magnitude: float, duration: float, direction_deg: float = 0.0) -> Push:
    """A horizontal push of ``magnitude`` N on the pelvis for :data:`PUSH_DURATION` s,
    centred on the middle of a motion of ``duration`` s; ``direction_deg`` is its heading
    in the world's xy plane (0 = +x, 90 = +y)."""
    value, direction_deg = check_push(magnitude, direction_deg)
    heading = math.radians(direction_deg)
    force = value * np.array([math.cos(heading), math.sin(heading), 0.0])
    return Push(force, max(0.0, duration / 2 - PUSH_DURATION / 2), PUSH_DURATION)


def true_soles(solution: Solution, robot: Robot) -> dict[str, ContactSurface]:
    """The physical soles, one per foot of the robot (also those the solution does not use,
    so that no foot passes through the floor) and per other contact the solution uses (a hand):
    the solution's ``true_cones`` sizes and mu where it has them, else the robot's own soles."""
    soles = {}
    for name in [*robot.feet, *(c for c in solution.contacts if c not in robot.feet)]:
        surface, cone = robot.contacts[name], solution.true_cones.get(name)
        soles[name] = (
            surface
            if cone is None
            else ContactSurface(
                surface.frame, cone["half_length"], cone["half_width"], cone["mu"], surface.kind
            )
        )
    return soles


def scene(solution: Solution, robot: Robot, options: SimOptions | None = None) -> SimModel:
    """The MuJoCo model a solution is replayed in: ``robot`` with the solution's true soles
    (:func:`true_soles`) and the surfaces its stances stand on, as solid blocks."""
    return build_model(robot, options, true_soles(solution, robot), solution.stance_surfaces())


def simulate(
    solution: Solution,
    speeds: Sequence[float] = (1.0,),
    *,
    controller: str = "qp",
    push: float = 0.0,
    push_direction: float = 0.0,
    robot: Robot | None = None,
    options: SimOptions | None = None,
    gains: Gains | QPGains | None = None,
    thresholds: Thresholds | None = None,
    settle: float = 0.5,
    hold: float = 1.0,
    sim: SimModel | None = None,
) -> list[SimResult]:
    """Replay ``solution`` at each speed factor and report.

    Parameters
    ----------
    solution:
        A planned motion (full or centroidal dynamics), sampled with its scheme's
        interpolant; the feedforward torques are the inverse dynamics of the sampled,
        time-scaled motion, see :mod:`planner.sim.reference`.
    speeds:
        Speed factors ``k`` (1.0 = as planned), in :data:`SPEEDS`.
    controller:
        ``"qp"`` or ``"pd"`` (see the module docstring).
    push, push_direction:
        A horizontal push on the pelvis, N, for 0.1 s at mid-motion (0: none), and its
        heading in degrees (0 = world +x), see :func:`pelvis_push`.
    robot:
        Defaults to ``robots.load_for(solution.robot, solution.robot_source)``.
    options, gains, thresholds:
        Simulator settings, controller gains (:class:`~planner.sim.tracking.Gains` for
        ``"pd"``, :class:`~planner.sim.qp_controller.QPGains` for ``"qp"``), event
        thresholds (defaults documented in :mod:`planner.sim.mjcf`,
        :mod:`planner.sim.tracking`, :mod:`planner.sim.qp_controller`,
        :mod:`planner.sim.events`).
    settle, hold:
        Seconds spent holding the first knot before the motion and the last one after it.
    sim:
        A model built beforehand with :func:`planner.sim.mjcf.build_model` (else built
        here with the solution's true soles).

    Raises
    ------
    SimulationError
        For a speed factor outside :data:`SPEEDS`, a replay shorter or longer than
        :data:`REPLAY` (:func:`check_replay`), ``settle`` or ``hold`` outside ``[0, REPLAY[1]]``,
        a push outside [0, :data:`MAX_PUSH`] N or a non-finite push heading, or an unknown
        controller (before any simulation).
    """
    if not isinstance(speeds, (list, tuple, np.ndarray)):
        raise SimulationError(f"speeds must be a list of speed factors, got {speeds!r}", name="speeds",
                              value=speeds)
    speeds = [check_speed(speed) for speed in speeds]
    for speed in speeds:
        check_replay(solution.duration, speed)
    settle, hold = (checks.in_range(k, v, SimulationError, 0.0, REPLAY[1], note="s")
                    for k, v in (("settle", settle), ("hold", hold)))  # fmt: skip
    make = CONTROLLERS[check_controller(controller)]
    check_push(push, push_direction)
    robot = robot or robots.load_for(solution.robot, solution.robot_source)
    thresholds = thresholds or Thresholds()
    sim = sim or scene(solution, robot, options)
    results = []
    for speed in speeds:
        reference = from_solution(solution, robot, speed)
        kick = pelvis_push(push, reference.duration, push_direction) if push > 0 else None
        recording = track(
            sim, reference, make(sim, reference, gains), settle, hold, thresholds.fall_fraction, kick
        )
        report = summarize(recording, sim.soles, speed, robot.mass, thresholds)
        results.append(SimResult(speed, controller, kick, reference, recording, report))
    return results


@dataclass(frozen=True)
class Robustness:
    """How much a plan tolerates with one controller.

    ``flat``: the soles stay flat at 1.0x (no push); ``max_speed``: the largest speed
    factor found flat (``None``: not flat at the lowest one tried) and ``failed_speed``
    the smallest found not flat (``None``: flat at the highest tried); ``max_push`` and
    ``failed_push`` the same for the push magnitude (N, 0.1 s on the pelvis at mid-motion,
    at 1.0x); ``saturation_time``: s with a joint at its torque limit at 1.0x.
    """

    controller: str
    flat: bool
    max_speed: float | None
    failed_speed: float | None
    max_push: float | None
    failed_push: float | None
    saturation_time: float


def robustness(
    solution: Solution,
    controllers: Sequence[str] = ("qp", "pd"),
    *,
    speeds: tuple[float, float] = (1.0, 2.0),
    pushes: tuple[float, float] = (0.0, 800.0),
    steps: int = 3,
    push_direction: float = 0.0,
    robot: Robot | None = None,
    sim: SimModel | None = None,
) -> list[Robustness]:
    """Per controller, bisections over the speed factor in ``speeds`` and over the push in
    ``pushes`` (N, at 1.0x), ``steps`` halvings each after testing both ends."""
    for controller in controllers:
        check_controller(controller)
    speeds = tuple(checks.vector("speeds", speeds, 2, SimulationError, note="the bisection's ends"))
    pushes = tuple(checks.vector("pushes", pushes, 2, SimulationError, note="the bisection's ends, N"))
    for value in speeds:
        check_replay(solution.duration, value)
    steps = checks.integer("steps", steps, SimulationError, 0, MAX_STEPS, note="halvings")
    for value in pushes:
        check_push(value, push_direction)
    robot = robot or robots.load_for(solution.robot, solution.robot_source)
    sim = sim or scene(solution, robot)
    return [
        _robustness_of(solution, controller, speeds, pushes, steps, push_direction, robot, sim)
        for controller in controllers
    ]


def _robustness_of(
    solution: Solution,
    controller: str,
    speeds: tuple[float, float],
    pushes: tuple[float, float],
    steps: int,
    push_direction: float,
    robot: Robot,
    sim: SimModel,
) -> Robustness:
    """:func:`robustness` for one controller (each distinct replay simulated once)."""
    reports: dict[tuple[float, float], SimReport] = {}

    def flat(speed: float, push: float) -> bool:
        if (speed, push) not in reports:
            result = simulate(
                solution, [speed], controller=controller, push=push, push_direction=push_direction,
                robot=robot, sim=sim,
            )  # fmt: skip
            reports[speed, push] = result[0].report
        return reports[speed, push].flat

    nominal = flat(1.0, 0.0)
    max_speed, failed_speed = bisect(lambda speed: flat(speed, 0.0), *speeds, steps)
    max_push, failed_push = bisect(lambda push: flat(1.0, push), *pushes, steps)
    saturation = reports[1.0, 0.0].saturation_time
    return Robustness(controller, nominal, max_speed, failed_speed, max_push, failed_push, saturation)


def bisect(
    passes: Callable[[float], bool], low: float, high: float, steps: int
) -> tuple[float | None, float | None]:
    """Largest value found to pass and smallest found to fail, assuming ``passes`` is
    monotone (true below a threshold): ``(None, low)`` if ``low`` fails, ``(high, None)``
    if ``high`` passes, else ``steps`` halvings of ``[low, high]``."""
    if not passes(low):
        return None, low
    if passes(high):
        return high, None
    for _ in range(steps):
        middle = (low + high) / 2
        low, high = (middle, high) if passes(middle) else (low, middle)
    return low, high


def bracket(passed: float | None, failed: float | None, digits: int) -> str:
    """A bisection's result (:func:`bisect`) as text: ``last passing-first failing``, ``< failed``
    (the low end failed) or ``>= passed`` (the high end passed)."""
    if passed is None:
        return f"< {failed:.{digits}f}"
    if failed is None:
        return f">= {passed:.{digits}f}"
    return f"{passed:.{digits}f}-{failed:.{digits}f}"


def robustness_table(rows: list[Robustness]) -> str:
    """Text table, one row per controller: flat at 1.0x, k*, push*, saturation time."""
    header = f"{'controller':<10} {'flat 1.0x':>9} {'k* (flat)':>14} {'push* N':>14} {'saturation s':>12}"
    lines = [header, "-" * len(header)]
    for row in rows:
        lines.append(
            f"{row.controller:<10} {'yes' if row.flat else 'NO':>9}"
            f" {bracket(row.max_speed, row.failed_speed, 3):>14}"
            f" {bracket(row.max_push, row.failed_push, 0):>14}"
            f" {row.saturation_time:>12.3f}"
        )
    return "\n".join(lines)


def walk_reports(results: list[SimResult], solution: Solution) -> list[WalkReport] | None:
    """The walk report of every replay (:func:`planner.sim.walk_report.walk_report`), or ``None`` when
    the plan is not a walk (no sole lands again)."""
    mass = robots.load_for(solution.robot, solution.robot_source).mass
    # the world (x, y, heading) of every foothold, also of those on stairs, ramps and stones
    footholds = {key: foothold_of(solution.foothold_placement(key)).tolist() for key in solution.footholds}
    reports = [walk_report(r.recording, footholds, r.speed, mass) for r in results]
    return None if any(report is None for report in reports) else reports


def save_results(results: list[SimResult], solution: Solution, out: str | Path) -> list[Path]:
    """Write ``report.txt`` (table), ``report.json`` (reports), ``cop.png`` and ``tilt.png``
    (see :func:`planner.sim.plots.plot_cop` / ``plot_tilt``) into directory ``out``, and
    ``walk.txt`` (:func:`planner.sim.walk_report.walk_table`) for a walk."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    reports = [result.report for result in results]
    recordings = {result.speed: result.recording for result in results}
    soles = true_soles(solution, robots.load_for(solution.robot, solution.robot_source))
    planning = {c: (cone["half_length"], cone["half_width"]) for c, cone in solution.cones.items()}
    paths = [out / "report.txt", out / "report.json", out / "cop.png", out / "tilt.png"]
    atomic_write(paths[0], (report_table(reports) + "\n").encode())
    records = [
        {**asdict(r), "controller": result.controller, "flat": r.flat, "summary": r.summary()}
        for result, r in zip(results, reports, strict=True)
    ]
    atomic_write(paths[1], (json.dumps(records, indent=2) + "\n").encode())
    for path, figure in zip(
        paths[2:], (plot_cop(recordings, soles, planning), plot_tilt(recordings)), strict=True
    ):
        with atomic_open(path) as stream:
            figure.savefig(stream, dpi=120, format="png")
    walks = walk_reports(results, solution)
    if walks is not None:
        paths.append(out / "walk.txt")
        atomic_write(paths[-1], (walk_table(walks) + "\n").encode())
    return paths
