"""Events, per-speed reports and plots from a simulation :class:`~planner.sim.measure.Recording`.

Events are looked for from the start of the motion (``t >= 0``), for each sole only while
the reference has it active (between two active knots):

* **tilt**: the angle between the sole's z axis and the planned sole's z axis (the normal
  of the surface it stands on: a sole on a ramp is meant to be tilted) exceeds ``tilt_deg``;
* **edge**: for at least ``edge_duration`` s, fewer than three of the sole's contact
  points carry a normal force or they lie on one line: the foot rotates about an edge
  or a corner, or lifts off; counted while the plan has the sole carry at least
  ``edge_load`` of the robot's weight. A sole planned to carry less (unloading before
  lift-off or loading after touch-down, in double support) has its CoP set by small
  tracking errors (12 mm of CoP under 200 N is 2.4 N m, under a milliradian of ankle
  error at the default gains): its line contacts are reported apart
  (``light_edge_time``, "rolls on an edge while lightly loaded") and do not make the
  motion "not flat"; tilt and slip events still apply to it;
* **slip**: the sole centre moves horizontally by more than ``slip`` m, or the sole turns
  about the vertical by more than ``yaw_deg``, from where it was when the contact became
  active (its position at ``t = 0`` for a contact active from the start);
* **fall**: the base height drops below ``fall_fraction`` of its initial value
  (the simulation stops there).

* **plan outside the cone**: the reference's expected wrench of an active sole leaves the
  sole's true CWC by more than ``plan_tolerance`` of the weight (N, or N m per m of sole
  half size: the margins of :meth:`~planner.cwc.ContactWrenchCone.margins` divided by
  ``m g``): no controller can realise such a plan without the sole tipping or slipping;
  reported with the first time and the row (e.g. ``cop +x``);
* **torque saturation**: a joint whose requested torque is at its limit (within
  ``SATURATION`` of it) or above, from the start of the motion on: MuJoCo applied the
  clamped torque, so what was simulated is the motion *with clamped torques*. Reported
  per joint (seconds) and as the time any joint saturates.

* **side contact** (information: it does not make the motion "not flat"): a sole, active or
  swinging, touches a terrain block anywhere but its top face (``Recording.side``, see
  :mod:`planner.sim.measure`): one :class:`SideContact` per episode (steps on the same block,
  gaps shorter than ``side_gap`` bridged: a toe bouncing off a riser for 40 ms is one episode,
  not six), with its start, length, largest penetration and force.

Wrench tracking errors compare the measured sole wrench with the reference's expected one
(``Recording.expected``) over the motion, as RMS of the force
and torque error norms (N, N m).

A walk (a plan where some sole lands again: :func:`walk_report`) also gets, per stance, the
error of the sole centre from its planned foothold, its tilt, edge and slip, and the distance
the soles' midpoint walked against the plan.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from planner.constants import GRAVITY
from planner.contact import ContactSurface
from planner.sim.measure import Recording

#: A torque counts as saturated from this fraction of its limit on (QP controllers sit on it).
SATURATION = 1.0 - 1e-3


@dataclass(frozen=True)
class Thresholds:
    """Event thresholds (see module docstring); angles in degrees, lengths in m, time in s."""

    tilt_deg: float = 2.0
    slip: float = 5e-3
    yaw_deg: float = 2.0
    edge_duration: float = 0.02
    edge_load: float = 0.25
    fall_fraction: float = 0.6
    plan_tolerance: float = 1e-3
    side_gap: float = 0.02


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


def summarize(
    recording: Recording,
    soles: dict[str, ContactSurface],
    speed: float,
    mass: float,
    thresholds: Thresholds | None = None,
) -> SimReport:
    """Report of one simulation (a motion replayed at ``speed``; robot mass in kg)."""
    thresholds = thresholds or Thresholds()
    t = recording.t
    motion = t >= 0
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    edge_steps = max(1, int(round(thresholds.edge_duration / dt)))
    in_motion = motion & (t <= recording.duration)
    contacts = {}
    for name, sole in soles.items():
        active = motion & recording.active[name]
        if not active.any():
            continue
        rotation = recording.rotation[name]
        tilt = tilt_deg(recording, name)
        heading = np.arctan2(rotation[:, 1, 0], rotation[:, 0, 0])
        start = _run_starts(active)
        position = recording.position[name]
        slip = np.linalg.norm(position[:, :2] - position[start, :2], axis=1)
        yaw = np.degrees(np.angle(np.exp(1j * (heading - heading[start]))))
        wrench = recording.wrench[name]
        loaded = active & (wrench[:, 2] > 0.01 * mass * GRAVITY)
        cop = np.stack([-wrench[loaded, 4], wrench[loaded, 3]], 1) / wrench[loaded, 2:3]
        margin = np.minimum(sole.half_length - np.abs(cop[:, 0]), sole.half_width - np.abs(cop[:, 1]))
        error = (wrench - recording.expected[name])[in_motion & active]
        heavy = recording.expected[name][:, 2] >= thresholds.edge_load * mass * GRAVITY
        line = active & recording.line[name]
        slipped = (slip > thresholds.slip) | (np.abs(yaw) > thresholds.yaw_deg)
        cone = sole.cone()
        plan_margins = cone.margins(recording.expected[name]) / (mass * GRAVITY)
        planned = in_motion & active
        outside = planned & (plan_margins.min(axis=1) < -thresholds.plan_tolerance)
        first = int(np.argmax(outside))
        contacts[name] = ContactReport(
            contact=name,
            max_tilt_deg=float(tilt[active].max()),
            max_slip=float(slip[active].max()),
            max_yaw_deg=float(np.abs(yaw[active]).max()),
            cop_margin=float(margin.min()) if len(margin) else float("nan"),
            tilt_time=_first(t, active & (tilt > thresholds.tilt_deg)),
            edge_time=_first(t, _persistent(line & heavy, edge_steps)),
            slip_time=_first(t, active & slipped),
            light_edge_time=_first(t, _persistent(line & ~heavy, edge_steps)),
            force_error=_rms(error[:, :3]),
            torque_error=_rms(error[:, 3:]),
            plan_outside_time=_first(t, outside),
            plan_outside_row=cone.row_names()[int(np.argmin(plan_margins[first]))] if outside.any() else "",
            plan_cone_margin=float(plan_margins[planned].min()) if planned.any() else float("nan"),
        )
    saturated = (recording.torque_ratio >= SATURATION) & motion[:, None]
    fell = recording.base_height[-1] < thresholds.fall_fraction * recording.base_height[0]
    sides = sorted(
        (
            side
            for name in recording.side
            for side in _side_contacts(recording, name, motion, dt, thresholds.side_gap)
        ),
        key=lambda side: (side.time, side.contact),
    )
    return SimReport(
        speed=speed,
        duration=recording.duration,
        simulated=float(t[-1]),
        fall_time=float(t[-1]) if fell else None,
        contacts=contacts,
        max_joint_error_deg=float(np.degrees(recording.joint_error[motion].max())),
        max_torque_ratio=float(recording.torque_ratio[motion].max()),
        saturation={
            joint: float(dt * count)
            for joint, count in zip(recording.joints, saturated.sum(axis=0), strict=True)
            if count
        },
        saturation_time=float(dt * saturated.any(axis=1).sum()),
        max_com_error=(
            float("nan")
            if recording.expected_com is None
            else float(np.linalg.norm(recording.com - recording.expected_com, axis=1)[motion].max())
        ),
        side_contacts=tuple(sides),
    )


def _side_contacts(
    recording: Recording, contact: str, motion: np.ndarray, dt: float, gap: float
) -> list[SideContact]:
    """The side-contact episodes of one sole over ``motion``: runs of steps on the same block,
    joined across gaps shorter than ``gap`` s."""
    block = np.where(motion, recording.side[contact], -1)
    changes = np.flatnonzero(np.diff(np.concatenate([[-1], block, [-1]])))
    runs: list[list[int]] = []  # [block, begin, end)
    for begin, end in zip(changes[:-1], changes[1:], strict=True):
        if block[begin] < 0:
            continue
        if runs and runs[-1][0] == block[begin] and (begin - runs[-1][2]) * dt < gap:
            runs[-1][2] = end
        else:
            runs.append([int(block[begin]), int(begin), int(end)])
    episodes = []
    for surface, begin, end in runs:
        touching = np.flatnonzero(block[begin:end] == surface) + begin
        episodes.append(
            SideContact(
                contact=contact,
                surface=recording.surfaces[surface],
                time=float(recording.t[begin]),
                duration=float(dt * (end - begin)),
                touching=float(dt * len(touching)),
                depth=float(-recording.side_dist[contact][touching].min()),
                force=float(recording.side_force[contact][touching].max()),
            )
        )
    return episodes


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
                f" {c.max_tilt_deg:>8.2f} {_time(c.edge_time):>8} {1e3 * c.max_slip:>7.2f}"
                f" {c.max_yaw_deg:>7.2f} {1e3 * c.cop_margin:>13.1f} {c.force_error:>7.1f}"
                f" {c.torque_error:>9.2f} {report.max_joint_error_deg:>13.2f}"
                f" {1e3 * report.max_com_error:>10.1f}"
                f" {report.max_torque_ratio:>10.2f} {report.saturation_time:>6.3f}"
                f" {_time(report.fall_time):>7} {f'{1e3 * max(sides):.0f}' if sides else '-':>7}"
            )
    lines.append("")
    lines.extend(report.summary() for report in reports)
    return "\n".join(lines)


def plot_cop(
    recordings: dict[float, Recording],
    soles: dict[str, ContactSurface],
    planning: dict[str, tuple[float, float]] | None = None,
) -> Figure:
    """CoP path of each sole that supports the robot (sole frame, mm; x forward drawn up,
    y left drawn left) inside its true rectangle (solid) and, when given, the planning
    rectangle ``{contact: (half_length, half_width)}`` (dashed); one line per speed
    factor, over the motion while the sole is active and loaded."""
    used = [n for n in soles if any(r.active[n][r.t >= 0].any() for r in recordings.values())]
    fig = Figure(figsize=(4.5 * len(used), 5), layout="constrained")
    for ax, name in zip(fig.subplots(1, len(used), squeeze=False)[0], used, strict=True):
        X, Y = 1e3 * soles[name].half_length, 1e3 * soles[name].half_width
        ax.add_patch(Rectangle((-Y, -X), 2 * Y, 2 * X, fill=False, lw=2, label="true sole"))
        if planning and name in planning:
            px, py = (1e3 * s for s in planning[name])
            ax.add_patch(Rectangle((-py, -px), 2 * py, 2 * px, fill=False, ls="--", label="planning"))
        for speed, recording in recordings.items():
            w = recording.wrench[name]
            use = (recording.t >= 0) & recording.active[name] & (w[:, 2] > 1.0)
            ax.plot(-1e3 * w[use, 3] / w[use, 2], -1e3 * w[use, 4] / w[use, 2], label=f"x{speed:g}")
        ax.set(title=f"CoP, {name}", xlabel="-y (mm)", ylabel="x (mm, forward)", aspect="equal")
        ax.set_xlim(-1.3 * Y, 1.3 * Y)
        ax.set_ylim(-1.2 * X, 1.2 * X)
        ax.legend(fontsize="small")
    return fig


def plot_tilt(recordings: dict[float, Recording], threshold_deg: float = 2.0) -> Figure:
    """Tilt of each sole from its planned orientation (deg, :func:`tilt_deg`) over time while it
    is active, one line per speed and sole."""
    fig = Figure(figsize=(8, 4), layout="constrained")
    ax = fig.subplots()
    for speed, recording in recordings.items():
        for name in recording.rotation:
            if not recording.active[name].any():
                continue
            tilt = tilt_deg(recording, name)
            ax.plot(recording.t, np.where(recording.active[name], tilt, np.nan), label=f"x{speed:g} {name}")
    ax.axhline(threshold_deg, color="k", ls=":", label="threshold")
    ax.set(xlabel="time from motion start (s)", ylabel="sole tilt (deg)", ylim=(0, None))
    ax.legend(fontsize="small")
    return fig


def tilt_deg(recording: Recording, contact: str) -> np.ndarray:
    """(n,) angle (deg) between the simulated sole's z axis and the planned sole's
    (``Recording.expected_rotation``), both in the world frame."""
    measured, planned = recording.rotation[contact][:, :, 2], recording.expected_rotation[contact][:, :, 2]
    return np.degrees(np.arccos(np.clip(np.einsum("ni,ni->n", measured, planned), -1.0, 1.0)))


def _run_starts(active: np.ndarray) -> np.ndarray:
    """For each sample, the index where the current run of ``active`` began (0 before any)."""
    begins = active & ~np.concatenate([[False], active[:-1]])
    return np.maximum.accumulate(np.where(begins, np.arange(len(active)), 0))


def _persistent(mask: np.ndarray, steps: int) -> np.ndarray:
    """True at the first sample of every run of at least ``steps`` consecutive Trues."""
    if len(mask) < steps:
        return np.zeros_like(mask)
    full = np.convolve(mask.astype(int), np.ones(steps, dtype=int), "valid") == steps
    return np.concatenate([full, np.zeros(steps - 1, dtype=bool)])


def _first(t: np.ndarray, mask: np.ndarray) -> float | None:
    return float(t[np.argmax(mask)]) if mask.any() else None


def _rms(error: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum(error**2, axis=1)))) if len(error) else float("nan")


def _time(value: float | None) -> str:
    return "-" if value is None else f"{value:.3f}"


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
        edges = _persistent(active & recording.line[contact] & heavy, edge_steps)
        for (point, foothold), first, last in zip(planned, begins, ends, strict=False):
            span = slice(first, last + 1)
            error = float(np.linalg.norm(position[last, :2] - foothold[:2]))
            yaw_error = float(np.degrees(np.angle(np.exp(1j * (heading[last] - foothold[2])))))
            slip = float(np.linalg.norm(position[span, :2] - position[first, :2], axis=1).max())
            max_tilt = float(tilt[span].max())
            edge_time = _first(t[span], edges[span])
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
                f" {s.yaw_error_deg:>11.2f} {s.max_tilt_deg:>8.2f} {_time(s.edge_time):>8}"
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
