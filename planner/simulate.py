"""Check a planned motion in a physics simulator (MuJoCo) that knows nothing of the CWC.

``simulate(solution, speeds)`` replays a :class:`~planner.trajectory.Solution` at each
speed factor ``k`` (``q_k(t) = q(k t)``) on a MuJoCo model of the robot with the **true**
soles (``solution.true_cones`` when present, else the robot's catalogue soles), tracking it
with feedforward torques plus joint PD, and reports what the soles did: measured contact
wrench, CoP, tilt, slip, yaw, and the events "tilts onto an edge", "slips", "falls".

The pieces live in :mod:`planner.sim`: ``mjcf`` (model building), ``mapping``
(pinocchio <-> MuJoCo states), ``reference`` (time scaling, inverse dynamics),
``tracking`` (controller and run loop), ``measure`` (contact data), ``report`` (events,
tables, plots).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import robots
from planner.contact import ContactSurface
from planner.sim.measure import Recording
from planner.sim.mjcf import SimModel, SimOptions, build_model
from planner.sim.reference import Reference, from_solution
from planner.sim.report import SimReport, Thresholds, plot_cop, plot_tilt, report_table, summarize
from planner.sim.tracking import Gains, track
from planner.trajectory import Solution
from robots.catalogue import Robot


@dataclass(frozen=True)
class SimResult:
    """One replay: the speed factor, what was tracked, what was measured, the report."""

    speed: float
    reference: Reference
    recording: Recording
    report: SimReport


def true_soles(solution: Solution, robot: Robot) -> dict[str, ContactSurface]:
    """The physical soles, one per robot contact (also those the solution does not use,
    so that no foot passes through the floor): the solution's ``true_cones`` sizes and
    mu where it has them, else the robot's own soles."""
    soles = {}
    for name, surface in robot.contacts.items():
        cone = solution.true_cones.get(name)
        soles[name] = (
            surface
            if cone is None
            else ContactSurface(surface.frame, cone["half_length"], cone["half_width"], cone["mu"])
        )
    return soles


def simulate(
    solution: Solution,
    speeds: Sequence[float] = (1.0,),
    *,
    robot: Robot | None = None,
    options: SimOptions | None = None,
    gains: Gains | None = None,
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
        Speed factors ``k`` (1.0 = as planned).
    robot:
        Defaults to ``robots.load(solution.robot)``.
    options, gains, thresholds:
        Simulator settings, PD gains, event thresholds (defaults documented in
        :mod:`planner.sim.mjcf`, :mod:`planner.sim.tracking`, :mod:`planner.sim.report`).
    settle, hold:
        Seconds spent holding the first knot before the motion and the last one after it.
    sim:
        A model built beforehand with :func:`planner.sim.mjcf.build_model` (else built
        here with the solution's true soles).
    """
    robot = robot or robots.load(solution.robot)
    thresholds = thresholds or Thresholds()
    sim = sim or build_model(robot, options, true_soles(solution, robot))
    results = []
    for speed in speeds:
        reference = from_solution(solution, robot, speed)
        recording = track(sim, reference, gains, settle, hold, thresholds.fall_fraction)
        report = summarize(recording, sim.soles, speed, robot.mass, thresholds)
        results.append(SimResult(speed, reference, recording, report))
    return results


def save_results(results: list[SimResult], solution: Solution, out: str | Path) -> list[Path]:
    """Write ``report.txt`` (table), ``report.json`` (reports), ``cop.png`` and ``tilt.png``
    (see :func:`planner.sim.report.plot_cop` / ``plot_tilt``) into directory ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    reports = [result.report for result in results]
    recordings = {result.speed: result.recording for result in results}
    soles = true_soles(solution, robots.load(solution.robot))
    planning = {c: (cone["half_length"], cone["half_width"]) for c, cone in solution.cones.items()}
    paths = [out / "report.txt", out / "report.json", out / "cop.png", out / "tilt.png"]
    paths[0].write_text(report_table(reports) + "\n")
    records = [{**asdict(r), "flat": r.flat, "summary": r.summary()} for r in reports]
    paths[1].write_text(json.dumps(records, indent=2) + "\n")
    plot_cop(recordings, soles, planning).savefig(paths[2], dpi=120)
    plot_tilt(recordings).savefig(paths[3], dpi=120)
    return paths
