r"""Limits between the points: the joint position, velocity and torque limits and the CWC of the
planned wrench hold over the whole of every interval, on the scheme's own interpolant.

Within an interval of length ``h`` each of these channels is a polynomial in ``s = (t - t_k) / h``
(:mod:`planner.schemes`): with ``p`` points per interval the wrenches and the torques (the
Lagrange interpolant of the points) have degree ``p``, the velocity ``p + 1`` and the
configuration of a one-degree-of-freedom joint ``q_k + dq(s)`` degree ``p + 2``. A polynomial of
degree ``d`` on ``[0, 1]`` is a convex combination of its Bernstein coefficients
:math:`b_0 .. b_d`,

.. math::

    x(s) = \sum_{j=0}^{d} b_j \binom{d}{j} s^j (1 - s)^{d - j}, \qquad b_0 = x(0), \; b_d = x(1),

so a convex set (a box of limits, the cone) that holds the coefficients holds the whole curve: a
certified bound, not a sample. The ends are the points, whose rows and bounds are already in
the NLP; the rows here put the interior coefficients :math:`b_1 .. b_{d-1}` (each linear in the
interval's variables: the interpolant's values at ``d + 1`` fractions times a constant matrix)
inside the same limits:

* joint positions, degree 3 (trapezoid) or 4 (Hermite–Simpson): 2 or 3 rows per joint, scaled to
  ``[-1, 1]`` over the joint's range;
* joint velocities, degree 2 or 3: 1 or 2 rows per joint, scaled by the limit;
* torques (full dynamics; the torque variables' interpolant) and the CWC of each contact loaded
  at a point of the interval, degree 1 or 2: no row for the trapezoid, whose linear
  interpolant of a linear constraint holds between the points already (a convex combination of
  the points), one coefficient for Hermite–Simpson, whose quadratic through the ends and the
  midpoint is not (its coefficient ``2 x_m - (x_k + x_k+1) / 2`` can leave the set when the
  midpoint is on its boundary).

The coefficients bound the curve from outside: the rows are sufficient, not necessary, and cost
a little of the set near its boundary (docs/benchmarks.md, "Limits between the points").
"""

from __future__ import annotations

from collections.abc import Mapping
from math import comb

import casadi as ca
import numpy as np
import pinocchio as pin

from planner.assembly import Block, Constants
from planner.dynamics import ContactVariables
from planner.layout import Layout
from planner.schedule import Schedule
from planner.symbolic import SymbolicModel


def bernstein_matrix(degree: int) -> np.ndarray:
    """(degree + 1, degree + 1) ``M`` with ``b = M x``: the Bernstein coefficients ``b`` of the
    polynomial of ``degree`` on ``[0, 1]`` whose values at the fractions ``j / degree`` are ``x``."""
    s = np.arange(degree + 1) / degree
    basis = [[comb(degree, j) * si**j * (1 - si) ** (degree - j) for j in range(degree + 1)] for si in s]
    return np.linalg.inv(basis)


def _interior(values: list[ca.SX]) -> list[ca.SX]:
    """The interior Bernstein coefficients of the polynomial through ``values`` at equal fractions."""
    matrix = bernstein_matrix(len(values) - 1)
    n = len(values)
    return [sum(float(matrix[j, i]) * values[i] for i in range(n)) for j in range(1, n - 1)]


