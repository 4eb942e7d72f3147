"""Transcription of a :class:`planner.problem.Problem` into a CasADi NLP.

Decision variables (scaled, see :mod:`planner.dynamics.contacts`):

* per point ``k`` a column ``x_k = (dq, v, a, z_1..z_c, tau_s)`` where the
  configuration is ``q_k = integrate(q_ref_k, dq_k)`` around a fixed reference
  ``q_ref_k`` (the initial guess), ``z_i`` parametrizes contact ``i``'s wrench
  divided by ``m g``, and ``tau_s = tau / tau_max`` (full dynamics only);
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
per-point block (dynamics, cones, contact fixity, swing clearance, running cost)
is one SX ``casadi.Function`` mapped over the points, each per-interval block
(collocation defects, wrench rate, jerk) one mapped over the intervals, and, where the
environment has surfaces other than the ground, each contact's swing clearance between the
points (:meth:`NLP._swing_interval_blocks`) one mapped over the intervals it swings in; their
derivatives are built once per block (:mod:`planner.assembly`): building the NLP
does a fixed amount of Python work whatever the number of knots.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
import pinocchio as pin

from planner import swing
from planner.assembly import Block, BlockNLP
from planner.constants import GRAVITY
from planner.contact import wrench_unit
from planner.dynamics import ContactVariables, centroidal_residual, whole_body_residual
from planner.environment import GROUND, Surface
from planner.errors import ProblemError
from planner.guess import InitialGuess, initial_guess
from planner.problem import Problem
from planner.schedule import Schedule, schedule
from planner.symbolic import SymbolicModel

_SYMBOLIC: dict[int, tuple[pin.Model, SymbolicModel]] = {}


def symbolic_model(model: pin.Model) -> SymbolicModel:
    """The cached :class:`SymbolicModel` of a pinocchio model (kept alive with it)."""
    if id(model) not in _SYMBOLIC:
        _SYMBOLIC[id(model)] = (model, SymbolicModel(model))
    return _SYMBOLIC[id(model)][1]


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


def _yaw_rotation(yaw: ca.SX) -> ca.SX:
    c, s = ca.cos(yaw), ca.sin(yaw)
    return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))


def orientation_error(target: ca.SX, rotation: ca.SX) -> ca.SX:
    """Vee of the skew part of ``target^T rotation`` (3,): zero iff equal, near equality."""
    m = ca.mtimes(target.T, rotation)
    return 0.5 * ca.vertcat(m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1])


class NLP:
    """The transcribed problem: variables, constraints, objective, bounds, guess."""

    def __init__(self, problem: Problem, build: bool = True, cse: bool = False) -> None:
        """Work out the schedule (:func:`planner.schedule.schedule`), compute the initial guess
        (:func:`planner.guess.initial_guess`) and (unless ``build=False``) build the NLP;
        ``transcription_time`` is the wall time (s) all this took. ``cse``: the block derivative
        functions with common-subexpression elimination (:class:`planner.assembly.BlockNLP`)."""
        start = time.perf_counter()
        self.problem = problem
        self.cse = cse
        self.schedule: Schedule = schedule(problem)
        robot = problem.robot
        self.model = robot.model
        self.sym = symbolic_model(self.model)
        self.nq, self.nv = self.model.nq, self.model.nv
        self.grid = self.schedule.grid
        self.n_points = self.grid.n_points
        self.contacts = self.schedule.contacts
        self.weight = robot.mass * GRAVITY
        self.cones = {}
        self.contact_vars = {}
        for c in self.contacts:
            options = problem.contact_options(c)
            mu = problem.planning_mu(c)
            self.cones[c] = robot.contacts[c].cone(options.cwc_scale, mu, problem.friction)
            self.contact_vars[c] = ContactVariables(problem.contact_model, self.cones[c])
        self.full = problem.dynamics == "full"
        self.n_tau = self.nv - 6 if self.full else 0
        self.tau_scale = np.maximum(robot.tau_max, 1e-3)
        self._layout()
        self.active, self.loaded = self.schedule.active, self.schedule.loaded
        self.keyframes, self.keyframe_points = self.schedule.keyframes, self.schedule.keyframe_points
        self.stances = self.schedule.stances
        self.guess: InitialGuess = initial_guess(problem, self.schedule, self.contact_vars)
        if build:
            self._build()
        self.transcription_time = time.perf_counter() - start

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

    # ------------------------------------------------------------ blocks
    def _point_function(self) -> ca.Function:
        """The per-point SX function: ``(x, qref, footholds, planes) -> (dynamics, contact
        equalities, contact inequalities, swing clearance, running cost)``, each of all contacts;
        ``planes`` holds each contact's surface placement (:meth:`_plane_parameters`)."""
        x = ca.SX.sym("x", self.n_x)
        qref = ca.SX.sym("qref", self.nq)
        target = ca.SX.sym("target", 3 * len(self.contacts))
        planes = ca.SX.sym("planes", 12 * len(self.contacts))
        v, a, tau = x[self.slices["v"]], x[self.slices["a"]], x[self.slices["tau"]]
        q = self.sym.integrate(qref, x[self.slices["dq"]])
        z = {c: x[self.slices[c]] for c in self.contacts}
        w = {c: self.contact_vars[c].wrench(z[c]) for c in self.contacts}
        dynamics = self._dynamics_rows(q, v, a, w, tau)
        equalities, inequalities, swing = self._contact_rows(q, z, target, planes)
        velocities = ca.vertcat(
            *[self.sym.frame_velocity(self.problem.robot.contacts[c].frame)(q, v) for c in self.contacts]
        )
        running = self._running_cost(q, v, a, w, tau)
        return ca.Function(
            "point",
            [x, qref, target, planes],
            [dynamics, equalities, inequalities, swing, velocities, running],
            ["x", "qref", "target", "planes"],
            ["dynamics", "contact_eq", "contact_ineq", "swing", "sole_velocity", "running"],
            {"cse": True},
        )

    def _tilted_surfaces(self) -> bool:
        """Whether a stance is on a surface that is not horizontal (else the sole pose rows
        leave the rotation parameters out: the same rows, and Hessian pattern, as on flat ground)."""
        return any(
            not np.array_equal(self.problem.environment.surface(s.surface).rotation, np.eye(3))
            for s in self.stances
        )

    def _plane_parameters(self, k: int) -> np.ndarray:
        """(12 n_contacts,): per contact, the rotation (row-major) and centre (m) in the world of
        the surface of its stance at point k (:meth:`planner.schedule.Schedule.stance_at`)."""
        out = []
        for c in self.contacts:
            name = self.stances[self.schedule.stance_at(c, k)].surface if self.stances else GROUND
            surface = self.problem.environment.surface(name)
            out += [surface.rotation.ravel(), surface.translation]
        return np.concatenate(out)

    def _dynamics_rows(
        self, q: ca.SX, v: ca.SX, a: ca.SX, w: dict[str, ca.SX], tau: ca.SX
    ) -> ca.SX:
        """Centroidal (6 rows) or full (nv rows) dynamics residual, in units of m g (and tau_max)."""
        frames = [self.problem.robot.contacts[c].frame for c in self.contacts]
        wrenches = [w[c] for c in self.contacts]
        if self.full:
            return whole_body_residual(self.sym, frames, q, v, a, wrenches, tau, self.weight, self.tau_scale)
        return centroidal_residual(self.sym, frames, q, v, a, wrenches, self.weight)

    def _contact_rows(
        self, q: ca.SX, z: dict[str, ca.SX], target: ca.SX, planes: ca.SX
    ) -> tuple[ca.SX, ca.SX, ca.SX]:
        """Per contact: sole pose on its foothold ``target`` (x, y, yaw in the plane whose
        rotation and centre ``planes`` holds) plus the contact model's equalities; the contact
        model's inequalities (CWC rows); the :func:`clearance` (m) of the contact's four corners
        (its centre for a point contact) off each of :meth:`swing_surfaces` (kept >= 0 while
        the contact is off the surfaces)."""
        equalities, inequalities, swing = [], [], []
        tilted = self._tilted_surfaces()
        for i, c in enumerate(self.contacts):
            surface = self.problem.robot.contacts[c]
            position, rotation = self.sym.frame_placement(surface.frame)(q)
            xy_yaw = target[3 * i : 3 * i + 3]
            plane = planes[12 * i : 12 * i + 12]
            in_plane, sole_rotation = ca.vertcat(xy_yaw[0], xy_yaw[1], 0), _yaw_rotation(xy_yaw[2])
            if tilted:
                plane_rotation = ca.reshape(plane[:9], 3, 3).T  # row-major parameters
                in_plane = ca.mtimes(plane_rotation, in_plane)
                sole_rotation = ca.mtimes(plane_rotation, sole_rotation)
            equalities.append(
                ca.vertcat(
                    position - (plane[9:] + in_plane),
                    orientation_error(sole_rotation, rotation),
                    self.contact_vars[c].equalities(z[c]),
                )
            )
            inequalities.append(self.contact_vars[c].inequalities(z[c]))
            swing += self._swing_clearance(c, position, rotation)
        return ca.vertcat(*equalities), ca.vertcat(*inequalities), ca.vertcat(*swing)

    def _swing_clearance(self, contact: str, position: ca.SX, rotation: ca.SX) -> list[ca.SX]:
        """The :func:`clearance` (m) of ``contact``'s swing points (its sole's four corners, its
        centre for a point contact) off each of :meth:`swing_surfaces`, surface by surface, for
        its frame at world ``position`` (3,) and ``rotation`` (3, 3)."""
        points = [
            position + ca.mtimes(rotation[:, :2], ca.DM(xy))
            for xy in self.problem.robot.contacts[contact].swing_points()
        ]
        return [
            clearance(self.problem.environment.surface(name), point)
            for name in self.swing_surfaces(contact)
            for point in points
        ]

    def swing_surfaces(self, contact: str) -> list[str]:
        """The surfaces whose clearance rows hold while ``contact`` is off them: those of its
        stances, in order, then every other surface of the environment but the ground (a foot
        going from the ground to step 2 passes step 1's riser without standing on it). On flat
        ground this is the ground alone: no row is added."""
        own = [s.surface for s in self.stances if s.contact == contact]
        others = [name for name in self.problem.environment.names if name != GROUND]
        return list(dict.fromkeys(own + others))

    def _running_cost(self, q: ca.SX, v: ca.SX, a: ca.SX, w: dict[str, ca.SX], tau: ca.SX) -> ca.SX:
        """The integrand of the default costs (:data:`planner.problem.DEFAULT_WEIGHTS`) and the
        user's: wrenches ``w`` are in m g, torques in the planning sole's
        :func:`planner.contact.wrench_unit` (the CoP shift they cause)."""
        weights = self.problem.weights
        posture = self.sym.difference(ca.DM(self.problem.q0), q)[6:]
        units = {c: ca.DM(wrench_unit(cone.half_length, cone.half_width)) for c, cone in self.cones.items()}
        running = (
            weights["posture"] * ca.sumsqr(posture)
            + weights["velocity"] * ca.sumsqr(v)
            + weights["acceleration"] * ca.sumsqr(a)
            + weights["wrench"] * sum(ca.sumsqr(w[c] / units[c]) for c in self.contacts)
        )
        if self.full:
            running += weights["torque"] * ca.sumsqr(tau)
        knot = Knot(
            q,
            v,
            a,
            tau * ca.DM(self.tau_scale) if self.full else None,
            {c: self.weight * w[c] for c in self.contacts},
            self.sym,
        )
        for cost in self.problem.costs:
            term = cost.fn(knot)
            if not isinstance(term, (ca.SX, float, int)) or ca.SX(term).numel() != 1:
                raise ProblemError(
                    f"cost {cost.name!r} must return a CasADi scalar", name=f"cost {cost.name}", value=term
                )
            running += cost.weight * term
        return running

    def _interval_function(self) -> ca.Function:
        s = self.grid.points_per_interval
        xs = [ca.SX.sym(f"x{j}", self.n_x) for j in range(s + 1)]
        qrefs = [ca.SX.sym(f"qref{j}", self.nq) for j in range(s + 1)]
        h = ca.SX.sym("h")
        qs = [self.sym.integrate(qr, x[self.slices["dq"]]) for qr, x in zip(qrefs, xs, strict=True)]
        defects = self.problem.scheme.defects(
            self.sym.difference,
            qs,
            [x[self.slices["v"]] for x in xs],
            [x[self.slices["a"]] for x in xs],
            h,
        )
        weights = self.problem.weights
        rate = weights["jerk"] * _rate([x[self.slices["a"]] for x in xs], h / s)
        for c in self.contacts:
            rate += weights["wrench_rate"] * _rate(
                [self.contact_vars[c].wrench(x[self.slices[c]]) for x in xs], h / s
            )
        return ca.Function("interval", [*xs, *qrefs, h], [defects, rate], {"cse": True})

    # ------------------------------------------------------------ assembly
    def _build(self) -> None:
        K, grid = self.n_points, self.grid
        self.n_stance_columns = max(len(self.stances), 1)
        self.n_variables = self.n_x * K + grid.n_phases + 3 * self.n_stance_columns
        self.point_function = self._point_function()
        blocks = [self._point_block(), self._interval_block(), *self._swing_interval_blocks()]
        blocks += [blk for blk in (self._keyframe_block(i) for i in range(len(self.keyframes))) if blk]
        corners = self._corner_block()
        if corners is not None:
            blocks.append(corners)
        if self.problem.weights["time"] > 0:
            blocks.append(self._time_block())
        blocks += swing.height_blocks(
            self.problem, self.schedule, self.sym, self.slices["dq"], self.n_x, self._x_index, self.guess.q
        )
        self.block_nlp = BlockNLP(self.n_variables, blocks, cse=self.cse)
        self.x, self.f, self.g = self.block_nlp.x, self.block_nlp.f, self.block_nlp.g
        self.lbg, self.ubg = self.block_nlp.lbg, self.block_nlp.ubg
        self.row_names = self.block_nlp.names
        self._bounds()

    def _x_index(self, k: int) -> np.ndarray:
        return k * self.n_x + np.arange(self.n_x)

    def _interval_index(self, phase: int, points: np.ndarray) -> np.ndarray:
        """Columns of an interval's variables: its points' ``x``, then its phase's duration."""
        return np.concatenate([*(self._x_index(k) for k in points), [self._t_index(phase)]])

    def _t_index(self, phase: int) -> int:
        return self.n_x * self.n_points + phase

    def _s_index(self, stance: int) -> np.ndarray:
        return self.n_x * self.n_points + self.grid.n_phases + 3 * stance + np.arange(3)

    def _point_block(self) -> Block:
        """Dynamics, contacts and running cost at every point: z = (x_k, footholds, T_a, T_b)."""
        nc = len(self.contacts)
        x = ca.SX.sym("x", self.n_x)
        footholds = ca.SX.sym("footholds", 3 * nc)
        durations = ca.SX.sym("durations", 2)
        qref = ca.SX.sym("qref", self.nq)
        weights = ca.SX.sym("quadrature", 2)
        planes = ca.SX.sym("planes", 12 * nc)
        dyn, ceq, cineq, swing, velocity, running = self.point_function(x, qref, footholds, planes)
        function = ca.Function(
            "point_block",
            [ca.vertcat(x, footholds, durations), ca.vertcat(qref, weights, planes)],
            [ca.vertcat(dyn, ceq, cineq, swing, velocity), ca.dot(weights, durations) * running],
        )
        quadrature = self.grid.quadrature_matrix()
        index, params = [], []
        for k, phases in enumerate(self.grid.point_phases()):
            pa, pb = phases[0], phases[-1]
            stance_columns = [self._s_index(self.schedule.stance_at(c, k)) for c in self.contacts]
            index.append(
                np.concatenate([self._x_index(k), *stance_columns, [self._t_index(pa), self._t_index(pb)]])
            )
            wb = quadrature[pb, k] if pb != pa else 0.0
            params.append(
                np.concatenate([self.guess.q[k], [quadrature[pa, k], wb], self._plane_parameters(k)])
            )
        block = Block(function, np.array(index, int), np.array(params))
        sizes = [dyn.shape[0], ceq.shape[0], cineq.shape[0], swing.shape[0]]
        offsets = np.cumsum([0, *sizes])
        dynamics_names = self._dynamics_names()
        kinds = ("eq", "ineq", "swing")
        row_names = {(c, kind): self._contact_row_names(c, kind) for c in self.contacts for kind in kinds}
        starts = {
            (c, kind): offsets[part] + sum(len(row_names[d, kind]) for d in self.contacts[:i])
            for part, kind in enumerate(kinds, start=1)
            for i, c in enumerate(self.contacts)
        }
        for k in range(self.n_points):
            self._select(block, k, offsets[0], dynamics_names, 0.0, 0.0, k)
            for i, c in enumerate(self.contacts):
                for kind, (lb, ub, on_ground) in zip(
                    kinds, ((0.0, 0.0, True), (-np.inf, 0.0, True), (0.0, np.inf, False)), strict=True
                ):
                    if self.active[i, k] != on_ground:
                        continue
                    names = [f"{n} of {c}" for n in row_names[c, kind]]
                    if on_ground and not self.loaded[i, k]:  # wrench fixed to zero: sole pose only
                        names = names[:6] if kind == "eq" else []
                    elif kind == "ineq" and self._point_wrench(c):
                        names = names[:4]  # friction rows; the torque variables are bounded to 0
                    self._select(block, k, starts[c, kind], names, lb, ub, k)
        for i, c, k in self._touchdown_liftoff_points():
            names = [f"sole {kind} velocity {a} of {c}" for kind in ("linear", "angular") for a in "xyz"]
            self._select(block, k, offsets[-1] + 6 * i, names, 0.0, 0.0, k)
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

    def _point_wrench(self, contact: str) -> bool:
        """Whether a contact is a point with a 6-D wrench variable: its torque variables are
        fixed to 0 by their bounds and only its 4 friction rows are kept (its other 12 CWC rows
        would be the pairs +-t <= 0, degenerate constraints for the solver)."""
        return self.cones[contact].is_point and self.contact_vars[contact].model == "wrench"

    @staticmethod
    def _select(
        block: Block, instance: int, offset: int, names: list[str], lb: float, ub: float, point: int
    ) -> None:
        """Select rows ``offset + r`` of one instance, named after grid ``point``."""
        block.rows += [(instance, offset + r) for r in range(len(names))]
        block.lb = np.concatenate([block.lb, np.full(len(names), lb)])
        block.ub = np.concatenate([block.ub, np.full(len(names), ub)])
        block.names += [(name, point) for name in names]

    def _interval_block(self) -> Block:
        """Collocation defects, wrench rate and jerk of every interval: z = (x_l, [x_m,] x_r, T_p)."""
        interval = self._interval_function()
        s = self.grid.points_per_interval
        xs = [ca.SX.sym(f"x{j}", self.n_x) for j in range(s + 1)]
        qrefs = [ca.SX.sym(f"qref{j}", self.nq) for j in range(s + 1)]
        duration, inv_n = ca.SX.sym("T"), ca.SX.sym("inv_n")
        defects, rate = interval(*xs, *qrefs, duration * inv_n)
        function = ca.Function(
            "interval_block", [ca.vertcat(*xs, duration), ca.vertcat(*qrefs, inv_n)], [defects, rate]
        )
        index, params = [], []
        for p, points in zip(self.grid.interval_phase(), self.grid.interval_points(), strict=True):
            index.append(self._interval_index(p, points))
            params.append(
                np.concatenate([*(self.guess.q[k] for k in points), [1.0 / self.grid.intervals_per_phase[p]]])
            )
        block = Block(function, np.array(index, int), np.array(params))
        names = self.problem.scheme.row_names(self.nv)
        for i, points in enumerate(self.grid.interval_points()):
            self._select(block, i, 0, names, 0.0, 0.0, int(points[0]))
        return block

    def clearance_fractions(self) -> list[float]:
        """Fractions ``s`` of an interval at which the swing clearance rows hold between its points:
        each gap between two consecutive points cut in equal pieces, as few as leave no piece
        longer than ``h /`` :data:`CLEARANCE_SUBDIVISIONS` (1/3, 2/3 for the trapezoid; 1/4, 3/4
        for Hermite-Simpson, whose midpoint is a point)."""
        p = self.grid.points_per_interval
        pieces = -(-CLEARANCE_SUBDIVISIONS // p)  # per gap, rounded up
        return [(j + i / pieces) / p for j in range(p) for i in range(1, pieces)]

    def _swing_interval_blocks(self) -> list[Block]:
        """Swing clearance between the points, one block per contact: the rows of
        :meth:`_swing_clearance` (m, >= 0) at each of :meth:`clearance_fractions` of every interval
        over which the contact is off its surfaces (not active at any of its points), on the
        scheme's own interpolant ``q(s) = integrate(q_l, dq(s))`` (:meth:`planner.schemes.Scheme.
        interpolate`: the curve :meth:`planner.solution.Solution.sample` gives and MuJoCo
        replays): z = (x_l, [x_m,] x_r, T_p), p = (qref_l, 1 / N_p). None where the environment is
        the ground alone: the flat-ground NLP is unchanged.

        Not in the intervals where the contact lifts off or touches down: there the smooth block's
        overhang (:func:`clearance_margin`, 6.2 cm) would make a toe that lifts off the ground under
        a stone's edge jump above the stone within the interval (rows off the other surfaces at
        s = 1/2 of those intervals: talos_stepping_stones 148 Ipopt iterations and an objective of
        3.54 instead of 31 and 0.80).

        A block of its own rather than rows of :meth:`_interval_block`: the forward kinematics
        couples ``dq_l``, ``v_l`` and the interval's accelerations in the Lagrangian Hessian, which
        only the swinging intervals of that contact then carry."""
        if all(name == GROUND for name in self.problem.environment.names):
            return []
        s = self.grid.points_per_interval
        fractions = self.clearance_fractions()
        blocks = []
        for i, c in enumerate(self.contacts):
            intervals = zip(self.grid.interval_phase(), self.grid.interval_points(), strict=True)
            swinging = [
                (n, p, points) for n, (p, points) in enumerate(intervals) if not self.active[i, points].any()
            ]
            if not swinging:
                continue
            xs = [ca.SX.sym(f"x{j}", self.n_x) for j in range(s + 1)]
            duration, qref, inv_n = ca.SX.sym("T"), ca.SX.sym("qref", self.nq), ca.SX.sym("inv_n")
            left = self.sym.integrate(qref, xs[0][self.slices["dq"]])
            v, a = [x[self.slices["v"]] for x in xs], [x[self.slices["a"]] for x in xs]
            frame = self.sym.frame_placement(self.problem.robot.contacts[c].frame)
            rows = []
            for fraction in fractions:
                dq = self.problem.scheme.interpolate(v, a, 0, duration * inv_n, fraction).dq
                rows += self._swing_clearance(c, *frame(self.sym.integrate(left, dq)))
            function = ca.Function(
                f"swing_interval_{c}",
                [ca.vertcat(*xs, duration), ca.vertcat(qref, inv_n)],
                [ca.vertcat(*rows), ca.SX(0)],
            )
            index = [self._interval_index(p, points) for _, p, points in swinging]
            params = [
                np.concatenate([self.guess.q[points[0]], [1.0 / self.grid.intervals_per_phase[p]]])
                for _, p, points in swinging
            ]
            block = Block(function, np.array(index, int), np.array(params))
            base = self._contact_row_names(c, "swing")
            for instance, (n, _, points) in enumerate(swinging):
                for j, fraction in enumerate(fractions):
                    names = [f"{name} of {c} at s = {fraction:.3g} of interval {n} starting" for name in base]
                    self._select(block, instance, j * len(base), names, 0.0, np.inf, int(points[0]))
            blocks.append(block)
        return blocks

    def _dynamics_names(self) -> list[str]:
        base = ["Newton-Euler force x", "force y", "force z", "torque x", "torque y", "torque z"]
        base = [f"dynamics {n}" for n in base]
        if self.full:
            base += [f"dynamics joint {name}" for name in self.problem.robot.joint_names]
        return base

    def _contact_row_names(self, contact: str, kind: str) -> list[str]:
        if kind == "eq":
            names = [f"sole position {a}" for a in "xyz"] + [f"sole orientation {a}" for a in "xyz"]
            if self.contact_vars[contact].model == "corner_forces":
                names += [f"net wrench lift row {r}" for r in range(6)]
            return names
        if kind == "ineq":
            return self.contact_vars[contact].inequality_names()
        corners = len(self.problem.robot.contacts[contact].swing_points())
        return [
            f"swing clearance corner C{i} above {surface}"
            for surface in self.swing_surfaces(contact)
            for i in range(1, corners + 1)
        ]

    def _keyframe_block(self, i: int) -> Block | None:
        """CoM and frame targets of keyframe i (postures are bounds): z = x_k."""
        kf, k = self.keyframes[i], self.keyframe_points[i]
        x, qref = ca.SX.sym("x", self.n_x), ca.SX.sym("qref", self.nq)
        q = self.sym.integrate(qref, x[self.slices["dq"]])
        rows, names = [], []
        if kf.com is not None:
            com = self.sym.com(q)
            for a in np.flatnonzero(np.isfinite(kf.com)):
                rows.append(com[a] - kf.com[a])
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
                rows.append(position[a] - target.position[a])
                names.append(f"keyframe {frame} position {'xyz'[a]}")
            if target.rotation is not None:
                rows.append(orientation_error(ca.DM(target.rotation), rotation))
                names += [f"keyframe {frame} orientation {a}" for a in "xyz"]
        if not rows:
            return None
        function = ca.Function(f"keyframe_{i}", [x, qref], [ca.vertcat(*rows), ca.SX(0)])
        block = Block(function, self._x_index(k)[None, :], self.guess.q[k][None, :])
        self._select(block, 0, 0, names, -kf.tolerance, kf.tolerance, k)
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
        block = Block(function, np.array([self._s_index(j) for j in stances], int), np.array(params))
        for i, j in enumerate(stances):
            stance = self.stances[j]
            names = [
                f"sole corner C{r // 4 + 1} {('+x', '-x', '+y', '-y')[r % 4]} edge of {stance.contact} "
                f"on {stance.surface}"
                for r in range(16)
            ]
            self._select(block, i, 0, names, -np.inf, 0.0, stance.first)
        return block

    def _time_block(self) -> Block:
        durations = ca.SX.sym("T", self.grid.n_phases)
        function = ca.Function(
            "time",
            [durations, ca.SX.sym("p", 0)],
            [ca.SX(0, 1), self.problem.weights["time"] * ca.sum1(durations)],
        )
        index = np.array([[self._t_index(p) for p in range(self.grid.n_phases)]])
        return Block(function, index, np.zeros((1, 0)))

    # ------------------------------------------------------------ bounds and guess
    def _bounds(self) -> None:
        K, nv, model = self.n_points, self.nv, self.model
        lbx = np.full((K, self.n_x), -np.inf)
        ubx = np.full((K, self.n_x), np.inf)
        x0 = np.zeros((K, self.n_x))
        guess = self.guess
        x0[:, self.slices["v"]] = guess.v
        x0[:, self.slices["a"]] = guess.a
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
                    raise ProblemError(
                        f"infeasible keyframe at point {k}: {joint} = {value:.4f} is outside its limits "
                        f"[{model.lowerPositionLimit[qi]:.4f}, {model.upperPositionLimit[qi]:.4f}]",
                        name=f"posture[{joint}]",
                        value=value,
                    )
                lbx[k, vi], ubx[k, vi] = max(lo, lbx[k, vi]), min(hi, ubx[k, vi])
        for end, flag in ((0, self.problem.start_at_rest), (K - 1, self.problem.end_at_rest)):
            if flag:
                lbx[end, self.slices["v"]] = ubx[end, self.slices["v"]] = 0.0
        if self.problem.end_static:  # held in static equilibrium at the last point
            for part in ("v", "a"):
                lbx[K - 1, self.slices[part]] = ubx[K - 1, self.slices[part]] = 0.0
        for i, c in enumerate(self.contacts):
            sl = self.slices[c]
            lbx[~self.loaded[i], sl] = ubx[~self.loaded[i], sl] = 0.0
            x0[:, sl] = guess.z[c]
            if self._point_wrench(c):
                lbx[:, sl.start + 3 : sl.start + 6] = ubx[:, sl.start + 3 : sl.start + 6] = 0.0
        if self.full:
            lbx[:, self.slices["tau"]], ubx[:, self.slices["tau"]] = -1.0, 1.0
            x0[:, self.slices["tau"]] = np.clip(guess.tau / self.tau_scale, -1, 1)
        x0 = np.clip(x0, lbx, ubx)
        t_lo = np.array([ph.duration[0] if ph.free else ph.duration for ph in self.problem.phases])
        t_hi = np.array([ph.duration[1] if ph.free else ph.duration for ph in self.problem.phases])
        n_st = self.n_stance_columns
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
        q = np.array([pin.integrate(self.model, self.guess.q[k], X[k, self.slices["dq"]]) for k in range(K)])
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


CLEARANCE_DEPTH = 0.5
"""Depth (m) below a surface (other than the ground) down to which its clearance rows reach."""

CLEARANCE_EDGE = 0.01
"""Width (m) of the smooth edge of a surface's clearance region."""

CLEARANCE_SUBDIVISIONS = 3
"""Pieces an interval is cut into, at least, by its points and the fractions at which the swing
clearance rows hold between them (:meth:`NLP.clearance_fractions`). Measured on talos_stairs
(trapezoidal; deepest sole corner in a tread's box, 200 samples per interval off at both ends):
without rows between the points 7.2 mm (3 knots per phase) and 6.2 mm (6); in 2 pieces (s = 1/2)
4.8 and 0.0 mm; in 3, 0.29 and 0.0 mm; in 4, 0.31 and 0.0 mm, with 41, 33 / 48, 44 / 42, 36 /
49, 43 Ipopt iterations. Hermite-Simpson in 6 pieces failed talos_hand_support (101 iterations,
Error_In_Step_Computation), in 4 it converges (65)."""

CLEARANCE_TOLERANCE = 0.002
"""Depth (m) a point at the edge of a surface's true box may reach below its plane while its
clearance row holds (:func:`clearance_margin`)."""


def clearance_margin(surface: Surface) -> float:
    r"""Margin (m) by which the smooth clearance block of :func:`clearance` overhangs ``surface``'s
    rectangle so that it contains the true box under it, to :data:`CLEARANCE_TOLERANCE` :math:`\delta`.

    At a point of the rectangle's edge (:math:`|u| = L`, :math:`|v| \le W`) the block's window
    is at least :math:`\sigma_L^2` (its lowest corner), and :math:`1 - \sigma^2 \le 2 (1 - \sigma)
    \le 2 e^{-x}` with :math:`x = (m - (\sqrt{L^2 + \epsilon^2} - L)) / \epsilon` and
    :math:`\sqrt{L^2 + \epsilon^2} - L \le \epsilon^2 / 2L`. The row lets the point sink
    :math:`D (1 - \sigma_L \sigma_W) \le 2 D e^{-x}` below the plane, which is at most
    :math:`\delta` when

    .. math::

        m = \epsilon \ln\frac{2 D}{\delta} + \frac{\epsilon^2}{2 \min(L, W)}

    (6.2 cm for :math:`\epsilon` = 1 cm, :math:`D` = 0.5 m, :math:`\delta` = 2 mm). Without it a toe
    1.8 cm inside a tread's edge could sit 3.6 cm under the tread, in its riser.
    """
    eps = CLEARANCE_EDGE
    smallest = min(surface.half_length, surface.half_width)
    return eps * np.log(2 * CLEARANCE_DEPTH / CLEARANCE_TOLERANCE) + eps**2 / (2 * smallest)


def clearance(surface: Surface, point: ca.SX) -> ca.SX:
    r"""Clearance (m, >= 0 required) of a world point (3,) off ``surface``: smooth, for swing rows.

    With :math:`(u, v, h)` the point in the surface frame (in-plane, and height along the
    outward normal), the row is :math:`h` for the ground (the point above z = 0), and for any
    other surface, of half sizes :math:`(L, W)`, the height above the top of a block
    :data:`CLEARANCE_DEPTH` deep under the rectangle widened by :math:`m` =
    :func:`clearance_margin` (so that it holds the true box), with smooth edges:

    .. math::

        h + D \, (1 - \sigma_L(u) \, \sigma_W(v)), \quad
        \sigma_L(u) = \sigma\Big(\frac{L + m - \sqrt{u^2 + \epsilon^2}}{\epsilon}\Big)

    (:math:`\sigma` the logistic function, :math:`\epsilon` = :data:`CLEARANCE_EDGE`). Over the
    rectangle (:math:`\sigma_L \sigma_W \approx 1`) the point stays above it; a few
    :math:`\epsilon` outside its edges the row lets the point go down to :math:`D` below the
    plane (beside a step, below a table's edge). Unlike a clearance above the plane alone (which
    would keep a foot stepping up above the step's plane from lift-off on) or a max over
    surfaces of the height above each (not differentiable), it is smooth in :math:`q`.
    """
    local = ca.mtimes(ca.DM(surface.rotation.T), point - ca.DM(surface.translation))
    if surface.name == GROUND:
        return local[2]
    eps = CLEARANCE_EDGE

    def inside(coordinate: ca.SX, half: float) -> ca.SX:
        return 1 / (1 + ca.exp(-(half - ca.sqrt(coordinate**2 + eps**2)) / eps))

    margin = clearance_margin(surface)
    window = inside(local[0], surface.half_length + margin) * inside(local[1], surface.half_width + margin)
    return local[2] + CLEARANCE_DEPTH * (1 - window)


def _rate(values: list[ca.SX], step: ca.SX) -> ca.SX:
    """``integral |dx/dt|^2 dt`` of a sequence sampled every ``step`` s, by finite
    differences: ``sum |x_j+1 - x_j|^2 / step``."""
    return sum(ca.sumsqr(x1 - x0) for x0, x1 in zip(values[:-1], values[1:], strict=True)) / step
