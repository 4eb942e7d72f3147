"""What a replay of a motion reports, per speed factor: per sole (:class:`ContactReport`), the
side contacts (:class:`SideContact`) and the whole (:class:`SimReport`, with its one-sentence
summary), and the text table of a list of them (:func:`report_table`).

The events and their thresholds are defined in :mod:`planner.sim.events`, which fills these
reports from a :class:`~planner.sim.measure.Recording`.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ContactReport:
    """What happened to one sole during the motion.

    Times are s from the start of the motion, ``None`` when the event did not happen;
    ``light_edge_time`` is a line contact while the plan had the sole carry less than
    ``edge_load`` of the weight (reported, not an event).
    ``cop_margin`` (m) is the smallest distance of the measured CoP from the edge of the
    true sole rectangle while the sole carries more than 1% of the weight.
    ``plan_outside_time`` is when the expected (planned) wrench first leaves the true CWC
    (``None``: never), ``plan_outside_row`` the most violated row then, and
    ``plan_cone_margin`` the smallest margin of the expected wrench over the motion
    (over ``m g``; negative: outside).
    """

    contact: str
    max_tilt_deg: float
    max_slip: float
    max_yaw_deg: float
    cop_margin: float
    tilt_time: float | None
    edge_time: float | None
    slip_time: float | None
    light_edge_time: float | None
    force_error: float
    torque_error: float
    plan_outside_time: float | None = None
    plan_outside_row: str = ""
    plan_cone_margin: float = float("nan")


@dataclass(frozen=True)
class SideContact:
    """One episode of a sole touching a terrain block's side (not its top face): ``time`` its
    start (s from the start of the motion), ``duration`` (s, first to last touching step, one
    time step included; ``Thresholds.side_gap`` bridges shorter gaps), ``touching`` how long
    the sole was in contact with the side during it (s),
    ``depth`` the largest penetration (m, ``-min contact.dist``; positive: into the block),
    ``force`` the largest force of the block on the sole (N)."""

    contact: str
    surface: str
    time: float
    duration: float
    touching: float
    depth: float
    force: float

    def describe(self) -> str:
        """E.g. ``left_foot touches step_1's side at 2.709 s for 42 ms (touching 17 ms, 0.73 mm
        deep, 670 N)``."""
        return (
            f"{self.contact} touches {self.surface}'s side at {self.time:.3f} s for"
            f" {1e3 * self.duration:.0f} ms (touching {1e3 * self.touching:.0f} ms, {1e3 * self.depth:.2f} mm"
            f" deep, {self.force:.0f} N)"
        )


@dataclass(frozen=True)
class SimReport:
    """One replay of a motion at one speed factor.

    ``duration`` is the replayed motion's length (s); ``simulated`` how long the simulation
    ran after its start (s; shorter than ``duration + hold`` when the robot fell);
    ``max_joint_error_deg`` the largest joint tracking error; ``max_torque_ratio`` the
    largest requested torque over its limit (above 1: saturated); ``saturation``
    ``{joint: seconds}`` how long each joint that reached its limit was at it, and
    ``saturation_time`` how long any joint was (s, from the start of the motion);
    ``max_com_error`` the largest distance between the simulated and the planned centre of
    mass from the start of the motion (m; NaN when the recording has no planned CoM);
    ``side_contacts`` every :class:`SideContact` from the start of the motion, in time order
    (information: not part of :attr:`flat`).
    """

    speed: float
    duration: float
    simulated: float
    fall_time: float | None
    contacts: dict[str, ContactReport]
    max_joint_error_deg: float
    max_torque_ratio: float
    saturation: dict[str, float]
    saturation_time: float
    max_com_error: float = float("nan")
    side_contacts: tuple[SideContact, ...] = ()

    @property
    def flat(self) -> bool:
        """Whether every active sole stayed flat and in place and the robot did not fall."""
        return self.fall_time is None and all(
            c.tilt_time is None and c.edge_time is None and c.slip_time is None
            for c in self.contacts.values()
        )

    def summary(self) -> str:
        """One sentence: what broke first, and when."""
        events = [
            (time, f"{c.contact} {what} at {time:.3f} s")
            for c in self.contacts.values()
            for time, what in (
                (c.edge_time, "tilts onto an edge"),
                (c.tilt_time, f"tilts by more than the threshold (max {c.max_tilt_deg:.1f} deg)"),
                (c.slip_time, "slips"),
            )
            if time is not None
        ]
        events += [
            (c.plan_outside_time, f"{c.contact}: the plan's wrench leaves the true CWC ({c.plan_outside_row})"
             f" at {c.plan_outside_time:.3f} s")
            for c in self.contacts.values()
            if c.plan_outside_time is not None
        ]  # fmt: skip
        if self.fall_time is not None:
            events.append((self.fall_time, f"the robot falls at {self.fall_time:.3f} s"))
        notes = "".join(
            f" ({c.contact} rolls on an edge while lightly loaded at {c.light_edge_time:.3f} s)"
            for c in self.contacts.values()
            if c.light_edge_time is not None
        )
        notes += "".join(f" ({side.describe()})" for side in self.side_contacts)
        if self.saturation:
            worst = sorted(self.saturation.items(), key=lambda item: -item[1])
            named = ", ".join(f"{joint} {seconds:.3f} s" for joint, seconds in worst[:5])
            more = f" and {len(worst) - 5} more" if len(worst) > 5 else ""
            notes += (
                f"; torque limits reached for {self.saturation_time:.3f} s ({named}{more}):"
                " simulated with clamped torques"
            )
        if not events:
            return f"x{self.speed:g}: soles stay flat and in place{notes}"
        return f"x{self.speed:g}: " + "; ".join(text for _, text in sorted(events)) + notes


def report_table(reports: list[SimReport]) -> str:
    """Text table, one row per speed factor and active sole, then one summary line each;
    ``side ms`` is the sole's longest side contact (:class:`SideContact`, ms)."""
    header = (
        f"{'speed':>5} {'flat':>4} {'contact':<11} {'tilt deg':>8} {'edge at':>8} {'slip mm':>7}"
        f" {'yaw deg':>7} {'CoP margin mm':>13} {'|df| N':>7} {'|dtau| Nm':>9}"
        f" {'joint err deg':>13} {'CoM err mm':>10} {'torque use':>10} {'sat s':>6} {'fall at':>7}"
        f" {'side ms':>7}"
    )
    lines = [header, "-" * len(header)]
    for report in reports:
        for c in report.contacts.values():
            sides = [side.duration for side in report.side_contacts if side.contact == c.contact]
            lines.append(
                f"{report.speed:>5.2f} {'yes' if report.flat else 'NO':>4} {c.contact:<11}"
                f" {c.max_tilt_deg:>8.2f} {format_time(c.edge_time):>8} {1e3 * c.max_slip:>7.2f}"
                f" {c.max_yaw_deg:>7.2f} {1e3 * c.cop_margin:>13.1f} {c.force_error:>7.1f}"
                f" {c.torque_error:>9.2f} {report.max_joint_error_deg:>13.2f}"
                f" {1e3 * report.max_com_error:>10.1f}"
                f" {report.max_torque_ratio:>10.2f} {report.saturation_time:>6.3f}"
                f" {format_time(report.fall_time):>7} {f'{1e3 * max(sides):.0f}' if sides else '-':>7}"
            )
    lines.append("")
    lines.extend(report.summary() for report in reports)
    return "\n".join(lines)


def format_time(value: float | None) -> str:
    """A time (s) to 1 ms, ``-`` for none (an event that did not happen)."""
    return "-" if value is None else f"{value:.3f}"