def one_dof_joints(model: pin.Model) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Configuration and velocity indices and names of the one-degree-of-freedom joints."""
    joints = [j for j in range(2, model.njoints) if model.nqs[j] == 1 and model.nvs[j] == 1]
    iq = np.array([model.idx_qs[j] for j in joints], int)
    iv = np.array([model.idx_vs[j] for j in joints], int)
    return iq, iv, [model.names[j] for j in joints]


class BetweenPoints:
    """The rows keeping the limits and the cones between the points (see the module docstring).

    Parameters
    ----------
    schedule:
        The schedule: its grid and scheme, which contact is loaded at which point.
    layout:
        Where the variables are in a point's column.
    contact_vars:
        Each contact's variables, in the schedule's contact order.
    torques:
        Whether the torques are variables (full dynamics).
    torque_limit:
        The bound of the scaled torques, as at the points: the fraction of the limits a plan
        may use (:attr:`planner.problem.Problem.torque_fraction`, the tracking margin).
    """

    def __init__(
        self,
        schedule: Schedule,
        layout: Layout,
        contact_vars: Mapping[str, ContactVariables],
        torques: bool,
        torque_limit: float = 1.0,
    ) -> None:
        self.schedule, self.layout = schedule, layout
        self.contact_vars, self.torques, self.torque_limit = contact_vars, torques, torque_limit

    def block(self, sym: SymbolicModel, qref: np.ndarray) -> Block:
        """One block mapped over the intervals: z = (x_l, [x_m,] x_r, T_p), p = (qref_l, 1 / N_p,
        the limits); the rows of the module docstring, scaled to ``[-1, 1]`` (limits) or ``<= 0``
        (cones); a joint with an infinite limit (or a range of zero, held by its bounds at the
        points) gets no row for it."""
        model, grid, sl = sym.model, self.schedule.grid, self.layout.slices
        p = grid.points_per_interval
        iq, iv, names = one_dof_joints(model)
        lo, hi = model.lowerPositionLimit[iq], model.upperPositionLimit[iq]
        limited = (lo > -1e10) & (hi < 1e10) & (hi > lo)
        vmax = model.velocityLimit[iv]
        fast = (vmax < 1e10) & (vmax > 0)
        xs = [ca.SX.sym(f"x{j}", self.layout.n_x) for j in range(p + 1)]
        duration, q0, inv_n = ca.SX.sym("T"), ca.SX.sym("qref", model.nq), ca.SX.sym("inv_n")
        h = duration * inv_n
        v, a = [x[sl["v"]] for x in xs], [x[sl["a"]] for x in xs]
        constants = Constants()
        mid, half = constants.dense((hi + lo)[limited] / 2), constants.dense((hi - lo)[limited] / 2)
        speed = constants.dense(vmax[fast])
        left = q0[iq[limited]] + xs[0][sl["dq"]][iv[limited]]

        def values(degree: int, channel: str) -> list:
            fractions = [j / degree for j in range(degree + 1)]
            return [getattr(grid.scheme.interpolate(v, a, 0, h, s), channel) for s in fractions]

        groups: list[tuple[str, list[ca.SX], list[str], float, float]] = []
        positions = _interior([(left + dq[iv[limited]] - mid) / half for dq in values(p + 2, "dq")])
        joint_names = [n for n, keep in zip(names, limited, strict=True) if keep]
        groups.append(("joint position", positions, joint_names, -1.0, 1.0))
        speeds = _interior([vs[iv[fast]] / speed for vs in values(p + 1, "v")])
        fast_names = [n for n, keep in zip(names, fast, strict=True) if keep]
        groups.append(("joint velocity", speeds, fast_names, -1.0, 1.0))
        if self.torques and p > 1:
            torques = _interior([x[sl["tau"]] for x in xs])
            limit = self.torque_limit
            groups.append(("joint torque", torques, list(model.names[2:]), -limit, limit))
        cones = {}
        if p > 1:
            for c, variables in self.contact_vars.items():
                m = variables.symbolic(constants)
                kept = len(variables.kept_inequality_names())
                coefficients = _interior([x[sl[c]] for x in xs])
                cones[c] = [variables.inequalities(z, m)[:kept] for z in coefficients]
        rows, offsets = [], {}
        for kind, coefficients, _, _, _ in groups:
            for j, coefficient in enumerate(coefficients):
                offsets[kind, j] = sum(r.numel() for r in rows)
                rows.append(coefficient)
        for c, coefficients in cones.items():
            for j, coefficient in enumerate(coefficients):
                offsets[c, j] = sum(r.numel() for r in rows)
                rows.append(coefficient)
        function = ca.Function(
            "between_points",
            [ca.vertcat(*xs, duration), ca.vertcat(q0, inv_n, constants.symbol)],
            [ca.vertcat(*rows), ca.SX(0)],
        )
        intervals = list(zip(grid.interval_phase(), grid.interval_points(), strict=True))
        index = [self.layout.interval_index(phase, points) for phase, points in intervals]
        params = [
            np.r_[qref[points[0]], 1.0 / grid.intervals_per_phase[phase], constants.values]
            for phase, points in intervals
        ]
        block = Block(function, np.array(index, int), np.array(params))
        for n, (_, points) in enumerate(intervals):
            where = f"of interval {n} starting"
            for kind, coefficients, joints, lb, ub in groups:
                d = len(coefficients) + 1
                for j in range(len(coefficients)):
                    labels = [f"{kind} {joint} Bernstein coefficient {j + 1}/{d} {where}" for joint in joints]
                    block.select(n, offsets[kind, j], labels, lb, ub, int(points[0]))
            for c, coefficients in cones.items():
                i = self.schedule.contacts.index(c)
                if not self.schedule.loaded[i, points].any():
                    continue
                d = len(coefficients) + 1
                for j in range(len(coefficients)):
                    labels = [
                        f"{name} of {c} Bernstein coefficient {j + 1}/{d} {where}"
                        for name in self.contact_vars[c].kept_inequality_names()
                    ]
                    block.select(n, offsets[c, j], labels, -np.inf, 0.0, int(points[0]))
        return block
