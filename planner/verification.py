"""Check a :class:`~planner.solution.Solution` with pinocchio numerics only.

Nothing here reuses the NLP's CasADi functions: dynamics are checked with
``pin.rnea`` and frame Jacobians, contacts with ``pin.framesForwardKinematics``,
cones with :class:`planner.cwc.ContactWrenchCone`. Checks at the knots decide
``ok``, and so do the limits, the planning cones and the swing clearance on a dense grid of the
scheme's interpolant (:meth:`Solution.sample`, :data:`BETWEEN_SAMPLES` per interval), which the
NLP keeps between the points (:mod:`planner.between`, :mod:`planner.clearance`); the contact
drift and the inverse-dynamics torques between the knots are reported to show the
discretization error. Each swing (:func:`planner.swing.swing_runs`) reports its peak height
and fails when its sole stays within :data:`LEAST_SWING_HEIGHT` of the surfaces it leaves and
lands on: a foot that slides along the ground.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from planner.clearance import CLEARANCE_TOLERANCE
from planner.constants import GRAVITY
from planner.contact import cone_from_spec
from planner.environment import solid
from planner.schemes import scheme_named
from planner.solution import Solution
from planner.swing import swing_runs
from robots import Robot

LEAST_SWING_HEIGHT = 0.01
"""Height (m) a swing's sole must rise above: the least, over its corners and over the planes
of the footholds it leaves and lands on, of its height, at its highest sample."""


@dataclass(frozen=True)
class Check:
    """One verification: the worst value found, where, and the tolerance (a most value, or a
    least one with ``least=True``)."""

    name: str
    worst: float
    t: float
    tolerance: float
    decides: bool = True
    least: bool = False

    @property
    def ok(self) -> bool:
        if not self.decides:
            return True
        return self.worst >= self.tolerance if self.least else self.worst <= self.tolerance


@dataclass(frozen=True)
class Report:
    checks: list[Check]

    @property
    def ok(self) -> bool:
        return all(c.ok for c in self.checks)

    def __getitem__(self, name: str) -> Check:
        return next(c for c in self.checks if c.name == name)

    def __str__(self) -> str:
        lines = [f"{'check':<58} {'worst':>11} {'at t (s)':>9} {'tolerance':>10}  result"]
        for c in self.checks:
            verdict = ("ok" if c.ok else "FAIL") if c.decides else "info"
            lines.append(
                f"{c.name:<58} {c.worst:>11.3e} {c.t:>9.3f} {c.tolerance:>10.1e}  {verdict}"
            )
        return "\n".join(lines)


def dynamics_residual(
    model: pin.Model,
    frames: dict[str, str],
    q: np.ndarray,
    v: np.ndarray,
    a: np.ndarray,
    wrenches: dict[str, np.ndarray],
    tau: np.ndarray | None,
) -> np.ndarray:
    """``rnea(q, v, a) - S^T tau - sum_i J_i^T w_i`` (nv,), N and N m.

    With ``tau=None`` (centroidal dynamics) only the six base rows are returned.
    """
    data = model.createData()
    residual = pin.rnea(model, data, q, v, a).copy()
    pin.computeJointJacobians(model, data, q)
    pin.framesForwardKinematics(model, data, q)
    for contact, w in wrenches.items():
        jac = pin.getFrameJacobian(model, data, model.getFrameId(frames[contact]), pin.LOCAL)
        residual -= jac.T @ w
    if tau is None:
        return residual[:6]
    residual[6:] -= tau
    return residual


def check_solution(solution: Solution, robot: Robot, tolerance: float = 1e-6) -> Report:
    """Dynamics, contacts, cones, limits and keyframes of a solution of ``robot``
    (``robots.load_for(solution.robot, solution.robot_source)``; :func:`planner.verify` loads it)."""
    model = robot.model
    weight = robot.mass * GRAVITY
    frames = {c: robot.contacts[c].frame for c in solution.contacts}
    footholds = _footholds(solution)
    t = solution.t
    checks = []

    residuals = np.array(
        [
            dynamics_residual(
                model,
                frames,
                solution.q[k],
                solution.v[k],
                solution.a[k],
                {c: solution.wrenches[c][k] for c in solution.contacts},
                None if solution.tau is None else solution.tau[k],
            )
            for k in range(len(t))
        ]
    )
    base = np.abs(residuals[:, :6]).max(axis=1) / weight
    checks.append(Check("dynamics: base rows / m g", base.max(), t[base.argmax()], tolerance))
    if solution.tau is not None:
        joints = np.abs(residuals[:, 6:]).max(axis=1)
        checks.append(
            Check("dynamics: joint rows (N m)", joints.max(), t[joints.argmax()], 1e3 * tolerance)
        )

    drift_p, drift_r = _drift(model, frames, footholds, solution.q, solution.active, range(len(t)))
    checks.append(
        Check("contact drift at knots: position (m)", drift_p.max(), t[drift_p.argmax()], tolerance)
    )
    checks.append(
        Check(
            "contact drift at knots: rotation (rad)", drift_r.max(), t[drift_r.argmax()], tolerance
        )
    )

    for name, specs in (("planning", solution.cones), ("true", solution.true_cones)):
        worst, when = -np.inf, 0.0
        for c, spec in specs.items():
            rows = cone_from_spec(spec).rows(solution.wrenches[c]) / weight
            rows[~solution.active[c]] = -np.inf
            if rows.max() > worst:
                worst, when = rows.max(), t[np.unravel_index(rows.argmax(), rows.shape)[0]]
        checks.append(
            Check(f"{name} CWC: max U w / m g", worst, when, tolerance, decides=name == "planning")
        )

    lo, hi = robot.q_min, robot.q_max
    excess = np.maximum(solution.q[:, 7:] - hi, lo - solution.q[:, 7:]).max(axis=1)
    checks.append(Check("joint position limits (rad)", excess.max(), t[excess.argmax()], tolerance))
    vmax = np.where(robot.v_max > 1e10, np.inf, robot.v_max)
    excess = (np.abs(solution.v[:, 6:]) - vmax).max(axis=1)
    checks.append(
        Check("joint velocity limits (rad/s)", excess.max(), t[excess.argmax()], tolerance)
    )
    if solution.tau is not None:
        excess = (np.abs(solution.tau) - robot.tau_max).max(axis=1)
        checks.append(
            Check("joint torque limits (N m)", excess.max(), t[excess.argmax()], 1e3 * tolerance)
        )

    checks += _keyframe_checks(model, solution, tolerance)

    dense = dense_times(solution)
    sampled = solution.sample(dense, model)
    checks += _between_checks(robot, solution, dense, sampled, tolerance)
    checks += _swing_checks(robot, solution, footholds, dense, sampled["q"])
    active = {c: solution.active_at(c, dense) for c in solution.contacts}
    drift_p, drift_r = _drift(
        model, frames, footholds, sampled["q"], active, range(len(dense)), dense, t
    )
    checks.append(
        Check(
            "contact drift between knots: position (m)",
            drift_p.max(),
            dense[drift_p.argmax()],
            0,
            False,
        )
    )
    checks.append(
        Check(
            "contact drift between knots: rotation (rad)",
            drift_r.max(),
            dense[drift_r.argmax()],
            0,
            False,
        )
    )
    return Report(checks)


BETWEEN_SAMPLES = 10
"""Samples per interval of the dense grid the checks between the knots use (its ends included)."""


def dense_times(solution: Solution, samples: int = BETWEEN_SAMPLES) -> np.ndarray:
    """Times (s): ``samples`` equally spaced in every interval of the scheme, from its left end,
    then the last knot."""
    stride = scheme_named(solution.scheme).points_per_interval
    ends = solution.t[::stride]
    fractions = np.arange(samples) / samples
    inner = (ends[:-1, None] + np.diff(ends)[:, None] * fractions).ravel()
    return np.append(inner, solution.t[-1])


def _worst(values: np.ndarray, times: np.ndarray) -> tuple[float, float]:
    """The largest of ``values`` (n, m) (0 when empty) and the time of its row."""
    if values.size == 0:
        return 0.0, float(times[0])
    per_time = values.max(axis=1)
    return float(per_time.max()), float(times[per_time.argmax()])


def _between_checks(
    robot: Robot, solution: Solution, times: np.ndarray, sampled: dict, tolerance: float
) -> list[Check]:
    """The limits, the planning cones and the swing clearance on the interpolant at ``times``
    (``sampled`` there, :meth:`Solution.sample`), as the NLP's rows between the points keep them
    (:mod:`planner.between`, :mod:`planner.clearance`); the torques of inverse dynamics there
    for information (the dynamics hold at the points only)."""
    weight = robot.mass * GRAVITY
    checks = []
    excess = np.maximum(sampled["q"][:, 7:] - robot.q_max, robot.q_min - sampled["q"][:, 7:])
    worst, when = _worst(excess, times)
    checks.append(Check("joint position limits between knots (rad)", worst, when, tolerance))
    vmax = np.where(robot.v_max > 1e10, np.inf, robot.v_max)
    worst, when = _worst(np.abs(sampled["v"][:, 6:]) - vmax, times)
    checks.append(Check("joint velocity limits between knots (rad/s)", worst, when, tolerance))
    if solution.tau is not None:
        worst, when = _worst(np.abs(sampled["tau"]) - robot.tau_max, times)
        checks.append(Check("joint torque limits between knots (N m)", worst, when, 1e3 * tolerance))
    frames = {c: robot.contacts[c].frame for c in solution.contacts}
    inverse = np.array(
        [
            dynamics_residual(
                robot.model,
                frames,
                sampled["q"][n],
                sampled["v"][n],
                sampled["a"][n],
                {c: sampled["wrenches"][c][n] for c in solution.contacts},
                np.zeros(robot.model.nv - 6),
            )[6:]
            for n in range(len(times))
        ]
    )
    worst, when = _worst(np.abs(inverse) - robot.tau_max, times)
    checks.append(
        Check("inverse-dynamics torque beyond limits between knots (N m)", worst, when, 0, False)
    )
    worst, when = -np.inf, float(times[0])
    for c, spec in solution.cones.items():
        rows = cone_from_spec(spec).rows(sampled["wrenches"][c]) / weight
        if rows.max() > worst:
            worst, when = float(rows.max()), float(times[rows.max(axis=1).argmax()])
    checks.append(Check("planning CWC between knots: max U w / m g", worst, when, tolerance))
    depth, when = _penetration(robot, solution, times, sampled["q"])
    checks.append(
        Check("swing clearance between knots: depth in a surface (m)", depth, when, CLEARANCE_TOLERANCE)
    )
    return checks


def _penetration(
    robot: Robot, solution: Solution, times: np.ndarray, qs: np.ndarray
) -> tuple[float, float]:
    """The deepest (m, 0 if none) any swing point of a contact off the surfaces at ``times``
    (``qs`` there) reaches into the solid body (:func:`planner.environment.solid`) of a surface
    the solution stands on or below the ground plane (when a stance is on the ground), and when."""
    model, data = robot.model, robot.model.createData()
    solids = [solid(surface) for surface in solution.stance_surfaces()]
    ground = any(key not in solution.surfaces for key in solution.footholds)
    deepest, when = 0.0, float(times[0])
    off = {c: ~solution.active_at(c, times) for c in solution.contacts}
    for n, q in enumerate(qs):
        swinging = [c for c in solution.contacts if off[c][n]]
        if not swinging:
            continue
        pin.framesForwardKinematics(model, data, q)
        for c in swinging:
            sole = data.oMf[model.getFrameId(robot.contacts[c].frame)]
            corners = np.array([[x, y, 0.0] for x, y in robot.contacts[c].swing_points()])
            world = corners @ sole.rotation.T + sole.translation
            depths = [-world[:, 2]] if ground else []
            for box in solids:
                local = (world - box.centre) @ box.rotation
                depths.append((box.half_sizes - np.abs(local)).min(axis=1))
            depth = float(np.max(depths)) if depths else 0.0
            if depth > deepest:
                deepest, when = depth, float(times[n])
    return deepest, when


def _footholds(solution: Solution) -> dict[str, list[tuple[int, pin.SE3]]]:
    """Per contact, (first point, world sole placement) of its stances, on their surfaces."""
    out: dict[str, list[tuple[int, pin.SE3]]] = {c: [] for c in solution.contacts}
    for key in solution.footholds:
        contact, first = key.rsplit("@", 1)
        out[contact].append((int(first), solution.foothold_placement(key)))
    for c in out:
        out[c].sort(key=lambda item: item[0])
    return out


KNOT_ROUNDING = 1e-9
"""Time (s) within which a sample time is taken at a knot (rounding of the sampled grid)."""


def _drift(model, frames, footholds, qs, active, indices, times=None, knot_times=None):
    """Distance (m) and rotation (rad) of active soles from their footholds.

    ``qs[k]`` at ``times[k]`` (s) between the knots ``knot_times`` (or at knot k when ``times``
    is None); an active sole is compared with the foothold of the stance under way there: the
    last stance begun at a knot at or before the time, a time within :data:`KNOT_ROUNDING` of a
    knot taken at it. (:func:`planner.solution.active_between` interpolates the flags, so a
    time an ulp before a stance's first knot reads active: taken before that knot, a hand whose
    only stance starts after t = 0 had no foothold there.)"""
    data = model.createData()
    dp, dr = np.zeros(len(qs)), np.zeros(len(qs))
    for k in indices:
        pin.framesForwardKinematics(model, data, qs[k])
        for c, stances in footholds.items():
            if not active[c][k] or not stances:
                continue
            point = (
                k
                if times is None
                else int(np.searchsorted(knot_times, times[k] + KNOT_ROUNDING, side="right") - 1)
            )
            foothold = [f for first, f in stances if first <= point][-1]
            error = foothold.actInv(data.oMf[model.getFrameId(frames[c])])
            dp[k] = max(dp[k], np.linalg.norm(error.translation))
            dr[k] = max(dr[k], np.linalg.norm(pin.log3(error.rotation)))
    return dp, dr


def _swing_checks(
    robot: Robot,
    solution: Solution,
    footholds: dict[str, list[tuple[int, pin.SE3]]],
    times: np.ndarray,
    qs: np.ndarray,
) -> list[Check]:
    """One check per swing: its peak height (m), the highest over the knots and ``times``
    (``qs`` sampled there) within the swing of the least height of the sole's swing points
    above the planes of the footholds it leaves and lands on; it must be at least
    :data:`LEAST_SWING_HEIGHT`."""
    model, data = robot.model, robot.model.createData()
    t = solution.t
    checks = []
    for c in solution.contacts:
        stances = dict(footholds[c])
        frame = model.getFrameId(robot.contacts[c].frame)
        points = np.array([[x, y, 0.0] for x, y in robot.contacts[c].swing_points()])
        for a, b in swing_runs(solution.active[c]):
            planes = [f for first, f in footholds[c] if first <= a][-1:] + [stances[b]]
            inside = (times > t[a]) & (times < t[b])
            when = np.concatenate([t[a + 1 : b], times[inside]])
            configurations = np.concatenate([solution.q[a + 1 : b], qs[inside]])
            heights = []
            for q in configurations:
                pin.framesForwardKinematics(model, data, q)
                sole = data.oMf[frame]
                world = points @ sole.rotation.T + sole.translation
                heights.append(
                    min(float(((world - f.translation) @ f.rotation[:, 2]).min()) for f in planes)
                )
            peak = int(np.argmax(heights))
            checks.append(
                Check(
                    f"swing of {c} at {t[a]:.2f}-{t[b]:.2f} s: peak (m)",
                    float(heights[peak]),
                    float(when[peak]),
                    LEAST_SWING_HEIGHT,
                    least=True,
                )
            )
    return checks


def _keyframe_checks(model: pin.Model, solution: Solution, tolerance: float) -> list[Check]:
    data = model.createData()
    worst, when = 0.0, 0.0
    for kf in solution.keyframes:
        k = kf["point"]
        q = solution.q[k]
        pin.framesForwardKinematics(model, data, q)
        errors = []
        if kf.get("com") is not None:
            target = np.array(kf["com"], float)
            com = pin.centerOfMass(model, data, q)
            errors.append(np.nanmax(np.abs(com - target)) - kf["tolerance"])
        for frame, target in kf.get("frames", {}).items():
            target = np.array(target, float)
            position = data.oMf[model.getFrameId(frame)].translation
            errors.append(np.nanmax(np.abs(position - target)) - kf["tolerance"])
        for joint, value in kf.get("posture", {}).items():
            errors.append(abs(q[model.idx_qs[model.getJointId(joint)]] - value) - kf["tolerance"])
        if errors and max(errors) > worst:
            worst, when = max(errors), solution.t[k]
    return [Check("keyframes: error beyond tolerance", worst, when, tolerance)]

