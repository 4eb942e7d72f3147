"""Whole-body QP balance controller (TSID style) for the MuJoCo replay.

At every control step the controller solves one quadratic program in the joint-space
acceleration ``a`` (pinocchio's ``nv``: base twist rate in the base frame, then joints)
and the wrench ``w_i`` of every active contact (ground on foot, sole frame, at the sole
centre: ``(fx, fy, fz, tx, ty, tz)``, N and N m)::

    minimise    sum_k  weight_k |A_k x - b_k|^2                    x = (a, w_1, ..., w_n)
    subject to  M[:6] a + b[:6] = sum_i J_i[:, :6]^T w_i         (6 unactuated base rows)
                J_i a + Jdot_i v = -kd_contact J_i v              (each active sole, 6 rows)
                U_i w_i <= 0                                      (CWC, 16 rows each)
                -tau_max <= M[6:] a + b[6:] - sum_i J_i[:, 6:]^T w_i <= tau_max

Torques are eliminated: they follow from ``(a, w)`` through the actuated rows of the
dynamics (``tau = M[6:] a + b[6:] - sum J_i[:, 6:]^T w_i``). ``J_i`` is the sole frame's
Jacobian in its LOCAL frame, ``Jdot_i v`` its classical drift acceleration; ``U_i`` is
the face matrix of :class:`~planner.cwc.ContactWrenchCone` of the simulated (true) sole,
its friction and its half sizes times ``QPGains.cwc_scale`` (0.9): a wrench on the true
cone's CoP boundary puts MuJoCo's soft sole on a line contact (two corners carry it), which
the report counts as tipping; measured standing under a forward push of the pelvis, the
true cone (1.0) gave line contacts from 150 N on, 0.95 none at 300 N, 0.85 none at 400 N.

Tasks (costs), each a desired acceleration from the reference plus PD feedback:

* **centroidal momentum** ``A_g a + Adot_g v`` (pinocchio's ``Ag``, about the CoM, world
  axes): linear part ``m (cddot_ref + kp_com (c_ref - c) + kd_com (cdot_ref - cdot))``,
  angular part ``Ldot_ref + kd_momentum (L_ref - L)``; rows divided by ``m`` (m/s^2);
* **base orientation** (angular rows of the root frame, world-aligned, rad/s^2);
* **swing soles** (inactive contacts) pose, world-aligned: ``a_ref + kp_frame e + kd_frame
  (v_ref - v)`` with ``e`` = position error (m) and rotation error ``log3(R_ref R^T)``;
* **posture**: joint accelerations ``a_ref + kp_posture (q_ref - q) + kd_posture (v_ref - v)``;
* **wrenches**: ``w_i`` close to the reference's expected wrench, forces in units of
  ``m g``, torques in ``m g`` times the sole's ``Y, X, X + Y`` (as the planner's wrench
  cost), so that the split between the feet follows the plan.

The QP is dense and small (Talos: 38 + 6 n variables, 6 + 6 n equalities, 16 n + 32
inequalities) and solved by ProxQP (``proxsuite``, dense), warm-started from the previous
solution of the same contact set, every 2 ms (the torques are held over two 1 ms MuJoCo
steps). ``scripts/bench_controller.py`` compares it with DAQP, OSQP and qpOASES on the
same QPs.
When it is infeasible (a push asking for more than the torque limits), it is solved again
without the torque rows; MuJoCo then clamps the torques (counted in ``relaxed_steps``).
"""

from __future__ import annotations

from dataclasses import dataclass
from time import perf_counter

import numpy as np
import pinocchio as pin
import proxsuite

from planner.sim.mjcf import SimModel
from planner.sim.reference import Reference

G = 9.81


@dataclass(frozen=True)
class QPGains:
    """Task gains (1/s^2 for ``kp``, 1/s for ``kd``) and weights (dimensionless, on rows
    in the units stated in the module docstring); ``cwc_scale`` is the factor on the true
    sole's half sizes of the cone the controller enforces (1.0: the true cone itself; the
    simulated sole is always the true one)."""

    kp_com: float = 100.0
    kd_com: float = 20.0
    kd_momentum: float = 10.0
    kp_frame: float = 400.0
    kd_frame: float = 40.0
    kp_posture: float = 100.0
    kd_posture: float = 20.0
    kd_contact: float = 20.0
    w_com: float = 10.0
    w_momentum: float = 0.1
    w_base: float = 1.0
    w_swing: float = 10.0
    w_posture: float = 0.1
    w_wrench: float = 1.0
    w_regularization: float = 1e-6
    cwc_scale: float = 0.9


