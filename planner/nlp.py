"""Transcription of a :class:`planner.problem.Problem` into a CasADi NLP: the blocks.

Decision variables (scaled, see :mod:`planner.dynamics.contacts`; where each sits:
:class:`planner.layout.Layout`; their bounds: :func:`planner.bounds.variable_bounds`):

* per point ``k`` a column ``x_k = (dq, v, a, z_1..z_c, tau_s)`` where the
  configuration is ``q_k = integrate(q_ref_k, dq_k)`` around a fixed reference
  ``q_ref_k`` (the initial guess), ``z_i`` parametrizes contact ``i``'s wrench
  divided by ``m g``, and ``tau_s = tau / tau_max`` (the dynamics model's torque variables,
  :class:`planner.dynamics.DynamicsModel`);
* the phase durations ``T`` (s), fixed by their bounds unless free;
* the footholds: ``(x, y, yaw)`` of every stance (one contact continuously on
  one surface), in the surface frame (:mod:`planner.environment`), fixed by their bounds
  unless free; a free foothold on a surface other than the ground gets the 16 linear rows
  keeping the sole's corners inside the surface rectangle (``sole corner``).

The sole pose rows put the contact frame at the surface placement of its foothold (the
surface's rotation and centre are parameters of the per-point block, so the block is the
same function for every surface); the CWC rows act on the wrench in the contact frame.
Where a stance begins and ends with the velocity free (touch-down, lift-off), the sole's
velocity is zero too (:meth:`NLP._touchdown_liftoff_points`).

Every point carries the same variables: the wrench variables of contacts that
are off the ground are fixed to zero by their bounds (also at the phase boundary
where a contact is made or broken, where only its sole pose rows are kept: feet lift
off and touch down unloaded, so the planned wrench is continuous), and only the rows
of active contacts are selected, so no row is duplicated or degenerate. Each
per-point block (dynamics, cones, contact fixity, swing clearance, running cost:
:meth:`planner.residuals.Residuals.point_function`) is one SX ``casadi.Function`` mapped
over the points, each per-interval block (collocation defects, wrench rate, jerk:
:meth:`planner.residuals.Residuals.interval_function`) one mapped over the intervals, and,
where the environment has surfaces other than the ground, each contact's swing clearance
between the points (:meth:`planner.clearance.SwingClearance.interval_blocks`) one mapped over
the intervals it swings in, and the limits and cones between the points
(:class:`planner.between.BetweenPoints`) one mapped over all intervals; their derivatives are
built once per block (:mod:`planner.assembly`): building the NLP does a fixed amount of Python
work whatever the number of knots.
"""

from __future__ import annotations

import time
from typing import Any

import casadi as ca
import numpy as np
import pinocchio as pin

from planner import swing
from planner.assembly import Block, BlockNLP, Constants
from planner.between import BetweenPoints
from planner.bounds import variable_bounds
from planner.clearance import SwingClearance
from planner.dynamics import contact_variables, dynamics_named
from planner.environment import GROUND
from planner.errors import ProblemError
from planner.guess import InitialGuess, initial_guess
from planner.layout import Layout
from planner.problem import Problem
from planner.problem_size import check_size
from planner.residuals import Knot, Residuals, orientation_error
from planner.schedule import Schedule, schedule

__all__ = ["NLP", "Knot"]


