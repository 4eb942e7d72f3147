"""Reference motions for the tracking controller: samples, time scaling, inverse dynamics.

A :class:`Reference` holds, at sample times ``t`` (s), the planned pinocchio state
``(q, v, a)``, the feedforward joint torques ``tau`` (N m or N, pinocchio's ``v[6:]``
order) and the contact wrenches ``wrenches`` the motion is expected to produce (ground on
foot, in the sole frame at the sole centre: ``(fx, fy, fz, tx, ty, tz)``, N and N m).
A plan is sampled densely (every 2 ms by default) with its scheme's own interpolant;
between samples everything is interpolated linearly (joint coordinates are linear on
their own; the base is not used by the controller). Before the first sample and after
the last one the reference holds it **at rest**: zero velocity, and the torques and
wrenches of inverse dynamics at ``(q, 0, 0)`` (a plan may start or end with a nonzero
acceleration, whose torques would not hold the robot still).

Feedforward torques come from pinocchio's inverse dynamics of the sampled motion with the
contact wrenches as external forces, ``tau = rnea(q, v, a, fext = wrenches)[6:]``, once
the wrenches satisfy the six unactuated (base) rows
``rnea(q, v, a)[:6] = sum_i J_i[:, :6]^T w_i``, with ``J_i`` the sole frame Jacobian in
the LOCAL frame. The wrenches are **the ones closest to the planned (interpolated)
wrenches that satisfy the base rows** (least squares, forces in units of ``m g``, the
torques ``tx, ty, tz`` in units of ``m g`` times the sole's ``Y, X, X + Y``, as in the
planner's wrench cost): in single support this is the
unique wrench the six base rows determine; in double support the split between the feet
is not determined by the motion, and keeping the plan's split (corrected by the smallest
change the motion requires) is the choice that changes the plan least. At the knots of a
consistent plan the correction vanishes and the torques are the planned ones; between
knots they are what the interpolated motion needs, which the plan does not constrain.

Time scaling (speed factor ``k``): ``q_k(t) = q(k t)``, ``v_k = k v``, ``a_k = k^2 a``, so
``rnea(q, k v, k^2 a) = g(q) + k^2 (M a + C v)``: torques and wrenches are recomputed the
same way for the scaled motion.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from planner import checks
from planner.constants import GRAVITY
from planner.contact import external_forces, wrench_unit
from planner.errors import SimulationError
from planner.solution import Solution, active_between
from robots import Robot


@dataclass(frozen=True)
class Reference:
    """A motion to track, at samples.

    Attributes
    ----------
    t:
        (K,) sample times, s, increasing.
    q, v, a:
        (K, nq), (K, nv), (K, nv) pinocchio configuration, velocity, acceleration.
    tau:
        (K, nv - 6) feedforward joint torques.
    wrenches:
        ``{contact: (K, 6)}`` expected contact wrenches (sole frame, at the sole centre).
    active:
        ``{contact: (K,) bool}`` whether each contact supports the robot.
    rest_tau, rest_wrenches:
        (2, nv - 6) and ``{contact: (2, 6)}``: torques and wrenches holding the first and
        the last sample's configuration at rest.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    tau: np.ndarray
    wrenches: dict[str, np.ndarray]
    active: dict[str, np.ndarray]
    rest_tau: np.ndarray
    rest_wrenches: dict[str, np.ndarray]

    @property
    def duration(self) -> float:
        """Length of the motion, s."""
        return float(self.t[-1] - self.t[0])

    def sample(self, time: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Joint positions, joint velocities and feedforward torques at ``time`` (s)."""
        if time < self.t[0] or time > self.t[-1]:
            end = int(time > self.t[-1])
            return self.q[-end, 7:], np.zeros(self.v.shape[1] - 6), self.rest_tau[end]
        k = min(int(np.searchsorted(self.t, time, side="right")) - 1, len(self.t) - 2)
        s = (time - self.t[k]) / (self.t[k + 1] - self.t[k])

        def lerp(x: np.ndarray) -> np.ndarray:
            return (1 - s) * x[k] + s * x[k + 1]

        return lerp(self.q[:, 7:]), lerp(self.v[:, 6:]), lerp(self.tau)

    def is_active(self, contact: str, times: np.ndarray) -> np.ndarray:
        """(n,) whether ``contact`` is active at ``times``: between two samples only when it
        is active at both (phase transitions count as inactive); held beyond the ends.
        A contact the reference does not have is never active."""
        if contact not in self.active:
            return np.zeros(len(times), dtype=bool)
        return active_between(times, self.t, self.active[contact])

    def wrench(self, contact: str, times: np.ndarray) -> np.ndarray:
        """(n, 6) expected wrench of ``contact`` at ``times``, zero where it is inactive."""
        if contact not in self.active:
            return np.zeros((len(times), 6))
        expected = np.where(self.active[contact][:, None], self.wrenches[contact], 0.0)
        first, last = self.rest_wrenches[contact]
        return np.stack(
            [np.interp(times, self.t, expected[:, i], left=first[i], right=last[i]) for i in range(6)], 1
        )


def from_solution(solution: Solution, robot: Robot, speed: float = 1.0, step: float = 2e-3) -> Reference:
    """Reference for replaying ``solution`` ``speed`` times faster.

    The plan is sampled at its points and at least every ``step`` s of its own clock in
    between, with :meth:`~planner.solution.Solution.sample` (the interpolant of its
    collocation scheme, not a straight line between knots: the controller then sees the
    accelerations the plan integrates). Torques and wrenches come from inverse dynamics of
    the sampled, time-scaled motion (see the module docstring); at the knots of a
    consistent full-dynamics plan at ``speed == 1`` they are the planned ones.
    """
    speed = checks.positive("speed", speed, SimulationError, note="the speed factor")
    step = checks.positive("step", step, SimulationError, note="the sampling step, s")
    times = _sample_times(solution.t, step)
    planned = solution.sample(times, robot.model)
    active = {c: solution.active_at(c, times) for c in solution.contacts}
    t = solution.t[0] + (times - solution.t[0]) / speed
    q, v, a = planned["q"], speed * planned["v"], speed**2 * planned["a"]
    tau, wrenches = inverse_dynamics(robot, q, v, a, active, planned["wrenches"])
    ends, rest = [0, -1], np.zeros((2, robot.nv))
    rest_tau, rest_wrenches = inverse_dynamics(
        robot,
        q[ends],
        rest,
        rest,
        {c: on[ends] for c, on in active.items()},
        {c: w[ends] for c, w in planned["wrenches"].items()},
    )
    return Reference(t, q, v, a, tau, wrenches, active, rest_tau, rest_wrenches)


def _sample_times(points: np.ndarray, step: float) -> np.ndarray:
    """``points`` and, in every gap between two of them, equally spaced times at most ``step``
    apart (zero-length gaps at phase boundaries are kept once)."""
    pieces = [points[:1]]
    for start, end in zip(points[:-1], points[1:], strict=True):
        if end > start:
            pieces.append(np.linspace(start, end, int(np.ceil((end - start) / step)) + 1)[1:])
    return np.concatenate(pieces)


def static_reference(robot: Robot, q: np.ndarray, contacts: list[str], duration: float) -> Reference:
    """Holding configuration ``q`` for ``duration`` s on ``contacts``, weight split evenly
    between them (then corrected so that the wrenches balance gravity exactly)."""
    knots = 2
    active = {c: np.full(knots, c in contacts) for c in robot.contacts}
    even = np.array([0.0, 0.0, robot.mass * GRAVITY / len(contacts), 0.0, 0.0, 0.0])
    prior = {c: np.tile(even, (knots, 1)) for c in robot.contacts}
    qs, zeros = np.tile(q, (knots, 1)), np.zeros((knots, robot.nv))
    tau, wrenches = inverse_dynamics(robot, qs, zeros, zeros, active, prior)
    t = np.array([0.0, duration])
    return Reference(t, qs, zeros, zeros, tau, wrenches, active, tau, wrenches)


def inverse_dynamics(
    robot: Robot,
    q: np.ndarray,
    v: np.ndarray,
    a: np.ndarray,
    active: dict[str, np.ndarray],
    prior: dict[str, np.ndarray],
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Joint torques and contact wrenches that realise a motion, sample by sample.

    Parameters
    ----------
    q, v, a:
        (K, nq), (K, nv), (K, nv) pinocchio state and acceleration.
    active:
        ``{contact: (K,) bool}``; inactive contacts get a zero wrench.
    prior:
        ``{contact: (K, 6)}`` wrenches to stay closest to (sole frame, sole centre).

    Returns
    -------
    tau:
        (K, nv - 6) joint torques, ``rnea(q, v, a, fext)[6:]``.
    wrenches:
        ``{contact: (K, 6)}`` wrenches satisfying the base rows exactly (to machine
        precision); where no contact is active they are zero and the base rows are not met.
    """
    model, data = robot.model, robot.model.createData()
    weight = robot.mass * GRAVITY
    tau = np.zeros((len(q), robot.nv - 6))
    wrenches = {c: np.zeros((len(q), 6)) for c in active}
    for k in range(len(q)):
        base = pin.rnea(model, data, q[k], v[k], a[k])[:6].copy()
        on = [c for c in active if active[c][k]]
        if on:
            pin.computeJointJacobians(model, data, q[k])
            columns, scales = [], []
            for c in on:
                surface = robot.contacts[c]
                jacobian = pin.getFrameJacobian(model, data, robot.frame_id(surface.frame), pin.LOCAL)
                columns.append(jacobian[:, :6].T)
                scales.append(weight * wrench_unit(surface.half_length, surface.half_width))
            A, scale2 = np.hstack(columns), np.concatenate(scales) ** 2
            w0 = np.concatenate([prior[c][k] for c in on])
            w = w0 + scale2 * (A.T @ np.linalg.solve((A * scale2) @ A.T, base - A @ w0))
            for i, c in enumerate(on):
                wrenches[c][k] = w[6 * i : 6 * i + 6]
        fext = external_forces(model, {robot.contacts[c].frame: w[k] for c, w in wrenches.items()})
        tau[k] = pin.rnea(model, data, q[k], v[k], a[k], fext)[6:]
    return tau, wrenches

