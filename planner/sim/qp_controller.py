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
its friction pyramid inscribed in the Coulomb cone (``friction="inscribed"``: |fx|, |fy| <=
mu fz / sqrt 2, as MuJoCo's elliptic cone is round; the true pyramid's corner, |ft| = sqrt 2
mu fz, let the QP count on friction MuJoCo does not give: on ``talos_hand_support``, whose
plan takes |ft| = 0.70 fz of the wall's 0.6, the hand would slip at 1.18 s and the robot fall)
and its half sizes times ``QPGains.cwc_scale`` (0.9): a wrench on the true
cone's CoP boundary puts MuJoCo's soft sole on a line contact (two corners carry it), which
the report counts as tipping; standing under a forward push of the pelvis, the true cone
(1.0) gives line contacts from 150 N on, 0.95 none at 300 N, 0.85 none at 400 N.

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
  cost), so that the split between the contacts follows the plan. Weight 10
  (``QPGains.w_wrench``): at 1 the momentum and posture tasks outweighed it, the QP chose its
  own split (talos_step: 36 N from the plan, 9 N at 10) and on ``talos_hand_support`` it
  loaded the hand pad off its planned centre of pressure; the pad rocked on an edge, slipped
  at 1.3 s and the robot fell. At 3, 10 and 20 that replay stays flat (hand slip 1.2-2.2 mm).

The QP is dense and small (Talos: 38 + 6 n variables, 6 + 6 n equalities, 16 n + 32
inequalities) and solved by ProxQP (``proxsuite``, dense), warm-started from the previous
solution of the same contact set, every 2 ms (the torques are held over two 1 ms MuJoCo
steps). ``scripts/bench_controller.py`` compares it with DAQP, OSQP and qpOASES on the
same QPs.

ProxQP runs its primal LDLT backend (``DenseBackend.PrimalLDLT``: it factorises an ``n x n``
matrix, the Hessian with the equality and active inequality rows folded in), not the
primal-dual KKT factorisation its ``Automatic`` rule picks at these sizes: in the AVX2 build
that factorisation's result depends on where the allocator places a buffer (the same QP,
solved by fresh objects in one process, comes out one of two ways in the last digits;
``MALLOC_PERTURB_`` does not change them, the build without SIMD gives one): two replays of
one plan in fresh processes part at the first contact change, and a replay near its limits
ends in other events. With ``PrimalLDLT`` a replay is the same bit for bit in every process,
whatever its hash seed, with the BLAS and OpenMP thread counts unset
(``tests/test_reproducible.py``), at a median solve of 160-169 µs against 137-138 µs
(docs/benchmarks.md, "Reproducible replays").

