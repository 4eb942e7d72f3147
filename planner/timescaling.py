"""Analysis of time-optimal motions: saturated constraints, and replays k times faster.

A time-optimal motion is bang-bang: at every instant some constraint is
saturated, so replaying it faster must leave the cone somewhere (Caron, Pham
and Nakamura, section V). :func:`saturation` lists the saturated planning-CWC
rows and torque limits at every knot; :func:`time_scaling` replays the motion
``k`` times faster, ``q_k(t) = q(k t)``, ``v_k = k v``, ``a_k = k^2 a``, and
computes with pinocchio's numeric inverse dynamics the contact wrench that the
replay needs. In single support that wrench is determined by the six
unactuated rows of the equation of motion::

    rnea(q, v_k, a_k)[:6] = J[:, :6]^T w

with ``J`` the sole frame's Jacobian in its own frame (``pin.LOCAL``), so ``w``
is in the sole frame at the sole centre, like :attr:`Solution.wrenches`.
Violations are the largest row of ``U w / (m g)`` (``U`` the cone's face
matrix): positive means outside the cone, by that many body weights (friction
rows) or body weights times metres (CoP and yaw rows). Since the required wrench is
``w(k) = k^2 w(1) + (1 - k^2) w_static`` (``w_static`` that of the same posture at
rest), a row saturated at ``k = 1`` is violated by ``(k^2 - 1)`` times its static
margin: ``mu (k^2 - 1)`` body weights for a friction row, which is why friction rows
are often the worst by this measure even where CoP and yaw rows break too.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from planner import checks
from planner.constants import GRAVITY
from planner.contact import cone_from_spec
from planner.errors import ProblemError
from planner.solution import Solution
from robots import Robot


@dataclass(frozen=True)
class Saturation:
    """Saturated constraints at every knot.

    Attributes
    ----------
    t:
        Knot times (K,), s.
    cwc:
        Per knot, the saturated planning-CWC rows of the active contacts, named
        ``"<row> of <contact>"`` with ``<row>`` from :meth:`ContactWrenchCone.row_names`.
    torque:
        Per knot, the joints at a torque limit, named ``"torque <joint> +"`` or ``"torque <joint> -"``.
    """

    t: np.ndarray
    cwc: list[tuple[str, ...]]
    torque: list[tuple[str, ...]]

    def counts(self) -> dict[str, int]:
        """Number of knots at which each constraint is saturated, most frequent first."""
        counts: dict[str, int] = {}
        for names in (*self.cwc, *self.torque):
            for name in names:
                counts[name] = counts.get(name, 0) + 1
        return dict(sorted(counts.items(), key=lambda item: -item[1]))

    def group_fractions(self) -> dict[str, float]:
        """Fraction of knots with a saturated row of each kind: friction, CoP, yaw, torque, any CWC."""
        n = len(self.t)
        kinds = {"friction": ("friction",), "CoP": ("CoP",), "yaw": ("yaw-min", "yaw-max")}
        out = {
            kind: sum(any(name.startswith(prefixes) for name in names) for names in self.cwc) / n
            for kind, prefixes in kinds.items()
        }
        out["torque"] = sum(bool(names) for names in self.torque) / n
        out["any CWC"] = sum(bool(names) for names in self.cwc) / n
        return out

    def summary(self, top: int = 8) -> str:
        """Fractions of knots per kind of constraint, then the ``top`` most often saturated rows."""
        fractions = self.group_fractions()
        lines = ["knots with a saturated row: " + ", ".join(f"{k} {v:.0%}" for k, v in fractions.items())]
        counts = list(self.counts().items())
        lines += [f"  {name:<36} {count:>4} of {len(self.t)} knots" for name, count in counts[:top]]
        if len(counts) > top:
            lines.append(f"  ... and {len(counts) - top} more")
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.summary()


def saturation(solution: Solution, robot: Robot, tol: float = 1e-4) -> Saturation:
    """Planning-CWC rows and torque limits saturated at each knot of ``solution`` of ``robot``
    (``robots.load_for(solution.robot, solution.robot_source)``).

    A CWC row is saturated where ``U w / (m g) >= -tol`` (for a CoP row ``tol`` is
    the CoP's distance to the planning edge in m, times ``f_z / (m g)``), at the knots
    where the contact carries load (:meth:`Solution.loaded`: not where it lifts off or
    touches down, whose zero wrench sits on every row); a torque where
    ``|tau| >= (1 - tol) tau_max``.
    """
    weight = robot.mass * GRAVITY
    K = len(solution.t)
    cwc: list[list[str]] = [[] for _ in range(K)]
    for contact, spec in solution.cones.items():
        cone = cone_from_spec(spec)
        rows = cone.rows(solution.wrenches[contact]) / weight
        for k in np.flatnonzero(solution.loaded(contact)):
            cwc[k] += [f"{cone.row_names()[r]} of {contact}" for r in np.flatnonzero(rows[k] >= -tol)]
    torque: list[tuple[str, ...]] = [() for _ in range(K)]
    if solution.tau is not None:
        ratio = solution.tau / robot.tau_max
        torque = [
            tuple(
                f"torque {robot.joint_names[j]} {'+' if ratio[k, j] > 0 else '-'}"
                for j in np.flatnonzero(np.abs(ratio[k]) >= 1 - tol)
            )
            for k in range(K)
        ]
    return Saturation(solution.t.copy(), [tuple(names) for names in cwc], torque)


@dataclass(frozen=True)
class TimeScaling:
    """Result of :func:`time_scaling`.

    Attributes
    ----------
    table:
        One dict per factor, in the order given: ``factor``; ``planning_violation`` and
        ``true_violation``, the largest ``U w / (m g)`` of each cone (positive: outside);
        ``planning_row``/``true_row``, the row reaching it (``"<row> of <contact>"``);
        ``planning_time``/``true_time``, where, in the *original* motion's time (s).
        Compatible with :func:`planner.viz.plots.plot_time_scaling`.
    tolerance:
        Violation above which a cone counts as broken.
    samples:
        Number of time samples evaluated (single-support points).
    skipped:
        Number of time samples skipped (no contact, or several: the wrench is not determined).
    """

    table: list[dict[str, Any]]
    tolerance: float
    samples: int = 0
    skipped: int = 0

    def breaks(self, cone: str = "true") -> dict[str, Any] | None:
        """The row of the smallest factor at which ``cone`` ("planning" or "true") breaks, or None."""
        broken = [row for row in self.table if row[f"{cone}_violation"] > self.tolerance]
        return min(broken, key=lambda row: row["factor"]) if broken else None

    def __str__(self) -> str:
        lines = [
            f"{'factor':>6} {'planning U w/mg':>16} {'worst planning row':<24} {'true U w/mg':>12}"
            f" {'worst true row':<24} {'at t (s)':>8}"
        ]
        for row in self.table:
            lines.append(
                f"{row['factor']:>6.3f} {row['planning_violation']:>16.3e} {row['planning_row']:<24}"
                f" {row['true_violation']:>12.3e} {row['true_row']:<24} {row['true_time']:>8.3f}"
            )
        for cone in ("planning", "true"):
            row = self.breaks(cone)
            if row is None:
                lines.append(f"{cone} cone holds at every factor")
            else:
                where = f"{row[f'{cone}_row']}, t = {row[f'{cone}_time']:.3f} s"
                lines.append(f"{cone} cone breaks first at k = {row['factor']:g} ({where})")
        skipped = f", {self.skipped} skipped (not in single support)" if self.skipped else ""
        lines.append(
            f"({self.samples} single-support samples{skipped}; t is the time in the original motion; "
            f"broken means above {self.tolerance:g})"
        )
        return "\n".join(lines)


def required_wrench(
    model: pin.Model, data: pin.Data, frame_id: int, q: np.ndarray, v: np.ndarray, a: np.ndarray
) -> np.ndarray:
    """Wrench (6,) on a single support sole (its frame, at its origin; N, N m) that ``(q, v, a)`` needs.

    Solves the six unactuated rows ``rnea(q, v, a)[:6] = J[:, :6]^T w``.
    """
    base = pin.rnea(model, data, q, v, a)[:6]
    jacobian = pin.computeFrameJacobian(model, data, q, frame_id, pin.LOCAL)
    return np.linalg.solve(jacobian[:, :6].T, base)


def time_scaling(
    solution: Solution,
    robot: Robot,
    factors: Sequence[float],
    samples_per_interval: int = 1,
    tolerance: float = 1e-5,
) -> TimeScaling:
    """Replay ``solution`` ``k`` times faster for each ``k`` in ``factors`` and check both cones.

    Parameters
    ----------
    solution:
        A planned motion; points where exactly one contact is active are evaluated.
    robot:
        Its robot (``robots.load_for(solution.robot, solution.robot_source)``).
    factors:
        Speed-up factors ``k`` (> 0); ``k = 1`` is the motion as planned.
    samples_per_interval:
        Time samples per collocation interval (1: the knots, where the plan satisfies
        its dynamics; more: also between knots, on :meth:`Solution.sample`, which adds
        the discretization error of the plan).
    tolerance:
        Violation (``U w / (m g)``) above which a cone counts as broken.
    """
    factors = [checks.positive("factors", k, ProblemError, note="a time-scaling factor") for k in factors]
    if not factors:
        raise ProblemError("time_scaling needs at least one positive factor", name="factors", value=[])
    samples_per_interval = checks.integer("samples_per_interval", samples_per_interval, ProblemError, 1)
    model, data = robot.model, robot.model.createData()
    weight = robot.mass * GRAVITY
    t = solution.t
    times = np.unique(
        np.concatenate([np.linspace(t[k], t[k + 1], samples_per_interval + 1) for k in range(len(t) - 1)])
    )
    sampled = solution.sample(times, model)
    active = np.array([solution.active_at(c, times) for c in solution.contacts])
    single = np.flatnonzero(active.sum(axis=0) == 1)
    if single.size == 0:
        raise ProblemError(
            "time scaling needs single-support points; the motion has none", name="solution", value=None
        )
    contacts = [solution.contacts[int(np.argmax(active[:, i]))] for i in single]
    frame_ids = {c: model.getFrameId(robot.contacts[c].frame) for c in solution.contacts}
    cones = {
        name: {c: cone_from_spec(spec) for c, spec in specs.items()}
        for name, specs in (("planning", solution.cones), ("true", solution.true_cones))
    }
    table = []
    for k in factors:
        worst = {name: (-np.inf, "", 0.0) for name in cones}
        for i, contact in zip(single, contacts, strict=True):
            w = required_wrench(
                model, data, frame_ids[contact], sampled["q"][i], k * sampled["v"][i], k * k * sampled["a"][i]
            )
            for name, by_contact in cones.items():
                cone = by_contact[contact]
                rows = cone.rows(w) / weight
                r = int(np.argmax(rows))
                if rows[r] > worst[name][0]:
                    worst[name] = (float(rows[r]), f"{cone.row_names()[r]} of {contact}", float(times[i]))
        row: dict[str, Any] = {"factor": k}
        for name, (value, where, when) in worst.items():
            row |= {f"{name}_violation": value, f"{name}_row": where, f"{name}_time": when}
        table.append(row)
    return TimeScaling(table, tolerance, int(single.size), int(times.size - single.size))
