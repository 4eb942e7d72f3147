"""The walk report of a simulation: for a plan where some sole lands again, per stance, the
error of the sole centre from its planned foothold, its tilt, edge and slip (the events of
:mod:`planner.sim.events`), and the distance the soles' midpoint walked against the plan."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.constants import GRAVITY
from planner.sim.events import Thresholds, first_time, persistent_starts, tilt_deg
from planner.sim.measure import Recording
from planner.sim.report import format_time


@dataclass(frozen=True)
class StepReport:
    """One stance of a walk in the simulator: ``step`` 0 for the soles on the ground at the
    start, then the landings in time order (1, 2, ...); ``planned`` the foothold ``(x, y, yaw)``
    (m, m, rad); ``error`` (m) the horizontal distance of the sole centre from it and
    ``yaw_error_deg`` its heading error, at the stance's last sample (lift-off, or the end);
    ``max_tilt_deg``, ``edge_time`` and ``slip`` (m, from where the sole touched down) over
    the stance; ``flat``: no tilt above the threshold, no edge while loaded, no slip."""

    step: int
    contact: str
    planned: tuple[float, float, float]
    error: float
    yaw_error_deg: float
    max_tilt_deg: float
    edge_time: float | None
    slip: float
    flat: bool



@dataclass(frozen=True)
class WalkReport:
    """A walk replayed at ``speed``: how far the midpoint of the soles went, planned and
    simulated (m, start to end of the recording), every stance (:class:`StepReport`), and the
    final foothold error of each sole (m, its last stance)."""

    speed: float
    planned_distance: float
    walked_distance: float
    steps: tuple[StepReport, ...]
    final_errors: dict[str, float]

    @property
    def flat(self) -> bool:
        """Whether every stance stayed flat and in place."""
        return all(step.flat for step in self.steps)


def walk_report(
    recording: Recording,
    footholds: dict[str, list[float]],
    speed: float,
    mass: float,
    thresholds: Thresholds | None = None,
) -> WalkReport | None:
    """Walk report of one simulation against the planned footholds (``Solution.footholds``:
    ``{"<contact>@<first point>": [x, y, yaw]}``); ``None`` when no sole takes a step.

    The ``j``-th stance of a contact in the plan is its ``j``-th run of activity in the
    recording (the reference's, at the replayed speed); a stance the simulation did not reach
    (it stopped at a fall) is left out."""
    thresholds = thresholds or Thresholds()
    stances: dict[str, list[tuple[int, np.ndarray]]] = {}
    for key, value in footholds.items():
        contact, _, point = key.rpartition("@")
        stances.setdefault(contact, []).append((int(point), np.asarray(value, float)))
    if all(len(s) < 2 for s in stances.values()):
        return None
    order = sorted((point, contact) for contact, s in stances.items() for point, _ in s if point > 0)
    number = {key: i + 1 for i, key in enumerate(order)}
    t = recording.t
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    edge_steps = max(1, int(round(thresholds.edge_duration / dt)))
    steps, final_errors, last_position = [], {}, {}
    for contact, planned in stances.items():
        planned.sort(key=lambda item: item[0])
        active = recording.active[contact]
        begins = np.flatnonzero(active & ~np.concatenate([[False], active[:-1]]))
        ends = np.flatnonzero(active & ~np.concatenate([active[1:], [False]]))
        rotation, position = recording.rotation[contact], recording.position[contact]
        tilt = tilt_deg(recording, contact)
        heading = np.arctan2(rotation[:, 1, 0], rotation[:, 0, 0])
        heavy = recording.expected[contact][:, 2] >= thresholds.edge_load * mass * GRAVITY
        edges = persistent_starts(active & recording.line[contact] & heavy, edge_steps)
        for (point, foothold), first, last in zip(planned, begins, ends, strict=False):
            span = slice(first, last + 1)
            error = float(np.linalg.norm(position[last, :2] - foothold[:2]))
            yaw_error = float(np.degrees(np.angle(np.exp(1j * (heading[last] - foothold[2])))))
            slip = float(np.linalg.norm(position[span, :2] - position[first, :2], axis=1).max())
            max_tilt = float(tilt[span].max())
            edge_time = first_time(t[span], edges[span])
            flat = max_tilt <= thresholds.tilt_deg and edge_time is None and slip <= thresholds.slip
            steps.append(
                StepReport(number.get((point, contact), 0), contact, tuple(float(v) for v in foothold),
                           error, yaw_error, max_tilt, edge_time, slip, flat)
            )  # fmt: skip
            final_errors[contact] = error
        last_position[contact] = position[-1, :2]
    motion = np.flatnonzero(t >= 0)
    start = motion[0] if motion.size else 0
    first_planned = np.mean([s[0][1][:2] for s in stances.values()], axis=0)
    last_planned = np.mean([s[-1][1][:2] for s in stances.values()], axis=0)
    first_simulated = np.mean([recording.position[c][start, :2] for c in stances], axis=0)
    last_simulated = np.mean(list(last_position.values()), axis=0)
    return WalkReport(
        speed=speed,
        planned_distance=float(np.linalg.norm(last_planned - first_planned)),
        walked_distance=float(np.linalg.norm(last_simulated - first_simulated)),
        steps=tuple(sorted(steps, key=lambda s: (s.step, s.contact))),
        final_errors=final_errors,
    )


def walk_table(reports: list[WalkReport]) -> str:
    """Text table of walk reports: one row per speed and stance, then distances and final errors."""
    header = (
        f"{'speed':>5} {'step':>4} {'contact':<11} {'planned x, y m, yaw deg':>24} {'error mm':>8}"
        f" {'yaw err deg':>11} {'tilt deg':>8} {'edge at':>8} {'slip mm':>7} {'flat':>4}"
    )
    lines = [header, "-" * len(header)]
    for report in reports:
        for s in report.steps:
            planned = f"{s.planned[0]:.3f}, {s.planned[1]:.3f}, {np.degrees(s.planned[2]):.1f}"
            lines.append(
                f"{report.speed:>5.2f} {s.step:>4} {s.contact:<11} {planned:>24} {1e3 * s.error:>8.1f}"
                f" {s.yaw_error_deg:>11.2f} {s.max_tilt_deg:>8.2f} {format_time(s.edge_time):>8}"
                f" {1e3 * s.slip:>7.2f} {'yes' if s.flat else 'NO':>4}"
            )
    lines.append("")
    for report in reports:
        finals = ", ".join(f"{c} {1e3 * e:.1f} mm" for c, e in report.final_errors.items())
        difference = report.walked_distance - report.planned_distance
        lines.append(
            f"x{report.speed:g}: walked {report.walked_distance:.3f} m"
            f" of {report.planned_distance:.3f} m planned ({1e3 * difference:+.1f} mm);"
            " final foothold errors:"
            f" {finals}; {'every stance flat' if report.flat else 'NOT flat'}"
        )
    return "\n".join(lines)
