"""The symbolic rows and running costs of one point and of one interval of the grid.

:class:`Residuals` builds the two SX functions the NLP's blocks map (:mod:`planner.nlp`): per
point, of its column ``x_k`` (:class:`planner.layout.Layout`), the dynamics residual (the
:class:`planner.dynamics.DynamicsModel`), per contact the sole pose on its foothold and the
contact model's rows (:class:`planner.dynamics.ContactVariables`), the swing clearance
(:class:`planner.clearance.SwingClearance`), the sole velocity and the running cost; per
interval, the scheme's collocation defects (:class:`planner.schemes.Scheme`) and the wrench rate
and jerk costs. Configurations are ``q = integrate(q_ref, dq)`` around a reference ``q_ref``
given as a parameter (the initial guess).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import casadi as ca
import numpy as np
import pinocchio as pin

from planner.assembly import Constants
from planner.clearance import SwingClearance
from planner.constants import GRAVITY
from planner.contact import wrench_unit
from planner.cwc import ContactWrenchCone
from planner.dynamics import ContactVariables, DynamicsModel
from planner.errors import ProblemError
from planner.layout import Layout
from planner.problem import Problem
from planner.schedule import Stance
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


def _rate(values: list[ca.SX], step: ca.SX) -> ca.SX:
    """``integral |dx/dt|^2 dt`` of a sequence sampled every ``step`` s, by finite
    differences: ``sum |x_j+1 - x_j|^2 / step``."""
    return sum(ca.sumsqr(x1 - x0) for x0, x1 in zip(values[:-1], values[1:], strict=True)) / step


class Residuals:
    """The per-point and per-interval SX functions of ``problem``.

    Parameters
    ----------
    problem:
        The problem (robot, environment, scheme, weights, user costs).
    stances:
        The schedule's stances.
    layout:
        Where the variables are in a point's column.
    contact_vars, cones:
        Each contact's variables and planning cone, in the schedule's contact order.
    dynamics:
        The dynamics model.
    swing:
        The swing clearance rows.
    """

    def __init__(
        self,
        problem: Problem,
        stances: list[Stance],
        layout: Layout,
        contact_vars: Mapping[str, ContactVariables],
        cones: Mapping[str, ContactWrenchCone],
        dynamics: DynamicsModel,
        swing: SwingClearance,
    ) -> None:
        self.problem = problem
        self.sym = symbolic_model(problem.robot.model)
        self.slices = layout.slices
        self.n_x = layout.n_x
        self.contacts = list(contact_vars)
        self.contact_vars, self.cones = contact_vars, cones
        self.dynamics = dynamics
        self.swing = swing
        self.weight = problem.robot.mass * GRAVITY
        self.tau_scale = np.maximum(problem.robot.tau_max, 1e-3)
        self.tilted = any(
            not np.array_equal(problem.environment.surface(s.surface).rotation, np.eye(3)) for s in stances
        )
        """Whether a stance is on a surface that is not horizontal (else the sole pose rows leave
        the rotation parameters out: the same rows, and Hessian pattern, as on flat ground)."""

    def point_function(self) -> tuple[ca.Function, np.ndarray]:
        """The per-point SX function: ``(x, qref, footholds, planes, constants) -> (dynamics,
        contact equalities, contact inequalities, swing clearance, sole velocity, running cost)``,
        each of all contacts; ``planes`` holds each contact's surface placement: per contact the
        rotation (row-major) and centre (m) in the world (12 entries); ``constants`` the problem's
        numbers (:class:`planner.assembly.Constants`: the contact models' matrices, the weights,
        the reference posture, the surfaces the soles clear), whose values come second."""
        nc = len(self.contacts)
        x = ca.SX.sym("x", self.n_x)
        qref = ca.SX.sym("qref", self.problem.robot.model.nq)
        target = ca.SX.sym("target", 3 * nc)
        planes = ca.SX.sym("planes", 12 * nc)
        constants = Constants()
        m = {c: self.contact_vars[c].symbolic(constants) for c in self.contacts}
        v, a, tau = x[self.slices["v"]], x[self.slices["a"]], x[self.slices["tau"]]
        q = self.sym.integrate(qref, x[self.slices["dq"]])
        z = {c: x[self.slices[c]] for c in self.contacts}
        w = {c: self.contact_vars[c].wrench(z[c], m[c]) for c in self.contacts}
        frames = [self.problem.robot.contacts[c].frame for c in self.contacts]
        wrenches = [w[c] for c in self.contacts]
        dynamics = self.dynamics.residual(
            self.sym, frames, q, v, a, wrenches, tau, self.weight, self.tau_scale
        )
        equalities, inequalities, swing = self.contact_rows(q, z, target, planes, m, constants)
        velocities = ca.vertcat(*[self.sym.frame_velocity(frame)(q, v) for frame in frames])
        running = self.running_cost(q, v, a, w, tau, constants)
        function = ca.Function(
            "point",
            [x, qref, target, planes, constants.symbol],
            [dynamics, equalities, inequalities, swing, velocities, running],
            ["x", "qref", "target", "planes", "constants"],
            ["dynamics", "contact_eq", "contact_ineq", "swing", "sole_velocity", "running"],
            {"cse": True},
        )
        return function, constants.values

    def contact_rows(
        self,
        q: ca.SX,
        z: dict[str, ca.SX],
        target: ca.SX,
        planes: ca.SX,
        m: Mapping[str, Mapping[str, ca.SX]],
        constants: Constants,
    ) -> tuple[ca.SX, ca.SX, ca.SX]:
        """Per contact: sole pose on its foothold ``target`` (x, y, yaw in the plane whose
        rotation and centre ``planes`` holds) plus the contact model's equalities; the contact
        model's inequalities (CWC rows); the swing clearance (m) of the contact's swing points
        (:meth:`planner.clearance.SwingClearance.rows`, kept >= 0 while the contact is off the
        surfaces). ``m``: each contact model's matrices
        (:meth:`planner.dynamics.ContactVariables.symbolic`); the surfaces are parameters of
        ``constants``."""
        equalities, inequalities, swing = [], [], []
        for i, c in enumerate(self.contacts):
            surface = self.problem.robot.contacts[c]
            position, rotation = self.sym.frame_placement(surface.frame)(q)
            xy_yaw = target[3 * i : 3 * i + 3]
            plane = planes[12 * i : 12 * i + 12]
            in_plane, sole_rotation = ca.vertcat(xy_yaw[0], xy_yaw[1], 0), _yaw_rotation(xy_yaw[2])
            if self.tilted:
                plane_rotation = ca.reshape(plane[:9], 3, 3).T  # row-major parameters
                in_plane = ca.mtimes(plane_rotation, in_plane)
                sole_rotation = ca.mtimes(plane_rotation, sole_rotation)
            equalities.append(
                ca.vertcat(
                    position - (plane[9:] + in_plane),
                    orientation_error(sole_rotation, rotation),
                    self.contact_vars[c].equalities(z[c], m[c]),
                )
            )
            inequalities.append(self.contact_vars[c].inequalities(z[c], m[c]))
            swing += self.swing.rows(c, position, rotation, self.swing.parameters(c, constants))
        return ca.vertcat(*equalities), ca.vertcat(*inequalities), ca.vertcat(*swing)

    def contact_row_names(self, contact: str, kind: str) -> list[str]:
        """Names of a contact's rows of :meth:`contact_rows`: its equalities (``kind="eq"``),
        inequalities (``"ineq"``) or swing clearance rows (``"swing"``)."""
        if kind == "eq":
            pose = [f"sole position {a}" for a in "xyz"] + [f"sole orientation {a}" for a in "xyz"]
            return pose + self.contact_vars[contact].equality_names()
        if kind == "ineq":
            return self.contact_vars[contact].inequality_names()
        return self.swing.row_names(contact)

    def running_cost(
        self, q: ca.SX, v: ca.SX, a: ca.SX, w: dict[str, ca.SX], tau: ca.SX, constants: Constants
    ) -> ca.SX:
        """The integrand of the default costs (:data:`planner.problem.DEFAULT_WEIGHTS`) and the
        user's: wrenches ``w`` are in m g, torques in the planning sole's
        :func:`planner.contact.wrench_unit` (the CoP shift they cause). The weights (a zero one
        drops its term), the reference posture and the units are parameters of ``constants``."""
        weight = constants.sparse_each(self.problem.weights)
        posture = self.sym.difference(constants.dense(self.problem.q0), q)[6:]
        units = {c: constants.dense(wrench_unit(k.half_length, k.half_width)) for c, k in self.cones.items()}
        running = (
            weight["posture"] * ca.sumsqr(posture)
            + weight["velocity"] * ca.sumsqr(v)
            + weight["acceleration"] * ca.sumsqr(a)
            + weight["wrench"] * sum(ca.sumsqr(w[c] / units[c]) for c in self.contacts)
        )
        if self.dynamics.torques:
            running += weight["torque"] * ca.sumsqr(tau)
        knot = Knot(
            q,
            v,
            a,
            tau * ca.DM(self.tau_scale) if self.dynamics.torques else None,
            {c: self.weight * w[c] for c in self.contacts},
            self.sym,
        )
        for cost in self.problem.costs:
            term = cost.fn(knot)
            if not isinstance(term, (ca.SX, float, int)) or ca.SX(term).numel() != 1:
                raise ProblemError(
                    f"cost {cost.name!r} must return a CasADi scalar", name=f"cost {cost.name}", value=term
                )
            running += constants.sparse(cost.weight) * term
        return running

    def interval_function(self) -> tuple[ca.Function, np.ndarray]:
        """The per-interval SX function: ``(x_0..x_s, qref_0..qref_s, h, constants) -> (defects,
        rate cost)`` of an interval of length ``h`` (s) through its ``s + 1`` points, and the
        values of ``constants`` (the rate weights, the contact models' matrices:
        :class:`planner.assembly.Constants`)."""
        s = self.problem.scheme.points_per_interval
        xs = [ca.SX.sym(f"x{j}", self.n_x) for j in range(s + 1)]
        qrefs = [ca.SX.sym(f"qref{j}", self.problem.robot.model.nq) for j in range(s + 1)]
        h = ca.SX.sym("h")
        qs = [self.sym.integrate(qr, x[self.slices["dq"]]) for qr, x in zip(qrefs, xs, strict=True)]
        defects = self.problem.scheme.defects(
            self.sym.difference,
            qs,
            [x[self.slices["v"]] for x in xs],
            [x[self.slices["a"]] for x in xs],
            h,
        )
        constants = Constants()
        weight = constants.sparse_each(self.problem.weights)
        rate = weight["jerk"] * _rate([x[self.slices["a"]] for x in xs], h / s)
        for c in self.contacts:
            m = self.contact_vars[c].symbolic(constants)
            wrenches = [self.contact_vars[c].wrench(x[self.slices[c]], m) for x in xs]
            rate += weight["wrench_rate"] * _rate(wrenches, h / s)
        function = ca.Function("interval", [*xs, *qrefs, h, constants.symbol], [defects, rate], {"cse": True})
        return function, constants.values