class _FrameReference:
    """A frame's planned pose, velocity and classical acceleration (world-aligned) at the
    reference samples, and at rest before the first and after the last one."""

    def __init__(self, robot, reference: Reference, frame: int) -> None:
        model, data = robot.model, robot.model.createData()
        n = len(reference.t)
        self.position, self.rotation = np.zeros((n, 3)), np.zeros((n, 3, 3))
        self.velocity, self.acceleration = np.zeros((n, 6)), np.zeros((n, 6))
        frame_type = pin.LOCAL_WORLD_ALIGNED
        for k in range(n):
            pin.forwardKinematics(model, data, reference.q[k], reference.v[k], reference.a[k])
            placement = pin.updateFramePlacement(model, data, frame)
            self.position[k], self.rotation[k] = placement.translation, placement.rotation
            self.velocity[k] = pin.getFrameVelocity(model, data, frame, frame_type).vector
            self.acceleration[k] = pin.getFrameClassicalAcceleration(model, data, frame, frame_type).vector

    def at(self, k: int, s: float, rest: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Pose and motion between samples ``k`` and ``k + 1`` (fraction ``s``)."""
        if rest:
            return self.position[k], self.rotation[k], np.zeros(6), np.zeros(6)
        j = min(k + 1, len(self.position) - 1)
        turn = pin.exp3(s * pin.log3(self.rotation[k].T @ self.rotation[j]))
        return (
            (1 - s) * self.position[k] + s * self.position[j],
            self.rotation[k] @ turn,
            (1 - s) * self.velocity[k] + s * self.velocity[j],
            (1 - s) * self.acceleration[k] + s * self.acceleration[j],
        )


class WholeBodyQP:
    """Torque controller solving the QP of the module docstring at every call.

    Parameters
    ----------
    sim:
        The MuJoCo model (its ``soles`` give the true cones).
    reference:
        The motion to track.
    gains:
        Task gains and weights.
    period:
        Control period, s: the QP is solved when at least this much time has passed since
        the last solve, and its torques are held in between (2 ms: two 1 ms MuJoCo steps).

    Attributes
    ----------
    damping:
        (nj,) zeros: no joint damping is left to MuJoCo's actuators.
    solve_times:
        Wall time of each QP solve, s (the ProxQP call only).
    relaxed_steps:
        Number of steps solved without the torque-limit rows.
    problems:
        ``None``, or a list to which every QP solved is appended as ``(active contacts,
        H, g, A, b, C, l, u, x)`` (ProxQP's form: ``min x^T H x / 2 + g^T x``, ``A x = b``,
        ``l <= C x <= u``), for benchmarks of other solvers.
    """

    name = "qp"

    def __init__(
        self, sim: SimModel, reference: Reference, gains: QPGains | None = None, period: float = 2e-3
    ) -> None:
        self.robot, self.reference, self.period = sim.robot, reference, period
        self._last: tuple[float, np.ndarray] | None = None
        self.gains = gains or QPGains()
        model = self.robot.model
        self.data = model.createData()
        self.nv, self.nj = model.nv, model.nv - 6
        self.damping = np.zeros(self.nj)
        self.tau_max = self.robot.tau_max
        self.contacts = list(sim.soles)
        self.frames = {c: self.robot.frame_id(sim.soles[c].frame) for c in self.contacts}
        self.faces = {c: sim.soles[c].cone(self.gains.cwc_scale).face_matrix() for c in self.contacts}
        weight = self.robot.mass * G
        self.wrench_scale = {
            c: 1.0 / (weight * np.array([1, 1, 1, s.half_width, s.half_length, s.half_length + s.half_width]))
            for c, s in sim.soles.items()
        }
        self.base_frame = model.getFrameId("root_joint")
        self.frame_refs = {c: _FrameReference(self.robot, reference, f) for c, f in self.frames.items()}
        self.base_ref = _FrameReference(self.robot, reference, self.base_frame)
        self.com_ref, self.momentum_ref = self._centroidal_reference()
        self.active = {c: reference.is_active(c, reference.t) for c in self.contacts}
        self.expected = {c: reference.wrench(c, reference.t) for c in self.contacts}
        self._zero_v = np.zeros(self.nv)
        self._momentum_weights = np.repeat([self.gains.w_com, self.gains.w_momentum], 3)
        self._posture_hessian = np.diag(np.r_[np.zeros(6), np.full(self.nj, self.gains.w_posture)])
        self._qps: dict[tuple[str, ...], proxsuite.proxqp.dense.QP] = {}
        self.solve_times: list[float] = []
        self.relaxed_steps = 0
        self.problems: list[tuple] | None = None

    def _centroidal_reference(self) -> tuple[np.ndarray, np.ndarray]:
        """(K, 3, 3) CoM position, velocity, acceleration and (K, 2, 3) angular momentum
        about the CoM and its rate (world axes) at the reference samples."""
        model, data, ref = self.robot.model, self.robot.model.createData(), self.reference
        com, momentum = np.zeros((len(ref.t), 3, 3)), np.zeros((len(ref.t), 2, 3))
        mass = self.robot.mass
        for k in range(len(ref.t)):
            rate = pin.computeCentroidalMomentumTimeVariation(model, data, ref.q[k], ref.v[k], ref.a[k])
            com[k] = [data.com[0], data.hg.linear / mass, rate.linear / mass]
            momentum[k] = [data.hg.angular, rate.angular]
        return com, momentum

    def _locate(self, time: float) -> tuple[int, float, bool]:
        """Sample index, fraction to the next one, and whether the reference is at rest."""
        t = self.reference.t
        if time <= t[0]:
            return 0, 0.0, True
        if time >= t[-1]:
            return len(t) - 1, 0.0, True
        k = min(int(np.searchsorted(t, time, side="right")) - 1, len(t) - 2)
        return k, float((time - t[k]) / (t[k + 1] - t[k])), False

    def control(self, time: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Joint torques (nj,) for pinocchio state ``(q, v)`` at reference time ``time`` (s)
        (those of the last solve if it is less than ``period`` old)."""
        if self._last is not None and 0.0 <= time - self._last[0] < self.period - 1e-9:
            return self._last[1]
        torques = self._torques(time, q, v)
        self._last = (time, torques)
        return torques

    def _torques(self, time: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Solve the QP at ``(q, v)``, reference time ``time``; joint torques (nj,)."""
        gains, model, data, ref = self.gains, self.robot.model, self.data, self.reference
        k, s, rest = self._locate(time)

        def lerp(x: np.ndarray) -> np.ndarray:
            return x[k] if rest else (1 - s) * x[k] + s * x[k + 1]

        active = tuple(c for c in self.contacts if self.active[c][k] and (rest or self.active[c][k + 1]))
        pin.computeAllTerms(model, data, q, v)
        pin.forwardKinematics(model, data, q, v, self._zero_v)
        pin.updateFramePlacements(model, data)
        nv, nj, nc, mass = self.nv, self.nj, len(active), self.robot.mass
        rows, targets, weights = [], [], []
        # Centroidal momentum (rows / m: m/s^2).
        c_ref, cd_ref, cdd_ref = lerp(self.com_ref)
        l_ref, ld_ref = lerp(self.momentum_ref)
        if rest:
            cd_ref, cdd_ref, l_ref, ld_ref = (np.zeros(3),) * 4
        hg, drift = data.hg, data.dAg @ v
        linear = cdd_ref + gains.kp_com * (c_ref - data.com[0]) + gains.kd_com * (cd_ref - hg.linear / mass)
        angular = ld_ref + gains.kd_momentum * (l_ref - hg.angular)
        rows.append(data.Ag / mass)
        targets.append(np.concatenate([linear, angular]) - drift / mass)
        weights.append(self._momentum_weights)
        # Base orientation and swing soles (world-aligned frame tasks).
        self._frame_task(
            rows, targets, weights, self.base_frame, self.base_ref.at(k, s, rest), gains.w_base, True
        )
        for c in self.contacts:
            if c not in active:
                self._frame_task(
                    rows, targets, weights, self.frames[c], self.frame_refs[c].at(k, s, rest), gains.w_swing
                )
        matrix, target, weight = np.vstack(rows), np.concatenate(targets), np.concatenate(weights)
        # Posture: a diagonal task on the joint accelerations.
        q_ref, v_ref = lerp(ref.q[:, 7:]), (np.zeros(nj) if rest else lerp(ref.v[:, 6:]))
        a_ref = np.zeros(nj) if rest else lerp(ref.a[:, 6:])
        posture = a_ref + gains.kp_posture * (q_ref - q[7:]) + gains.kd_posture * (v_ref - v[6:])
        n = nv + 6 * nc
        hessian = np.zeros((n, n))
        gradient = np.zeros(n)
        weighted = matrix.T * weight
        hessian[:nv, :nv] = weighted @ matrix + self._posture_hessian
        gradient[:nv] = -weighted @ target
        gradient[6:nv] -= gains.w_posture * posture
        # Wrenches (diagonal costs), equalities, inequalities.
        eq_a, eq_b = np.zeros((6 + 6 * nc, n)), np.zeros(6 + 6 * nc)
        eq_a[:6, :nv], eq_b[:6] = data.M[:6], -data.nle[:6]
        torque_a = np.zeros((nj, n))
        torque_a[:, :nv] = data.M[6:]
        cone_a = np.zeros((16 * nc, n))
        for i, c in enumerate(active):
            cols = slice(nv + 6 * i, nv + 6 * i + 6)
            jacobian = pin.getFrameJacobian(model, data, self.frames[c], pin.LOCAL)
            classical = pin.getFrameClassicalAcceleration(model, data, self.frames[c], pin.LOCAL).vector
            eq_a[:6, cols] = -jacobian[:, :6].T
            eq_a[6 + 6 * i : 12 + 6 * i, :nv] = jacobian
            eq_b[6 + 6 * i : 12 + 6 * i] = -classical - gains.kd_contact * (jacobian @ v)
            torque_a[:, cols] = -jacobian[:, 6:].T
            cone_a[16 * i : 16 * i + 16, cols] = self.faces[c]
            scale2 = gains.w_wrench * self.wrench_scale[c] ** 2
            hessian[cols, cols] = np.diag(scale2)
            expected = self.reference.rest_wrenches[c][int(k > 0)] if rest else lerp(self.expected[c])
            gradient[cols] = -scale2 * expected
        hessian[np.diag_indices(n)] += gains.w_regularization
        bias = data.nle[6:]
        in_a = np.vstack([cone_a, torque_a])
        lower = np.concatenate([np.full(16 * nc, -1e20), -self.tau_max - bias])
        upper = np.concatenate([np.zeros(16 * nc), self.tau_max - bias])
        x = self._solve(active, hessian, gradient, eq_a, eq_b, in_a, lower, upper)
        return torque_a @ x + bias

    def _frame_task(
        self,
        rows: list,
        targets: list,
        weights: list,
        frame: int,
        reference,
        weight: float,
        angular_only=False,
    ) -> None:
        """Add a world-aligned pose task of ``frame`` tracking ``(p, R, v, a)`` = ``reference``."""
        gains, model, data = self.gains, self.robot.model, self.data
        position, rotation, velocity, acceleration = reference
        placement = data.oMf[frame]
        jacobian = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)
        current = pin.getFrameVelocity(model, data, frame, pin.LOCAL_WORLD_ALIGNED).vector
        drift = pin.getFrameClassicalAcceleration(model, data, frame, pin.LOCAL_WORLD_ALIGNED).vector
        error = np.concatenate([position - placement.translation, pin.log3(rotation @ placement.rotation.T)])
        desired = acceleration + gains.kp_frame * error + gains.kd_frame * (velocity - current)
        picked = slice(3, 6) if angular_only else slice(0, 6)
        rows.append(jacobian[picked])
        targets.append(desired[picked] - drift[picked])
        weights.append(np.full(3 if angular_only else 6, weight))

    def _solve(self, active, hessian, gradient, eq_a, eq_b, in_a, lower, upper) -> np.ndarray:
        qp = self._qps.get(active)
        start = perf_counter()
        if qp is None:
            qp = proxsuite.proxqp.dense.QP(len(gradient), len(eq_b), len(lower))
            qp.settings.eps_abs = 1e-6
            qp.settings.verbose = False
            qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            qp.init(hessian, gradient, eq_a, eq_b, in_a, lower, upper)
            self._qps[active] = qp
        else:
            qp.update(hessian, gradient, eq_a, eq_b, in_a, lower, upper)
        qp.solve()
        if qp.results.info.status != proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED:
            self.relaxed_steps += 1
            torque_rows = slice(len(lower) - self.nj, len(lower))
            lower, upper = lower.copy(), upper.copy()
            lower[torque_rows], upper[torque_rows] = -1e20, 1e20
            qp.update(hessian, gradient, eq_a, eq_b, in_a, lower, upper)
            qp.solve()
        self.solve_times.append(perf_counter() - start)
        if self.problems is not None:
            self.problems.append(
                (active, hessian, gradient, eq_a, eq_b, in_a, lower, upper, qp.results.x.copy())
            )
        return qp.results.x
