"""Events of a simulation :class:`~planner.sim.measure.Recording`: what happened to each sole, per speed.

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

:func:`summarize` gathers them into a :class:`~planner.sim.report.SimReport`; a walk also gets a
per-stance report (:mod:`planner.sim.walk_report`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner import checks
from planner.constants import GRAVITY
from planner.contact import ContactSurface
from planner.errors import SimulationError
from planner.sim.measure import Recording
from planner.sim.report import ContactReport, SideContact, SimReport
from planner.wrench import centre_of_pressure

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

    def __post_init__(self) -> None:
        """Each threshold a finite number >= 0 (``fall_fraction`` in (0, 1]); a
        :class:`SimulationError` names the one that is not."""
        for name in ("tilt_deg", "slip", "yaw_deg", "edge_duration", "edge_load", "plan_tolerance"):
            checks.non_negative(name, getattr(self, name), SimulationError)
        checks.non_negative("side_gap", self.side_gap, SimulationError)
        checks.in_range("fall_fraction", self.fall_fraction, SimulationError, 0.0, 1.0, low_open=True)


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
        cop = centre_of_pressure(wrench[loaded])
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
            tilt_time=first_time(t, active & (tilt > thresholds.tilt_deg)),
            edge_time=first_time(t, persistent_starts(line & heavy, edge_steps)),
            slip_time=first_time(t, active & slipped),
            light_edge_time=first_time(t, persistent_starts(line & ~heavy, edge_steps)),
            force_error=_rms(error[:, :3]),
            torque_error=_rms(error[:, 3:]),
            plan_outside_time=first_time(t, outside),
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


def tilt_deg(recording: Recording, contact: str) -> np.ndarray:
    """(n,) angle (deg) between the simulated sole's z axis and the planned sole's
    (``Recording.expected_rotation``), both in the world frame."""
    measured, planned = recording.rotation[contact][:, :, 2], recording.expected_rotation[contact][:, :, 2]
    return np.degrees(np.arccos(np.clip(np.einsum("ni,ni->n", measured, planned), -1.0, 1.0)))


def _run_starts(active: np.ndarray) -> np.ndarray:
    """For each sample, the index where the current run of ``active`` began (0 before any)."""
    begins = active & ~np.concatenate([[False], active[:-1]])
    return np.maximum.accumulate(np.where(begins, np.arange(len(active)), 0))


def persistent_starts(mask: np.ndarray, steps: int) -> np.ndarray:
    """True at the first sample of every run of at least ``steps`` consecutive Trues."""
    if len(mask) < steps:
        return np.zeros_like(mask)
    full = np.convolve(mask.astype(int), np.ones(steps, dtype=int), "valid") == steps
    return np.concatenate([full, np.zeros(steps - 1, dtype=bool)])


def first_time(t: np.ndarray, mask: np.ndarray) -> float | None:
    """The first of the times ``t`` (s) where ``mask`` holds, ``None`` if it never does."""
    return float(t[np.argmax(mask)]) if mask.any() else None


def _rms(error: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum(error**2, axis=1)))) if len(error) else float("nan")