class NLP:
    """The transcribed problem: variables, constraints, objective, bounds, guess."""

    def __init__(self, problem: Problem, build: bool = True, cse: bool = False, between: bool = True) -> None:
        """Work out the schedule (:func:`planner.schedule.schedule`), compute the initial guess
        (:func:`planner.guess.initial_guess`) and (unless ``build=False``) build the NLP;
        ``transcription_time`` is the wall time (s) all this took. ``cse``: the block derivative
        functions with common-subexpression elimination (:class:`planner.assembly.BlockNLP`).
        ``between=False`` leaves out the limits and cones between the points
        (:class:`planner.between.BetweenPoints`) and the swing clearance rows of the intervals a
        contact lifts off or touches down in (:meth:`planner.clearance.SwingClearance.interval_blocks`;
        ``scripts/bench_between.py`` measures them).

        Raises :class:`ProblemError` first of all for a problem larger than the limit
        (:func:`planner.problem_size.check_size`)."""
        start = time.perf_counter()
        check_size(problem)  # before any work: a refusal with the estimate, in microseconds
        self.problem = problem
        self.cse, self.between = cse, between
        self.schedule: Schedule = schedule(problem)
        robot = problem.robot
        self.model = robot.model
        self.nq, self.nv = self.model.nq, self.model.nv
        self.grid = self.schedule.grid
        self.n_points = self.grid.n_points
        self.contacts = self.schedule.contacts
        self.cones = {}
        self.contact_vars = {}
        for c in self.contacts:
            self.cones[c] = problem.planning_cone(c)
            self.contact_vars[c] = contact_variables(problem.contact_model, self.cones[c])
        self.dynamics = dynamics_named(problem.dynamics)
        self.n_tau = self.dynamics.n_torques(self.nv)
        self.active, self.loaded = self.schedule.active, self.schedule.loaded
        self.keyframes, self.keyframe_points = self.schedule.keyframes, self.schedule.keyframe_points
        self.stances = self.schedule.stances
        sizes = {c: self.contact_vars[c].size for c in self.contacts}
        self.layout = Layout(self.nv, sizes, self.n_tau, self.n_points, self.grid.n_phases, len(self.stances))
        self.slices, self.n_x, self.n_variables = self.layout.slices, self.layout.n_x, self.layout.n_variables
        self.swing = SwingClearance(problem.environment, robot.contacts, self.schedule)
        self.residuals = Residuals(
            problem, self.stances, self.layout, self.contact_vars, self.cones, self.dynamics, self.swing
        )
        self.sym = self.residuals.sym
        self.weight, self.tau_scale = self.residuals.weight, self.residuals.tau_scale
        self.guess: InitialGuess = initial_guess(problem, self.schedule, self.contact_vars)
        if build:
            self._build()
        self.transcription_time = time.perf_counter() - start

    def _plane_parameters(self, k: int) -> np.ndarray:
        """(12 n_contacts,): per contact, the rotation (row-major) and centre (m) in the world of
        the surface of its stance at point k (:meth:`planner.schedule.Schedule.stance_at`)."""
        out = []
        for c in self.contacts:
            name = self.stances[self.schedule.stance_at(c, k)].surface if self.stances else GROUND
            surface = self.problem.environment.surface(name)
            out += [surface.rotation.ravel(), surface.translation]
        return np.concatenate(out)

    # ------------------------------------------------------------ assembly
    def _build(self) -> None:
        self.point_function, self.point_constants = self.residuals.point_function()
        blocks = [self._point_block(), self._interval_block()]
        blocks += self.swing.interval_blocks(self.sym, self.layout, self.guess.q, self.between)
        if self.between:
            limits = BetweenPoints(self.schedule, self.layout, self.contact_vars, self.dynamics.torques,
                                   self.problem.torque_fraction)
            blocks.append(limits.block(self.sym, self.guess.q))
        blocks += [blk for blk in (self._keyframe_block(i) for i in range(len(self.keyframes))) if blk]
        corners = self._corner_block()
        if corners is not None:
            blocks.append(corners)
        if self.problem.weights["time"] > 0:
            blocks.append(self._time_block())
        blocks += swing.height_blocks(self.problem, self.schedule, self.sym, self.layout, self.guess.q)
        self.block_nlp = BlockNLP(self.n_variables, blocks, cse=self.cse)
        self.x, self.f, self.g = self.block_nlp.x, self.block_nlp.f, self.block_nlp.g
        self.lbg, self.ubg = self.block_nlp.lbg, self.block_nlp.ubg
        self.row_names = self.block_nlp.names
        self.lbx, self.ubx, self.x0 = variable_bounds(
            self.problem, self.schedule, self.layout, self.guess, self.contact_vars, self.tau_scale
        )

    def _point_block(self) -> Block:
        """Dynamics, contacts and running cost at every point: z = (x_k, footholds, T_a, T_b)."""
        nc = len(self.contacts)
        x = ca.SX.sym("x", self.n_x)
        footholds = ca.SX.sym("footholds", 3 * nc)
        durations = ca.SX.sym("durations", 2)
        qref = ca.SX.sym("qref", self.nq)
        weights = ca.SX.sym("quadrature", 2)
        planes = ca.SX.sym("planes", 12 * nc)
        constants = ca.SX.sym("constants", len(self.point_constants))
        dyn, ceq, cineq, swing, velocity, running = self.point_function(x, qref, footholds, planes, constants)
        function = ca.Function(
            "point_block",
            [ca.vertcat(x, footholds, durations), ca.vertcat(qref, weights, planes, constants)],
            [ca.vertcat(dyn, ceq, cineq, swing, velocity), ca.dot(weights, durations) * running],
        )
        quadrature = self.grid.quadrature_matrix()
        index, params = [], []
        for k, phases in enumerate(self.grid.point_phases()):
            pa, pb = phases[0], phases[-1]
            stance_columns = [self.layout.s_index(self.schedule.stance_at(c, k)) for c in self.contacts]
            durations_columns = [self.layout.t_index(pa), self.layout.t_index(pb)]
            index.append(np.concatenate([self.layout.x_index(k), *stance_columns, durations_columns]))
            wb = quadrature[pb, k] if pb != pa else 0.0
            weights_k = [quadrature[pa, k], wb]
            params.append(
                np.concatenate([self.guess.q[k], weights_k, self._plane_parameters(k), self.point_constants])
            )
        block = Block(function, np.array(index, int), np.array(params))
        sizes = [dyn.shape[0], ceq.shape[0], cineq.shape[0], swing.shape[0]]
        offsets = np.cumsum([0, *sizes])
        dynamics_names = self.dynamics.row_names(self.problem.robot.joint_names)
        kinds = ("eq", "ineq", "swing")
        row_names = {
            (c, kind): self.residuals.contact_row_names(c, kind) for c in self.contacts for kind in kinds
        }
        kept = {c: self.contact_vars[c].kept_inequality_names() for c in self.contacts}
        starts = {
            (c, kind): offsets[part] + sum(len(row_names[d, kind]) for d in self.contacts[:i])
            for part, kind in enumerate(kinds, start=1)
            for i, c in enumerate(self.contacts)
        }
        for k in range(self.n_points):
            block.select(k, offsets[0], dynamics_names, 0.0, 0.0, k)
            for i, c in enumerate(self.contacts):
                for kind, (lb, ub, on_ground) in zip(
                    kinds, ((0.0, 0.0, True), (-np.inf, 0.0, True), (0.0, np.inf, False)), strict=True
                ):
                    if self.active[i, k] != on_ground:
                        continue
                    names = [f"{n} of {c}" for n in (kept[c] if kind == "ineq" else row_names[c, kind])]
                    if on_ground and not self.loaded[i, k]:  # wrench fixed to zero: sole pose only
                        names = names[:6] if kind == "eq" else []
                    block.select(k, starts[c, kind], names, lb, ub, k)
        for i, c, k in self._touchdown_liftoff_points():
            names = [f"sole {kind} velocity {a} of {c}" for kind in ("linear", "angular") for a in "xyz"]
            block.select(k, offsets[-1] + 6 * i, names, 0.0, 0.0, k)
        return block

    def _touchdown_liftoff_points(self) -> list[tuple[int, str, int]]:
        """(contact index, contact, point) of each stance's first and last points where the
        velocity is a variable (not fixed by ``start_at_rest``, ``end_at_rest``, ``end_static``):
        the sole is at rest there (LOCAL velocity rows, m/s and rad/s). With the pose rows at
        every point of the stance and the schemes' defects this holds the sole at rest at every
        point (:mod:`planner.schemes`); without them it could slide as it touches down or lifts
        off, its velocity decaying geometrically into the stance."""
        fixed = {0} if self.problem.start_at_rest else set()
        if self.problem.end_at_rest or self.problem.end_static:
            fixed.add(self.n_points - 1)
        return [
            (self.contacts.index(st.contact), st.contact, k)
            for st in self.stances
            for k in dict.fromkeys((st.first, st.last))
            if k not in fixed
        ]

    def _interval_block(self) -> Block:
        """Collocation defects, wrench rate and jerk of every interval: z = (x_l, [x_m,] x_r, T_p)."""
        interval, values = self.residuals.interval_function()
        s = self.grid.points_per_interval
        xs = [ca.SX.sym(f"x{j}", self.n_x) for j in range(s + 1)]
        qrefs = [ca.SX.sym(f"qref{j}", self.nq) for j in range(s + 1)]
        duration, inv_n = ca.SX.sym("T"), ca.SX.sym("inv_n")
        constants = ca.SX.sym("constants", len(values))
        defects, rate = interval(*xs, *qrefs, duration * inv_n, constants)
        function = ca.Function(
            "interval_block",
            [ca.vertcat(*xs, duration), ca.vertcat(*qrefs, inv_n, constants)],
            [defects, rate],
        )
        index, params = [], []
        for p, points in zip(self.grid.interval_phase(), self.grid.interval_points(), strict=True):
            index.append(self.layout.interval_index(p, points))
            params.append(
                np.concatenate(
                    [*(self.guess.q[k] for k in points), [1.0 / self.grid.intervals_per_phase[p]], values]
                )
            )
        block = Block(function, np.array(index, int), np.array(params))
        names = self.problem.scheme.row_names(self.nv)
        for i, points in enumerate(self.grid.interval_points()):
            block.select(i, 0, names, 0.0, 0.0, int(points[0]))
        return block

    def _keyframe_block(self, i: int) -> Block | None:
        """CoM and frame targets of keyframe i (postures are bounds): z = x_k, p = (qref_k, the
        targets); keyframes targeting the same axes of the same frames share the function."""
        kf, k = self.keyframes[i], self.keyframe_points[i]
        x, qref = ca.SX.sym("x", self.n_x), ca.SX.sym("qref", self.nq)
        q = self.sym.integrate(qref, x[self.slices["dq"]])
        constants = Constants("target")
        rows, names = [], []
        if kf.com is not None:
            com = self.sym.com(q)
            for a in np.flatnonzero(np.isfinite(kf.com)):
                rows.append(com[a] - constants.dense(kf.com[a]))
                names.append(f"keyframe CoM {'xyz'[a]}")
        for frame, target in kf.frames.items():
            if frame in self.contacts and self.active[self.contacts.index(frame), k]:
                if any(s.contact == frame and s.first == k for s in self.stances):
                    continue  # this keyframe sets the foothold itself
                raise ProblemError(
                    f"keyframe on {frame} at point {k}: the contact is on the ground there and "
                    "its placement is set by its stance; target it where the stance begins",
                    name=f"frames[{frame}]",
                    value=k,
                )
            position, rotation = self.sym.frame_placement(frame)(q)
            for a in np.flatnonzero(np.isfinite(target.position)):
                rows.append(position[a] - constants.dense(target.position[a]))
                names.append(f"keyframe {frame} position {'xyz'[a]}")
            if target.rotation is not None:
                rows.append(orientation_error(constants.dense(target.rotation), rotation))
                names += [f"keyframe {frame} orientation {a}" for a in "xyz"]
        if not rows:
            return None
        p = ca.vertcat(qref, constants.symbol)
        function = ca.Function("keyframe", [x, p], [ca.vertcat(*rows), ca.SX(0)])
        params = np.concatenate([self.guess.q[k], constants.values])
        block = Block(function, self.layout.x_index(k)[None, :], params[None, :])
        block.select(0, 0, names, -kf.tolerance, kf.tolerance, k)
        return block

    def _corner_block(self) -> Block | None:
        """The 16 rows keeping the sole's corners inside its surface rectangle
        (:func:`planner.environment.corners_rows`, m) for every free foothold off the ground:
        z = the stance's (x, y, yaw); none for the ground, whose rectangle has no reachable edge."""
        stances = [
            j for j, st in enumerate(self.stances) if st.placement is None and st.surface != GROUND
        ]
        if not stances:
            return None
        pose = ca.SX.sym("pose", 3)
        A, b = ca.SX.sym("A", 16, 4), ca.SX.sym("b", 16)
        rows = ca.mtimes(A, ca.vertcat(pose[0], pose[1], ca.cos(pose[2]), ca.sin(pose[2]))) - b
        function = ca.Function("sole_corners", [pose, ca.vertcat(ca.vec(A), b)], [rows, ca.SX(0)])
        params = []
        for j in stances:
            stance = self.stances[j]
            sole = self.problem.robot.contacts[stance.contact]
            rows = self.problem.environment.corners_rows(stance.surface, sole.half_length, sole.half_width)
            params.append(np.concatenate([rows.A.ravel(order="F"), rows.b]))
        block = Block(function, np.array([self.layout.s_index(j) for j in stances], int), np.array(params))
        for i, j in enumerate(stances):
            stance = self.stances[j]
            names = [
                f"sole corner C{r // 4 + 1} {('+x', '-x', '+y', '-y')[r % 4]} edge of {stance.contact} "
                f"on {stance.surface}"
                for r in range(16)
            ]
            block.select(i, 0, names, -np.inf, 0.0, stance.first)
        return block

    def _time_block(self) -> Block:
        durations, weight = ca.SX.sym("T", self.grid.n_phases), ca.SX.sym("weight")
        function = ca.Function("time", [durations, weight], [ca.SX(0, 1), weight * ca.sum1(durations)])
        index = np.array([[self.layout.t_index(p) for p in range(self.grid.n_phases)]])
        return Block(function, index, np.array([[self.problem.weights["time"]]]))

    # ------------------------------------------------------------ results
    def unpack(self, x: np.ndarray) -> dict[str, Any]:
        """Split a primal vector into named arrays (physical units)."""
        X, T, S = self.layout.split(x)
        dq = X[:, self.slices["dq"]]
        q = np.array([pin.integrate(self.model, qref, d) for qref, d in zip(self.guess.q, dq, strict=True)])
        wrenches = {}
        for c in self.contacts:
            f = ca.Function(
                "w",
                [z := ca.SX.sym("z", self.contact_vars[c].size)],
                [self.contact_vars[c].wrench(z)],
            )
            wrenches[c] = self.weight * np.array(f(X[:, self.slices[c]].T)).T
        tau = X[:, self.slices["tau"]] * self.tau_scale if self.dynamics.torques else None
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

