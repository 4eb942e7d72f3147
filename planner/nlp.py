"""Transcription of a :class:`planner.problem.Problem` into a CasADi NLP.

Decision variables (scaled, see :mod:`planner.dynamics.contacts`):

* per point ``k`` a column ``x_k = (dq, v, a, z_1..z_c, tau_s)`` where the
  configuration is ``q_k = integrate(q_ref_k, dq_k)`` around a fixed reference
  ``q_ref_k`` (the initial guess), ``z_i`` parametrizes contact ``i``'s wrench
  divided by ``m g``, and ``tau_s = tau / tau_max`` (full dynamics only);
* the phase durations ``T`` (s), fixed by their bounds unless free;
* the footholds: ``(x, y, yaw)`` of every stance (one contact continuously on
  the ground), fixed by their bounds unless free.

Every point carries the same variables: the wrench variables of contacts that
are off the ground are fixed to zero by their bounds, and only the rows of
active contacts are selected, so no row is duplicated or degenerate. Each
per-point block (dynamics, cones, contact fixity, swing clearance, running cost)
is one SX ``casadi.Function`` mapped over the points, and each per-interval block
(collocation defects, wrench rate) one mapped over the intervals: building the
NLP does a fixed amount of Python work whatever the number of knots.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
import pinocchio as pin

from planner.dynamics import ContactVariables, centroidal_residual, whole_body_residual
from planner.keyframes import InitialGuess, initial_guess, resolve_point
from planner.problem import Boundary, Keyframe, Problem
from planner.symbolic import SymbolicModel
from planner.transcription import TimeGrid, collocation_defects

GRAVITY = 9.81
_SYMBOLIC: dict[int, SymbolicModel] = {}
_FUNCTION_OPTIONS: dict = {}


def symbolic_model(model: pin.Model) -> SymbolicModel:
    """The cached :class:`SymbolicModel` of a pinocchio model."""
    if id(model) not in _SYMBOLIC:
        _SYMBOLIC[id(model)] = SymbolicModel(model)
    return _SYMBOLIC[id(model)]


@dataclass(frozen=True)
class Stance:
    """A contact continuously on the ground from point ``first`` to point ``last``."""

    contact: str
    first: int
    last: int
    placement: np.ndarray | None  # (x, y, yaw) when fixed, None when free


@dataclass
class Knot:
    """Variables of one point, as CasADi SX, for user cost terms.

    ``q, v, a`` (pinocchio layout), ``tau`` (N m, or None), ``wrenches[contact]``
    (N, N m in the sole frame), ``model`` the :class:`SymbolicModel`
    (``model.com(q)``, ``model.frame_placement(name)(q)`` ...).
    """

    q: ca.SX
    v: ca.SX
    a: ca.SX
    tau: ca.SX | None
    wrenches: dict[str, ca.SX]
    model: SymbolicModel


@dataclass
class Block:
    """Constraint rows ``lb <= g <= ub`` with a name per row."""

    g: ca.MX
    lb: np.ndarray
    ub: np.ndarray
    names: list[tuple[str, int]]  # (description, point index)


def _yaw_rotation(yaw: ca.SX) -> ca.SX:
    c, s = ca.cos(yaw), ca.sin(yaw)
    return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))


def orientation_error(target: ca.SX, rotation: ca.SX) -> ca.SX:
    """Vee of the skew part of ``target^T rotation`` (3,): zero iff equal, near equality."""
    m = ca.mtimes(target.T, rotation)
    return 0.5 * ca.vertcat(m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1])


class NLP:
    """The transcribed problem: variables, constraints, objective, bounds, guess."""

    def __init__(self, problem: Problem) -> None:
        if not problem.phases:
            raise ValueError("the problem has no phase: add one with Problem.phase()")
        self.problem = problem
        robot = problem.robot
        self.model = robot.model
        self.sym = symbolic_model(self.model)
        self.nq, self.nv = self.model.nq, self.model.nv
        self.grid = TimeGrid(problem.scheme, tuple(ph.intervals for ph in problem.phases))
        self.n_points = self.grid.n_points
        self.contacts = problem.contacts
        self.weight = robot.mass * GRAVITY
        self.cones = {}
        self.contact_vars = {}
        for c in self.contacts:
            options = problem.contact_options(c)
            self.cones[c] = robot.contacts[c].cone(options.cwc_scale, options.mu, problem.friction)
            self.contact_vars[c] = ContactVariables(problem.contact_model, self.cones[c])
        self.full = problem.dynamics == "full"
        self.n_tau = self.nv - 6 if self.full else 0
        self.tau_scale = np.maximum(robot.tau_max, 1e-3)
        self._layout()
        self.active = self._active_matrix()
        self.keyframes = list(problem.keyframes)
        self.keyframe_points = [resolve_point(problem, self.grid, kf.at) for kf in self.keyframes]
        if problem.start_posture and not any(
            kf.posture for kf, k in zip(self.keyframes, self.keyframe_points, strict=True) if k == 0
        ):
            self.keyframes.append(Keyframe("start", problem._posture(problem.q0)))
            self.keyframe_points.append(0)
        self.stances = self._stances()
        self.guess: InitialGuess = initial_guess(self)
        self._build()

    # ------------------------------------------------------------ layout
    def _layout(self) -> None:
        nv = self.nv
        self.slices: dict[str, slice] = {
            "dq": slice(0, nv),
            "v": slice(nv, 2 * nv),
            "a": slice(2 * nv, 3 * nv),
        }
        offset = 3 * nv
        for c in self.contacts:
            size = self.contact_vars[c].size
            self.slices[c] = slice(offset, offset + size)
            offset += size
        self.slices["tau"] = slice(offset, offset + self.n_tau)
        self.n_x = offset + self.n_tau

    def _active_matrix(self) -> np.ndarray:
        """(n_contacts, n_points) bool: contact on the ground at a point (union at boundaries)."""
        phases = self.grid.point_phases()
        return np.array(
            [
                [
                    any(c in self.problem.phases[p].contacts for p in phases[k])
                    for k in range(self.n_points)
                ]
                for c in self.contacts
            ],
            dtype=bool,
        )

    def _stances(self) -> list[Stance]:
        stances = []
        for i, c in enumerate(self.contacts):
            row = self.active[i]
            k = 0
            while k < self.n_points:
                if not row[k]:
                    k += 1
                    continue
                first = k
                while k + 1 < self.n_points and row[k + 1]:
                    k += 1
                stances.append(Stance(c, first, k, self._foothold_target(c, first)))
                k += 1
        return stances

    def _foothold_target(self, contact: str, first: int) -> np.ndarray | None:
        """(x, y, yaw) fixed by a keyframe at the stance's first point, or by q0 at t = 0."""
        for kf, k in zip(self.keyframes, self.keyframe_points, strict=True):
            if contact in kf.frames and k == first:
                target = kf.frames[contact]
                if not np.isfinite(target.position[:2]).all():
                    raise ValueError(f"foothold of {contact} at point {k} needs x and y")
                if np.isfinite(target.position[2]) and abs(target.position[2]) > 1e-9:
                    raise ValueError(
                        f"{contact} lands at z = {target.position[2]:.3f} m; the ground is z = 0"
                    )
                yaw = 0.0
                if target.rotation is not None:
                    yaw = float(np.arctan2(target.rotation[1, 0], target.rotation[0, 0]))
                return np.array([target.position[0], target.position[1], yaw])
        if first == 0:
            data = self.model.createData()
            pin.framesForwardKinematics(self.model, data, self.problem.q0)
            placement = data.oMf[self.model.getFrameId(self.problem.robot.contacts[contact].frame)]
            if abs(placement.translation[2]) > 1e-4:
                raise ValueError(
                    f"{contact} is active at t = 0 but its sole is at "
                    f"z = {placement.translation[2]:.4f} m in q0"
                )
            r = placement.rotation
            return np.array([*placement.translation[:2], np.arctan2(r[1, 0], r[0, 0])])
        return None

    # ------------------------------------------------------------ blocks
    def _point_function(self) -> ca.Function:
        sym, nv = self.sym, self.nv
        x = ca.SX.sym("x", self.n_x)
        qref = ca.SX.sym("qref", self.nq)
        target = ca.SX.sym("target", 3 * len(self.contacts))
        dq, v, a = x[self.slices["dq"]], x[self.slices["v"]], x[self.slices["a"]]
        q = sym.integrate(qref, dq)
        tau = x[self.slices["tau"]]
        z = {c: x[self.slices[c]] for c in self.contacts}
        w = {c: self.contact_vars[c].wrench(z[c]) for c in self.contacts}
        frames = [self.problem.robot.contacts[c].frame for c in self.contacts]
        if self.full:
            dynamics = whole_body_residual(
                sym,
                frames,
                q,
                v,
                a,
                [w[c] for c in self.contacts],
                tau,
                self.weight,
                self.tau_scale,
            )
        else:
            dynamics = centroidal_residual(
                sym, frames, q, v, a, [w[c] for c in self.contacts], self.weight
            )
        equalities, inequalities, swing = [], [], []
        for i, (c, frame) in enumerate(zip(self.contacts, frames, strict=True)):
            position, rotation = sym.frame_placement(frame)(q)
            xy_yaw = target[3 * i : 3 * i + 3]
            equalities.append(
                ca.vertcat(
                    position - ca.vertcat(xy_yaw[0], xy_yaw[1], 0),
                    orientation_error(_yaw_rotation(xy_yaw[2]), rotation),
                    self.contact_vars[c].equalities(z[c]),
                )
            )
            inequalities.append(self.contact_vars[c].inequalities(z[c]))
            surface = self.problem.robot.contacts[c]
            swing.append(
                ca.vertcat(
                    *[
                        position[2] + ca.mtimes(rotation[2, :2], ca.DM(corner))
                        for corner in surface.corners()
                    ]
                )
            )
        weights = self.problem.weights
        posture = sym.difference(ca.DM(self.problem.q0), q)[6:]
        running = (
            weights["posture"] * ca.sumsqr(posture)
            + weights["velocity"] * ca.sumsqr(v)
            + weights["acceleration"] * ca.sumsqr(a)
            + weights["wrench"] * sum(ca.sumsqr(w[c]) for c in self.contacts)
        )
        if self.full:
            running += weights["torque"] * ca.sumsqr(tau)
        knot = Knot(
            q,
            v,
            a,
            tau * ca.DM(self.tau_scale) if self.full else None,
            {c: self.weight * w[c] for c in self.contacts},
            sym,
        )
        for cost in self.problem.costs:
            term = cost.fn(knot)
            if not isinstance(term, (ca.SX, float, int)) or ca.SX(term).numel() != 1:
                raise ValueError(f"cost {cost.name!r} must return a CasADi scalar")
            running += cost.weight * term
        del nv
        return ca.Function(
            "point",
            [x, qref, target],
            [
                dynamics,
                ca.vertcat(*equalities),
                ca.vertcat(*inequalities),
                ca.vertcat(*swing),
                running,
            ],
            ["x", "qref", "target"],
            ["dynamics", "contact_eq", "contact_ineq", "swing", "running"],
            {"cse": True, **_FUNCTION_OPTIONS},
        )

    def _interval_function(self) -> ca.Function:
        s = self.grid.points_per_interval
        xs = [ca.SX.sym(f"x{j}", self.n_x) for j in range(s + 1)]
        qrefs = [ca.SX.sym(f"qref{j}", self.nq) for j in range(s + 1)]
        h = ca.SX.sym("h")
        qs = [self.sym.integrate(qr, x[self.slices["dq"]]) for qr, x in zip(qrefs, xs, strict=True)]
        defects = collocation_defects(
            self.problem.scheme,
            self.sym.difference,
            qs,
            [x[self.slices["v"]] for x in xs],
            [x[self.slices["a"]] for x in xs],
            h,
        )
        rate = 0
        for c in self.contacts:
            ws = [self.contact_vars[c].wrench(x[self.slices[c]]) for x in xs]
            rate += sum(ca.sumsqr(w1 - w0) for w0, w1 in zip(ws[:-1], ws[1:], strict=True)) * s / h
        return ca.Function(
            "interval",
            [*xs, *qrefs, h],
            [defects, self.problem.weights["wrench_rate"] * rate],
            {"cse": True, **_FUNCTION_OPTIONS},
        )

    # ------------------------------------------------------------ assembly
    def _build(self) -> None:
        K, grid = self.n_points, self.grid
        X = ca.MX.sym("X", self.n_x, K)
        T = ca.MX.sym("T", grid.n_phases)
        S = ca.MX.sym("S", 3, max(len(self.stances), 1))
        self.X, self.T, self.S = X, T, S
        qref = ca.DM(self.guess.q.T)

        targets = []
        for c in self.contacts:
            select = np.zeros((S.shape[1], K))
            for j, stance in enumerate(self.stances):
                if stance.contact == c:
                    select[j, stance.first : stance.last + 1] = 1.0
            targets.append(ca.mtimes(S, ca.DM(select)))
        target = ca.vertcat(*targets) if targets else ca.MX(0, K)

        point = self._point_function()
        self.point_function = point
        dyn, ceq, cineq, swing, running = point.map(K)(X, qref, target)
        blocks: list[Block] = []
        blocks.append(self._all_rows(dyn, "dynamics", self._dynamics_names(), 0.0, 0.0))
        blocks += self._contact_rows(ceq, cineq, swing)

        interval = self._interval_function()
        points = grid.interval_points()
        h_matrix = np.zeros((grid.n_phases, grid.n_intervals))
        for i, p in enumerate(grid.interval_phase()):
            h_matrix[p, i] = 1.0 / grid.intervals_per_phase[p]
        h = ca.mtimes(T.T, ca.DM(h_matrix))
        columns = [X[:, points[:, j].tolist()] for j in range(points.shape[1])]
        refs = [qref[:, points[:, j].tolist()] for j in range(points.shape[1])]
        defects, rate = interval.map(grid.n_intervals)(*columns, *refs, h)
        defect_names = [
            f"collocation {part} row {r}" for part in self._defect_parts() for r in range(self.nv)
        ]
        blocks.append(self._interval_rows(defects, defect_names))
        blocks += self._keyframe_rows()

        quadrature = ca.mtimes(T.T, ca.DM(grid.quadrature_matrix()))
        objective = (
            ca.dot(quadrature, running) + ca.sum2(rate) + self.problem.weights["time"] * ca.sum1(T)
        )

        self.blocks = blocks
        self.x = ca.vertcat(ca.vec(X), T, ca.vec(S))
        self.g = ca.vertcat(*[b.g for b in blocks])
        self.lbg = np.concatenate([b.lb for b in blocks])
        self.ubg = np.concatenate([b.ub for b in blocks])
        self.row_names = [name for b in blocks for name in b.names]
        self.f = objective
        self._bounds()

    def _dynamics_names(self) -> list[str]:
        base = ["Newton-Euler force x", "force y", "force z", "torque x", "torque y", "torque z"]
        base = [f"dynamics {n}" for n in base]
        if self.full:
            base += [f"dynamics joint {name}" for name in self.problem.robot.joint_names]
        return base

    def _defect_parts(self) -> list[str]:
        if self.problem.scheme == "trapezoidal":
            return ["q", "v"]
        return ["q midpoint", "q", "v midpoint", "v"]

    def _all_rows(self, out: ca.MX, kind: str, names: list[str], lb: float, ub: float) -> Block:
        rows, K = out.shape
        return Block(
            ca.vec(out),
            np.full(rows * K, lb),
            np.full(rows * K, ub),
            [(names[r], k) for k in range(K) for r in range(rows)],
        )

    def _interval_rows(self, out: ca.MX, names: list[str]) -> Block:
        rows, n = out.shape
        left = self.grid.interval_points()[:, 0]
        return Block(
            ca.vec(out),
            np.zeros(rows * n),
            np.zeros(rows * n),
            [(names[r], int(left[i])) for i in range(n) for r in range(rows)],
        )

    def _contact_rows(self, ceq: ca.MX, cineq: ca.MX, swing: ca.MX) -> list[Block]:
        blocks = []
        for out, kind, lb, ub, on_ground in (
            (ceq, "eq", 0.0, 0.0, True),
            (cineq, "ineq", -np.inf, 0.0, True),
            (swing, "swing", 0.0, np.inf, False),
        ):
            rows = out.shape[0]
            per_contact = rows // max(len(self.contacts), 1)
            index, names = [], []
            for i, c in enumerate(self.contacts):
                row_names = self._contact_row_names(c, kind)
                for k in np.flatnonzero(self.active[i] == on_ground):
                    for r in range(per_contact):
                        index.append(int(k) * rows + i * per_contact + r)
                        names.append((f"{row_names[r]} of {c}", int(k)))
            if index:
                blocks.append(
                    Block(
                        ca.vec(out)[index], np.full(len(index), lb), np.full(len(index), ub), names
                    )
                )
        return blocks

    def _contact_row_names(self, contact: str, kind: str) -> list[str]:
        if kind == "eq":
            names = [f"sole position {a}" for a in "xyz"] + [f"sole orientation {a}" for a in "xyz"]
            if self.contact_vars[contact].model == "corner_forces":
                names += [f"net wrench lift row {r}" for r in range(6)]
            return names
        if kind == "ineq":
            return self.contact_vars[contact].inequality_names()
        return [f"swing clearance corner C{i}" for i in range(1, 5)]

    def _keyframe_rows(self) -> list[Block]:
        blocks = []
        for kf, k in zip(self.keyframes, self.keyframe_points, strict=True):
            x = self.X[:, k]
            q = self.sym.integrate(ca.DM(self.guess.q[k]), x[self.slices["dq"]])
            rows, names = [], []
            if kf.com is not None:
                free = np.isfinite(kf.com)
                com = self.sym.com(q)
                rows += [com[i] - kf.com[i] for i in np.flatnonzero(free)]
                names += [f"keyframe CoM {'xyz'[i]}" for i in np.flatnonzero(free)]
            for frame, target in kf.frames.items():
                if frame in self.contacts and self.active[self.contacts.index(frame), k]:
                    if any(s.contact == frame and s.first == k for s in self.stances):
                        continue  # this keyframe sets the foothold itself
                    raise ValueError(
                        f"keyframe on {frame} at point {k}: the contact is on the ground there and "
                        "its placement is set by its stance; target it where the stance begins"
                    )
                position, rotation = self.sym.frame_placement(frame)(q)
                axes = np.flatnonzero(np.isfinite(target.position))
                rows += [position[i] - target.position[i] for i in axes]
                names += [f"keyframe {frame} position {'xyz'[i]}" for i in axes]
                if target.rotation is not None:
                    rows.append(orientation_error(ca.DM(target.rotation), rotation))
                    names += [f"keyframe {frame} orientation {a}" for a in "xyz"]
            if rows:
                g = ca.vertcat(*rows)
                tol = kf.tolerance
                blocks.append(
                    Block(
                        g,
                        np.full(g.shape[0], -tol),
                        np.full(g.shape[0], tol),
                        [(n, k) for n in names],
                    )
                )
        return blocks

    # ------------------------------------------------------------ bounds and guess
    def _bounds(self) -> None:
        K, nv, model = self.n_points, self.nv, self.model
        lbx = np.full((K, self.n_x), -np.inf)
        ubx = np.full((K, self.n_x), np.inf)
        x0 = np.zeros((K, self.n_x))
        guess = self.guess
        x0[:, self.slices["v"]] = guess.v
        x0[:, self.slices["a"]] = guess.a
        robot = self.problem.robot
        one_dof = [j for j in range(2, model.njoints) if model.nqs[j] == 1 and model.nvs[j] == 1]
        iq = np.array([model.idx_qs[j] for j in one_dof], int)
        iv = np.array([model.idx_vs[j] for j in one_dof], int)
        q_lo, q_hi = model.lowerPositionLimit[iq], model.upperPositionLimit[iq]
        q_lo = np.where(q_lo < -1e10, -np.inf, q_lo)
        q_hi = np.where(q_hi > 1e10, np.inf, q_hi)
        lbx[:, iv] = q_lo - guess.q[:, iq]
        ubx[:, iv] = q_hi - guess.q[:, iq]
        vmax = np.where(model.velocityLimit[iv] > 1e10, np.inf, model.velocityLimit[iv])
        lbx[:, nv + iv], ubx[:, nv + iv] = -vmax, vmax
        for kf, k in zip(self.keyframes, self.keyframe_points, strict=True):
            for joint, value in kf.posture.items():
                j = model.getJointId(joint)
                qi, vi = model.idx_qs[j], model.idx_vs[j]
                lo, hi = (
                    value - kf.tolerance - guess.q[k, qi],
                    value + kf.tolerance - guess.q[k, qi],
                )
                if lo > ubx[k, vi] + 1e-12 or hi < lbx[k, vi] - 1e-12:
                    raise ValueError(
                        f"infeasible keyframe at point {k}: {joint} = {value:.4f} is outside its limits "
                        f"[{model.lowerPositionLimit[qi]:.4f}, {model.upperPositionLimit[qi]:.4f}]"
                    )
                lbx[k, vi], ubx[k, vi] = max(lo, lbx[k, vi]), min(hi, ubx[k, vi])
        for end, flag in ((0, self.problem.start_at_rest), (K - 1, self.problem.end_at_rest)):
            if flag:
                lbx[end, self.slices["v"]] = ubx[end, self.slices["v"]] = 0.0
        for i, c in enumerate(self.contacts):
            sl = self.slices[c]
            off = ~self.active[i]
            lbx[off, sl] = ubx[off, sl] = 0.0
            x0[:, sl] = guess.z[c]
        if self.full:
            lbx[:, self.slices["tau"]], ubx[:, self.slices["tau"]] = -1.0, 1.0
            x0[:, self.slices["tau"]] = np.clip(guess.tau / self.tau_scale, -1, 1)
        del robot
        x0 = np.clip(x0, lbx, ubx)
        t_lo = np.array([ph.duration[0] if ph.free else ph.duration for ph in self.problem.phases])
        t_hi = np.array([ph.duration[1] if ph.free else ph.duration for ph in self.problem.phases])
        n_st = self.S.shape[1]
        s_lo, s_hi = np.full((n_st, 3), -np.inf), np.full((n_st, 3), np.inf)
        s0 = np.zeros((n_st, 3))
        for j, stance in enumerate(self.stances):
            s0[j] = guess.footholds[j]
            if stance.placement is not None:
                s_lo[j] = s_hi[j] = stance.placement
        if not self.stances:
            s_lo[:] = s_hi[:] = 0.0
        self.lbx = np.concatenate([lbx.ravel(), t_lo, s_lo.ravel()])
        self.ubx = np.concatenate([ubx.ravel(), t_hi, s_hi.ravel()])
        self.x0 = np.concatenate([x0.ravel(), guess.durations, s0.ravel()])

    # ------------------------------------------------------------ results
    def unpack(self, x: np.ndarray) -> dict[str, Any]:
        """Split a primal vector into named arrays (physical units)."""
        K = self.n_points
        n = self.n_x * K
        X = np.asarray(x[:n]).reshape(K, self.n_x)
        T = np.asarray(x[n : n + self.grid.n_phases])
        S = np.asarray(x[n + self.grid.n_phases :]).reshape(-1, 3)
        q = np.array(
            [pin.integrate(self.model, self.guess.q[k], X[k, self.slices["dq"]]) for k in range(K)]
        )
        wrenches = {}
        for c in self.contacts:
            f = ca.Function(
                "w",
                [z := ca.SX.sym("z", self.contact_vars[c].size)],
                [self.contact_vars[c].wrench(z)],
            )
            wrenches[c] = self.weight * np.array(f(X[:, self.slices[c]].T)).T
        tau = X[:, self.slices["tau"]] * self.tau_scale if self.full else None
        return {
            "t": self.grid.times(T),
            "q": q,
            "v": X[:, self.slices["v"]].copy(),
            "a": X[:, self.slices["a"]].copy(),
            "wrenches": wrenches,
            "tau": tau,
            "durations": T,
            "footholds": S[: len(self.stances)],
        }

    def describe_row(self, row: int, times: np.ndarray) -> str:
        """A sentence naming constraint ``row``, e.g. 'CWC yaw-max 2 of right_foot at t = 1.23 s'."""
        name, k = self.row_names[row]
        return f"{name} at t = {times[k]:.3f} s (point {k})"

    @property
    def boundary_points(self) -> dict[Boundary, int]:
        return {
            Boundary(p, side): self.grid.phase_start_point(p + (side == "end"))
            for p in range(self.grid.n_phases)
            for side in ("start", "end")
        }