When it is infeasible (a push asking for more than the torque limits), it is solved again
without the torque rows; MuJoCo then clamps the torques.
"""

from __future__ import annotations

from dataclasses import dataclass
from time import perf_counter

import numpy as np
import pinocchio as pin
import proxsuite

from planner.constants import GRAVITY
from planner.sim.mjcf import SimModel
from planner.sim.reference import Reference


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
    w_wrench: float = 10.0
    w_regularization: float = 1e-6
    cwc_scale: float = 0.9


def _frame_motion(robot, reference: Reference, frame: int) -> tuple[np.ndarray, np.ndarray]:
    """A frame's planned rotation (K, 3, 3) and, packed as (K, 15), its position, velocity
    and classical acceleration (world-aligned: linear then angular) at the reference samples."""
    model, data = robot.model, robot.model.createData()
    n = len(reference.t)
    rotation, packed = np.zeros((n, 3, 3)), np.zeros((n, 15))
    aligned = pin.LOCAL_WORLD_ALIGNED
    for k in range(n):
        pin.forwardKinematics(model, data, reference.q[k], reference.v[k], reference.a[k])
        placement = pin.updateFramePlacement(model, data, frame)
        rotation[k] = placement.rotation
        packed[k, :3] = placement.translation
        packed[k, 3:9] = pin.getFrameVelocity(model, data, frame, aligned).vector
        packed[k, 9:] = pin.getFrameClassicalAcceleration(model, data, frame, aligned).vector
    return rotation, packed


class _Workspace:
    """The QP of one set of active contacts: ProxQP object and preallocated matrices whose
    constant parts (cone rows, wrench costs, bounds of the cone rows) are filled once."""

    def __init__(self, controller: WholeBodyQP, active: tuple[str, ...]) -> None:
        nv, nj, nc = controller.nv, controller.nj, len(active)
        self.n = n = nv + 6 * nc
        self.cols = [slice(nv + 6 * i, nv + 6 * i + 6) for i in range(nc)]
        self.hessian_base = np.zeros((n, n))
        self.hessian_base[:nv, :nv] = controller.posture_hessian
        self.wrench_weights = []
        for c, cols in zip(active, self.cols, strict=True):
            weights = controller.gains.w_wrench * controller.wrench_scale[c] ** 2
            self.hessian_base[cols, cols] = np.diag(weights)
            self.wrench_weights.append(weights)
        self.hessian_base[np.diag_indices(n)] += controller.gains.w_regularization
        self.hessian, self.gradient = np.zeros((n, n)), np.zeros(n)
        self.eq_a, self.eq_b = np.zeros((6 + 6 * nc, n)), np.zeros(6 + 6 * nc)
        self.in_a = np.zeros((16 * nc + nj, n))
        for i, c in enumerate(active):
            self.in_a[16 * i : 16 * i + 16, self.cols[i]] = controller.faces[c]
        self.torque_a = self.in_a[16 * nc :]
        self.lower = np.concatenate([np.full(16 * nc, -1e20), np.zeros(nj)])
        self.upper = np.zeros(16 * nc + nj)
        self.torque_rows = slice(16 * nc, 16 * nc + nj)
        self.qp = proxqp(n, len(self.eq_b), len(self.lower))
        self.started = False


def proxqp(n: int, n_eq: int, n_in: int, warm: bool = True) -> proxsuite.proxqp.dense.QP:
    """The controller's ProxQP object for ``n`` variables, ``n_eq`` equalities and ``n_in``
    inequalities: dense, the primal LDLT backend (reproducible, see the module docstring),
    ``eps_abs`` 1e-6, quiet, warm-started from its previous result when ``warm``.

    Its primal infeasibility test has the accuracy's tolerance (``eps_primal_inf`` 1e-6, ProxQP's
    default 1e-4): with the default, the primal LDLT backend, warm-started, calls feasible QPs of a
    replay infeasible and returns their unfinished iterates (docs/simulator.md, "Reproducible
    replays")."""
    dense = proxsuite.proxqp.dense
    qp = dense.QP(n, n_eq, n_in, False, dense.HessianType.Dense, dense.DenseBackend.PrimalLDLT)
    qp.settings.eps_abs = 1e-6
    qp.settings.eps_primal_inf = 1e-6
    qp.settings.verbose = False
    if warm:
        qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
    return qp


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
        self.gains = gains = gains or QPGains()
        model = self.robot.model
        self.data = model.createData()
        self.nv, self.nj = model.nv, model.nv - 6
        self.damping = np.zeros(self.nj)
        self.tau_max = self.robot.tau_max
        self.contacts = list(sim.soles)
        self.frames = {c: self.robot.frame_id(sim.soles[c].frame) for c in self.contacts}
        # inscribed pyramid: within MuJoCo's elliptic (round) cone in every tangential direction
        self.faces = {
            c: sim.soles[c].cone(gains.cwc_scale, friction="inscribed").face_matrix() for c in self.contacts
        }
        weight = self.robot.mass * GRAVITY
        self.wrench_scale = {
            c: 1.0 / (weight * np.array([1, 1, 1, s.half_width, s.half_length, s.half_length + s.half_width]))
            for c, s in sim.soles.items()
        }
        self.base_frame = model.getFrameId("root_joint")
        self.posture_hessian = np.diag(np.r_[np.zeros(6), np.full(self.nj, gains.w_posture)])
        self._momentum_weights = np.repeat([gains.w_com, gains.w_momentum], 3)
        self._zero_v = np.zeros(self.nv)
        self._pack_reference()
        self._workspaces: dict[tuple[str, ...], _Workspace] = {}
        self.solve_times: list[float] = []
        self.problems: list[tuple] | None = None

    def _pack_reference(self) -> None:
        """Everything the tasks interpolate, packed per reference sample in one (K, D)
        table (one interpolation per step), its two rest rows (velocities, accelerations
        and rates zeroed, the rest wrenches), and the frames' rotations (K, 3, 3)."""
        ref, robot, nj = self.reference, self.robot, self.nj
        model, data = robot.model, robot.model.createData()
        mass, n = robot.mass, len(ref.t)
        centroidal = np.zeros((n, 15))  # c, cdot, cddot, L, Ldot
        for k in range(n):
            rate = pin.computeCentroidalMomentumTimeVariation(model, data, ref.q[k], ref.v[k], ref.a[k])
            centroidal[k] = np.r_[
                data.com[0], data.hg.linear / mass, rate.linear / mass, data.hg.angular, rate.angular
            ]
        frames = {"base": self.base_frame, **self.frames}
        motions = {name: _frame_motion(robot, ref, frame) for name, frame in frames.items()}
        self.rotations = {name: motion[0] for name, motion in motions.items()}
        columns = [centroidal, ref.q[:, 7:], ref.v[:, 6:], ref.a[:, 6:]]
        columns += [motions[name][1] for name in frames]
        columns += [ref.wrench(c, ref.t) for c in self.contacts]
        table = np.hstack(columns)
        widths = [15, nj, nj, nj, *[15] * len(frames), *[6] * len(self.contacts)]
        names = ["centroidal", "q", "v", "a", *frames, *[f"wrench {c}" for c in self.contacts]]
        offsets = np.cumsum([0, *widths])
        self.slices = {name: slice(offsets[i], offsets[i + 1]) for i, name in enumerate(names)}
        rest = table[[0, -1]].copy()
        for name in ("v", "a"):
            rest[:, self.slices[name]] = 0.0
        rest[:, 3:9] = 0.0  # cdot, cddot
        rest[:, 12:15] = 0.0  # Ldot
        rest[:, 9:12] = 0.0  # L
        for name in frames:
            rest[:, self.slices[name].start + 3 : self.slices[name].stop] = 0.0
        for c in self.contacts:
            rest[:, self.slices[f"wrench {c}"]] = ref.rest_wrenches.get(c, 0.0)  # none: never active
        self.table, self.rest = table, rest
        self.active = {c: ref.is_active(c, ref.t) for c in self.contacts}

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
        gains, model, data, sl = self.gains, self.robot.model, self.data, self.slices
        k, s, rest = self._locate(time)
        if rest:
            row = self.rest[int(k > 0)]
            active = tuple(c for c in self.contacts if self.active[c][k])
        else:
            row = (1 - s) * self.table[k] + s * self.table[k + 1]
            active = tuple(c for c in self.contacts if self.active[c][k] and self.active[c][k + 1])
        work = self._workspaces.get(active) or self._workspaces.setdefault(active, _Workspace(self, active))
        pin.computeAllTerms(model, data, q, v)
        pin.forwardKinematics(model, data, q, v, self._zero_v)
        pin.updateFramePlacements(model, data)
        nv, mass = self.nv, self.robot.mass
        # Centroidal momentum (rows / m: m/s^2).
        c_ref, cd_ref, cdd_ref, l_ref, ld_ref = row[0:3], row[3:6], row[6:9], row[9:12], row[12:15]
        hg = data.hg
        linear = cdd_ref + gains.kp_com * (c_ref - data.com[0]) + gains.kd_com * (cd_ref - hg.linear / mass)
        angular = ld_ref + gains.kd_momentum * (l_ref - hg.angular)
        rows = [data.Ag / mass]
        targets = [np.r_[linear, angular / mass] - (data.dAg @ v) / mass]
        weights = [self._momentum_weights]
        # Base orientation and swing soles (world-aligned frame tasks).
        self._frame_task(rows, targets, weights, "base", self.base_frame, row, k, s, rest, gains.w_base)
        for c in self.contacts:
            if c not in active:
                self._frame_task(rows, targets, weights, c, self.frames[c], row, k, s, rest, gains.w_swing)
        matrix, target = np.vstack(rows), np.concatenate(targets)
        weighted = matrix.T * np.concatenate(weights)
        hessian, gradient = work.hessian, work.gradient
        np.copyto(hessian, work.hessian_base)
        hessian[:nv, :nv] += weighted @ matrix
        gradient[:nv] = -weighted @ target
        # Posture: a diagonal task on the joint accelerations.
        posture = (
            row[sl["a"]]
            + gains.kp_posture * (row[sl["q"]] - q[7:])
            + gains.kd_posture * (row[sl["v"]] - v[6:])
        )
        gradient[6:nv] -= gains.w_posture * posture
        # Dynamics, contacts, torque rows; wrench costs.
        eq_a, eq_b, torque_a = work.eq_a, work.eq_b, work.torque_a
        eq_a[:6, :nv], eq_b[:6] = data.M[:6], -data.nle[:6]
        torque_a[:, :nv] = data.M[6:]
        for i, c in enumerate(active):
            cols = work.cols[i]
            jacobian = pin.getFrameJacobian(model, data, self.frames[c], pin.LOCAL)
            classical = pin.getFrameClassicalAcceleration(model, data, self.frames[c], pin.LOCAL).vector
            eq_a[:6, cols] = -jacobian[:, :6].T
            eq_a[6 + 6 * i : 12 + 6 * i, :nv] = jacobian
            eq_b[6 + 6 * i : 12 + 6 * i] = -classical - gains.kd_contact * (jacobian @ v)
            torque_a[:, cols] = -jacobian[:, 6:].T
            gradient[cols] = -work.wrench_weights[i] * row[sl[f"wrench {c}"]]
        bias = data.nle[6:]
        work.lower[work.torque_rows] = -self.tau_max - bias
        work.upper[work.torque_rows] = self.tau_max - bias
        x = self._solve(active, work)
        return torque_a @ x + bias

    def _frame_task(
        self, rows: list, targets: list, weights: list, name: str, frame: int, row, k, s, rest, weight: float
    ) -> None:
        """Add the world-aligned pose task of ``frame`` (all six rows; the base: its three
        angular rows) tracking the packed reference ``row``."""
        gains, model, data = self.gains, self.robot.model, self.data
        packed = row[self.slices[name]]
        rotations = self.rotations[name]
        rotation = (
            rotations[k] if rest else rotations[k] @ pin.exp3(s * pin.log3(rotations[k].T @ rotations[k + 1]))
        )
        placement = data.oMf[frame]
        jacobian = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)
        current = pin.getFrameVelocity(model, data, frame, pin.LOCAL_WORLD_ALIGNED).vector
        drift = pin.getFrameClassicalAcceleration(model, data, frame, pin.LOCAL_WORLD_ALIGNED).vector
        error = np.r_[packed[:3] - placement.translation, pin.log3(rotation @ placement.rotation.T)]
        desired = packed[9:] + gains.kp_frame * error + gains.kd_frame * (packed[3:9] - current) - drift
        if name == "base":
            rows.append(jacobian[3:])
            targets.append(desired[3:])
            weights.append(np.full(3, weight))
        else:
            rows.append(jacobian)
            targets.append(desired)
            weights.append(np.full(6, weight))

    def _solve(self, active: tuple[str, ...], work: _Workspace) -> np.ndarray:
        """Solve the workspace's QP (again without torque rows if it is infeasible)."""
        qp, start = work.qp, perf_counter()
        problem = (work.hessian, work.gradient, work.eq_a, work.eq_b, work.in_a, work.lower, work.upper)
        if work.started:
            qp.update(*problem)
        else:
            qp.init(*problem)
            work.started = True
        qp.solve()
        if qp.results.info.status != proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED:
            lower, upper = work.lower.copy(), work.upper.copy()
            lower[work.torque_rows], upper[work.torque_rows] = -1e20, 1e20
            qp.update(work.hessian, work.gradient, work.eq_a, work.eq_b, work.in_a, lower, upper)
            qp.solve()
        self.solve_times.append(perf_counter() - start)
        if self.problems is not None:
            self.problems.append((active, *(a.copy() for a in problem), qp.results.x.copy()))
        return qp.results.x
